//! glTF 2.0 binaries (`.glb`) that play a clip in three.js, Blender and engines: one mesh in the
//! source's render layout (its own vertices with `TEXCOORD_0`, `COLOR_0`, the base-colour
//! texture, a WebP one written as a PNG of its pixels), and one morph target per frame driven
//! by a `LINEAR` weights animation that puts weight 1 on frame `k` at time `k / fps`. Linear
//! blending between consecutive targets is linear interpolation between frames, so the file
//! plays what the pack stores. A looping clip gets one more key, back on frame 0, at
//! `frames / fps`. Root motion becomes the node's translation and rotation (yaw about +Y)
//! channels, so morph targets stay root-relative.
//!
//! What the Khronos validator checks and the writer keeps: every accessor in its own 4-byte
//! aligned buffer view inside the one buffer; `min`/`max` on every `POSITION` accessor (morph
//! targets' too) and animation input, equal to the written values (stored as the exact decimal
//! of the f32); GLB chunks padded to 4 bytes (JSON with spaces, BIN with zeros).

use super::ExportClip;
use crate::error::{Error, IoContext, Result};
use serde_json::{json, Value};
use std::path::Path;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// The binary chunk being built and the accessors that point into it.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// Appends `bytes` as a new buffer view (4-byte aligned) and returns its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    /// A float accessor of `N`-component elements with `min`/`max` when `bounds`.
    fn floats<const N: usize>(&mut self, values: &[[f32; N]], bounds: bool, target: Option<u32>) -> usize {
        let bytes: Vec<u8> = values.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let kind = match N {
            1 => "SCALAR",
            2 => "VEC2",
            3 => "VEC3",
            _ => "VEC4",
        };
        let mut acc = json!({ "bufferView": view, "componentType": FLOAT, "count": values.len(), "type": kind });
        if bounds {
            let (mut min, mut max) = ([f32::INFINITY; N], [f32::NEG_INFINITY; N]);
            for v in values {
                for a in 0..N {
                    min[a] = min[a].min(v[a]);
                    max[a] = max[a].max(v[a]);
                }
            }
            // f64 of the f32: the exact value, whether a reader parses it as f32 or f64.
            acc["min"] = json!(min.iter().map(|&c| c as f64).collect::<Vec<_>>());
            acc["max"] = json!(max.iter().map(|&c| c as f64).collect::<Vec<_>>());
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    fn indices(&mut self, triangles: &[[u32; 3]]) -> usize {
        let bytes: Vec<u8> = triangles.iter().flatten().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(ELEMENT_ARRAY_BUFFER));
        let count = triangles.len() * 3;
        let (min, max) = (triangles.iter().flatten().min(), triangles.iter().flatten().max());
        self.accessors.push(json!({
            "bufferView": view, "componentType": UNSIGNED_INT, "count": count, "type": "SCALAR",
            "min": [min.copied().unwrap_or(0)], "max": [max.copied().unwrap_or(0)],
        }));
        self.accessors.len() - 1
    }
}

