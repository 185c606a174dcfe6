//! Hostile and broken glTF files: each is refused with an error that says what is wrong, never a
//! panic, a hang or an allocation sized by the file's claims.

use base64::Engine as _;
use serde_json::{json, Value};
use surfpack_offline::import::gltf::{load, GltfOptions};
use surfpack_offline::ErrorKind;

/// A one-triangle glTF whose node is translated by a two-key animation ending at `last_key` s.
fn triangle(last_key: f32) -> Value {
    let mut bin = Vec::new();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        bin.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    for t in [0.0f32, last_key] {
        bin.extend(t.to_le_bytes());
    }
    for v in [[0.0f32, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        bin.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    for i in [0u16, 1, 2, 0] {
        bin.extend(i.to_le_bytes());
    }
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    json!({
        "asset": { "version": "2.0" },
        "buffers": [{ "byteLength": bin.len(), "uri": uri }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 36 },
            { "buffer": 0, "byteOffset": 36, "byteLength": 8 },
            { "buffer": 0, "byteOffset": 44, "byteLength": 24 },
            { "buffer": 0, "byteOffset": 68, "byteLength": 8 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0] },
            { "bufferView": 1, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0], "max": [last_key] },
            { "bufferView": 2, "componentType": 5126, "count": 2, "type": "VEC3" },
            { "bufferView": 3, "componentType": 5123, "count": 3, "type": "SCALAR" }
        ],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 3 }] }],
        "nodes": [{ "mesh": 0 }],
        "scenes": [{ "nodes": [0] }],
        "scene": 0,
        "animations": [{
            "name": "lift",
            "samplers": [{ "input": 1, "output": 2, "interpolation": "LINEAR" }],
            "channels": [{ "sampler": 0, "target": { "node": 0, "path": "translation" } }]
        }]
    })
}

/// Writes `doc` to a fresh folder and imports it.
fn import(doc: &Value) -> surfpack_offline::Result<surfpack_offline::Character> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("case.gltf");
    std::fs::write(&path, serde_json::to_vec(doc).unwrap()).unwrap();
    load(&path, &GltfOptions::default())
}

/// `mutate` breaks the triangle; the import must fail with `kind` and a message containing `says`.
fn refused(mutate: impl FnOnce(&mut Value), kind: ErrorKind, says: &str) {
    let mut doc = triangle(1.0);
    mutate(&mut doc);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| import(&doc)));
    let err = match result {
        Err(_) => panic!("the importer panicked (expected an error saying '{says}')"),
        Ok(Ok(_)) => panic!("the broken file was accepted (expected an error saying '{says}')"),
        Ok(Err(e)) => e,
    };
    assert_eq!(err.kind(), kind, "{err}");
    assert!(err.to_string().contains(says), "expected '{says}' in: {err}");
}

#[test]
fn the_unbroken_triangle_imports() {
    let c = import(&triangle(1.0)).unwrap();
    assert_eq!(
        (c.vertex_count, c.sequences.len(), c.sequences[0].frames.len()),
        (3, 1, 31)
    );
}

#[test]
fn an_accessor_index_out_of_range_is_named() {
    refused(
        |d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(99),
        ErrorKind::Malformed,
        "attributes.Positions = 99",
    );
}

#[test]
fn a_channel_naming_a_missing_node_is_named() {
    refused(
        |d| d["animations"][0]["channels"][0]["target"]["node"] = json!(5),
        ErrorKind::Malformed,
        "target.node = 5",
    );
}

#[test]
fn a_node_that_is_its_own_child_is_refused() {
    refused(
        |d| d["nodes"][0]["children"] = json!([0]),
        ErrorKind::Malformed,
        "its own child",
    );
    refused(
        |d| d["nodes"] = json!([{ "mesh": 0, "children": [1] }, { "children": [0] }]),
        ErrorKind::Malformed,
        "its own ancestor",
    );
    refused(
        |d| {
            d["nodes"] = json!([{ "children": [2] }, { "children": [2] }, { "mesh": 0 }]);
            d["scenes"][0]["nodes"] = json!([0, 1]);
            d["animations"][0]["channels"][0]["target"]["node"] = json!(2);
        },
        ErrorKind::Malformed,
        "nodes[2] is a child of both nodes[0] and nodes[1]",
    );
}

