//! glTF 2.0 (`.gltf` and `.glb`): morph-target and skinned animations baked to vertex frames.
//!
//! Every mesh primitive of the scene (or of the meshes picked by name) is merged into one
//! topology, nodes taken depth-first in scene order, primitives in mesh order. Each frame
//! evaluates the node hierarchy at time `t`:
//! 1. animated node transforms (translation, rotation, scale; LINEAR, STEP or CUBICSPLINE),
//! 2. morph targets: `base + sum_k weight_k * delta_k` at the interpolated weights,
//! 3. skinned primitives: linear blend skinning with `world(joint) * inverse_bind`; the mesh
//!    node's own transform is ignored, as the spec says. Unskinned primitives (including rigid
//!    parts parented to animated nodes) take their node's world transform.
//!
//! Each animation of the file becomes one sequence of the character, baked at a chosen rate.
//! A file without animations gives one single-frame sequence `rest`.

use crate::character::{Character, Sequence};
use anyhow::{anyhow, bail, Context, Result};
use base64::Engine as _;
use glam::{Mat4, Quat, Vec3};
use gltf::animation::{Interpolation, Property};
use gltf::mesh::Mode;
use std::path::Path;

/// How to import a glTF file.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfOptions {
    /// Baking rate in frames per second.
    pub fps: f32,
    /// A looping bake leaves out the frame at the very end (it equals the first).
    pub looping: bool,
    /// Meshes (by name) that form the character; `None` takes every mesh of the scene.
    pub meshes: Option<Vec<String>>,
    /// The animation to bake; `None` bakes every animation as its own sequence.
    pub animation: Option<String>,
}

impl Default for GltfOptions {
    fn default() -> Self {
        GltfOptions {
            fps: 30.0,
            looping: false,
            meshes: None,
            animation: None,
        }
    }
}

/// Loads `path` and bakes its animations (see the module docs). The character is not welded;
/// see [`super::weld`].
pub fn load(path: &Path, options: &GltfOptions) -> Result<Character> {
    load_with_progress(path, options, &mut |_, _, _| {})
}

/// [`load`], calling `on_frame(animation, done, total)` as frames are baked.
pub fn load_with_progress(
    path: &Path,
    options: &GltfOptions,
    on_frame: &mut dyn FnMut(&str, usize, usize),
) -> Result<Character> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let scene = Scene::parse(&bytes, path.parent().unwrap_or(Path::new("")), options)
        .with_context(|| format!("glTF {}", path.display()))?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    scene
        .bake(&name, options, on_frame)
        .with_context(|| format!("glTF {}", path.display()))
}

/// The names of the animations in a glTF file, in file order (unnamed ones as `animation<i>`).
pub fn animation_names(path: &Path) -> Result<Vec<String>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let gltf = gltf::Gltf::from_slice(&bytes).with_context(|| format!("{} is not valid glTF", path.display()))?;
    Ok(gltf.animations().map(|a| animation_name(&a)).collect())
}

fn animation_name(a: &gltf::Animation) -> String {
    a.name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("animation{}", a.index()))
}

/// A node's rest transform.
#[derive(Debug, Clone, Copy)]
struct Trs {
    translation: Vec3,
    rotation: Quat,
    scale: Vec3,
}

