//! `cargo run -p surfpack-tests --example replay_source -- SEED CASE`: builds one mutated source of
//! the fuzz run again (`--example fuzz`, same seed and case numbering), so a reported panic can be
//! rerun with `RUST_BACKTRACE=1`.

use surfpack_tests::fuzz::{build_source, mutate_source, seed_sources, Rng};
fn main() {
    let a: Vec<u64> = std::env::args().skip(1).map(|v| v.parse().unwrap()).collect();
    let (seed, case) = (a[0], a[1]);
    let seeds = seed_sources();
    let mut rng = Rng(seed ^ case.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x5eed);
    let which = rng.below(seeds.len());
    let source = mutate_source(&seeds[which], &mut rng);
    let dir = tempfile::tempdir().unwrap();
    println!("{:?}", build_source(&source, dir.path(), &mut rng));
}
