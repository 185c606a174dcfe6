//! `cargo run --release -p surfpack-tests --example fuzz -- --packs N --sources M --seed S
//! [--frames F]`: mutated packs through validation and playback, mutated sources
//! through the builder (see `surfpack_tests::fuzz`). Prints the tally and the peak memory; exits
//! 1 if anything panicked, played out of bounds or was refused without a message, 3 on a hang.

use std::time::{Duration, Instant};
use surfpack_tests::fuzz::{fuzz_packs, fuzz_sources, peak_rss, quiet_panics, seed_packs, Tally, Watchdog};

fn arg(args: &[String], name: &str, default: u64) -> u64 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().unwrap_or_else(|_| panic!("{name} takes a number, got {v}")))
        .unwrap_or(default)
}

fn report(what: &str, t: &Tally, seconds: f64) {
    println!(
        "{what}: {} cases in {seconds:.1} s: {} accepted, {} refused, {} panics, {} out of bounds or broken, {} unexplained refusals, slowest case {:.1} ms",
        t.cases,
        t.accepted,
        t.rejected,
        t.panics,
        t.non_finite,
        t.unexplained,
        t.slowest.as_secs_f64() * 1e3
    );
    for f in &t.failures {
        println!("  {f}");
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let packs = arg(&args, "--packs", 10_000);
    let sources = arg(&args, "--sources", 1_000);
    let seed = arg(&args, "--seed", 1);
    let frames = arg(&args, "--frames", 24) as usize;
    let seeds = seed_packs();
    println!(
        "seed packs: {} ({} bytes); seed {seed}",
        seeds.len(),
        seeds.iter().map(|s| s.len().to_string()).collect::<Vec<_>>().join(", ")
    );
    quiet_panics();
    let mut clean = true;
    let watchdog = Watchdog::new(Duration::from_secs(20), "pack");
    let start = Instant::now();
    let t = fuzz_packs(seeds, packs, seed, frames, &watchdog);
    report("packs", &t, start.elapsed().as_secs_f64());
    clean &= t.clean();
    let watchdog = Watchdog::new(Duration::from_secs(60), "source");
    let start = Instant::now();
    let t = fuzz_sources(sources, seed, &watchdog);
    report("sources", &t, start.elapsed().as_secs_f64());
    clean &= t.clean();
    println!(
        "hangs: 0 (a hang exits with status 3); peak memory (VmHWM): {:.1} MB",
        peak_rss() as f64 / 1e6
    );
    if !clean {
        std::process::exit(1);
    }
}