impl Trs {
    fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// One primitive's geometry, with where its vertices land in the merged topology.
struct Part {
    node: usize,
    skin: Option<usize>,
    positions: Vec<Vec3>,
    /// Position deltas per morph target (empty vectors for targets without positions).
    targets: Vec<Vec<Vec3>>,
    /// Per vertex: the (joint slot, weight) influences with non-zero weight.
    influences: Vec<Vec<(usize, f32)>>,
}

struct Skin {
    joints: Vec<usize>,
    inverse_bind: Vec<Mat4>,
}

/// An animation channel, its outputs flattened (`width` floats per value).
struct Channel {
    node: usize,
    property: Property,
    interpolation: Interpolation,
    times: Vec<f32>,
    values: Vec<f32>,
    width: usize,
}

struct Animation {
    name: String,
    channels: Vec<Channel>,
    start: f32,
    end: f32,
}

/// Everything needed to evaluate the file at any time.
struct Scene {
    rest: Vec<Trs>,
    parent: Vec<Option<usize>>,
    /// Nodes ordered so that a parent comes before its children.
    order: Vec<usize>,
    /// Default morph weights per node (node weights, else mesh weights, else zeros).
    rest_weights: Vec<Vec<f32>>,
    parts: Vec<Part>,
    skins: Vec<Skin>,
    triangles: Vec<[u32; 3]>,
    uvs: Option<Vec<[f32; 2]>>,
    animations: Vec<Animation>,
}

impl Scene {
    fn parse(bytes: &[u8], base_dir: &Path, options: &GltfOptions) -> Result<Scene> {
        // Name an unsupported required extension before validation calls it merely invalid.
        let unchecked =
            gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| anyhow!("not a valid glTF 2.0 file: {e}"))?;
        if let Some(ext) = unchecked.extensions_required().next() {
            bail!("unsupported glTF feature: required extension {ext}");
        }
        let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| anyhow!("not a valid glTF 2.0 file: {e}"))?;
        let buffers = load_buffers(&gltf, base_dir)?;
        let get = |b: gltf::Buffer| buffers.get(b.index()).map(|v| v.as_slice());

        let node_count = gltf.nodes().count();
        let mut parent = vec![None; node_count];
        for node in gltf.nodes() {
            for child in node.children() {
                parent[child.index()] = Some(node.index());
            }
        }
        let mut order = Vec::with_capacity(node_count);
        let mut stack: Vec<usize> = (0..node_count).filter(|&n| parent[n].is_none()).rev().collect();
        let nodes: Vec<gltf::Node> = gltf.nodes().collect();
        while let Some(n) = stack.pop() {
            order.push(n);
            stack.extend(
                nodes[n]
                    .children()
                    .map(|c| c.index())
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev(),
            );
        }
        if order.len() != node_count {
            bail!("the node hierarchy is not a tree (a cycle, or a node with two parents)");
        }
        let rest = nodes
            .iter()
            .map(|n| {
                let (t, r, s) = n.transform().decomposed();
                Trs {
                    translation: Vec3::from(t),
                    rotation: Quat::from_array(r).normalize(),
                    scale: Vec3::from(s),
                }
            })
            .collect();
        let rest_weights = nodes
            .iter()
            .map(|n| {
                let targets = n
                    .mesh()
                    .and_then(|m| m.primitives().map(|p| p.morph_targets().len()).max())
                    .unwrap_or(0);
                let w = n.weights().or_else(|| n.mesh().and_then(|m| m.weights()));
                let mut w = w.map(|w| w.to_vec()).unwrap_or_default();
                w.resize(targets.max(w.len()), 0.0);
                w
            })
            .collect();

        // The scene's nodes, in hierarchy order.
        let scene = gltf
            .default_scene()
            .or_else(|| gltf.scenes().next())
            .ok_or_else(|| anyhow!("the file has no scene"))?;
        // Meshes are taken depth-first in scene order (roots as listed, children in order).
        let mut scene_order = Vec::new();
        let mut stack: Vec<gltf::Node> = scene.nodes().collect();
        stack.reverse();
        while let Some(n) = stack.pop() {
            scene_order.push(n.index());
            let children: Vec<gltf::Node> = n.children().collect();
            stack.extend(children.into_iter().rev());
        }
        if let Some(wanted) = &options.meshes {
            let available: Vec<&str> = gltf.meshes().filter_map(|m| m.name()).collect();
            for w in wanted {
                if !available.contains(&w.as_str()) {
                    bail!("no mesh named '{w}' (meshes: {})", available.join(", "));
                }
            }
        }

