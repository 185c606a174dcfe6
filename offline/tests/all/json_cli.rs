//! `--json` on `inspect`, `verify`, `play` and `build`, and shell completions: the documents
//! parse, carry numbers as numbers, and name spaces, parameters, transitions and events.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use surfpack_offline::fixtures::tube::Tube;
use surfpack_offline::motion::spec::{SpaceEntry, TransitionsSection};
use surfpack_offline::motion::stage::encode_motion_sections;
use surfpack_offline::progress::Silent;

fn surfpack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_surfpack"))
        .args(args)
        .output()
        .unwrap()
}

fn json(o: &Output) -> Value {
    let text = String::from_utf8_lossy(&o.stdout);
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}\n{}", String::from_utf8_lossy(&o.stderr)))
}

/// The walking tube with a `locomotion` space (walk and run by speed, unit m/s) and
/// transitions, written to `dir/tube.pack`.
fn tube_pack(dir: &Path) -> PathBuf {
    let tube = Tube {
        rings: 24,
        segments: 12,
    };
    let mut character = tube.character("tube");
    let space = SpaceEntry {
        unit: Some(surfpack_offline::motion::spec::OneOrTwo::One("m/s".into())),
        ..SpaceEntry::new("locomotion", &["walk", "run"], "speed")
    };
    let (bytes, _, _) =
        encode_motion_sections(&mut character, &[space], Some(&TransitionsSection::default()), &Silent).unwrap();
    let path = dir.join("tube.pack");
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn inspect_json_names_spaces_parameters_and_the_transition_graph() {
    let dir = tempfile::tempdir().unwrap();
    let pack = tube_pack(dir.path());
    let o = surfpack(&["inspect", pack.to_str().unwrap(), "--json"]);
    assert!(o.status.success());
    let doc = json(&o);
    assert_eq!(doc["name"], "tube");
    assert_eq!(doc["bytes"].as_u64(), Some(std::fs::metadata(&pack).unwrap().len()));
    let space = &doc["spaces"][0];
    assert_eq!(space["name"], "locomotion");
    assert_eq!(space["sources"], serde_json::json!(["walk", "run"]));
    let speed = &space["parameters"][0];
    assert_eq!(speed["name"], "speed");
    assert_eq!(speed["unit"], "m/s");
    let (lo, hi) = (speed["min"].as_f64().unwrap(), speed["max"].as_f64().unwrap());
    assert!(0.0 < lo && lo < hi, "{speed}");
    // The graph: edges between named motions, each with its points.
    let edges = doc["transitions"].as_array().unwrap();
    assert!(!edges.is_empty());
    let motions = ["locomotion", "walk", "run", "jump"];
    for e in edges {
        assert!(motions.contains(&e["from"].as_str().unwrap()), "{e}");
        assert!(motions.contains(&e["to"].as_str().unwrap()), "{e}");
        let details = e["details"].as_array().unwrap();
        assert_eq!(e["points"].as_u64(), Some(details.len() as u64));
        let best = e["best_similarity"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&best), "{e}");
        for p in details {
            let cost = p["cost"].as_f64().unwrap();
            assert!((p["similarity"].as_f64().unwrap() - (1.0 - cost.sqrt())).abs() < 1e-6);
            assert!(p["similarity"].as_f64().unwrap() <= best + 1e-9);
            assert!(p["window_frames"].as_u64().unwrap() > 0);
        }
    }
    assert!(edges.iter().any(|e| e["from"] == "locomotion" && e["to"] == "jump"));
    // Sections: counts and bytes are numbers, never inside the strings.
    for s in doc["sections"].as_array().unwrap() {
        assert!(s["bytes"].is_u64(), "{s}");
        let kind = s["kind"].as_str().unwrap();
        assert!(
            !kind.contains(|c: char| c.is_ascii_digit() || c == '(' || c == '\''),
            "{s}"
        );
    }
    let sections = doc["sections"].as_array().unwrap();
    let spaces = sections.iter().find(|s| s["kind"] == "spaces").unwrap();
    assert_eq!(spaces["count"], 1);
    let clips: Vec<&str> = sections
        .iter()
        .filter(|s| s["kind"] == "clip")
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(clips, ["walk", "run", "jump"]);
    // Format 10: the vertex parents the modes (and here the clips) are predicted from, one per
    // vertex, and each clip says whether it uses them.
    let parents = sections.iter().find(|s| s["kind"] == "vertex_parents").unwrap();
    let vertices = doc["vertex_count"].as_u64().unwrap();
    assert_eq!(parents["count"], vertices);
    assert!(parents["bytes"].as_u64().unwrap() >= vertices, "{parents}");
    let parented = doc["clips"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["vertex_parents"] == true)
        .count();
    assert!(parented > 0, "{}", doc["clips"]);
    // Format 11: the tube's clips are smooth (of low rank): stored modal.
    assert!(
        doc["clips"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["encoding"] == "modal"),
        "{}",
        doc["clips"]
    );
    // The text form shows the same space and graph.
    let text = String::from_utf8_lossy(&surfpack(&["inspect", pack.to_str().unwrap()]).stdout).into_owned();
    assert!(
        text.contains("locomotion") && text.contains("speed") && text.contains("m/s"),
        "{text}"
    );
    assert!(text.contains("best similarity"), "{text}");
    assert!(text.contains(" from vertex parents"), "{text}");
}

