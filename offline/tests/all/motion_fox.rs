//! Real data: the Khronos Fox's Walk and Run as a speed space with Survey as an idle
//! (examples/fox_motion.toml, on the repository's copy of Fox.glb), built and played through
//! `surfpack play`.

use crate::common;

use common::{centroid, diagonal, largest_step, max_acceleration};
use std::path::Path;
use std::process::Command;
use surfpack_formats::write::aligned_copy;
use surfpack_offline::build::build_character;
use surfpack_offline::build::manifest::Manifest;
use surfpack_offline::motion::blend::PoissonBlend;
use surfpack_offline::motion::blend_table::{source_meshes, NonlinearBlend};
use surfpack_offline::motion::stage::encode_motion_sections;
use surfpack_offline::progress::Silent;
use surfpack_runtime::Pack;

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

#[test]
fn fox_walk_run_space_with_survey_builds_and_plays() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = tempfile::tempdir().unwrap();
    // Speed up from walk to run, stop to survey, go on: both transitions happen.
    let script = "0 play locomotion\n0 param speed 180\n3.0 goto survey\n5.0 goto locomotion\n";
    let (report, log, frames) = build_and_play(
        dir.path(),
        "fox_motion",
        &root.join("examples/fox_motion.toml"),
        script,
        240,
    );
    println!("{report}");
    assert!(
        report.contains("space 'locomotion'") && report.contains("corrections"),
        "{report}"
    );
    // The report gives the speed measured at each source.
    let sources = report
        .lines()
        .find(|l| l.contains("at the sources"))
        .expect("source values");
    assert!(sources.contains("walk ") && sources.contains("run "), "{sources}");
    println!("{log}");
    assert_eq!(log.matches("Started").count(), 2, "{log}");
    assert_eq!(log.matches("Finished").count(), 2, "{log}");
    // Before the first transition the Fox moves at the requested speed (after the smoothing).
    let (a, b) = (centroid(&frames[30]), centroid(&frames[80]));
    let speed = ((b[0] - a[0]).powi(2) + (b[2] - a[2]).powi(2)).sqrt() / (50.0 / 30.0);
    println!("Fox: requested 180 units/s, played {speed:.1}");
    assert!((speed - 180.0).abs() < 0.05 * 180.0, "played {speed}");
    // Every frame is finite; the largest per-vertex step across the blends against inside them.
    assert!(frames.iter().flatten().flatten().all(|v| v.is_finite()));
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
        let step = largest_step(&frames[f], &frames[f + 1]);
        if blends.iter().any(|&(s, e)| f + 1 >= s && f <= e) {
            across = across.max(step);
        } else {
            inside = inside.max(step);
        }
    }
    println!("Fox: largest per-vertex step across the transitions {across:.2}, elsewhere {inside:.2} (units)");
    assert!(across <= 2.0 * inside, "across {across}, inside {inside}");
}

/// The Fox's Walk and Run fold and collapse a few triangles at the leg creases; blended from
/// their own rotations (close to 180 degrees between the sources) the nonlinear blend jumped
/// from one phase to the next (its difference from the linear blend by 2.4e-2 of the diagonal
/// over 1/1024 of the cycle, against 3.8e-4 on average) and the table
/// could not meet its tolerance (4.4e-3 at the refinement limit, against 2e-3). From the
/// triangles' one-rings the blend is continuous and the table meets it.
#[test]
fn fox_blend_table_meets_its_tolerance_and_the_blend_is_continuous_in_phase() {
    let manifest = Manifest::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/fox_motion.toml")).unwrap();
    let (mut character, _) = build_character(&manifest, &Silent).unwrap();
    let (bytes, _, summary) = encode_motion_sections(&mut character, &manifest.spaces, None, &Silent).unwrap();
    let table = summary.spaces[0].corrections.clone().unwrap();
    println!("Fox table: {table:?}");
    assert!(table.converged && table.max_error <= table.tolerance, "{table:?}");
    // The pack codes the table (format 6) within 5% of its tolerance at the samples, and the
    // hybrid error re-measured with the coded table moves by less than that.
    assert!(
        table.coding_error > 0.0 && table.coding_error <= 0.05 * table.tolerance,
        "{table:?}"
    );
    assert!(
        (table.max_error - table.uncoded_error).abs() <= 0.05 * table.tolerance,
        "{table:?}"
    );
    let displacements = summary.displacements.clone().unwrap();
    assert_eq!(displacements.ranks.len(), 1, "one basis for the table");
    println!("Fox table coded: {displacements:?}");
    // The nonlinear blend halfway between walk and run, over the cycle in steps of 1/1024.
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let space = pack.space(0).unwrap();
    let n = pack.vertex_count();
    let blender = PoissonBlend::new(n, &character.triangles).unwrap();
    let diag = diagonal(&character.sequences[0].frames[0]);
    // Its difference from the linear blend (what the table stores), over the cycle in steps
    // of 1/1024: continuous, so the steps are small everywhere.
    let correction = |phase: f32| -> Vec<[f32; 3]> {
        let sources = source_meshes(&space, phase, n);
        let full = blender.prepare(&sources).unwrap().blend(&[(0, 0.5), (1, 0.5)]).unwrap();
        full.iter()
            .enumerate()
            .map(|(v, f)| core::array::from_fn(|k| f[k] - 0.5 * (sources[0][v][k] + sources[1][v][k])))
            .collect()
    };
    let steps = 1024;
    let mut previous = correction(0.0);
    let (mut largest, mut total) = (0.0f32, 0.0f32);
    for k in 1..=steps {
        let next = correction(k as f32 / steps as f32);
        let gap = largest_step(&previous, &next) / diag;
        largest = largest.max(gap);
        total += gap;
        previous = next;
    }
    println!(
        "Fox nonlinear-minus-linear blend at u = 0.5 over 1/{steps} of the cycle: largest vertex step {largest:.2e}, mean {:.2e} (of the diagonal)",
        total / steps as f32
    );
    assert!(
        largest < 3e-3,
        "the blend jumps by {largest} of the diagonal between neighbouring phases"
    );
}