        let mut parts = Vec::new();
        let mut triangles = Vec::new();
        let mut uvs: Vec<Option<[f32; 2]>> = Vec::new();
        let mut used_skins: Vec<usize> = Vec::new();
        for &n in &scene_order {
            let node = &nodes[n];
            let Some(mesh) = node.mesh() else { continue };
            if let Some(wanted) = &options.meshes {
                if !mesh.name().is_some_and(|name| wanted.iter().any(|w| w == name)) {
                    continue;
                }
            }
            let mesh_label = mesh
                .name()
                .map(|s| format!("'{s}'"))
                .unwrap_or_else(|| format!("#{}", mesh.index()));
            for primitive in mesh.primitives() {
                let label = format!("mesh {mesh_label} primitive {}", primitive.index());
                let offset = uvs.len() as u32;
                let (part, prim_triangles, prim_uvs) =
                    read_primitive(node, &primitive, &get).with_context(|| label.clone())?;
                if let Some(s) = part.skin {
                    if !used_skins.contains(&s) {
                        used_skins.push(s);
                    }
                }
                triangles.extend(prim_triangles.into_iter().map(|t| t.map(|v| v + offset)));
                match prim_uvs {
                    Some(t) => uvs.extend(t.into_iter().map(Some)),
                    None => uvs.extend(std::iter::repeat_n(None, part.positions.len())),
                }
                parts.push(part);
            }
        }
        if parts.is_empty() {
            bail!("the scene has no mesh to import");
        }

        let mut skins = Vec::new();
        for skin in gltf.skins() {
            let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
            let inverse_bind = match skin.reader(get).read_inverse_bind_matrices() {
                Some(m) => m.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
                None => vec![Mat4::IDENTITY; joints.len()],
            };
            if inverse_bind.len() < joints.len() {
                bail!(
                    "skin {}: {} inverse bind matrices for {} joints",
                    skin.index(),
                    inverse_bind.len(),
                    joints.len()
                );
            }
            skins.push(Skin { joints, inverse_bind });
        }
        for part in &parts {
            if let Some(s) = part.skin {
                let joints = skins[s].joints.len();
                if let Some(bad) = part.influences.iter().flatten().find(|(j, _)| *j >= joints) {
                    bail!(
                        "skin {s}: a vertex uses joint {} but the skin has {joints} joints",
                        bad.0
                    );
                }
            }
        }

        let mut animations = Vec::new();
        for a in gltf.animations() {
            let name = animation_name(&a);
            if options.animation.as_ref().is_some_and(|w| *w != name) {
                continue;
            }
            animations.push(read_animation(&a, &get, name.clone()).with_context(|| format!("animation '{name}'"))?);
        }
        if let Some(wanted) = &options.animation {
            if animations.is_empty() {
                let names: Vec<String> = gltf.animations().map(|a| animation_name(&a)).collect();
                bail!(
                    "no animation named '{wanted}' (animations: {})",
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                );
            }
        }