#[test]
fn verify_json_says_ok_with_figures_or_the_error() {
    let dir = tempfile::tempdir().unwrap();
    let pack = tube_pack(dir.path());
    let o = surfpack(&["verify", pack.to_str().unwrap(), "--json"]);
    assert!(o.status.success());
    let doc = json(&o);
    assert_eq!(doc["ok"], true);
    let inspect = json(&surfpack(&["inspect", pack.to_str().unwrap(), "--json"]));
    let frames: u64 = inspect["clips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["frames"].as_u64().unwrap())
        .sum();
    assert_eq!(doc["frames"].as_u64(), Some(frames));
    assert_eq!(doc["clips"], 3);
    assert_eq!(doc["vertex_count"], inspect["vertex_count"]);

    let mut bytes = std::fs::read(&pack).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 1;
    let bad = dir.path().join("bad.pack");
    std::fs::write(&bad, bytes).unwrap();
    let o = surfpack(&["verify", bad.to_str().unwrap(), "--json"]);
    assert!(!o.status.success());
    let doc = json(&o);
    assert_eq!(doc["ok"], false);
    assert!(doc["error"].as_str().unwrap().contains("bad.pack"), "{doc}");
}

#[test]
fn play_prints_events_with_motion_names_as_text_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let pack = tube_pack(dir.path());
    let script = dir.path().join("jump.script");
    std::fs::write(&script, "0 play locomotion\n0.5 goto jump\n1 orbit 10 0\n").unwrap();
    let run = |extra: &[&str], out: &str| {
        let out = dir.path().join(out);
        let mut args = vec![
            "play",
            pack.to_str().unwrap(),
            "--script",
            script.to_str().unwrap(),
            "--frames",
            "90",
            "--format",
            "bin",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        surfpack(&args)
    };
    let text = run(&[], "text");
    assert!(text.status.success(), "{}", String::from_utf8_lossy(&text.stderr));
    let text = String::from_utf8_lossy(&text.stdout).into_owned();
    assert!(text.contains("Started locomotion -> jump"), "{text}");
    assert!(!text.contains("Clip(") && !text.contains("Space("), "{text}");

    let doc = json(&run(&["--json"], "json"));
    assert_eq!(doc["frames"], 90);
    let events = doc["events"].as_array().unwrap();
    let kinds: Vec<&str> = events.iter().map(|e| e["kind"].as_str().unwrap()).collect();
    assert_eq!(&kinds[..3], ["scheduled", "started", "finished"], "{events:?}");
    assert!(events.iter().all(|e| e["to"] == "jump" && e["frame"].is_u64()));
    assert_eq!(events[1]["from"], "locomotion");
    assert!(events[0]["wait"].as_f64().unwrap() >= 0.0);
    assert!(events[1]["frame"].as_u64() >= events[0]["frame"].as_u64());
    assert!(doc["final_motion"].is_string() && doc["final_phase"].is_f64());
}

#[test]
fn build_json_has_the_build_figures_and_the_pack() {
    let dir = tempfile::tempdir().unwrap();
    let fox = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/Fox.glb");
    let manifest = dir.path().join("fox.toml");
    std::fs::write(
        &manifest,
        format!(
            "[character]\nname = \"fox\"\n[[clip]]\nname = \"walk\"\nsource = {{ gltf = {:?}, animation = \"Walk\" }}\nloop = true\n",
            fox.display().to_string()
        ),
    )
    .unwrap();
    let out = dir.path().join("fox.pack");
    let o = surfpack(&[
        "build",
        manifest.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc = json(&o);
    assert!(doc["seconds"].as_f64().unwrap() > 0.0);
    assert_eq!(doc["clips"][0]["name"], "walk");
    let error = doc["clips"][0]["max_error"].as_f64().unwrap();
    assert!(error > 0.0 && error < 1.0, "{doc}");
    assert_eq!(doc["largest_quantization_error"].as_f64(), Some(error));
    assert_eq!(
        doc["pack"]["bytes"].as_u64(),
        Some(std::fs::metadata(&out).unwrap().len())
    );
    assert_eq!(doc["pack"]["clips"][0]["frames"], doc["clips"][0]["frames"]);
}

#[test]
fn completions_are_printed_for_each_shell() {
    let shells = [
        ("bash", "_surfpack()", "--json"),
        ("zsh", "#compdef surfpack", "--json"),
        ("fish", "complete -c surfpack", "-l json"),
    ];
    for (shell, needle, json_flag) in shells {
        let o = surfpack(&["completions", shell]);
        assert!(o.status.success());
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains(needle), "{shell}: {}", &text[..text.len().min(300)]);
        assert!(text.contains("inspect") && text.contains(json_flag), "{shell}");
    }
}
