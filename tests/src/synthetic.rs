//! A small glTF scene written by the tests themselves (so it needs no licence and is always
//! present) that exercises what the real files do not all cover:
//!
//! - scene roots listed out of index order (`[3, 0, 4]`), so merge order is tested,
//! - a mesh with two primitives (indexed and non-indexed) sharing two morph targets,
//! - a rigid part (a triangle strip) parented to an animated node,
//! - a skinned primitive on a two-bone chain with inverse bind matrices,
//! - animations `linear`, `step` and `cubic` (CUBICSPLINE on weights, rotation, translation).

use base64::Engine as _;
use serde_json::{json, Value};
use std::path::Path;

/// Builds the binary buffer and the accessors that point into it.
struct Buffer {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Buffer {
    /// Adds f32 data with `width` components per element ("SCALAR", "VEC3", ...).
    fn floats(&mut self, data: &[f32], kind: &str) -> usize {
        let width = match kind {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            _ => unreachable!(),
        };
        let mut min = vec![f32::INFINITY; width];
        let mut max = vec![f32::NEG_INFINITY; width];
        for (i, v) in data.iter().enumerate() {
            min[i % width] = min[i % width].min(*v);
            max[i % width] = max[i % width].max(*v);
        }
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5126, "count": data.len() / width, "type": kind,
            "min": min, "max": max,
        }));
        self.accessors.len() - 1
    }

    fn u16s(&mut self, data: &[u16], kind: &str) -> usize {
        let width = if kind == "VEC4" { 4 } else { 1 };
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5123, "count": data.len() / width, "type": kind,
        }));
        self.accessors.len() - 1
    }

    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        self.views
            .push(json!({ "buffer": 0, "byteOffset": self.bytes.len(), "byteLength": bytes.len() }));
        self.bytes.extend_from_slice(bytes);
        self.views.len() - 1
    }
}

