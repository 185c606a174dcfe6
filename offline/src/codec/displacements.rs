//! Coding a pack's correction tables and bridges (issue 12): every stored displacement (a
//! table's lattice sample at one phase key, a bridge frame) is a row of `3n` values; all rows of
//! the pack share one basis of modes, the leading right singular vectors of the stacked rows
//! (they are smooth in parameter and phase, so few modes span them), and each row keeps only its
//! weights. Modes and weights are quantized on uniform grids and coded with the clip codec's
//! rANS stream, predicted from an earlier mesh neighbour (modes, [`super::parents`]) and the row
//! before (weights) (`surfpack_formats::coding`, `docs/FORMAT.md`).
//!
//! Error bound: each block (a table or a bridge) has its own tolerance on the vertex distance;
//! the rank is the least whose truncation keeps every row within half of it, then the grids are
//! refined until every decoded row is within all of it (measured, not estimated).

use crate::error::{Error, Result};
use faer::Mat;
use surfpack_formats::coding::{MAX_MODES, MODE_LIMIT};
use surfpack_formats::{write, DisplacementModes};

/// Share of a correction table row's tolerance the rank's truncation may take (the grids take
/// the rest).
pub const TABLE_TRUNCATION_SHARE: f64 = 0.6;

/// The same for a bridge row. Fewer modes on finer grids code the demo's bridges smaller:
/// `surfpack demo` at a share of 0.6 for tables and bridges, 2,024,912 bytes; 0.75: 2,007,250;
/// 0.85: 2,000,984; 0.92: 1,993,088; 0.96: 1,988,826 (format 10, 2026-12-17). Every row stays
/// within its whole tolerance either way (the grids are refined until it does); tables keep 0.6,
/// at 0.95 the Fox motion pack's hybrid error went from 1.695e-3 to 1.710e-3.
pub const BRIDGE_TRUNCATION_SHARE: f64 = 0.95;

/// The displacements of one correction table or bridge: rows of `3n` values (xyz interleaved),
/// and the largest vertex error allowed when coding them (absolute).
#[derive(Debug, Clone, PartialEq)]
pub struct RawBlock {
    pub rows: Vec<Vec<f32>>,
    pub tolerance: f32,
    /// Share of `tolerance` the basis's truncation may take ([`TABLE_TRUNCATION_SHARE`],
    /// [`BRIDGE_TRUNCATION_SHARE`]).
    pub truncation_share: f64,
}

/// A pack's coded displacements.
#[derive(Debug, Clone, PartialEq)]
pub struct CodedBlocks {
    pub modes: DisplacementModes,
    /// Each block's weight stream, in the order given.
    pub streams: Vec<Vec<u16>>,
    /// Each block's largest vertex error after decoding (absolute).
    pub max_errors: Vec<f32>,
}

impl CodedBlocks {
    /// Bytes of the coded basis (the modes' stream and tables).
    pub fn mode_bytes(&self) -> usize {
        self.modes.modes.len() * 2 + (self.modes.mode_frequencies.len() + self.modes.weight_frequencies.len()) * 2
    }
}

fn vertex_error(a: &[f64], b: &[f32]) -> f64 {
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| (0..3).map(|i| (p[i] - q[i] as f64).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max)
}

/// One group's displacements quantized: the basis's rank, grids and integer modes, each block's
/// integer weights and largest decoded error. Entropy coding waits for the pack's mode parents
/// ([`mode_parents`]), which are chosen on every group's modes.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantizedBlocks {
    rank: usize,
    mode_steps: Vec<f32>,
    weight_step: f32,
    /// `rank * n3` integers, mode after mode.
    modes: Vec<i32>,
    /// Per block, `rows * rank` integers.
    weights: Vec<Vec<i32>>,
    max_errors: Vec<f32>,
}

impl QuantizedBlocks {
    /// Modes of the basis.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// Each block's largest vertex error after decoding (absolute).
    pub fn max_errors(&self) -> &[f32] {
        &self.max_errors
    }

