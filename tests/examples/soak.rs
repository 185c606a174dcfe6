//! `cargo run --release -p surfpack-tests --example soak -- [--days D] [--sample-every K]
//! [--seed S]`: the controller on a demo-like pack for `D` simulated days at 60
//! fps (default 30), every frame advanced, every `K`-th frame sampled (default 3600). Prints the
//! figures (see `surfpack_tests::soak`); exits 1 on anything non-finite or out of bounds.

use std::time::Instant;
use surfpack_runtime::Pack;
use surfpack_tests::fuzz::seed_packs;
use surfpack_tests::soak::soak;

fn arg(args: &[String], name: &str, default: f64) -> f64 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().unwrap_or_else(|_| panic!("{name} takes a number, got {v}")))
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let days = arg(&args, "--days", 30.0);
    let every = arg(&args, "--sample-every", 3600.0) as u64;
    let seed = arg(&args, "--seed", 1.0) as u64;
    // The coded demo-like pack (the last seed).
    let bytes = surfpack_formats::write::aligned_copy(seed_packs().last().unwrap());
    let pack = Pack::from_bytes(&bytes).expect("seed pack opens");
    let start = Instant::now();
    let r = soak(&pack, days * 86400.0, every, seed);
    println!(
        "soak: {:.1} simulated days, {} frames advanced, {} sampled, {} transitions, in {:.1} s",
        r.simulated_seconds / 86400.0,
        r.frames,
        r.samples,
        r.transitions,
        start.elapsed().as_secs_f64()
    );
    println!("  farthest root from the origin: {:.1} units", r.farthest);
    println!(
        "  largest mesh error vs the pose at the origin: {:.3e} (first tenth), {:.3e} (last tenth), sampling relative to a rebased origin",
        r.error_start, r.error_end
    );
    println!(
        "  the same at the end in f32 world coordinates (Controller::sample): {:.3e}",
        r.error_end_f32_world
    );
    println!("  failures: {} {}", r.failures, r.first_failure.unwrap_or_default());
    if r.failures > 0 {
        std::process::exit(1);
    }
}
