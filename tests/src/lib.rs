//! Shared helpers for surfpack's end-to-end tests (the tests themselves are in `tests/tests/all/`).
//!
//! - [`shared_data`] / [`repo_data`]: where test files live.
//! - [`reference`](mod@reference): an independent evaluator of glTF animations, written separately from the
//!   importer, so baked frames can be checked against the source.
//! - [`fuzz`]: mutated packs and sources, in-process, with panic, hang and bounds checks.
//! - [`soak`](mod@soak): the controller for simulated weeks: finite, bounded and precise far away.
//! - [`synthetic`]: writes small glTF files (morph targets with every interpolation, a rigid part
//!   under an animated node) for tests that must run on a fresh clone.

pub mod fuzz;
pub mod reference;
pub mod soak;
pub mod synthetic;

use std::path::{Path, PathBuf};

/// A file under `shared/data/` (third-party data beside the repository), searching upward from
/// this crate so it works from the main checkout and from worktrees. `None` (with a printed
/// note) when absent: such tests skip.
pub fn shared_data(relative: &str) -> Option<PathBuf> {
    let mut dir: Option<&Path> = Some(Path::new(env!("CARGO_MANIFEST_DIR")));
    while let Some(d) = dir {
        let candidate = d.join("shared/data").join(relative);
        if candidate.is_file() {
            return Some(candidate);
        }
        dir = d.parent();
    }
    eprintln!("note: shared/data/{relative} not found; skipping the part of this test that needs it");
    None
}

/// A file in this crate's `data/` folder (small redistributable files, always present).
pub fn repo_data(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data").join(relative)
}

/// Diagonal of the bounding box of `points`.
pub fn diagonal(points: &[[f32; 3]]) -> f32 {
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            min[a] = min[a].min(p[a]);
            max[a] = max[a].max(p[a]);
        }
    }
    (0..3).map(|a| (max[a] - min[a]).powi(2)).sum::<f32>().sqrt()
}

/// Largest coordinate difference between `baked` (welded vertices) and `source` (the file's own
/// vertices), through the weld map when there is one (source vertices it maps to `u32::MAX`,
/// on no triangle, are left out).
pub fn max_difference(baked: &[[f32; 3]], source: &[[f32; 3]], map: Option<&[u32]>) -> f32 {
    let mut worst = 0.0f32;
    for (s, p) in source.iter().enumerate() {
        let b = match map {
            Some(m) if m[s] == u32::MAX => continue,
            Some(m) => baked[m[s] as usize],
            None => baked[s],
        };
        for a in 0..3 {
            worst = worst.max((b[a] - p[a]).abs());
        }
    }
    worst
}

/// The weld map of a pack built from a glTF file: per source vertex, the pack vertex its
/// corners show (`u32::MAX` for one on no triangle). The builder reorders and turns triangles
/// (format 13), so they are matched by place: `source_frame` and `pack_frame` are the same
/// frame of both, and a source vertex may only show a pack vertex within `tolerance` (per
/// coordinate). Asserted: every source triangle (`source_corners`:
/// [`reference::Reference::corners`]) is one of the pack's, turned at most, each pack triangle
/// used once, and no source vertex shows two pack vertices.
pub fn weld_map(
    pack: &surfpack_runtime::Pack,
    source_corners: &[u32],
    (source_frame, pack_frame): (&[[f32; 3]], &[[f32; 3]]),
    tolerance: f32,
) -> Vec<u32> {
    assert_eq!(
        3 * pack.triangle_count(),
        source_corners.len(),
        "a source triangle was dropped"
    );
    // A triangle turned to start at its least corner (its winding kept).
    let canonical = |t: [u32; 3]| {
        let k = (0..3).min_by_key(|&k| t[k]).unwrap();
        [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
    };
    let mut left: std::collections::HashMap<[u32; 3], usize> = std::collections::HashMap::new();
    for t in pack.triangles() {
        *left.entry(canonical(t)).or_default() += 1;
    }
    let near = |s: u32| -> Vec<u32> {
        let p = source_frame[s as usize];
        (0..pack_frame.len() as u32)
            .filter(|&v| (0..3).all(|a| (pack_frame[v as usize][a] - p[a]).abs() <= tolerance))
            .collect()
    };
    let mut candidates: std::collections::HashMap<u32, Vec<u32>> = std::collections::HashMap::new();
    let mut map = vec![u32::MAX; source_frame.len()];
    for (i, t) in source_corners.chunks_exact(3).enumerate() {
        for &s in t {
            candidates.entry(s).or_insert_with(|| near(s));
        }
        let options = |k: usize| -> Vec<u32> {
            match map[t[k] as usize] {
                u32::MAX => candidates[&t[k]].clone(),
                v => vec![v],
            }
        };
        let (a, b, c) = (options(0), options(1), options(2));
        let (b, c) = (&b, &c);
        let found = a
            .iter()
            .flat_map(|&x| b.iter().flat_map(move |&y| c.iter().map(move |&z| [x, y, z])))
            .find(|&m| left.get(&canonical(m)).is_some_and(|&n| n > 0));
        let Some(m) = found else {
            panic!("source triangle {i} ({t:?}) is none of the pack's triangles");
        };
        *left.get_mut(&canonical(m)).unwrap() -= 1;
        for (&s, v) in t.iter().zip(m) {
            assert!(
                map[s as usize] == u32::MAX || map[s as usize] == v,
                "source vertex {s} is two pack vertices"
            );
            map[s as usize] = v;
        }
    }
    assert!(left.values().all(|&n| n == 0), "a pack triangle is no source triangle");
    map
}

/// The largest error decoding a clip may introduce: half a quantization step, plus the f32
/// rounding of `min + q * step` at the clip's largest coordinate.
pub fn quantization_bound(clip: &surfpack_runtime::ClipView) -> f32 {
    let (min, max) = clip.bounds();
    let step = clip.max_step();
    let largest = min.iter().chain(&max).fold(0.0f32, |m, v| m.max(v.abs()));
    0.5 * step + 4.0 * f32::EPSILON * largest
}