#[test]
fn buffers_outside_the_files_folder_are_not_read() {
    for (uri, says) in [
        ("/etc/passwd", "absolute"),
        ("../../secret.bin", "leaves the glTF's folder"),
        ("file:///etc/passwd", "scheme"),
    ] {
        refused(|d| d["buffers"][0]["uri"] = json!(uri), ErrorKind::Malformed, says);
    }
}

#[test]
fn key_counts_component_types_and_index_counts_are_checked() {
    refused(
        |d| d["animations"][0]["samplers"][0]["interpolation"] = json!("CUBICSPLINE"),
        ErrorKind::Malformed,
        "2 key times but 2 output values (expected 6",
    );
    refused(
        |d| d["accessors"][0]["componentType"] = json!(5123),
        ErrorKind::Malformed,
        "componentType U16",
    );
    refused(
        |d| d["accessors"][3]["count"] = json!(2),
        ErrorKind::Malformed,
        "not a multiple of 3",
    );
    refused(
        |d| d["meshes"][0]["weights"] = json!([0.5]),
        ErrorKind::Malformed,
        "1 entries for 0 morph targets",
    );
    refused(
        |d| {
            d["accessors"][2]["sparse"] = json!({ "count": 5, "indices": { "bufferView": 3, "componentType": 5123 }, "values": { "bufferView": 2 } })
        },
        ErrorKind::Malformed,
        "sparse.count = 5",
    );
    // Index values: accessor 2 has 2 elements; bufferView 3 holds the u16s 0, 1, 2, 0.
    refused(
        |d| d["accessors"][2]["sparse"] = json!({ "count": 1, "indices": { "bufferView": 3, "byteOffset": 4, "componentType": 5123 }, "values": { "bufferView": 2 } }),
        ErrorKind::Malformed,
        "accessors[2].sparse.indices[0] = 2, but the accessor has 2 elements",
    );
    refused(
        |d| d["accessors"][2]["sparse"] = json!({ "count": 2, "indices": { "bufferView": 3, "byteOffset": 2, "componentType": 5123 }, "values": { "bufferView": 2 } }),
        ErrorKind::Malformed,
        "accessors[2].sparse.indices[1] = 2, but the accessor has 2 elements",
    );
    refused(
        |d| d["accessors"][0]["count"] = json!(1000),
        ErrorKind::Malformed,
        "run past the end of bufferViews[0]",
    );
}

#[test]
fn a_last_key_at_a_billion_seconds_is_refused_before_allocating() {
    let err = import(&triangle(1e9)).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Invalid, "{err}");
    assert!(err.to_string().contains("[limits] frames"), "{err}");
}

#[test]
fn found_by_the_long_fuzz_run_an_accessor_of_count_0_is_refused() {
    // The gltf crate reads an accessor with `count - 1`: count 0 overflowed (a panic in builds
    // with overflow checks). Seed 3, source case 353 of the 2026-12-16 run.
    refused(
        |d| d["accessors"][0]["count"] = json!(0),
        ErrorKind::Malformed,
        "accessors[0]: count = 0",
    );
}

#[test]
fn found_by_the_long_fuzz_run_a_glb_declaring_less_than_its_header_is_refused() {
    // The gltf crate subtracts the 12-byte header from the declared length unchecked.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("short.glb");
    let mut bytes = b"glTF".to_vec();
    bytes.extend_from_slice(&2u32.to_le_bytes());
    bytes.extend_from_slice(&4u32.to_le_bytes());
    bytes.extend_from_slice(&[0; 16]);
    std::fs::write(&path, &bytes).unwrap();
    let result = std::panic::catch_unwind(|| load(&path, &GltfOptions::default()));
    let err = result.expect("no panic").expect_err("refused");
    assert_eq!(err.kind(), ErrorKind::Malformed, "{err}");
    assert!(err.to_string().contains("declares a length of 4 bytes"), "{err}");
}