/// The scene as glTF JSON with an embedded base64 buffer.
pub fn document() -> Value {
    let mut b = Buffer {
        bytes: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    // Mesh 0 "blob": a tetrahedron (indexed) and a loose triangle (not indexed), 2 morph targets.
    let tet_pos = b.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1.], "VEC3");
    let tet_idx = b.u16s(&[0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3], "SCALAR");
    let tet_t0 = b.floats(&[0., 0., 0., 0.5, 0., 0., 0., 0., 0., 0., 0., 0.], "VEC3");
    let tet_t1 = b.floats(&[0., 0., 0., 0., 0., 0., 0., 0.7, 0., 0., 0., -0.3], "VEC3");
    let tri_pos = b.floats(&[2., 0., 0., 3., 0., 0., 2., 1., 0.], "VEC3");
    let tri_t0 = b.floats(&[0., 0., 0.2, 0., 0., 0., 0., 0., 0.], "VEC3");
    let tri_t1 = b.floats(&[0., 0., 0., 0., 0.4, 0., 0., 0., 0.], "VEC3");
    // Mesh 1 "box": a quad as a triangle strip.
    let quad = b.floats(&[0., 0., 0., 1., 0., 0., 0., 1., 0., 1., 1., 0.], "VEC3");
    // Mesh 2 "strip": a column of 6 vertices over two bones, 4 triangles.
    let col = b.floats(
        &[
            0., 0., 0., 0.2, 0., 0., 0., 1., 0., 0.2, 1., 0., 0., 2., 0., 0.2, 2., 0.,
        ],
        "VEC3",
    );
    let col_idx = b.u16s(&[0, 1, 2, 1, 3, 2, 2, 3, 4, 3, 5, 4], "SCALAR");
    let joints = b.u16s(
        &[0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0],
        "VEC4",
    );
    let weights = b.floats(
        &[
            1., 0., 0., 0., 1., 0., 0., 0., 0.5, 0.5, 0., 0., 0.4, 0.6, 0., 0., 1., 0., 0., 0., 1., 0., 0., 0.,
        ],
        "VEC4",
    );
    let mut ibm = glam::Mat4::IDENTITY.to_cols_array().to_vec();
    ibm.extend(glam::Mat4::from_translation(glam::Vec3::new(0.0, -1.0, 0.0)).to_cols_array());
    let ibm = b.floats(&ibm, "MAT4");

    // Animation data.
    let t3 = b.floats(&[0.0, 0.5, 1.0], "SCALAR");
    let t2 = b.floats(&[0.1, 0.9], "SCALAR");
    let w_lin = b.floats(&[0.0, 0.0, 1.0, 0.5, 0.2, 1.0], "SCALAR");
    let q = |axis: glam::Vec3, angle: f32| glam::Quat::from_axis_angle(axis, angle).to_array();
    let rot_lin: Vec<f32> = [q(glam::Vec3::Z, 0.0), q(glam::Vec3::Z, 1.2), q(glam::Vec3::X, 0.4)].concat();
    let rot_lin = b.floats(&rot_lin, "VEC4");
    let bend: Vec<f32> = [q(glam::Vec3::Z, 0.0), q(glam::Vec3::Z, -0.9), q(glam::Vec3::Z, 0.3)].concat();
    let bend = b.floats(&bend, "VEC4");
    let w_step = b.floats(&[1.0, 0.0, 0.3, 0.6], "SCALAR");
    let tr_step = b.floats(&[0., 1., 0., 0.5, 1.5, 0.], "VEC3");
    // CUBICSPLINE: per key [in-tangent, value, out-tangent].
    let w_cub = b.floats(
        &[
            0.0, 0.0, 0.0, 0.0, 2.0, -1.0, // key 0: in (2 weights), value, out
            1.0, 1.0, 0.5, 0.5, 0.0, 0.0, // key 1
        ],
        "SCALAR",
    );
    let rot_cub: Vec<f32> = [
        [0.0, 0.0, 0.3, 0.0],
        q(glam::Vec3::Z, 0.0),
        [0.0, 0.0, 0.8, 0.0],
        [0.0, 0.0, -0.2, 0.0],
        q(glam::Vec3::Z, 0.7),
        [0.0, 0.0, 0.0, 0.0],
    ]
    .concat();
    let rot_cub = b.floats(&rot_cub, "VEC4");
    let tr_cub = b.floats(
        &[
            0., 0., 0., 0., 1., 0., 1., 0., 0., 0., -1., 0., 0.3, 1.2, 0., 0., 0., 0.,
        ],
        "VEC3",
    );

    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&b.bytes)
    );
    json!({
        "asset": { "version": "2.0", "generator": "surfpack-tests synthetic" },
        "scene": 0,
        "scenes": [{ "nodes": [3, 0, 4] }],
        "nodes": [
            { "name": "body", "mesh": 0, "translation": [1.0, 0.0, 0.0], "children": [1] },
            { "name": "arm", "translation": [0.0, 1.0, 0.0], "children": [2] },
            { "name": "box", "mesh": 1, "translation": [0.0, 0.5, 0.0], "scale": [0.5, 0.5, 0.5] },
            { "name": "skinned", "mesh": 2, "skin": 0, "translation": [9.0, 9.0, 9.0] },
            { "name": "bone0", "children": [5], "translation": [-2.0, 0.0, 0.0] },
            { "name": "bone1", "translation": [0.0, 1.0, 0.0] },
        ],
        "meshes": [
            { "name": "blob", "weights": [0.25, 0.0], "primitives": [
                { "attributes": { "POSITION": tet_pos }, "indices": tet_idx,
                  "targets": [{ "POSITION": tet_t0 }, { "POSITION": tet_t1 }] },
                { "attributes": { "POSITION": tri_pos },
                  "targets": [{ "POSITION": tri_t0 }, { "POSITION": tri_t1 }] },
            ]},
            { "name": "box", "primitives": [{ "attributes": { "POSITION": quad }, "mode": 5 }] },
            { "name": "strip", "primitives": [{ "attributes": { "POSITION": col, "JOINTS_0": joints, "WEIGHTS_0": weights },
              "indices": col_idx }] },
        ],
        "skins": [{ "joints": [4, 5], "inverseBindMatrices": ibm }],
        "animations": [
            { "name": "linear",
              "samplers": [
                  { "input": t3, "output": w_lin, "interpolation": "LINEAR" },
                  { "input": t3, "output": rot_lin, "interpolation": "LINEAR" },
                  { "input": t3, "output": bend, "interpolation": "LINEAR" },
              ],
              "channels": [
                  { "sampler": 0, "target": { "node": 0, "path": "weights" } },
                  { "sampler": 1, "target": { "node": 1, "path": "rotation" } },
                  { "sampler": 2, "target": { "node": 5, "path": "rotation" } },
              ]},
            { "name": "step",
              "samplers": [
                  { "input": t2, "output": w_step, "interpolation": "STEP" },
                  { "input": t2, "output": tr_step, "interpolation": "STEP" },
              ],
              "channels": [
                  { "sampler": 0, "target": { "node": 0, "path": "weights" } },
                  { "sampler": 1, "target": { "node": 1, "path": "translation" } },
              ]},
            { "name": "cubic",
              "samplers": [
                  { "input": t2, "output": w_cub, "interpolation": "CUBICSPLINE" },
                  { "input": t2, "output": rot_cub, "interpolation": "CUBICSPLINE" },
                  { "input": t2, "output": tr_cub, "interpolation": "CUBICSPLINE" },
              ],
              "channels": [
                  { "sampler": 0, "target": { "node": 0, "path": "weights" } },
                  { "sampler": 1, "target": { "node": 5, "path": "rotation" } },
                  { "sampler": 2, "target": { "node": 1, "path": "translation" } },
              ]},
        ],
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{ "byteLength": b.bytes.len(), "uri": uri }],
    })
}

/// Writes `doc` as a `.gltf` file.
pub fn write(path: &Path, doc: &Value) {
    std::fs::write(path, serde_json::to_string_pretty(doc).unwrap()).unwrap();
}
