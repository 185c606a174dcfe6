//! glTF 2.0 binaries (`.glb`) that play a clip in three.js, Blender and engines: one mesh in the
//! source's render layout (its own vertices with `TEXCOORD_0`, `COLOR_0`, the base-colour
//! texture), and one morph target per frame driven by a `LINEAR` weights animation that puts
//! weight 1 on frame `k` at time `k / fps`. Linear blending between consecutive targets is
//! linear interpolation between frames, so the file plays what the pack stores. A looping clip
//! gets one more key, back on frame 0, at `frames / fps`. Root motion becomes the node's
//! translation and rotation (yaw about +Y) channels, so morph targets stay root-relative.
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
        let view = b.view(&texture.data, None);
        images.push(json!({ "bufferView": view, "mimeType": texture.mime_type }));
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
    let mut json_bytes = serde_json::to_vec(&doc).map_err(|e| Error::invalid(format!("glTF JSON: {e}")))?;
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let total = 12 + 8 + json_bytes.len() + 8 + b.bin.len();
    let total = u32::try_from(total).map_err(|_| {
        Error::invalid(format!(
            "clip '{}' needs a {total}-byte GLB; the format stops at 4 GiB",
            clip.name
        ))
    })?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(b.bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b.bin);
    Ok(out)
}

/// Writes [`glb_bytes`] to `path` atomically.
pub fn write_glb(clip: &ExportClip, path: &Path) -> Result<()> {
    let bytes = glb_bytes(clip)?;
    surfpack_formats::write::write_atomic(path, &bytes).at("cannot write", path)
}