/// The `.glb` bytes of `clip` (see the module docs).
pub fn glb_bytes(clip: &ExportClip) -> Result<Vec<u8>> {
    let render = clip.render;
    let frame_count = clip.frames.len();
    if frame_count == 0 {
        return Err(Error::invalid(format!("clip '{}' has no frames", clip.name)));
    }
    if !(clip.fps.is_finite() && clip.fps > 0.0) {
        return Err(Error::invalid(format!(
            "clip '{}': fps {} is not positive",
            clip.name, clip.fps
        )));
    }
    let gather =
        |values: &[[f32; 3]]| -> Vec<[f32; 3]> { render.position.iter().map(|&v| values[v as usize]).collect() };
    let mut b = Builder::default();
    let base = gather(&clip.frames[0]);
    let base_normals = gather(&super::normals(&clip.frames[0], clip.triangles));
    let mut attributes = serde_json::Map::new();
    attributes.insert("POSITION".into(), json!(b.floats(&base, true, Some(ARRAY_BUFFER))));
    attributes.insert(
        "NORMAL".into(),
        json!(b.floats(&base_normals, false, Some(ARRAY_BUFFER))),
    );
    if let Some(uvs) = &render.uvs {
        attributes.insert("TEXCOORD_0".into(), json!(b.floats(uvs, false, Some(ARRAY_BUFFER))));
    }
    if let Some(colors) = &render.colors {
        attributes.insert("COLOR_0".into(), json!(b.floats(colors, false, Some(ARRAY_BUFFER))));
    }
    let indices = b.indices(&render.triangles);

    let animated = frame_count > 1 || clip.root_motion.is_some();
    let mut targets = Vec::new();
    let mut target_names = Vec::new();
    if frame_count > 1 {
        for (f, frame) in clip.frames.iter().enumerate() {
            let positions = gather(frame);
            let normals = gather(&super::normals(frame, clip.triangles));
            let sub = |a: &[[f32; 3]], b: &[[f32; 3]]| -> Vec<[f32; 3]> {
                a.iter()
                    .zip(b)
                    .map(|(p, q)| [p[0] - q[0], p[1] - q[1], p[2] - q[2]])
                    .collect()
            };
            let dp = b.floats(&sub(&positions, &base), true, Some(ARRAY_BUFFER));
            let dn = b.floats(&sub(&normals, &base_normals), false, Some(ARRAY_BUFFER));
            targets.push(json!({ "POSITION": dp, "NORMAL": dn }));
            target_names.push(format!("frame_{f:04}"));
        }
    }
    let mut primitive = json!({ "attributes": attributes, "indices": indices, "mode": 4, "material": 0 });
    if !targets.is_empty() {
        primitive["targets"] = json!(targets);
    }
    let mut mesh = json!({ "name": clip.character, "primitives": [primitive] });
    if !targets.is_empty() {
        mesh["weights"] = json!((0..frame_count)
            .map(|f| if f == 0 { 1.0 } else { 0.0 })
            .collect::<Vec<f32>>());
        mesh["extras"] = json!({ "targetNames": target_names });
    }

    let mut material = json!({
        "name": format!("{} surface", clip.character),
        "pbrMetallicRoughness": {
            "baseColorFactor": render.base_color.map(|c| c as f64),
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
        },
        "doubleSided": false,
    });
    let mut images = Vec::new();
    if let (Some(texture), Some(_)) = (&render.texture, &render.uvs) {
        // glTF's core takes PNG and JPEG only: a WebP texture goes out as a PNG of its pixels,
        // so three.js and Blender read the file without EXT_texture_webp.
        let png;
        let (data, mime_type) = if texture.mime_type == "image/webp" {
            png = crate::codec::texture::webp_to_png(&texture.data).map_err(|why| {
                Error::malformed(format!(
                    "clip '{}': the pack's WebP texture does not decode: {why}",
                    clip.name
                ))
            })?;
            (png.as_slice(), "image/png")
        } else {
            (texture.data.as_slice(), texture.mime_type.as_str())
        };
        let view = b.view(data, None);
        images.push(json!({ "bufferView": view, "mimeType": mime_type }));
        material["pbrMetallicRoughness"]["baseColorTexture"] = json!({ "index": 0 });
    }

    let mut animations = Vec::new();
    if animated {
        let mut samplers = Vec::new();
        let mut channels = Vec::new();
        let times: Vec<[f32; 1]> = (0..frame_count).map(|k| [k as f32 / clip.fps]).collect();
        let input = b.floats(&times, true, None);
        if frame_count > 1 {
            let keys = frame_count + usize::from(clip.looping);
            let mut key_times = times.clone();
            if clip.looping {
                key_times.push([frame_count as f32 / clip.fps]);
            }
            let weights_input = if clip.looping {
                b.floats(&key_times, true, None)
            } else {
                input
            };
            let weights: Vec<[f32; 1]> = (0..keys)
                .flat_map(|k| (0..frame_count).map(move |t| [if t == k % frame_count { 1.0 } else { 0.0 }]))
                .collect();
            let output = b.floats(&weights, false, None);
            samplers.push(json!({ "input": weights_input, "output": output, "interpolation": "LINEAR" }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": 0, "path": "weights" } }));
        }
        if let Some(root) = clip.root_motion {
            let translation: Vec<[f32; 3]> = root.iter().map(|r| r.translation).collect();
            let rotation: Vec<[f32; 4]> = root
                .iter()
                .map(|r| [0.0, (r.yaw * 0.5).sin(), 0.0, (r.yaw * 0.5).cos()])
                .collect();
            for (path, output) in [
                ("translation", b.floats(&translation, false, None)),
                ("rotation", b.floats(&rotation, false, None)),
            ] {
                samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
                channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": 0, "path": path } }));
            }
        }
        animations.push(json!({ "name": clip.name, "samplers": samplers, "channels": channels }));
    }

    while !b.bin.len().is_multiple_of(4) {
        b.bin.push(0);
    }
    let mut doc = json!({
        "asset": { "version": "2.0", "generator": concat!("surfpack ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "name": clip.character, "mesh": 0 }],
        "meshes": [mesh],
        "materials": [material],
        "buffers": [{ "byteLength": b.bin.len() }],
        "bufferViews": b.views,
        "accessors": b.accessors,
    });
    if !animations.is_empty() {
        doc["animations"] = json!(animations);
    }
    if !images.is_empty() {
        doc["images"] = json!(images);
        doc["samplers"] = json!([{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }]);
        doc["textures"] = json!([{ "source": 0, "sampler": 0 }]);
    }
    container(&doc, b.bin, clip.name)
}

/// The GLB framing of `doc` and its binary chunk (padded to 4 bytes: JSON with spaces, BIN
/// with zeros); `name` says which clip or mesh is too big for the format.
fn container(doc: &Value, mut bin: Vec<u8>, name: &str) -> Result<Vec<u8>> {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut json_bytes = serde_json::to_vec(doc).map_err(|e| Error::invalid(format!("glTF JSON: {e}")))?;
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let total = u32::try_from(total)
        .map_err(|_| Error::invalid(format!("'{name}' needs a {total}-byte GLB; the format stops at 4 GiB")))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
}

/// Writes [`glb_bytes`] to `path` atomically.
pub fn write_glb(clip: &ExportClip, path: &Path) -> Result<()> {
    let bytes = glb_bytes(clip)?;
    surfpack_formats::write::write_atomic(path, &bytes).at("cannot write", path)
}

const UNSIGNED_SHORT: u32 = 5123;

/// One joint of [`SkinnedRest`]: its world placement in the rest (bind) pose.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinnedJoint {
    pub name: String,
    /// Index of the parent joint (parents come first); `None` for the root.
    pub parent: Option<usize>,
    /// World rotation of the joint's frame in the rest pose.
    pub rotation: glam::DQuat,
    /// World position of the joint in the rest pose.
    pub translation: glam::DVec3,
}

/// A mesh skinned to a skeleton, in its rest pose, with no animation: what a rig exported from
/// a DCC tool looks like (`surfpack performer`'s `rig.glb`).
#[derive(Debug, Clone, Copy)]
pub struct SkinnedRest<'a> {
    pub name: &'a str,
    /// Rest-pose positions (the bind pose: skinning at rest gives them back).
    pub positions: &'a [[f32; 3]],
    pub triangles: &'a [[u32; 3]],
    pub joints: &'a [SkinnedJoint],
    /// Per vertex four (joint, weight) influences summing to one (zero weights unused).
    pub influences: &'a [[(u32, f64); 4]],
}

/// The `.glb` bytes of `rest`: node 0 the skinned mesh (at the origin, as the spec wants of a
/// skinned mesh's node), nodes 1.. the joints with their local rest transforms, one skin whose
/// inverse bind matrices invert the joints' world matrices as the nodes compose them (from the
/// f32 values written, so skinning the file at rest gives the stored positions to f32 round-off).
/// `JOINTS_0` unsigned shorts, `WEIGHTS_0` floats renormalised in f32.
pub fn skinned_rest_glb(rest: &SkinnedRest) -> Result<Vec<u8>> {
    use glam::DMat4;
    let n = rest.positions.len();
    if n == 0 || rest.triangles.is_empty() {
        return Err(Error::invalid(format!(
            "'{}' has no vertices or no triangles",
            rest.name
        )));
    }
    if rest.influences.len() != n {
        return Err(Error::invalid(format!(
            "'{}': {} influences for {n} vertices",
            rest.name,
            rest.influences.len()
        )));
    }
    let joint_count = rest.joints.len();
    if joint_count == 0 || joint_count > u16::MAX as usize {
        return Err(Error::invalid(format!("'{}': {joint_count} joints", rest.name)));
    }
    if let Some((j, _)) = rest
        .joints
        .iter()
        .enumerate()
        .find(|(j, joint)| joint.parent.is_some_and(|p| p >= *j) || (*j > 0) != joint.parent.is_some())
    {
        return Err(Error::invalid(format!(
            "'{}': joint {j} is not after its parent, or is a second root",
            rest.name
        )));
    }
    // Local transforms as written (f32), and the world matrices they compose to.
    let mut local: Vec<(glam::Quat, glam::Vec3)> = Vec::with_capacity(joint_count);
    let mut world: Vec<DMat4> = Vec::with_capacity(joint_count);
    for joint in rest.joints {
        let (r, t) = match joint.parent {
            None => (joint.rotation, joint.translation),
            Some(p) => {
                let pr = rest.joints[p].rotation;
                (
                    (pr.inverse() * joint.rotation).normalize(),
                    pr.inverse() * (joint.translation - rest.joints[p].translation),
                )
            }
        };
        let (r, t) = (r.as_quat().normalize(), t.as_vec3());
        local.push((r, t));
        let m = DMat4::from_rotation_translation(r.as_dquat(), t.as_dvec3());
        world.push(joint.parent.map_or(m, |p| world[p] * m));
    }
    let mut b = Builder::default();
    let mut attributes = serde_json::Map::new();
    attributes.insert(
        "POSITION".into(),
        json!(b.floats(rest.positions, true, Some(ARRAY_BUFFER))),
    );
    let mut joints_bytes = Vec::with_capacity(n * 8);
    let mut weights = Vec::with_capacity(n);
    for (v, inf) in rest.influences.iter().enumerate() {
        let sum: f32 = inf.iter().map(|e| e.1.max(0.0) as f32).sum();
        if sum.is_nan() || sum <= 0.0 || inf.iter().any(|e| e.1 > 0.0 && e.0 as usize >= joint_count) {
            return Err(Error::invalid(format!(
                "'{}': vertex {v} has no weight or a joint out of range",
                rest.name
            )));
        }
        let mut w = [0.0f32; 4];
        for (k, e) in inf.iter().enumerate() {
            let used = e.1 > 0.0;
            // An unused slot names joint 0 (the validator refuses a joint listed twice with weight).
            joints_bytes.extend_from_slice(&(if used { e.0 as u16 } else { 0 }).to_le_bytes());
            w[k] = if used { e.1 as f32 / sum } else { 0.0 };
        }
        weights.push(w);
    }
    let view = b.view(&joints_bytes, Some(ARRAY_BUFFER));
    b.accessors
        .push(json!({ "bufferView": view, "componentType": UNSIGNED_SHORT, "count": n, "type": "VEC4" }));
    attributes.insert("JOINTS_0".into(), json!(b.accessors.len() - 1));
    attributes.insert("WEIGHTS_0".into(), json!(b.floats(&weights, false, Some(ARRAY_BUFFER))));
    let indices = b.indices(rest.triangles);
    let ibm_bytes: Vec<u8> = world
        .iter()
        .flat_map(|m| m.inverse().as_mat4().to_cols_array())
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let view = b.view(&ibm_bytes, None);
    b.accessors
        .push(json!({ "bufferView": view, "componentType": FLOAT, "count": joint_count, "type": "MAT4" }));
    let ibm = b.accessors.len() - 1;

    let mut nodes = vec![json!({ "name": rest.name, "mesh": 0, "skin": 0 })];
    for (j, joint) in rest.joints.iter().enumerate() {
        let (r, t) = local[j];
        let mut node = json!({
            "name": joint.name,
            "rotation": r.to_array(),
            "translation": t.to_array(),
        });
        let children: Vec<usize> = (0..joint_count)
            .filter(|&c| rest.joints[c].parent == Some(j))
            .map(|c| c + 1)
            .collect();
        if !children.is_empty() {
            node["children"] = json!(children);
        }
        nodes.push(node);
    }
    let doc = json!({
        "asset": { "version": "2.0", "generator": concat!("surfpack ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": [0, 1] }],
        "nodes": nodes,
        "meshes": [{ "name": rest.name, "primitives": [{ "attributes": attributes, "indices": indices, "mode": 4 }] }],
        "skins": [{ "name": format!("{} skeleton", rest.name), "inverseBindMatrices": ibm, "joints": (1..=joint_count).collect::<Vec<_>>(), "skeleton": 1 }],
        "buffers": [{ "byteLength": b.bin.len().next_multiple_of(4) }],
        "bufferViews": b.views,
        "accessors": b.accessors,
    });
    container(&doc, b.bin, rest.name)
}
