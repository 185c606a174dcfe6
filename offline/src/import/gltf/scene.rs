//! The node hierarchy, morph targets and skins of a file, evaluated at any time and baked to
//! frames.

use super::animation::{bake_count, bake_times, read_animation, sample, Animation};
use super::buffers::load_buffers;
use super::mesh::{read_primitive, Part};
use super::validate::{check_document, check_sparse_indices};
use super::{animation_name, GltfOptions};
use crate::character::{Character, JointPose, RenderLayout, Sequence, Skinning};
use crate::error::{Context, Error, Result};
use glam::{Mat4, Quat, Vec3};
use gltf::animation::Property;
use std::path::Path;

/// A node's rest transform.
#[derive(Debug, Clone, Copy)]
pub(super) struct Trs {
    pub(super) translation: Vec3,
    pub(super) rotation: Quat,
    pub(super) scale: Vec3,
}

impl Trs {
    pub(super) fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

pub(super) struct Skin {
    pub(super) joints: Vec<usize>,
    pub(super) inverse_bind: Vec<Mat4>,
    /// Whether the file gives `inverseBindMatrices` (else they are identities, as the spec says).
    pub(super) given_inverse_bind: bool,
}

/// What moves a joint of the scene's skinned form ([`Scene::skinning`]): a joint of a skin
/// (`world(joint) * inverse_bind`), or the node of an unskinned part (its world transform).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum JointSource {
    Skin { skin: usize, joint: usize },
    Node(usize),
}

/// Most influences a vertex may have for the scene to have a skinned form (the pack format's).
const MAX_INFLUENCES: usize = surfpack_formats::coding::MAX_INFLUENCES as usize;

/// Everything needed to evaluate the file at any time.
pub(super) struct Scene {
    pub(super) rest: Vec<Trs>,
    /// Node names (`None` for an unnamed node).
    pub(super) names: Vec<Option<String>>,
    pub(super) parent: Vec<Option<usize>>,
    /// Nodes ordered so that a parent comes before its children.
    pub(super) order: Vec<usize>,
    /// Default morph weights per node (node weights, else mesh weights, else zeros).
    pub(super) rest_weights: Vec<Vec<f32>>,
    pub(super) parts: Vec<Part>,
    pub(super) skins: Vec<Skin>,
    pub(super) triangles: Vec<[u32; 3]>,
    /// One render vertex per vertex of the file, with its attributes and the material's base colour.
    pub(super) render: RenderLayout,
    pub(super) animations: Vec<Animation>,
}

/// Required extensions the importer reads: quantized attributes (gltfpack's default), the
/// texture transform that dequantizes their UVs, and meshopt-compressed buffer views
/// (`gltfpack -c`, decoded in [`super::meshopt`]).
const HANDLED_EXTENSIONS: &[&str] = &[
    "KHR_mesh_quantization",
    "KHR_texture_transform",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
];