        let uvs = uvs.iter().copied().collect::<Option<Vec<_>>>();
        Ok(Scene {
            rest,
            parent,
            order,
            rest_weights,
            parts,
            skins,
            triangles,
            uvs,
            animations,
        })
    }

    fn bake(
        &self,
        name: &str,
        options: &GltfOptions,
        on_frame: &mut dyn FnMut(&str, usize, usize),
    ) -> Result<Character> {
        let mut sequences = Vec::new();
        if self.animations.is_empty() {
            sequences.push(Sequence {
                name: "rest".into(),
                fps: options.fps,
                looping: options.looping,
                frames: vec![self.evaluate(None, 0.0)],
                root_motion: None,
            });
        }
        for (i, anim) in self.animations.iter().enumerate() {
            let times = bake_times(anim.start, anim.end, options.fps, options.looping);
            let mut frames = Vec::with_capacity(times.len());
            for (f, &t) in times.iter().enumerate() {
                frames.push(self.evaluate(Some(i), t));
                on_frame(&anim.name, f + 1, times.len());
            }
            sequences.push(Sequence {
                name: anim.name.clone(),
                fps: options.fps,
                looping: options.looping,
                frames,
                root_motion: None,
            });
        }
        Ok(Character {
            name: name.to_string(),
            vertex_count: self.parts.iter().map(|p| p.positions.len()).sum(),
            triangles: self.triangles.clone(),
            uvs: self.uvs.clone(),
            source_vertices: None,
            sequences,
        })
    }

    /// All vertex positions at time `t` of animation `anim` (`None`: the rest pose).
    fn evaluate(&self, anim: Option<usize>, t: f32) -> Vec<[f32; 3]> {
        let mut trs = self.rest.clone();
        let mut weights = self.rest_weights.clone();
        if let Some(a) = anim {
            let mut value = Vec::new();
            for ch in &self.animations[a].channels {
                sample(ch, t, &mut value);
                let node = &mut trs[ch.node];
                match ch.property {
                    Property::Translation => node.translation = Vec3::from_slice(&value),
                    Property::Rotation => node.rotation = Quat::from_slice(&value).normalize(),
                    Property::Scale => node.scale = Vec3::from_slice(&value),
                    Property::MorphTargetWeights => {
                        let w = &mut weights[ch.node];
                        w.resize(w.len().max(value.len()), 0.0);
                        w[..value.len()].copy_from_slice(&value);
                    }
                }
            }
        }
        let mut world = vec![Mat4::IDENTITY; self.rest.len()];
        for &n in &self.order {
            let local = trs[n].matrix();
            world[n] = match self.parent[n] {
                Some(p) => world[p] * local,
                None => local,
            };
        }
        let joint_matrices: Vec<Vec<Mat4>> = self
            .skins
            .iter()
            .map(|s| {
                s.joints
                    .iter()
                    .zip(&s.inverse_bind)
                    .map(|(&j, ibm)| world[j] * *ibm)
                    .collect()
            })
            .collect();

        let mut out = Vec::with_capacity(self.parts.iter().map(|p| p.positions.len()).sum());
        for part in &self.parts {
            let w = &weights[part.node];
            for (v, &base) in part.positions.iter().enumerate() {
                let mut p = base;
                for (k, delta) in part.targets.iter().enumerate() {
                    let wk = w.get(k).copied().unwrap_or(0.0);
                    if wk != 0.0 && !delta.is_empty() {
                        p += wk * delta[v];
                    }
                }
                let placed = match part.skin {
                    Some(s) => part.influences[v]
                        .iter()
                        .map(|&(j, wj)| wj * joint_matrices[s][j].transform_point3(p))
                        .sum(),
                    None => world[part.node].transform_point3(p),
                };
                out.push(placed.to_array());
            }
        }
        out
    }
}

/// Sample times of a bake: every `1/fps` from `start`; a looping bake stops one step before
/// `end` (the loop returns to the start), a non-looping one includes `end`.
pub fn bake_times(start: f32, end: f32, fps: f32, looping: bool) -> Vec<f32> {
    let duration = (end - start).max(0.0);
    let steps = (duration * fps).round() as usize;
    let count = if looping { steps.max(1) } else { steps + 1 };
    (0..count).map(|i| start + (i as f32 / fps).min(duration)).collect()
}

