//! Baked glTF frames against an independent evaluation of the source at the same times
//! (`surfpack_tests::reference`): morph targets as base + sum of weight x delta at the
//! interpolated weights, skins by linear blend skinning, rigid parts by their node's world
//! transform. Real files from ../shared/data when present, the in-repo Fox and a synthetic scene
//! always.

use std::path::Path;
use surfpack_offline::import::gltf::{load, GltfOptions};
use surfpack_offline::import::weld::{default_tolerance, weld};
use surfpack_offline::Character;
use surfpack_tests::reference::Reference;
use surfpack_tests::{diagonal, max_difference, repo_data, shared_data, synthetic};

/// Bakes every animation of `path` and compares every frame with the reference, before and
/// after welding. Returns the largest error relative to the bounding-box diagonal.
fn check_against_reference(path: &Path, fps: f32, looping: bool) -> Character {
    let options = GltfOptions {
        fps,
        looping,
        ..GltfOptions::default()
    };
    let baked = load(path, &options).unwrap();
    let reference = Reference::open(path);
    let diag = diagonal(&reference.positions(None, 0.0));
    let mut welded = baked.clone();
    let tolerance = default_tolerance(&welded);
    weld(&mut welded, tolerance);
    let map = welded.render.clone().unwrap().position;
    let mut worst = 0.0f32;
    for (seq, wseq) in baked.sequences.iter().zip(&welded.sequences) {
        let a = reference.animation(&seq.name);
        let (start, end) = reference.time_range(a);
        let steps = ((end - start) * fps).round() as usize;
        let expected_frames = if looping { steps.max(1) } else { steps + 1 };
        assert_eq!(seq.frames.len(), expected_frames, "{}: frame count", seq.name);
        for (i, (frame, wframe)) in seq.frames.iter().zip(&wseq.frames).enumerate() {
            let t = start + (i as f32 / fps).min(end - start);
            let expected = reference.positions(Some(a), t);
            assert_eq!(frame.len(), expected.len());
            let err = max_difference(frame, &expected, None);
            let werr = max_difference(wframe, &expected, Some(&map));
            assert!(
                err <= 2e-6 * diag,
                "{} '{}' frame {i} (t = {t}): error {err} vs diagonal {diag}",
                path.display(),
                seq.name
            );
            assert!(
                werr <= 2e-6 * diag + tolerance,
                "{} '{}' frame {i} welded: error {werr}",
                path.display(),
                seq.name
            );
            worst = worst.max(err / diag);
        }
    }
    println!(
        "{}: {} clips, largest error {worst:.2e} of the diagonal ({diag}); welded {} -> {} vertices",
        path.display(),
        baked.sequences.len(),
        baked.vertex_count,
        welded.vertex_count
    );
    baked
}

#[test]
fn fox_in_repo_matches_independent_skinning() {
    let fox = check_against_reference(&repo_data("Fox.glb"), 30.0, true);
    let names: Vec<&str> = fox.sequences.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["Survey", "Walk", "Run"], "several animations = several clips");
    assert_eq!(fox.vertex_count, 1728);
    assert_eq!(fox.triangles.len(), 576);
    assert!(fox.render.as_ref().is_some_and(|r| r.uvs.is_some()));
    // The animation really moves the mesh (so the comparison above is not of static frames).
    let walk = &fox.sequences[1];
    let moved = max_difference(&walk.frames[0], &walk.frames[walk.frames.len() / 2], None);
    assert!(moved > 1.0, "walk frames barely differ: {moved}");
}

#[test]
fn fox_at_other_rates_and_non_looping() {
    check_against_reference(&repo_data("Fox.glb"), 24.0, false);
}

#[test]
fn fox_soup_welds_into_a_connected_surface() {
    let mut fox = load(&repo_data("Fox.glb"), &GltfOptions::default()).unwrap();
    // Triangle soup: no two triangles share a vertex index.
    let mut uses = vec![0; fox.vertex_count];
    fox.triangles.iter().flatten().for_each(|&v| uses[v as usize] += 1);
    assert!(uses.iter().all(|&u| u == 1));
    let tolerance = default_tolerance(&fox);
    let report = weld(&mut fox, tolerance);
    println!("{report:?}");
    assert!(report.vertices_after < 400, "{report:?}");
    assert_eq!(report.degenerate_triangles_dropped, 0);
    // After welding, almost every edge is shared by two triangles.
    let mut edges = std::collections::HashMap::new();
    for t in &fox.triangles {
        for k in 0..3 {
            let (a, b) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
            *edges.entry((a, b)).or_insert(0) += 1;
        }
    }
    let shared = edges.values().filter(|&&c| c == 2).count();
    println!("{shared} of {} edges shared by two triangles", edges.len());
    assert!(shared as f32 >= 0.9 * edges.len() as f32);
}

