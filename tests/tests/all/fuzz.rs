//! A short fuzz run in the suite (the long runs: `cargo run --release -p surfpack-tests
//! --example fuzz`, figures in the closing note): mutated packs opened and played, mutated
//! sources built, with no panic, no out-of-bounds frame and no refusal without a message.

use std::time::Duration;
use surfpack_tests::fuzz::{
    build_source, fuzz_packs, fuzz_sources, open_and_play, seed_packs, seed_sources, Rng, Watchdog,
};

#[test]
fn every_seed_opens_or_builds_before_it_is_mutated() {
    for (i, seed) in seed_packs().iter().enumerate() {
        assert_eq!(open_and_play(seed, &mut Rng(1), 30), Ok(true), "seed pack {i}");
    }
    let dir = tempfile::tempdir().unwrap();
    for (i, source) in seed_sources().iter().enumerate() {
        assert_eq!(
            build_source(source, dir.path(), &mut Rng(1)),
            Ok(true),
            "seed source {i}"
        );
    }
}

#[test]
fn mutated_packs_open_or_are_refused_and_play_within_bounds() {
    let seeds = seed_packs();
    let watchdog = Watchdog::new(Duration::from_secs(60), "pack");
    let t = fuzz_packs(seeds, 3000, 14, 12, &watchdog);
    println!("{t:?}");
    assert!(t.clean(), "{:#?}", t.failures);
    // The run must reach both sides of validation.
    assert!(t.accepted > 30 && t.rejected > 300, "{t:?}");
}

#[test]
fn mutated_sources_build_or_are_refused_without_panicking() {
    let watchdog = Watchdog::new(Duration::from_secs(120), "source");
    let t = fuzz_sources(400, 14, &watchdog);
    println!("{t:?}");
    assert!(t.clean(), "{:#?}", t.failures);
    assert!(t.accepted > 10 && t.rejected > 20, "{t:?}");
}