/// The value of `ch` at time `t`, clamped to the first and last keys.
fn sample(ch: &Channel, t: f32, out: &mut Vec<f32>) {
    let w = ch.width;
    let cubic = ch.interpolation == Interpolation::CubicSpline;
    // For CUBICSPLINE each key stores [in-tangent, value, out-tangent].
    let value = |k: usize| -> &[f32] {
        let stride = if cubic { 3 * w } else { w };
        let start = k * stride + if cubic { w } else { 0 };
        &ch.values[start..start + w]
    };
    out.clear();
    let last = ch.times.len() - 1;
    if t <= ch.times[0] || last == 0 {
        out.extend_from_slice(value(0));
        return;
    }
    if t >= ch.times[last] {
        out.extend_from_slice(value(last));
        return;
    }
    // The key interval [k, k + 1] holding t.
    let k = ch.times.partition_point(|&x| x <= t) - 1;
    let (t0, t1) = (ch.times[k], ch.times[k + 1]);
    let dt = t1 - t0;
    let s = if dt > 0.0 { (t - t0) / dt } else { 0.0 };
    match ch.interpolation {
        Interpolation::Step => out.extend_from_slice(value(k)),
        Interpolation::Linear => {
            if ch.property == Property::Rotation {
                let a = Quat::from_slice(value(k));
                let b = Quat::from_slice(value(k + 1));
                out.extend_from_slice(&a.slerp(b, s).to_array());
            } else {
                out.extend(value(k).iter().zip(value(k + 1)).map(|(a, b)| a + (b - a) * s));
            }
        }
        Interpolation::CubicSpline => {
            let b_k = &ch.values[k * 3 * w + 2 * w..k * 3 * w + 3 * w]; // out-tangent of k
            let a_k1 = &ch.values[(k + 1) * 3 * w..(k + 1) * 3 * w + w]; // in-tangent of k + 1
            let (v0, v1) = (value(k), value(k + 1));
            let (s2, s3) = (s * s, s * s * s);
            let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
            let h10 = s3 - 2.0 * s2 + s;
            let h01 = -2.0 * s3 + 3.0 * s2;
            let h11 = s3 - s2;
            out.extend((0..w).map(|i| h00 * v0[i] + h10 * dt * b_k[i] + h01 * v1[i] + h11 * dt * a_k1[i]));
            if ch.property == Property::Rotation {
                let q = Quat::from_slice(out).normalize();
                out.copy_from_slice(&q.to_array());
            }
        }
    }
}

type Primitive = (Part, Vec<[u32; 3]>, Option<Vec<[f32; 2]>>);

