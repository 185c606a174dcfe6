//! `cargo run -p surfpack-tests --example replay_pack -- SEED CASE`: rebuilds one mutated pack of
//! the fuzz run (`--example fuzz`, same seed and case numbering), writes it to
//! `/tmp/case_SEED_CASE.pack`, names the bytes the mutation changed and plays it again.

use surfpack_tests::fuzz::{mutate_pack, open_and_play, seed_packs, Rng};
fn main() {
    let a: Vec<u64> = std::env::args().skip(1).map(|v| v.parse().unwrap()).collect();
    let (seed, case) = (a[0], a[1]);
    let seeds = seed_packs();
    let mut rng = Rng(seed ^ case.wrapping_mul(0x2545_f491_4f6c_dd1d));
    let which = if rng.chance(10) {
        seeds.len() - 1
    } else {
        rng.below(seeds.len() - 1)
    };
    let bytes = mutate_pack(&seeds[which], &mut rng);
    std::fs::write(format!("/tmp/case_{seed}_{case}.pack"), &bytes).unwrap();
    let orig = &seeds[which];
    let diffs: Vec<usize> = (0..bytes.len().min(orig.len()))
        .filter(|&i| bytes[i] != orig[i])
        .collect();
    println!(
        "seed pack {which}, len {} vs {}, differing bytes at {:?}",
        bytes.len(),
        orig.len(),
        &diffs[..diffs.len().min(40)]
    );
    println!("{:?}", open_and_play(&bytes, &mut rng, 24));
}
