//! Every builder error a user can cause, each asserting what the message says, and the promise
//! that a failed build leaves an existing output file byte-identical.

use base64::Engine as _;
use std::path::Path;
use surfpack_offline::build::build_manifest;
use surfpack_offline::build::manifest::Manifest;
use surfpack_offline::progress::Silent;
use surfpack_tests::{repo_data, synthetic};

const TRIANGLE: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

/// Writes `manifest` into `dir` and builds it to `dir/out.pack`; the error as one line.
fn build_error(dir: &Path, manifest: &str) -> String {
    let path = dir.join("m.toml");
    std::fs::write(&path, manifest).unwrap();
    let result = Manifest::load(&path).and_then(|m| build_manifest(&m, &dir.join("out.pack"), &Silent));
    format!("{:#}", result.expect_err("the build should fail"))
}

fn obj_manifest(pattern: &str) -> String {
    format!("[character]\nname = \"c\"\n[[clip]]\nname = \"clip\"\nsource = {{ obj = \"{pattern}\" }}\n")
}

fn write_frames(dir: &Path, frames: &[&str]) {
    std::fs::create_dir_all(dir.join("frames")).unwrap();
    for (i, text) in frames.iter().enumerate() {
        std::fs::write(dir.join(format!("frames/f{i}.obj")), text).unwrap();
    }
}

#[test]
fn malformed_obj_names_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(
        dir.path(),
        &[TRIANGLE, TRIANGLE, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 one 0\nf 1 2 3\n"],
    );
    let err = build_error(dir.path(), &obj_manifest("frames/*.obj"));
    assert!(
        err.contains("f2.obj") && err.contains("line 4") && err.contains("'one'"),
        "{err}"
    );
}

#[test]
fn obj_face_out_of_range_names_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), &["v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 4\n"]);
    let err = build_error(dir.path(), &obj_manifest("frames"));
    assert!(
        err.contains("f0.obj") && err.contains("line 5") && err.contains("index 4"),
        "{err}"
    );
}

#[test]
fn obj_frame_that_differs_is_reported_with_how() {
    let dir = tempfile::tempdir().unwrap();
    let extra_vertex = format!("{TRIANGLE}v 5 5 5\n");
    write_frames(dir.path(), &[TRIANGLE, TRIANGLE, &extra_vertex, TRIANGLE]);
    let err = build_error(dir.path(), &obj_manifest("frames/*.obj"));
    assert!(
        err.contains("frame 2") && err.contains("f2.obj") && err.contains("4 vertices, frame 0 has 3"),
        "{err}"
    );

    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), &[TRIANGLE, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 3 2\n"]);
    let err = build_error(dir.path(), &obj_manifest("frames/*.obj"));
    assert!(
        err.contains("frame 1") && err.contains("triangle 0 is [1, 3, 2], in frame 0 it is [1, 2, 3]"),
        "{err}"
    );
}

#[test]
fn nan_or_infinite_obj_coordinates_name_frame_and_vertex() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(
        dir.path(),
        &[TRIANGLE, TRIANGLE, "v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n"],
    );
    let err = build_error(dir.path(), &obj_manifest("frames/*.obj"));
    assert!(
        err.contains("frame 2") && err.contains("f2.obj") && err.contains("line 2") && err.contains("vertex 1"),
        "{err}"
    );
    assert!(err.contains("non-finite"), "{err}");
}

#[test]
fn nan_in_a_gltf_buffer_names_clip_frame_and_vertex() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = synthetic::document();
    // Accessor 0 (the tetrahedron's positions) starts at byte 0: make vertex 2's y a NaN.
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
    let (head, payload) = uri.split_once(";base64,").unwrap();
    let mut bytes = base64::engine::general_purpose::STANDARD.decode(payload).unwrap();
    bytes[2 * 12 + 4..2 * 12 + 8].copy_from_slice(&f32::NAN.to_le_bytes());
    doc["buffers"][0]["uri"] = format!(
        "{head};base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bytes)
    )
    .into();
    synthetic::write(&dir.path().join("nan.gltf"), &doc);
    let err = build_error(
        dir.path(),
        "[character]\nname = \"c\"\n[[clip]]\nsource = { gltf = \"nan.gltf\", animation = \"step\" }\n",
    );
    // The tetrahedron follows the 6 strip vertices: its vertex 2 is vertex 8 of the character.
    assert!(
        err.contains("clip 'step'") && err.contains("frame 0, vertex 8") && err.contains("NaN or infinite"),
        "{err}"
    );
}

#[test]
fn missing_files_are_named_as_written_in_the_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let err = build_error(
        dir.path(),
        "[character]\nname = \"c\"\n[[clip]]\nsource = { gltf = \"models/Nope.glb\" }\n",
    );
    assert!(err.contains("'models/Nope.glb' not found"), "{err}");
    let err = build_error(dir.path(), &obj_manifest("captures/walk"));
    assert!(err.contains("'captures/walk' not found"), "{err}");
    let err = build_error(dir.path(), &obj_manifest("captures/*.obj"));
    assert!(
        err.contains("source 'captures/*.obj'") && err.contains("no OBJ files match"),
        "{err}"
    );
}

