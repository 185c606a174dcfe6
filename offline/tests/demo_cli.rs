//! `surfpack demo` end to end: it builds a pack that `surfpack verify` accepts, writes OBJ frames
//! on request that read back as the same surface, and refuses a bad resolution with a reason.

use std::process::{Command, Output};
use surfpack_offline::build::demo;
use surfpack_offline::import::obj;

fn surfpack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_surfpack"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn demo_builds_a_pack_that_verifies_and_obj_frames_that_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo out");
    let out_str = out.to_str().unwrap();
    let run = surfpack(&["demo", "--out", out_str, "--vertices", "2000", "--obj", "--json"]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let pack = out.join(demo::DEMO_PACK_FILE);
    let doc: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(doc["pack"]["file"].as_str(), pack.to_str());
    let clips: Vec<&str> = doc["pack"]["clips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(clips, ["walk", "run", "jump", "idle"]);
    assert_eq!(doc["pack"]["spaces"][0]["parameters"][0]["unit"], "m/s");
    assert!(doc["obj_files"].as_u64().unwrap() > 0);
    assert!(doc["seconds"].as_f64().unwrap() > 0.0);
    let verify = surfpack(&["verify", pack.to_str().unwrap()]);
    assert!(verify.status.success(), "{}", String::from_utf8_lossy(&verify.stderr));

    // The OBJ frames are the generated ones, in world space (root motion applied).
    let character = demo::demo_character(2000).unwrap();
    let walk = character.sequence("walk").unwrap();
    let pattern = out.join("obj").join("walk_*.obj");
    let read = obj::load_sequence(&pattern, "walk", 30.0, true).unwrap();
    assert_eq!(read.vertex_count, character.vertex_count);
    assert_eq!(read.triangles, character.triangles);
    let frames = &read.sequences[0].frames;
    assert_eq!(frames.len(), walk.frames.len());
    let last = frames.len() - 1;
    let root = walk.root_motion.as_ref().unwrap()[last];
    for (v, p) in frames[last].iter().enumerate() {
        let expected = [
            walk.frames[last][v][0] + root.translation[0],
            walk.frames[last][v][1] + root.translation[1],
            walk.frames[last][v][2] + root.translation[2],
        ];
        for k in 0..3 {
            assert!((p[k] - expected[k]).abs() < 1e-5, "vertex {v}: {p:?} vs {expected:?}");
        }
    }
}

#[test]
fn demo_refuses_a_bad_resolution() {
    let dir = tempfile::tempdir().unwrap();
    let run = surfpack(&["demo", "--out", dir.path().to_str().unwrap(), "--vertices", "10"]);
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("10 vertices") && stderr.contains("500..=200000"),
        "{stderr}"
    );
    assert!(!dir.path().join(demo::DEMO_PACK_FILE).exists());
}