#[test]
fn synthetic_scene_matches_reference_and_hand_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("synthetic.gltf");
    synthetic::write(&path, &synthetic::document());
    for looping in [false, true] {
        for fps in [30.0, 7.0] {
            check_against_reference(&path, fps, looping);
        }
    }
    let c = load(&path, &GltfOptions::default()).unwrap();
    // strip (6) + tetrahedron (4) + loose triangle (3) + quad strip (4), in scene order.
    assert_eq!(c.vertex_count, 17);
    assert_eq!(c.triangles.len(), 4 + 4 + 1 + 2);
    let names: Vec<&str> = c.sequences.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["linear", "step", "cubic"]);

    let at = |seq: &str, t: f32| {
        let s = c.sequence(seq).unwrap();
        // Frames are 1/30 s apart starting at the first key.
        let start = if seq == "linear" { 0.0 } else { 0.1 };
        let f = ((t - start) * 30.0).round() as usize;
        s.frames[f].iter().map(|p| glam::Vec3::from(*p)).collect::<Vec<_>>()
    };
    let close = |a: glam::Vec3, b: glam::Vec3| (a - b).length() < 1e-5;
    // STEP at t = 0.5: weights [1, 0] -> tetra vertex 1 = body (1,0,0) + (1,0,0) + 1 * (0.5,0,0).
    assert!(
        close(at("step", 0.5)[7], glam::vec3(2.5, 0.0, 0.0)),
        "{:?}",
        at("step", 0.5)[7]
    );
    // LINEAR at t = 0.5 (a key): bone1 bent by -0.9 rad about Z; strip vertex 4 (0,2,0) follows
    // bone1 only; the skinned node's own translation (9,9,9) is ignored.
    let (s, co) = (0.9f32.sin(), 0.9f32.cos());
    assert!(
        close(at("linear", 0.5)[4], glam::vec3(-2.0 + s, 1.0 + co, 0.0)),
        "{:?}",
        at("linear", 0.5)[4]
    );
    // LINEAR at t = 1: the rigid box under the arm (rotated 0.4 rad about X): quad corner (1,1,0).
    let (s, co) = (0.4f32.sin(), 0.4f32.cos());
    assert!(
        close(at("linear", 1.0)[16], glam::vec3(1.5, 1.0 + co, s)),
        "{:?}",
        at("linear", 1.0)[16]
    );
    // CUBICSPLINE at the end key: weights [0.5, 0.5] -> tetra vertex 2 = (0,1,0) + 0.5*(0,0.7,0),
    // arm translation at its end value (0.3, 1.2, 0) does not move the blob.
    assert!(
        close(at("cubic", 0.9)[8], glam::vec3(1.0, 1.35, 0.0)),
        "{:?}",
        at("cubic", 0.9)[8]
    );
}

#[test]
fn fox_shared_copy_when_present() {
    if let Some(path) = shared_data("khronos-fox-skinned/Fox.glb") {
        check_against_reference(&path, 30.0, true);
    }
}

#[test]
fn horse_morph_gallop_when_present() {
    let Some(path) = shared_data("threejs-horse-morph/Horse.glb") else {
        return;
    };
    let horse = check_against_reference(&path, 30.0, true);
    assert_eq!(horse.vertex_count, 796);
    assert_eq!(horse.triangles.len(), 984);
    assert_eq!(horse.sequences.len(), 1);
    assert_eq!(horse.sequences[0].name, "horse_A_");
    assert_eq!(horse.sequences[0].frames.len(), 45, "1.5 s at 30 fps, looping");
    check_against_reference(&path, 60.0, false);
}

#[test]
fn morph_stress_test_when_present() {
    let Some(path) = shared_data("khronos-morphstresstest/MorphStressTest.gltf") else {
        return;
    };
    let c = check_against_reference(&path, 30.0, false);
    assert_eq!(c.vertex_count, 1528, "both primitives merged");
    assert_eq!(c.triangles.len(), 2412);
    let names: Vec<&str> = c.sequences.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["Individuals", "Pulse", "TheWave"]);
}