    /// Adds what predicting each of its modes (`n3` values each) from each candidate parent costs.
    pub fn add_costs(&self, costs: &mut super::parents::ParentCosts, n3: usize) {
        for mode in self.modes.chunks_exact(n3.max(1)) {
            costs.add(mode);
        }
    }

    /// The entropy-coded basis and weight streams, modes predicted from `parents`.
    pub fn code(&self, parents: &[u32]) -> CodedBlocks {
        let (modes, streams) = write::code_displacements(
            self.rank,
            &self.mode_steps,
            self.weight_step,
            (&self.modes, parents),
            &self.weights,
        );
        CodedBlocks {
            modes,
            streams,
            max_errors: self.max_errors.clone(),
        }
    }
}

/// Vertex parents chosen on every group's modes alone ([`super::parents`]), for packs whose
/// clips do not use them. Predicting from a neighbour instead of the vertex before cut the demo's
/// modes from 1,177,864 to 884,154 bytes and the Fox motion pack's from 127,852 to 100,734
/// (`surfpack inspect`, 2026-12-16).
pub fn mode_parents(vertex_count: usize, triangles: &[[u32; 3]], groups: &[QuantizedBlocks]) -> Vec<u32> {
    let mut costs = super::parents::ParentCosts::new(vertex_count, triangles);
    for g in groups {
        g.add_costs(&mut costs, 3 * vertex_count);
    }
    costs.choose()
}

/// How the modes' and weights' grids are searched: the weights' share of a row's error (their
/// grid `weight_share * sqrt(3n / rank)` times the tightest tolerance, times the fineness), and
/// the fineness tried first and the ratio between tries (coarsest first; the first grids that
/// keep every row within its tolerance are taken).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSearch {
    pub weight_share: f64,
    pub coarsest: f64,
    pub ratio: f64,
}

/// Correction tables and bridges: weights on a grid half the modes' share, from fineness 1 in
/// steps of 1.25 (their hybrid errors and transition figures in docs/BENCHMARKS.md are measured
/// with these).
pub const TABLE_GRIDS: GridSearch = GridSearch {
    weight_share: 0.5,
    coarsest: 1.0,
    ratio: 1.25,
};

/// Modal clips: a few weights a frame against `3n` values a mode, so finer weights (a tenth)
/// leave the modes more of the error, and a finer search from coarser grids finds the coarsest
/// that holds. The three.js Horse 23,300 -> 20,984 bytes, the Parrot 13,266 -> 12,298 (at
/// gltfpack's errors; weight shares 0.5, 0.2, 0.1, 0.05 gave 22,828, 21,088, 20,984, 21,062 and
/// 13,216, 12,328, 12,298, 12,176 bytes with this search).
pub const MODAL_GRIDS: GridSearch = GridSearch {
    weight_share: 0.1,
    coarsest: 4.0,
    ratio: 1.05,
};

/// The finest fineness a search tries: [`TABLE_GRIDS`] makes 24 tries, down to 1.25^-23.
const FINEST: f64 = 0.0059;

/// Quantizes `blocks` (rows of `n3` values each) against one shared basis.
pub fn quantize_blocks(blocks: &[RawBlock], n3: usize) -> Result<QuantizedBlocks> {
    Ok(quantize_blocks_up_to(blocks, n3, None, &TABLE_GRIDS)?.expect("no rank limit"))
}