fn read_primitive<'a, 's, F>(node: &gltf::Node, primitive: &'a gltf::Primitive, get: &F) -> Result<Primitive>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let reader = primitive.reader(get.clone());
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or_else(|| anyhow!("no POSITION attribute"))?
        .map(Vec3::from)
        .collect();
    let n = positions.len();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n as u32).collect(),
    };
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
        bail!("index {bad} is out of range ({n} vertices)");
    }
    let triangles = match primitive.mode() {
        Mode::Triangles => indices.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (2..indices.len())
            .map(|i| {
                if i % 2 == 0 {
                    [indices[i - 2], indices[i - 1], indices[i]]
                } else {
                    [indices[i - 1], indices[i - 2], indices[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..indices.len())
            .map(|i| [indices[0], indices[i - 1], indices[i]])
            .collect(),
        other => bail!("unsupported glTF feature: primitive mode {other:?} (only triangles, strips and fans)"),
    };
    let uvs = reader.read_tex_coords(0).map(|t| t.into_f32().collect::<Vec<_>>());
    if uvs.as_ref().is_some_and(|u| u.len() != n) {
        bail!("TEXCOORD_0 has a different count than POSITION");
    }
    let mut targets = Vec::new();
    for (k, (deltas, _, _)) in reader.read_morph_targets().enumerate() {
        let deltas: Vec<Vec3> = deltas.map(|d| d.map(Vec3::from).collect()).unwrap_or_default();
        if !deltas.is_empty() && deltas.len() != n {
            bail!("morph target {k} has {} positions for {n} vertices", deltas.len());
        }
        targets.push(deltas);
    }
    let skin = node.skin().map(|s| s.index());
    let mut influences = vec![Vec::new(); if skin.is_some() { n } else { 0 }];
    if skin.is_some() {
        let mut set = 0;
        while let (Some(joints), Some(weights)) = (reader.read_joints(set), reader.read_weights(set)) {
            for (v, (j, w)) in joints.into_u16().zip(weights.into_f32()).enumerate().take(n) {
                for c in 0..4 {
                    if w[c] != 0.0 {
                        influences[v].push((j[c] as usize, w[c]));
                    }
                }
            }
            set += 1;
        }
        if set == 0 {
            bail!("the node has a skin but the primitive has no JOINTS_0/WEIGHTS_0");
        }
    }
    let part = Part {
        node: node.index(),
        skin,
        positions,
        targets,
        influences,
    };
    Ok((part, triangles, uvs))
}

fn read_animation<'a, 's, F>(a: &gltf::Animation<'a>, get: &F, name: String) -> Result<Animation>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    use gltf::animation::util::ReadOutputs;
    let mut channels = Vec::new();
    for ch in a.channels() {
        let reader = ch.reader(get.clone());
        let times: Vec<f32> = reader
            .read_inputs()
            .ok_or_else(|| anyhow!("channel {}: no input times", ch.index()))?
            .collect();
        let (values, width): (Vec<f32>, usize) = match reader.read_outputs() {
            Some(ReadOutputs::Translations(it)) => (it.flatten().collect(), 3),
            Some(ReadOutputs::Scales(it)) => (it.flatten().collect(), 3),
            Some(ReadOutputs::Rotations(it)) => (it.into_f32().flatten().collect(), 4),
            Some(ReadOutputs::MorphTargetWeights(it)) => {
                let values: Vec<f32> = it.into_f32().collect();
                let per_key = if ch.sampler().interpolation() == Interpolation::CubicSpline {
                    3 * times.len()
                } else {
                    times.len()
                };
                if per_key == 0 || !values.len().is_multiple_of(per_key) {
                    bail!(
                        "channel {}: {} weights for {} keys",
                        ch.index(),
                        values.len(),
                        times.len()
                    );
                }
                let width = values.len() / per_key;
                (values, width)
            }
            None => bail!("channel {}: no output values", ch.index()),
        };
        if times.is_empty() {
            bail!("channel {}: no keys", ch.index());
        }
        if times.windows(2).any(|w| w[1] < w[0]) || times.iter().any(|t| !t.is_finite()) {
            bail!("channel {}: key times are not increasing", ch.index());
        }
        let interpolation = ch.sampler().interpolation();
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if values.len() != times.len() * per_key * width {
            bail!(
                "channel {}: {} output values for {} keys of width {width}",
                ch.index(),
                values.len(),
                times.len()
            );
        }
        channels.push(Channel {
            node: ch.target().node().index(),
            property: ch.target().property(),
            interpolation,
            times,
            values,
            width,
        });
    }
    if channels.is_empty() {
        bail!("no channels");
    }
    let start = channels.iter().map(|c| c.times[0]).fold(f32::INFINITY, f32::min);
    let end = channels
        .iter()
        .map(|c| *c.times.last().unwrap())
        .fold(f32::NEG_INFINITY, f32::max);
    Ok(Animation {
        name,
        channels,
        start,
        end,
    })
}

/// The bytes of every buffer: the GLB blob, `data:` URIs, or files next to the glTF.
fn load_buffers(gltf: &gltf::Gltf, base_dir: &Path) -> Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    for buffer in gltf.buffers() {
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                anyhow!(
                    "buffer {} refers to the GLB binary chunk, which is missing",
                    buffer.index()
                )
            })?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                let (_, payload) = uri.split_once(";base64,").ok_or_else(|| {
                    anyhow!(
                        "unsupported glTF feature: buffer {} data URI is not base64",
                        buffer.index()
                    )
                })?;
                base64::engine::general_purpose::STANDARD
                    .decode(payload)
                    .map_err(|e| anyhow!("buffer {}: bad base64 data: {e}", buffer.index()))?
            }
            gltf::buffer::Source::Uri(uri) => {
                let file = base_dir.join(percent_decode(uri));
                std::fs::read(&file)
                    .with_context(|| format!("buffer {}: cannot read '{uri}' ({})", buffer.index(), file.display()))?
            }
        };
        if data.len() < buffer.length() {
            bail!(
                "buffer {} has {} bytes, the file declares {}",
                buffer.index(),
                data.len(),
                buffer.length()
            );
        }
        out.push(data);
    }
    Ok(out)
}

