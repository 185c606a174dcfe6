//! The Khronos glTF validator's rules that can be checked in a test, for the `.glb` writers.

use serde_json::Value;

/// The Khronos validator's rules that hold for any file (and the ones this writer promises):
/// GLB framing, buffer views inside the buffer and 4-byte aligned, accessors inside their views,
/// `min`/`max` on every POSITION accessor and animation input, equal to the data.
pub fn check_validator_rules(bytes: &[u8]) {
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(u32_at(4), 2, "GLB version");
    assert_eq!(u32_at(8), bytes.len(), "GLB length");
    let json_len = u32_at(12);
    assert_eq!(&bytes[16..20], b"JSON");
    assert_eq!(json_len % 4, 0, "JSON chunk padded to 4 bytes");
    let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    let bin_len = u32_at(bin_at);
    assert_eq!(&bytes[bin_at + 4..bin_at + 8], b"BIN\0");
    assert_eq!(bin_len % 4, 0, "BIN chunk padded to 4 bytes");
    assert_eq!(bin_at + 8 + bin_len, bytes.len());
    let bin = &bytes[bin_at + 8..];
    let buffer_len = doc["buffers"][0]["byteLength"].as_u64().unwrap() as usize;
    assert!(
        buffer_len <= bin_len && bin_len - buffer_len < 4,
        "buffer length vs BIN chunk"
    );
    assert_eq!(doc["asset"]["version"], "2.0");
    let views = doc["bufferViews"].as_array().unwrap();
    for (i, v) in views.iter().enumerate() {
        let (offset, len) = (
            v["byteOffset"].as_u64().unwrap() as usize,
            v["byteLength"].as_u64().unwrap() as usize,
        );
        assert_eq!(offset % 4, 0, "bufferViews[{i}] aligned");
        assert!(offset + len <= buffer_len, "bufferViews[{i}] inside the buffer");
        assert!(len > 0);
    }
    let accessors = doc["accessors"].as_array().unwrap();
    let floats_of = |a: usize| -> (Vec<f32>, usize) {
        let acc = &accessors[a];
        let width = match acc["type"].as_str().unwrap() {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            t => panic!("type {t}"),
        };
        assert_eq!(acc["componentType"], 5126);
        let view = &views[acc["bufferView"].as_u64().unwrap() as usize];
        let start = view["byteOffset"].as_u64().unwrap() as usize + acc["byteOffset"].as_u64().unwrap_or(0) as usize;
        let count = acc["count"].as_u64().unwrap() as usize;
        assert!(
            count * width * 4 <= view["byteLength"].as_u64().unwrap() as usize,
            "accessor {a} inside its view"
        );
        let values = (0..count * width)
            .map(|k| f32::from_le_bytes(bin[start + 4 * k..start + 4 * k + 4].try_into().unwrap()))
            .collect();
        (values, width)
    };
    let check_bounds = |a: usize, what: &str| {
        let acc = &accessors[a];
        let (min, max) = (acc["min"].as_array(), acc["max"].as_array());
        let (Some(min), Some(max)) = (min, max) else {
            panic!("{what} (accessor {a}) has no min/max")
        };
        let (values, width) = floats_of(a);
        for k in 0..width {
            let lo = values
                .iter()
                .skip(k)
                .step_by(width)
                .fold(f32::INFINITY, |m, &v| m.min(v));
            let hi = values
                .iter()
                .skip(k)
                .step_by(width)
                .fold(f32::NEG_INFINITY, |m, &v| m.max(v));
            // The validator compares in f32 (serde_json's default float parsing is not
            // correctly rounded in f64, so compare as the validator does).
            assert_eq!(min[k].as_f64().unwrap() as f32, lo, "{what} min[{k}]");
            assert_eq!(max[k].as_f64().unwrap() as f32, hi, "{what} max[{k}]");
        }
    };
    for mesh in doc["meshes"].as_array().unwrap() {
        for prim in mesh["primitives"].as_array().unwrap() {
            check_bounds(prim["attributes"]["POSITION"].as_u64().unwrap() as usize, "POSITION");
            for (t, target) in prim["targets"].as_array().into_iter().flatten().enumerate() {
                check_bounds(
                    target["POSITION"].as_u64().unwrap() as usize,
                    &format!("target {t} POSITION"),
                );
            }
        }
    }
    for anim in doc["animations"].as_array().into_iter().flatten() {
        for s in anim["samplers"].as_array().unwrap() {
            let input = s["input"].as_u64().unwrap() as usize;
            check_bounds(input, "animation input");
            let (times, _) = floats_of(input);
            assert!(times.windows(2).all(|w| w[0] < w[1]), "key times increase");
        }
    }

    // Skins: inverse bind matrices (MAT4 floats, one per joint, affine), JOINTS_0 unsigned
    // byte/short VEC4, WEIGHTS_0 float VEC4 summing to one with no joint listed twice with
    // weight; the skinned mesh's node a root without a transform; unit rotations.
    let nodes = doc["nodes"].as_array().cloned().unwrap_or_default();
    for (i, node) in nodes.iter().enumerate() {
        if let Some(r) = node["rotation"].as_array() {
            let len = r.iter().map(|c| c.as_f64().unwrap().powi(2)).sum::<f64>().sqrt();
            assert!((len - 1.0).abs() < 5e-6, "nodes[{i}] rotation not unit: {len}");
        }
        if node.get("skin").is_some() {
            assert!(
                node.get("translation").is_none()
                    && node.get("rotation").is_none()
                    && node.get("scale").is_none()
                    && node.get("matrix").is_none(),
                "skinned mesh node {i} has a transform"
            );
            assert!(
                !nodes.iter().any(|n| n["children"]
                    .as_array()
                    .is_some_and(|c| c.iter().any(|c| c.as_u64() == Some(i as u64)))),
                "skinned mesh node {i} is not a root"
            );
        }
    }
    for skin in doc["skins"].as_array().into_iter().flatten() {
        let joints = skin["joints"].as_array().unwrap().len();
        let ibm = skin["inverseBindMatrices"].as_u64().unwrap() as usize;
        assert_eq!(accessors[ibm]["type"], "MAT4");
        assert_eq!(accessors[ibm]["count"].as_u64().unwrap() as usize, joints);
        let (m, _) = floats_of(ibm);
        for k in 0..joints {
            let last_row = [m[16 * k + 3], m[16 * k + 7], m[16 * k + 11], m[16 * k + 15]];
            assert_eq!(last_row, [0.0, 0.0, 0.0, 1.0], "inverse bind matrix {k} not affine");
        }
    }
    for mesh in doc["meshes"].as_array().unwrap() {
        for prim in mesh["primitives"].as_array().unwrap() {
            let (Some(j), Some(w)) = (
                prim["attributes"]["JOINTS_0"].as_u64(),
                prim["attributes"]["WEIGHTS_0"].as_u64(),
            ) else {
                continue;
            };
            let (j, w) = (j as usize, w as usize);
            assert_eq!(accessors[j]["type"], "VEC4");
            let component = accessors[j]["componentType"].as_u64().unwrap();
            assert!(
                component == 5121 || component == 5123,
                "JOINTS_0 component type {component}"
            );
            let size = if component == 5121 { 1 } else { 2 };
            let view = &views[accessors[j]["bufferView"].as_u64().unwrap() as usize];
            let start = view["byteOffset"].as_u64().unwrap() as usize;
            let count = accessors[j]["count"].as_u64().unwrap() as usize;
            let (weights, width) = floats_of(w);
            assert_eq!(width, 4);
            assert_eq!(weights.len(), 4 * count);
            for v in 0..count {
                let ids: Vec<usize> = (0..4)
                    .map(|c| {
                        let at = start + (4 * v + c) * size;
                        if size == 1 {
                            bin[at] as usize
                        } else {
                            u16::from_le_bytes([bin[at], bin[at + 1]]) as usize
                        }
                    })
                    .collect();
                let ws = &weights[4 * v..4 * v + 4];
                assert!(ws.iter().all(|&x| x >= 0.0), "vertex {v} negative weight");
                let sum: f32 = ws.iter().sum();
                assert!(
                    (sum - 1.0).abs() < 2e-7 * 4.0 + f32::EPSILON,
                    "vertex {v} weights sum {sum}"
                );
                for a in 0..4 {
                    for b in a + 1..4 {
                        assert!(
                            !(ws[a] > 0.0 && ws[b] > 0.0 && ids[a] == ids[b]),
                            "vertex {v} joint twice"
                        );
                    }
                }
            }
        }
    }
}