/// [`quantize_blocks`] with at most `max_rank` modes and the grids of `grids`: `None` when more
/// modes would be needed to keep every row within its tolerance (checked before the grids are
/// searched, the costly part).
pub fn quantize_blocks_up_to(
    blocks: &[RawBlock],
    n3: usize,
    max_rank: Option<usize>,
    grids: &GridSearch,
) -> Result<Option<QuantizedBlocks>> {
    let rows: Vec<(&[f32], f64)> = blocks
        .iter()
        .flat_map(|b| b.rows.iter().map(move |r| (r.as_slice(), b.tolerance as f64)))
        .collect();
    // The truncation of a shared basis keeps within the least share of its blocks.
    let share = blocks.iter().map(|b| b.truncation_share).fold(1.0f64, f64::min);
    if rows.is_empty() || n3 == 0 || rows.iter().any(|(r, _)| r.len() != n3) {
        return Err(Error::solve(format!(
            "internal error: displacement rows of the wrong length (expected {n3})"
        )));
    }
    if let Some(bad) = rows.iter().position(|(r, _)| r.iter().any(|v| !v.is_finite())) {
        return Err(Error::solve(format!("displacement row {bad} is not finite")));
    }
    let m = Mat::<f64>::from_fn(rows.len(), n3, |i, c| rows[i].0[c] as f64);
    let svd = m
        .thin_svd()
        .map_err(|e| Error::solve(format!("SVD of the displacements: {e:?}")))?;
    let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
    let most = rows.len().min(n3).min(MAX_MODES as usize);
    let most = max_rank.map_or(most, |m| most.min(m));
    // The least rank whose truncation keeps every row within its share of the tolerance.
    let mut reconstruction = vec![vec![0.0f64; n3]; rows.len()];
    let mut rank = 0;
    let mut truncated_within = false;
    while rank < most {
        let j = rank;
        if s[j] <= 0.0 {
            // The modes so far span every row.
            truncated_within = true;
            break;
        }
        for (i, r) in reconstruction.iter_mut().enumerate() {
            let w = u[(i, j)] * s[j];
            if w != 0.0 {
                for (c, x) in r.iter_mut().enumerate() {
                    *x += w * v[(c, j)];
                }
            }
        }
        rank += 1;
        if rows
            .iter()
            .zip(&reconstruction)
            .all(|((row, tol), r)| vertex_error(r, row) <= share * tol)
        {
            truncated_within = true;
            break;
        }
    }
    if max_rank.is_some() && !truncated_within {
        return Ok(None);
    }
    let rank = rank.max(1);
    let weights: Vec<Vec<f64>> = (0..rows.len())
        .map(|i| (0..rank).map(|j| u[(i, j)] * s[j]).collect())
        .collect();
    // Each mode on its own grid: an error of `step` in mode j reaches a coordinate times the
    // row's weight, so modes whose weights are small (the minor ones) get coarse grids and
    // round mostly to zero. Weights share one grid; they reach a coordinate through unit-norm
    // modes.
    let largest_weight: Vec<f64> = (0..rank)
        .map(|j| {
            weights
                .iter()
                .map(|w| w[j].abs())
                .fold(0.0f64, f64::max)
                .max(f64::MIN_POSITIVE)
        })
        .collect();
    let largest_mode: Vec<f64> = (0..rank)
        .map(|j| {
            (0..n3)
                .map(|c| v[(c, j)].abs())
                .fold(0.0f64, f64::max)
                .max(f64::MIN_POSITIVE)
        })
        .collect();
    let tightest = rows
        .iter()
        .map(|(_, t)| *t)
        .fold(f64::INFINITY, f64::min)
        .max(f64::MIN_POSITIVE);
    let mut fineness = grids.coarsest;
    let mut best = None;
    while best.is_none() || fineness >= FINEST {
        let mode_steps: Vec<f64> = (0..rank)
            .map(|j| {
                (tightest * fineness / (rank as f64).sqrt() / largest_weight[j])
                    .max(largest_mode[j] / MODE_LIMIT as f64)
            })
            .collect();
        let weight_step = tightest * fineness * (n3 as f64 / rank as f64).sqrt() * grids.weight_share;
        let qm: Vec<i32> = (0..rank)
            .flat_map(|j| (0..n3).map(move |c| (j, c)))
            .map(|(j, c)| (v[(c, j)] / mode_steps[j]).round() as i32)
            .collect();
        let qw: Vec<Vec<i32>> = weights
            .iter()
            .map(|w| w.iter().map(|x| (x / weight_step).round() as i32).collect())
            .collect();
        let mut ok = true;
        let mut errors = vec![0.0f64; rows.len()];
        let mut decoded = vec![0.0f64; n3];
        for (i, ((row, tol), w)) in rows.iter().zip(&qw).enumerate() {
            decoded.fill(0.0);
            for (j, &wj) in w.iter().enumerate() {
                if wj != 0 {
                    let f = wj as f64 * weight_step * mode_steps[j];
                    for (x, &q) in decoded.iter_mut().zip(&qm[j * n3..(j + 1) * n3]) {
                        *x += f * q as f64;
                    }
                }
            }
            errors[i] = vertex_error(&decoded, row);
            ok &= errors[i] <= *tol;
        }
        best = Some((mode_steps, weight_step, qm, qw, errors));
        if ok {
            break;
        }
        fineness /= grids.ratio;
    }
    let (mode_steps, weight_step, qm, qw, errors) = best.expect("at least one try");
    let mode_steps: Vec<f32> = mode_steps.iter().map(|&s| s as f32).collect();
    let mut at = 0;
    let mut blocks_q = Vec::with_capacity(blocks.len());
    let mut max_errors = Vec::with_capacity(blocks.len());
    for b in blocks {
        let range = at..at + b.rows.len();
        blocks_q.push(qw[range.clone()].iter().flatten().copied().collect::<Vec<i32>>());
        max_errors.push(errors[range].iter().copied().fold(0.0, f64::max) as f32);
        at += b.rows.len();
    }
    Ok(Some(QuantizedBlocks {
        rank,
        mode_steps,
        weight_step: weight_step as f32,
        modes: qm,
        weights: blocks_q,
        max_errors,
    }))
}

