//! Real data: the Khronos Fox's Walk and Run as a speed space with Survey as an idle
//! (examples/fox_motion.toml, on the repository's copy of Fox.glb), built and played through
//! `surfpack play`.

use std::path::Path;
use std::process::Command;
use surfpack_formats::write::aligned_copy;
use surfpack_offline::blend::PoissonBlend;
use surfpack_offline::blend_table::{source_meshes, NonlinearBlend};
use surfpack_offline::build::{build_character, Silent};
use surfpack_offline::manifest::Manifest;
use surfpack_offline::motion_build::encode_motion_sections;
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

fn largest_gap(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
        .fold(0.0f32, f32::max)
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
    // The nonlinear blend halfway between walk and run, over the cycle in steps of 1/1024.
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let space = pack.space(0).unwrap();
    let n = pack.vertex_count();
    let blender = PoissonBlend::new(n, &character.triangles).unwrap();
    let diag = {
        let f = &character.sequences[0].frames[0];
        let lo = f
            .iter()
            .fold([f32::MAX; 3], |m, p| core::array::from_fn(|k| m[k].min(p[k])));
        let hi = f
            .iter()
            .fold([f32::MIN; 3], |m, p| core::array::from_fn(|k| m[k].max(p[k])));
        largest_gap(&[lo], &[hi])
    };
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
        let gap = largest_gap(&previous, &next) / diag;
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