#[test]
fn unsupported_gltf_features_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = "[character]\nname = \"c\"\n[[clip]]\nsource = { gltf = \"x.gltf\" }\n";

    let mut doc = synthetic::document();
    doc["extensionsUsed"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    doc["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    synthetic::write(&dir.path().join("x.gltf"), &doc);
    let err = build_error(dir.path(), manifest);
    assert!(
        err.contains("unsupported glTF feature: required extension KHR_draco_mesh_compression"),
        "{err}"
    );

    let mut doc = synthetic::document();
    doc["meshes"][1]["primitives"][0]["mode"] = 1.into(); // LINES
    synthetic::write(&dir.path().join("x.gltf"), &doc);
    let err = build_error(dir.path(), manifest);
    assert!(
        err.contains("mesh 'box' primitive 0") && err.contains("unsupported glTF feature: primitive mode Lines"),
        "{err}"
    );
}

#[test]
fn gltf_selection_errors_list_what_exists() {
    let dir = tempfile::tempdir().unwrap();
    let fox = repo_data("Fox.glb").display().to_string();
    let err = build_error(
        dir.path(),
        &format!("[character]\nname = \"c\"\n[[clip]]\nsource = {{ gltf = {fox:?}, animation = \"Gallop\" }}\n"),
    );
    assert!(
        err.contains("no animation named 'Gallop' (animations: Survey, Walk, Run)"),
        "{err}"
    );
    let err = build_error(
        dir.path(),
        &format!("[character]\nname = \"c\"\n[[clip]]\nname = \"fox\"\nsource = {{ gltf = {fox:?} }}\n"),
    );
    assert!(
        err.contains("name = 'fox' needs one animation") && err.contains("Survey, Walk, Run"),
        "{err}"
    );
    let err = build_error(
        dir.path(),
        &format!("[character]\nname = \"c\"\nmeshes = [\"tail\"]\n[[clip]]\nsource = {{ gltf = {fox:?} }}\n"),
    );
    assert!(err.contains("no mesh named 'tail'") && err.contains("fox1"), "{err}");
}

#[test]
fn clips_with_different_topology_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), &[TRIANGLE]);
    let fox = repo_data("Fox.glb").display().to_string();
    let manifest = format!(
        "[character]\nname = \"c\"\n[[clip]]\nsource = {{ gltf = {fox:?}, animation = \"Walk\" }}\n[[clip]]\nname = \"tri\"\nsource = {{ obj = \"frames\" }}\n"
    );
    let err = build_error(dir.path(), &manifest);
    assert!(
        err.contains("clip 'tri'")
            && err.contains("does not match the topology")
            && err.contains("3 vertices, expected 1728"),
        "{err}"
    );
}

#[test]
fn manifest_mistakes_name_the_key_and_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let err = build_error(dir.path(), "[character]\nname = \"c\"\nwled = true\n");
    assert!(err.contains("m.toml") && err.contains("wled"), "{err}");
    let err = build_error(
        dir.path(),
        "[character]\nname = \"c\"\n[[clip]]\nname = \"a\"\nsource = { obj = \"f\", anim = \"x\" }\n",
    );
    assert!(err.contains("anim"), "{err}");
    let err = build_error(
        dir.path(),
        "[character]\nname = \"c\"\n[[clip]]\nname = \"a\"\nsource = { obj = \"f\" }\nframes = [4, 2]\n",
    );
    assert!(err.contains("frames = [4, 2]"), "{err}");
}

#[test]
fn frame_range_past_the_end_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), &[TRIANGLE, TRIANGLE]);
    let err = build_error(
        dir.path(),
        "[character]\nname = \"c\"\n[[clip]]\nname = \"a\"\nsource = { obj = \"frames\" }\nframes = [0, 5]\n",
    );
    assert!(err.contains("frames = [0, 5], but clip 'a' has 2 frames"), "{err}");
}

#[test]
fn a_failed_build_leaves_the_existing_pack_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    write_frames(dir.path(), &[TRIANGLE, "v 0 0 0\nv 1 0 0\nv 0 1 0.5\nf 1 2 3\n"]);
    let manifest_path = dir.path().join("m.toml");
    std::fs::write(&manifest_path, obj_manifest("frames")).unwrap();
    let out = dir.path().join("out.pack");
    build_manifest(&Manifest::load(&manifest_path).unwrap(), &out, &Silent).unwrap();
    let before = std::fs::read(&out).unwrap();

    // Break the source in three different ways; each build fails and the pack stays as it was.
    std::fs::write(dir.path().join("frames/f1.obj"), "v 0 0 0\nv 1 x 0\n").unwrap();
    let err = build_error(dir.path(), &obj_manifest("frames"));
    assert!(err.contains("line 2"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), before);

    let err = build_error(dir.path(), &obj_manifest("gone"));
    assert!(err.contains("'gone' not found"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), before);

    std::fs::write(
        dir.path().join("frames/f1.obj"),
        "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    build_error(dir.path(), &obj_manifest("frames"));
    assert_eq!(std::fs::read(&out).unwrap(), before);

    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_node_hierarchy_that_is_not_a_tree_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut doc = synthetic::document();
    // bone1 (node 5) also becomes a child of arm (node 1): two parents.
    doc["nodes"][1]["children"] = serde_json::json!([2, 5]);
    synthetic::write(&dir.path().join("x.gltf"), &doc);
    let err = build_error(
        dir.path(),
        "[character]\nname = \"c\"\n[[clip]]\nsource = { gltf = \"x.gltf\" }\n",
    );
    assert!(
        err.contains("nodes[5] is a child of both nodes[1] and nodes[4]"),
        "{err}"
    );
}

#[test]
fn two_clips_with_one_name_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let fox = repo_data("Fox.glb").display().to_string();
    let err = build_error(
        dir.path(),
        &format!(
            "[character]\nname = \"c\"\n[[clip]]\nsource = {{ gltf = {fox:?} }}\n[[clip]]\nsource = {{ gltf = {fox:?}, animation = \"Run\" }}\n"
        ),
    );
    assert!(
        err.contains("[[clip]] #2") && err.contains("a clip named 'Run' already exists"),
        "{err}"
    );
}