/// Decodes `%20`-style escapes in a relative URI.
fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let Ok(b) = u8::from_str_radix(&uri[i + 1..i + 3], 16) {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn channel(
        interpolation: Interpolation,
        property: Property,
        times: Vec<f32>,
        values: Vec<f32>,
        width: usize,
    ) -> Channel {
        Channel {
            node: 0,
            property,
            interpolation,
            times,
            values,
            width,
        }
    }

    #[test]
    fn linear_step_and_clamping() {
        let ch = channel(
            Interpolation::Linear,
            Property::Translation,
            vec![1.0, 2.0],
            vec![0., 0., 0., 2., 4., 6.],
            3,
        );
        let mut v = Vec::new();
        sample(&ch, 1.25, &mut v);
        assert_eq!(v, [0.5, 1.0, 1.5]);
        sample(&ch, 0.0, &mut v);
        assert_eq!(v, [0.0, 0.0, 0.0]);
        sample(&ch, 9.0, &mut v);
        assert_eq!(v, [2.0, 4.0, 6.0]);
        let ch = channel(
            Interpolation::Step,
            Property::Translation,
            vec![1.0, 2.0],
            vec![0., 0., 0., 2., 4., 6.],
            3,
        );
        sample(&ch, 1.99, &mut v);
        assert_eq!(v, [0.0, 0.0, 0.0]);
    }

    #[test]
    fn cubic_spline_is_hermite() {
        // One weight, keys at 0 and 2: values 0 -> 1, out-tangent of key 0 = 1, in-tangent of key 1 = 0.
        let values = vec![9.0, 0.0, 1.0, 0.0, 1.0, 9.0];
        let ch = channel(
            Interpolation::CubicSpline,
            Property::MorphTargetWeights,
            vec![0.0, 2.0],
            values,
            1,
        );
        let mut v = Vec::new();
        sample(&ch, 1.0, &mut v);
        // s = 0.5: h00 = 0.5, h10 = 0.125, h01 = 0.5, h11 = -0.125; dt = 2.
        let expected = 0.5 * 0.0 + 0.125 * 2.0 * 1.0 + 0.5 * 1.0 + -0.125 * 2.0 * 0.0;
        assert!((v[0] - expected).abs() < 1e-6, "{v:?}");
        sample(&ch, 2.0, &mut v);
        assert_eq!(v, [1.0]);
    }

    #[test]
    fn rotation_slerps() {
        let a = Quat::IDENTITY;
        let b = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let mut values = a.to_array().to_vec();
        values.extend(b.to_array());
        let ch = channel(Interpolation::Linear, Property::Rotation, vec![0.0, 1.0], values, 4);
        let mut v = Vec::new();
        sample(&ch, 0.5, &mut v);
        let q = Quat::from_slice(&v);
        assert!(q.angle_between(Quat::from_rotation_y(std::f32::consts::FRAC_PI_4)) < 1e-5);
    }

    #[test]
    fn bake_times_loop_and_clip() {
        assert_eq!(bake_times(0.0, 1.0, 4.0, true), vec![0.0, 0.25, 0.5, 0.75]);
        assert_eq!(bake_times(0.0, 1.0, 4.0, false), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(bake_times(0.5, 0.5, 30.0, false), vec![0.5]);
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("my%20file.bin"), "my file.bin");
        assert_eq!(percent_decode("plain.bin"), "plain.bin");
        assert_eq!(percent_decode("odd%2"), "odd%2");
    }
}