impl Scene {
    pub(super) fn parse(bytes: &[u8], base_dir: &Path, options: &GltfOptions) -> Result<Scene> {
        // The gltf crate subtracts the 12-byte header from the GLB's declared length unchecked.
        if bytes.len() >= 12 && bytes.starts_with(b"glTF") {
            let length = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
            if length < 12 {
                return Err(Error::malformed(format!(
                    "not a valid glTF 2.0 file: the GLB header declares a length of {length} bytes, less than the header's 12"
                )));
            }
        }
        // Name an unsupported required extension before validation calls it merely invalid.
        let unchecked = gltf::Gltf::from_slice_without_validation(bytes)
            .map_err(|e| Error::malformed(format!("not a valid glTF 2.0 file: {e}")))?;
        if let Some(ext) = unchecked
            .extensions_required()
            .find(|e| !HANDLED_EXTENSIONS.contains(e))
        {
            if ext == "KHR_draco_mesh_compression" {
                return Err(Error::unsupported(
                    "unsupported glTF feature: required extension KHR_draco_mesh_compression (Draco); \
                     decompress the file first, e.g. `npx @gltf-transform/cli copy in.glb out.glb` \
                     (glTF-Transform decodes Draco on read and writes plain buffers)",
                ));
            }
            return Err(Error::unsupported(format!(
                "unsupported glTF feature: required extension {ext}"
            )));
        }
        check_document(unchecked.document.as_json())?;
        // The crate's validation refuses required extensions it does not know; these are
        // handled here, so they are taken off the list it checks.
        let gltf::Gltf { document, blob } = unchecked;
        let mut json = document.into_json();
        json.extensions_required
            .retain(|e| !HANDLED_EXTENSIONS.contains(&e.as_str()));
        let document =
            gltf::Document::from_json(json).map_err(|e| Error::malformed(format!("not a valid glTF 2.0 file: {e}")))?;
        let gltf = gltf::Gltf { document, blob };
        let buffers = load_buffers(&gltf, base_dir)?;
        check_sparse_indices(gltf.document.as_json(), &buffers)?;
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
            return Err(Error::malformed(
                "the node hierarchy is not a tree (a cycle, or a node with two parents)",
            ));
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
            .ok_or_else(|| Error::malformed("the file has no scene"))?;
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
                    return Err(Error::malformed(format!(
                        "no mesh named '{w}' (meshes: {})",
                        available.join(", ")
                    )));
                }
            }
        }

        let mut parts = Vec::new();
        let mut triangles = Vec::new();
        let mut uvs: Vec<Option<[f32; 2]>> = Vec::new();
        let mut colors: Vec<Option<[f32; 4]>> = Vec::new();
        let mut material: Option<gltf::Material> = None;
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
                let (part, prim_triangles, attributes) =
                    read_primitive(node, &primitive, &get, &buffers).with_context(|| label.clone())?;
                if material.is_none() && primitive.material().index().is_some() {
                    material = Some(primitive.material());
                }
                if let Some(s) = part.skin {
                    if !used_skins.contains(&s) {
                        used_skins.push(s);
                    }
                }
                triangles.extend(prim_triangles.into_iter().map(|t| t.map(|v| v + offset)));
                let count = part.positions.len();
                match attributes.uvs {
                    Some(t) => uvs.extend(t.into_iter().map(Some)),
                    None => uvs.extend(std::iter::repeat_n(None, count)),
                }
                match attributes.colors {
                    Some(c) => colors.extend(c.into_iter().map(Some)),
                    None => colors.extend(std::iter::repeat_n(None, count)),
                }
                parts.push(part);
            }
        }
        if parts.is_empty() {
            return Err(Error::malformed("the scene has no mesh to import"));
        }

        let mut skins = Vec::new();
        for skin in gltf.skins() {
            let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
            let given = skin.reader(get).read_inverse_bind_matrices();
            let given_inverse_bind = given.is_some();
            let inverse_bind = match given {
                Some(m) => m.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
                None => vec![Mat4::IDENTITY; joints.len()],
            };
            if inverse_bind.len() < joints.len() {
                return Err(Error::malformed(format!(
                    "skin {}: {} inverse bind matrices for {} joints",
                    skin.index(),
                    inverse_bind.len(),
                    joints.len()
                )));
            }
            skins.push(Skin {
                joints,
                inverse_bind,
                given_inverse_bind,
            });
        }
        for part in &parts {
            if let Some(s) = part.skin {
                let joints = skins[s].joints.len();
                if let Some(bad) = part.influences.iter().flatten().find(|(j, _)| *j >= joints) {
                    return Err(Error::malformed(format!(
                        "skin {s}: a vertex uses joint {} but the skin has {joints} joints",
                        bad.0
                    )));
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
                return Err(Error::malformed(format!(
                    "no animation named '{wanted}' (animations: {})",
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                )));
            }
        }

        // A primitive without an attribute that others have gets a neutral value for it.
        let any_uvs = uvs.iter().any(Option::is_some);
        let any_colors = colors.iter().any(Option::is_some);
        let mut render = crate::character::identity_layout(uvs.len(), &triangles);
        render.uvs = any_uvs.then(|| uvs.iter().map(|t| t.unwrap_or([0.0, 0.0])).collect());
        render.colors = any_colors.then(|| colors.iter().map(|c| c.unwrap_or([1.0; 4])).collect());
        if let Some(material) = material {
            let pbr = material.pbr_metallic_roughness();
            render.base_color = pbr.base_color_factor().map(|c| c.clamp(0.0, 1.0));
            if let (Some(info), true) = (pbr.base_color_texture(), any_uvs) {
                if info.tex_coord() == 0 {
                    render.texture = Some(
                        super::buffers::load_image(&info.texture().source(), &buffers, base_dir).with_context(
                            || format!("material {} base colour texture", material.index().unwrap_or(0)),
                        )?,
                    );
                }
            }
        }
        Ok(Scene {
            rest,
            names: nodes.iter().map(|n| n.name().map(str::to_string)).collect(),
            parent,
            order,
            rest_weights,
            parts,
            skins,
            triangles,
            render,
            animations,
        })
    }

    pub(super) fn bake(
        &self,
        name: &str,
        options: &GltfOptions,
        on_frame: &mut dyn FnMut(&str, usize, usize),
    ) -> Result<Character> {
        let mut sequences = Vec::new();
        let skinned = self.skinning();
        let joints = |anim: Option<usize>, times: &[f32]| {
            skinned
                .as_ref()
                .map(|(_, sources)| times.iter().map(|&t| self.joint_poses(anim, t, sources)).collect())
        };
        if self.animations.is_empty() {
            sequences.push(Sequence {
                joints: joints(None, &[0.0]),
                name: "rest".into(),
                fps: options.fps,
                looping: options.looping,
                frames: vec![self.evaluate(None, 0.0)],
                root_motion: None,
            });
        }
        for anim in &self.animations {
            let frames = bake_count(anim.start, anim.end, options.fps, options.looping);
            let what = format!(
                "animation '{}' ({:.3} s to {:.3} s at {} fps)",
                anim.name, anim.start, anim.end, options.fps
            );
            options.limits.check_clip(&what, frames, self.vertex_count() as u64)?;
        }
        for (i, anim) in self.animations.iter().enumerate() {
            let times = bake_times(anim.start, anim.end, options.fps, options.looping);
            let mut frames = Vec::with_capacity(times.len());
            for (f, &t) in times.iter().enumerate() {
                frames.push(self.evaluate(Some(i), t));
                on_frame(&anim.name, f + 1, times.len());
            }
            sequences.push(Sequence {
                joints: joints(Some(i), &times),
                name: anim.name.clone(),
                fps: options.fps,
                looping: options.looping,
                frames,
                root_motion: None,
            });
        }
        Ok(Character {
            skinning: skinned.map(|(skinning, _)| skinning),
            name: name.to_string(),
            vertex_count: self.parts.iter().map(|p| p.positions.len()).sum(),
            triangles: self.triangles.clone(),
            render: Some(self.render.clone()),
            sequences,
        })
    }

    fn vertex_count(&self) -> usize {
        self.parts.iter().map(|p| p.positions.len()).sum()
    }

    /// Every node's world transform and morph weights at time `t` of animation `anim` (`None`:
    /// the rest pose).
    fn nodes_at(&self, anim: Option<usize>, t: f32) -> (Vec<Mat4>, Vec<Vec<f32>>) {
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
        (world, weights)
    }

    /// The scene as linear blend skinning of its stored positions (every part skinned, or
    /// rigid under its node), with what moves each joint; `None` when a part has morph targets
    /// (skinning alone cannot give them) or a vertex has more than [`MAX_INFLUENCES`] influences.
    fn skinning(&self) -> Option<(Skinning, Vec<JointSource>)> {
        if self.parts.iter().any(|p| p.targets.iter().any(|d| !d.is_empty())) {
            return None;
        }
        let mut sources: Vec<JointSource> = Vec::new();
        let mut index = std::collections::HashMap::new();
        let mut joint = |source: JointSource| -> u32 {
            *index.entry(source).or_insert_with(|| {
                sources.push(source);
                sources.len() as u32 - 1
            })
        };
        let (mut bind, mut influences) = (Vec::new(), Vec::new());
        for part in &self.parts {
            for (v, p) in part.positions.iter().enumerate() {
                bind.push(p.to_array());
                influences.push(match part.skin {
                    Some(skin) => {
                        let list = &part.influences[v];
                        if list.len() > MAX_INFLUENCES {
                            return None;
                        }
                        list.iter()
                            .map(|&(j, w)| (joint(JointSource::Skin { skin, joint: j }), w))
                            .collect()
                    }
                    None => vec![(joint(JointSource::Node(part.node)), 1.0)],
                });
            }
        }
        let skinning = Skinning {
            joint_count: sources.len(),
            bind,
            influences,
        };
        Some((skinning, sources))
    }

    /// The affine map of each joint of the skinned form at time `t` of animation `anim`.
    fn joint_poses(&self, anim: Option<usize>, t: f32, sources: &[JointSource]) -> Vec<JointPose> {
        let (world, _) = self.nodes_at(anim, t);
        sources
            .iter()
            .map(|source| {
                let m = match *source {
                    JointSource::Skin { skin, joint } => {
                        let s = &self.skins[skin];
                        world[s.joints[joint]] * s.inverse_bind[joint]
                    }
                    JointSource::Node(n) => world[n],
                };
                let c = m.to_cols_array();
                [
                    c[0], c[1], c[2], c[4], c[5], c[6], c[8], c[9], c[10], c[12], c[13], c[14],
                ]
            })
            .collect()
    }

    /// All vertex positions at time `t` of animation `anim` (`None`: the rest pose).
    pub(super) fn evaluate(&self, anim: Option<usize>, t: f32) -> Vec<[f32; 3]> {
        let (world, weights) = self.nodes_at(anim, t);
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