/// Builds `manifest` into `dir/name.pack`, plays `script` for `frames` frames at 30 fps, and
/// returns the build report, the play log and the frames.
fn build_and_play(
    dir: &Path,
    name: &str,
    manifest: &Path,
    script: &str,
    frames: usize,
) -> (String, String, Vec<Vec<[f32; 3]>>) {
    let pack = dir.join(format!("{name}.pack"));
    let built = surfpack(&["build", manifest.to_str().unwrap(), "-o", pack.to_str().unwrap(), "-q"]);
    assert!(built.status.success(), "{}", String::from_utf8_lossy(&built.stderr));
    let script_path = dir.join(format!("{name}.script"));
    std::fs::write(&script_path, script).unwrap();
    let out = dir.join(format!("{name}-frames"));
    let played = surfpack(&[
        "play",
        pack.to_str().unwrap(),
        "--script",
        script_path.to_str().unwrap(),
        "--fps",
        "30",
        "--frames",
        &frames.to_string(),
        "--out",
        out.to_str().unwrap(),
        "--format",
        "bin",
    ]);
    assert!(played.status.success(), "{}", String::from_utf8_lossy(&played.stderr));
    let frames = (0..frames)
        .map(|f| read_bin(&out.join(format!("{f:05}.bin"))))
        .collect();
    (
        String::from_utf8_lossy(&built.stdout).into_owned(),
        String::from_utf8_lossy(&played.stdout).into_owned(),
        frames,
    )
}

#[test]
fn fox_seamless_transitions_remove_the_pop_into_survey() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = tempfile::tempdir().unwrap();
    // The example as shipped (seamless below 0.8), and the same without seamless variants.
    let text = std::fs::read_to_string(root.join("examples/fox_motion.toml"))
        .unwrap()
        .replace(
            "../tests/data/Fox.glb",
            root.join("tests/data/Fox.glb").to_str().unwrap(),
        );
    assert!(text.contains("seamless_below = 0.8"));
    let manifests = [
        ("seamless", text.clone()),
        ("plain", text.replace("seamless_below = 0.8", "seamless_below = 0.0")),
    ];
    let script = "0 play locomotion\n0 param speed 180\n3.0 goto survey\n6.0 goto locomotion\n";
    let mut results = Vec::new();
    for (name, text) in &manifests {
        let manifest = dir.path().join(format!("{name}.toml"));
        std::fs::write(&manifest, text).unwrap();
        results.push(build_and_play(dir.path(), name, &manifest, script, 270));
    }
    let (report, log, seamless) = &results[0];
    let (_, plain_log, plain) = &results[1];
    let events = |log: &str| -> Vec<String> {
        log.lines()
            .filter(|l| l.starts_with("frame"))
            .map(String::from)
            .collect()
    };
    assert_eq!(
        events(log),
        events(plain_log),
        "bridges must not change which transitions are taken"
    );
    // The build reports the bridged points per pair: every point of both pairs.
    let bridged: Vec<(usize, usize)> = report
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            let names = w.get(..2)?;
            let pair = w.len() == 5 && (names == ["locomotion", "survey"] || names == ["survey", "locomotion"]);
            pair.then(|| (w[2].parse().unwrap(), w[4].parse().unwrap()))
        })
        .collect();
    assert_eq!(bridged.len(), 2, "{report}");
    assert!(
        bridged
            .iter()
            .all(|&(points, seamless)| points == seamless && points > 0),
        "{report}"
    );
    let starts: Vec<usize> = log
        .lines()
        .filter(|l| l.contains("Started"))
        .map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(starts.len(), 2, "{log}");
    // Centred on each frame from the transition's start (the last unblended frame) through the
    // blend and the edit's fade-out (2 x window frames); and inside the walk.
    let span = |f: &[Vec<[f32; 3]>], s: usize| max_acceleration(&f[s - 1..(s + 14).min(f.len())]);
    let inside = max_acceleration(&seamless[30..starts[0] - 2]);
    for (k, &s) in starts.iter().enumerate() {
        let (a, b) = (span(plain, s), span(seamless, s));
        println!("Fox transition {k}: largest per-vertex acceleration plain {a:.2}, seamless {b:.2}, walking {inside:.2} (units/frame^2)");
        assert!(b < a, "transition {k}: seamless {b} plain {a}");
    }
}

/// The Fox's clips play in place and the example declares no speeds: they come from the paws.
#[test]
fn fox_speeds_are_measured_from_the_feet() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/fox_motion.toml");
    let manifest = Manifest::load(&path).unwrap();
    assert!(
        manifest.spaces[0].values.is_none(),
        "the example should not declare speeds"
    );
    let (mut character, _) = build_character(&manifest, &Silent).unwrap();
    assert!(character.sequences.iter().all(|s| s.root_motion.is_none()));
    let mut entry = manifest.spaces[0].clone();
    entry.nonlinear = false;
    let (_, _, summary) = encode_motion_sections(&mut character, &[entry], None, &Silent).unwrap();
    let (walk, run) = summary.spaces[0].map.ranges[0];
    println!("Fox ground speeds from the paws: walk {walk:.1}, run {run:.1} units/s (body about 170 units long)");
    // A walk of about 0.7 body lengths per second, a run at least half again as fast.
    assert!((80.0..160.0).contains(&walk), "walk {walk}");
    assert!((180.0..350.0).contains(&run) && run > 1.5 * walk, "run {run}");
}
