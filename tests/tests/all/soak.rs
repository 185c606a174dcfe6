//! A short soak in the suite (the month-long run: `cargo run --release -p surfpack-tests
//! --example soak`, figures in the closing note).

use surfpack_runtime::Pack;
use surfpack_tests::fuzz::seed_packs;
use surfpack_tests::soak::soak;

#[test]
fn an_hour_of_walking_stays_finite_bounded_and_precise() {
    let bytes = surfpack_formats::write::aligned_copy(seed_packs().last().unwrap());
    let pack = Pack::from_bytes(&bytes).unwrap();
    let r = soak(&pack, 3600.0, 600, 5);
    println!("{r:?}");
    assert_eq!(r.failures, 0, "{:?}", r.first_failure);
    assert_eq!(r.frames, 216_000);
    assert!(r.farthest > 100.0, "the character should have walked: {r:?}");
    // Relative to a rebased origin the mesh keeps f32 precision of its own size, far or near.
    assert!(r.error_end < 1e-4 && r.error_start < 1e-4, "{r:?}");
}
