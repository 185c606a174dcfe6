//! Real data: the Khronos Fox's Walk and Run as a speed space with Survey as an idle
//! (examples/fox_motion.toml, on the repository's copy of Fox.glb), built and played through
//! `surfpack play`.

use std::path::Path;
use std::process::Command;

fn surfpack(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_surfpack"))
        .args(args)
        .output()
        .unwrap()
}

fn read_bin(path: &Path) -> Vec<[f32; 3]> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(12)
        .map(|c| core::array::from_fn(|k| f32::from_le_bytes(c[k * 4..k * 4 + 4].try_into().unwrap())))
        .collect()
}

fn centroid(p: &[[f32; 3]]) -> [f32; 3] {
    let n = p.len() as f32;
    let s = p
        .iter()
        .fold([0.0f32; 3], |a, q| [a[0] + q[0], a[1] + q[1], a[2] + q[2]]);
    [s[0] / n, s[1] / n, s[2] / n]
}

#[test]
fn fox_walk_run_space_with_survey_builds_and_plays() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let manifest = root.join("examples/fox_motion.toml");
    let dir = tempfile::tempdir().unwrap();
    let pack = dir.path().join("fox_motion.pack");
    let built = surfpack(&["build", manifest.to_str().unwrap(), "-o", pack.to_str().unwrap(), "-q"]);
    let report = String::from_utf8_lossy(&built.stdout);
    assert!(built.status.success(), "{}", String::from_utf8_lossy(&built.stderr));
    println!("{report}");
    assert!(
        report.contains("space 'locomotion'") && report.contains("corrections"),
        "{report}"
    );
    // Speed up from walk to run, stop to survey, go on: both transitions happen.
    let script = dir.path().join("play.script");
    std::fs::write(
        &script,
        "0 play locomotion\n0 param speed 180\n3.0 goto survey\n5.0 goto locomotion\n",
    )
    .unwrap();
    let out = dir.path().join("frames");
    let played = surfpack(&[
        "play",
        pack.to_str().unwrap(),
        "--script",
        script.to_str().unwrap(),
        "--fps",
        "30",
        "--frames",
        "240",
        "--out",
        out.to_str().unwrap(),
        "--format",
        "bin",
    ]);
    let log = String::from_utf8_lossy(&played.stdout);
    assert!(played.status.success(), "{}", String::from_utf8_lossy(&played.stderr));
    println!("{log}");
    assert_eq!(log.matches("Started").count(), 2, "{log}");
    assert_eq!(log.matches("Finished").count(), 2, "{log}");
    // Before the first transition the Fox moves at the requested speed (after the smoothing).
    let a = centroid(&read_bin(&out.join("00030.bin")));
    let b = centroid(&read_bin(&out.join("00080.bin")));
    let speed = ((b[0] - a[0]).powi(2) + (b[2] - a[2]).powi(2)).sqrt() / (50.0 / 30.0);
    println!("Fox: requested 180 units/s, played {speed:.1}");
    assert!((speed - 180.0).abs() < 0.05 * 180.0, "played {speed}");
    // Every frame is finite; the largest per-vertex step across the blends against inside them.
    let frames: Vec<Vec<[f32; 3]>> = (0..240).map(|f| read_bin(&out.join(format!("{f:05}.bin")))).collect();
    assert!(frames.iter().flatten().flatten().all(|v| v.is_finite()));
    let step = |f: usize| {
        frames[f]
            .iter()
            .zip(&frames[f + 1])
            .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
            .fold(0.0f32, f32::max)
    };
    let frame_of = |word: &str, nth: usize| -> usize {
        log.lines()
            .filter(|l| l.contains(word))
            .nth(nth)
            .unwrap()
            .split_whitespace()
            .nth(1)
            .unwrap()
            .parse()
            .unwrap()
    };
    let mut across = 0.0f32;
    let mut inside = 0.0f32;
    let blends: Vec<(usize, usize)> = (0..2)
        .map(|k| (frame_of("Started", k), frame_of("Finished", k)))
        .collect();
    for f in 0..239 {
        let in_blend = blends.iter().any(|&(s, e)| f + 1 >= s && f <= e);
        if in_blend {
            across = across.max(step(f));
        } else {
            inside = inside.max(step(f));
        }
    }
    println!("Fox: largest per-vertex step across the transitions {across:.2}, elsewhere {inside:.2} (units)");
    assert!(across <= 2.0 * inside, "across {across}, inside {inside}");
}