#[test]
fn parrot_cubic_spline_weights_when_present() {
    if let Some(path) = shared_data("threejs-parrot-morph/Parrot.glb") {
        check_against_reference(&path, 30.0, true);
    }
}

#[test]
fn meshes_can_be_picked_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("synthetic.gltf");
    synthetic::write(&path, &synthetic::document());
    let all = load(&path, &GltfOptions::default()).unwrap();
    let options = GltfOptions {
        meshes: Some(vec!["box".into(), "strip".into()]),
        ..GltfOptions::default()
    };
    let picked = load(&path, &options).unwrap();
    // Scene order is kept: strip (vertices 0..6 of the full scene), then box (13..17).
    assert_eq!(picked.vertex_count, 10);
    assert_eq!(picked.triangles.len(), 4 + 2);
    for (seq_all, seq_picked) in all.sequences.iter().zip(&picked.sequences) {
        for (fa, fp) in seq_all.frames.iter().zip(&seq_picked.frames) {
            assert_eq!(fp[..6], fa[..6]);
            assert_eq!(fp[6..], fa[13..17]);
        }
    }
}

#[test]
fn external_buffer_files_are_read_relative_to_the_gltf() {
    use base64::Engine as _;
    let dir = tempfile::tempdir().unwrap();
    let mut doc = synthetic::document();
    let embedded = dir.path().join("embedded.gltf");
    synthetic::write(&embedded, &doc);
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(uri.split_once(";base64,").unwrap().1)
        .unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    std::fs::write(dir.path().join("sub/scene data.bin"), &bytes).unwrap();
    doc["buffers"][0]["uri"] = "scene%20data.bin".into();
    let external = dir.path().join("sub/external.gltf");
    synthetic::write(&external, &doc);
    let a = load(&embedded, &GltfOptions::default()).unwrap();
    let b = load(&external, &GltfOptions::default()).unwrap();
    assert_eq!(a.sequences, b.sequences);

    std::fs::remove_file(dir.path().join("sub/scene data.bin")).unwrap();
    let err = format!("{:#}", load(&external, &GltfOptions::default()).unwrap_err());
    assert!(
        err.contains("buffer 0 (uri 'scene%20data.bin'): cannot read") && err.contains("external.gltf"),
        "{err}"
    );
}

#[test]
fn sparse_morph_target_accessors_read_like_dense_ones() {
    use base64::Engine as _;
    let dir = tempfile::tempdir().unwrap();
    let dense = synthetic::document();
    let mut sparse = dense.clone();
    // Accessor 3 is the tetrahedron's second morph target: non-zero at vertices 2 and 3 only.
    let uri = sparse["buffers"][0]["uri"].as_str().unwrap().to_string();
    let mut bytes = base64::engine::general_purpose::STANDARD
        .decode(uri.split_once(";base64,").unwrap().1)
        .unwrap();
    let indices_at = bytes.len();
    bytes.extend([2u16, 3].iter().flat_map(|i| i.to_le_bytes()));
    let values_at = bytes.len();
    bytes.extend([0.0f32, 0.7, 0.0, 0.0, 0.0, -0.3].iter().flat_map(|v| v.to_le_bytes()));
    let views = sparse["bufferViews"].as_array_mut().unwrap();
    views.push(serde_json::json!({ "buffer": 0, "byteOffset": indices_at, "byteLength": 4 }));
    views.push(serde_json::json!({ "buffer": 0, "byteOffset": values_at, "byteLength": 24 }));
    let (iv, vv) = (views.len() - 2, views.len() - 1);
    let accessor = &mut sparse["accessors"][3];
    accessor.as_object_mut().unwrap().remove("bufferView");
    accessor["sparse"] = serde_json::json!({
        "count": 2,
        "indices": { "bufferView": iv, "componentType": 5123 },
        "values": { "bufferView": vv },
    });
    sparse["buffers"][0]["byteLength"] = bytes.len().into();
    sparse["buffers"][0]["uri"] = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bytes)
    )
    .into();
    synthetic::write(&dir.path().join("dense.gltf"), &dense);
    synthetic::write(&dir.path().join("sparse.gltf"), &sparse);
    let a = load(&dir.path().join("dense.gltf"), &GltfOptions::default()).unwrap();
    let b = load(&dir.path().join("sparse.gltf"), &GltfOptions::default()).unwrap();
    assert_eq!(a.sequences, b.sequences);
}