/// Decodes a pack's displacement rows as the runtime does: the streams by the reference
/// decoder (modes predicted from `parents`), then `sum_j w_j * (weight_step * mode_steps[j]) *
/// m_j` in `f32`. One `Vec` of rows per stream, `rows[k]` rows each.
pub fn decode_blocks(
    (modes, parents): (&DisplacementModes, &[u32]),
    streams: &[&[u16]],
    rows: &[usize],
    n3: usize,
) -> Vec<Vec<Vec<f32>>> {
    use surfpack_formats::coding::{parented_modes, strided_values, SYMBOLS};
    let rank = modes.rank as usize;
    let mut qm = vec![0i32; rank * n3];
    let symbols = |words: &[u16], table: &[u16], count: usize| -> Vec<i32> { reference_residuals(words, table, count) };
    parented_modes(
        symbols(&modes.modes, &modes.mode_frequencies, rank * n3),
        n3,
        |v| parents[v] as usize,
        |i| modes.mode_limits[i / n3] as i32,
        &mut qm,
    );
    debug_assert_eq!(modes.mode_frequencies.len(), SYMBOLS);
    streams
        .iter()
        .zip(rows)
        .map(|(words, &count)| {
            let mut qw = vec![0i32; count * rank];
            let limit = modes.weight_limit.min(i32::MAX as u32) as i32;
            strided_values(
                symbols(words, &modes.weight_frequencies, count * rank),
                rank,
                |_| limit,
                &mut qw,
            );
            qw.chunks_exact(rank.max(1))
                .map(|w| {
                    let mut out = vec![0.0f32; n3];
                    for (j, &wj) in w.iter().enumerate() {
                        let f = wj as f32 * (modes.weight_step * modes.mode_steps[j]);
                        for (o, &q) in out.iter_mut().zip(&qm[j * n3..(j + 1) * n3]) {
                            *o += q as f32 * f;
                        }
                    }
                    out
                })
                .collect()
        })
        .collect()
}

/// The residuals of one stream, decoded as docs/FORMAT.md describes (the reference decoder:
/// plain, slow, written from the page: [`surfpack_formats::coding::ReferenceDecoder`]).
pub fn reference_residuals(words: &[u16], frequencies: &[u16], count: usize) -> Vec<i32> {
    use surfpack_formats::coding::{table_starts, unzigzag, ReferenceDecoder};
    let Some(start) = table_starts(frequencies.iter().copied()) else {
        return vec![0; count];
    };
    let mut stream = ReferenceDecoder::new(words, start);
    (0..count).map(|_| unzigzag(stream.value())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(rows: usize, n3: usize, tolerance: f32, f: impl Fn(usize, usize) -> f32) -> RawBlock {
        RawBlock {
            truncation_share: TABLE_TRUNCATION_SHARE,
            rows: (0..rows).map(|i| (0..n3).map(|c| f(i, c)).collect()).collect(),
            tolerance,
        }
    }

    fn largest_error(a: &[f32], b: &[f32]) -> f32 {
        a.chunks_exact(3)
            .zip(b.chunks_exact(3))
            .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f32>().sqrt())
            .fold(0.0, f32::max)
    }

    #[test]
    fn decoded_rows_are_within_each_blocks_tolerance_and_smooth_rows_need_few_modes() {
        let n3 = 3 * 300;
        // A table smooth in its two row indices (a fade of two shapes), and a bridge that
        // fades a third shape out, with a tighter tolerance.
        let shape = |c: usize, k: f32| ((c as f32 * 0.037 * k).sin() + 0.3 * (c as f32 * 0.011).cos()) * 0.05;
        let table = block(40, n3, 2e-4, |i, c| {
            let (s, k) = ((i / 8) as f32 / 4.0, (i % 8) as f32 / 8.0);
            s * (1.0 - s)
                * (shape(c, 1.0) * (std::f32::consts::TAU * k).cos()
                    + shape(c, 2.0) * (std::f32::consts::TAU * k).sin())
        });
        let bridge = block(11, n3, 5e-5, |k, c| (1.0 - k as f32 / 11.0).powi(2) * shape(c, 3.0));
        let parents = write::previous_vertex_parents(n3 / 3);
        let coded = quantize_blocks(&[table.clone(), bridge.clone()], n3)
            .unwrap()
            .code(&parents);
        assert!(coded.modes.rank <= 6, "rank {}", coded.modes.rank);
        let streams: Vec<&[u16]> = coded.streams.iter().map(Vec::as_slice).collect();
        let decoded = decode_blocks((&coded.modes, &parents), &streams, &[40, 11], n3);
        for (b, (d, reported)) in [table, bridge].iter().zip(decoded.iter().zip(&coded.max_errors)) {
            let worst = b
                .rows
                .iter()
                .zip(d)
                .map(|(r, d)| largest_error(r, d))
                .fold(0.0, f32::max);
            assert!(worst <= b.tolerance * 1.001, "{worst} > {}", b.tolerance);
            assert!(
                (worst - reported).abs() <= 1e-3 * b.tolerance + 1e-7,
                "{worst} vs {reported}"
            );
        }
        // Smaller than the i16 rows they replace by far.
        let bytes: usize = coded.mode_bytes() + coded.streams.iter().map(|s| s.len() * 2).sum::<usize>();
        assert!(bytes * 10 < 51 * n3 * 2, "{bytes} bytes");
    }

    #[test]
    fn rough_rows_still_decode_within_tolerance() {
        // Rows of pseudo-random values: no low rank, so (nearly) every mode is kept.
        let n3 = 3 * 20;
        let mut seed = 12345u32;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            (seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        let rows: Vec<Vec<f32>> = (0..30).map(|_| (0..n3).map(|_| next()).collect()).collect();
        let b = RawBlock {
            truncation_share: TABLE_TRUNCATION_SHARE,
            rows,
            tolerance: 1e-3,
        };
        let parents = write::previous_vertex_parents(n3 / 3);
        let coded = quantize_blocks(std::slice::from_ref(&b), n3).unwrap().code(&parents);
        assert!(coded.modes.rank >= 20, "rank {}", coded.modes.rank);
        let decoded = decode_blocks((&coded.modes, &parents), &[&coded.streams[0]], &[30], n3);
        let worst = b
            .rows
            .iter()
            .zip(&decoded[0])
            .map(|(r, d)| largest_error(r, d))
            .fold(0.0, f32::max);
        assert!(worst <= 1e-3 * 1.001, "{worst}");
    }

    #[test]
    fn mode_parents_are_earlier_neighbours_and_code_a_smooth_field_smaller() {
        // A 40 x 40 grid with its vertices numbered in a scrambled order, so the vertex before
        // is mostly far away; a smooth displacement field.
        let side = 40usize;
        let order: Vec<usize> = {
            let mut o: Vec<usize> = (0..side * side).collect();
            o.sort_by_key(|&g| ((g % side) * 7919 + g / side * 104729) % (side * side));
            o
        };
        let id = |x: usize, y: usize| order.iter().position(|&g| g == y * side + x).unwrap() as u32;
        let mut triangles = Vec::new();
        for y in 0..side - 1 {
            for x in 0..side - 1 {
                let (a, b, c, d) = (id(x, y), id(x + 1, y), id(x, y + 1), id(x + 1, y + 1));
                triangles.push([a, b, d]);
                triangles.push([a, d, c]);
            }
        }
        let n = side * side;
        let n3 = 3 * n;
        let mut at = vec![(0.0f32, 0.0f32); n];
        for y in 0..side {
            for x in 0..side {
                at[id(x, y) as usize] = (x as f32 / side as f32, y as f32 / side as f32);
            }
        }
        let field = |k: f32| -> Vec<f32> {
            at.iter()
                .flat_map(|&(x, y)| [(k * x).sin() * 0.05, (k * y).cos() * 0.05, x * y * 0.01 * k])
                .collect()
        };
        let b = RawBlock {
            truncation_share: TABLE_TRUNCATION_SHARE,
            rows: (1..9).map(|k| field(k as f32)).collect(),
            tolerance: 1e-4,
        };
        let q = quantize_blocks(std::slice::from_ref(&b), n3).unwrap();
        let parents = mode_parents(n, &triangles, std::slice::from_ref(&q));
        assert_eq!(parents.len(), n);
        assert_eq!(parents[0], 0);
        let mut neighbours = std::collections::HashSet::new();
        for t in &triangles {
            for (u, v) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                neighbours.insert((u.min(v), u.max(v)));
            }
        }
        for (v, &p) in parents.iter().enumerate().skip(1) {
            assert!((p as usize) < v, "vertex {v} predicted from {p}");
            let has_earlier = neighbours.iter().any(|&(a, c)| c as usize == v && (a as usize) < v);
            // A neighbour, or the vertex before (a candidate too since format 13).
            assert!(
                !has_earlier || neighbours.contains(&(p, v as u32)) || p as usize == v - 1,
                "vertex {v}: {p} is neither a neighbour nor the vertex before"
            );
        }
        let by_parents = q.code(&parents);
        let by_previous = q.code(&write::previous_vertex_parents(n));
        assert!(
            by_parents.mode_bytes() < by_previous.mode_bytes(),
            "{} vs {} bytes",
            by_parents.mode_bytes(),
            by_previous.mode_bytes()
        );
        // The same integers come back either way.
        let decode = |c: &CodedBlocks, p: &[u32]| decode_blocks((&c.modes, p), &[&c.streams[0]], &[8], n3);
        assert_eq!(
            decode(&by_parents, &parents),
            decode(&by_previous, &write::previous_vertex_parents(n))
        );
    }
}
