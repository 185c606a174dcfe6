//! The clip codec (issue 12): positions quantized to an error bound, predicted, and entropy
//! coded, decoded by the runtime with bounded work per frame. The bytes are specified in
//! `surfpack_formats::coding` and `docs/FORMAT.md`.
//!
//! - Quantization: one uniform grid for the whole character, step `2 e / sqrt(3)` for a
//!   tolerance `e` on the vertex distance, so every vertex decodes within `e` of its source.
//! - Prediction: key frames every `key_interval` frames from the vertex before, the other
//!   frames from the previous frame, optionally continuing its motion
//!   ([`coding::FLAG_ORDER2`]) and with the motion of the vertex before
//!   ([`coding::FLAG_NEIGHBOUR`]); the encoder keeps whichever is smallest for the clip. "The
//!   vertex before" is `v - 1`, or the vertex's parent, an earlier mesh neighbour
//!   ([`coding::FLAG_PARENTS`], [`parents`], [`clip_parent_costs`]) where the pack's clips save more
//!   than the list costs (the demo's clips 18% smaller).
//! - Entropy coding: [`rans`], static per-clip tables for key and inter frames.
//!
//! The encoding is chosen per clip: the plain u16 grid stays where it is smaller, a skinned
//! source's clips are stored as joints per frame ([`skin`]) where that is smaller still, and a
//! clip of low rank (morph targets) as a mean and weights over modes of its own ([`modal`]).

pub mod displacements;
pub mod joint_tree;
pub mod key_frames;
pub mod modal;
pub mod parents;
pub mod skin;
pub mod texture;
pub use surfpack_formats::rans;

use crate::character::{Character, Sequence};
use rans::Table;
use surfpack_formats::coding::{self, zigzag, SYMBOLS};
use surfpack_formats::prefix::{self, PrefixTable};
use surfpack_formats::{PositionEncoding, PredictivePositions};

/// The default tolerance: the largest vertex error as a fraction of the bounding-box diagonal
/// of all frames. Below what gltfpack's default quantization gives on the shared test data
/// (1.4e-4 to 4.7e-4), and about 1/100 of a pixel of a character filling a 1080p screen.
pub const DEFAULT_TOLERANCE: f32 = 1e-4;
/// Frames between key frames: the most a jump to an arbitrary frame decodes.
pub const DEFAULT_KEY_INTERVAL: u32 = 32;

/// The character-wide grid: `value = origin + q * step`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub origin: [f32; 3],
    pub step: f32,
    /// The error bound it was made for (absolute, a vertex distance).
    pub max_error: f32,
}

/// Diagonal of the bounding box of every frame of every sequence, and its min corner.
pub fn bounds(character: &Character) -> ([f32; 3], f32) {
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in character.sequences.iter().flat_map(|s| s.frames.iter().flatten()) {
        for a in 0..3 {
            min[a] = min[a].min(p[a]);
            max[a] = max[a].max(p[a]);
        }
    }
    let diagonal = (0..3).map(|a| (max[a] - min[a]).powi(2)).sum::<f32>().sqrt();
    (min, diagonal)
}

/// The grid for `tolerance` (a fraction of the diagonal), or `None` when the tolerance is 0
/// (lossless u16 grid) or the character has no extent.
pub fn grid(character: &Character, tolerance: f32) -> Option<Grid> {
    let (origin, diagonal) = bounds(character);
    let max_error = tolerance * diagonal;
    // Per-axis rounding error of step/2 on three axes gives a vertex distance of sqrt(3)/2
    // step; a hair under, so float rounding cannot push a vertex over the bound.
    let step = 2.0 * max_error / 3f32.sqrt() * 0.999;
    (tolerance > 0.0 && step.is_finite() && step > 0.0 && origin.iter().all(|o| o.is_finite())).then_some(Grid {
        origin,
        step,
        max_error,
    })
}

/// A clip's frames on the grid, xyz interleaved per vertex, the largest coordinate error, and
/// the bounds of the decoded positions.
fn quantize(seq: &Sequence, grid: &Grid) -> (Vec<Vec<i32>>, f32, [[f32; 3]; 2]) {
    let mut max_error = 0.0f32;
    let mut bounds = [[f32::INFINITY; 3], [f32::NEG_INFINITY; 3]];
    let frames = seq
        .frames
        .iter()
        .map(|frame| {
            let mut q = Vec::with_capacity(frame.len() * 3);
            for p in frame {
                for a in 0..3 {
                    let v = ((p[a] - grid.origin[a]) / grid.step).round() as i32;
                    let decoded = grid.origin[a] + v as f32 * grid.step;
                    max_error = max_error.max((decoded - p[a]).abs());
                    bounds[0][a] = bounds[0][a].min(decoded);
                    bounds[1][a] = bounds[1][a].max(decoded);
                    q.push(v);
                }
            }
            q
        })
        .collect();
    (frames, max_error, bounds)
}

/// How a clip's frames are predicted: the inter frames' neighbour and constant velocity
/// ([`coding::FLAG_NEIGHBOUR`], [`coding::FLAG_ORDER2`]), and the vertex "before" each vertex
/// (`None`: `v - 1`; else the pack's vertex parents, [`coding::FLAG_PARENTS`]).
#[derive(Clone, Copy)]
struct Predictor<'a> {
    neighbour: bool,
    order2: bool,
    parents: Option<&'a [u32]>,
}

impl Predictor<'_> {
    fn flags(&self) -> u32 {
        let flag = |on: bool, bit: u32| if on { bit } else { 0 };
        flag(self.neighbour, coding::FLAG_NEIGHBOUR)
            | flag(self.order2, coding::FLAG_ORDER2)
            | flag(self.parents.is_some(), coding::FLAG_PARENTS)
    }

    /// The vertex vertex `v >= 1` is predicted from.
    fn before(&self, v: usize) -> usize {
        self.parents.map_or(v - 1, |p| p[v] as usize)
    }
}

/// The zigzag residuals of frame `f` (see `surfpack_formats::coding`).
fn residuals(q: &[Vec<i32>], f: usize, key_interval: usize, predictor: Predictor, out: &mut Vec<u32>) {
    out.clear();
    let frame = &q[f];
    let n = frame.len() / 3;
    let spatial = |field: &[i32], out: &mut Vec<u32>| {
        for v in 0..n {
            for a in 0..3 {
                let predicted = if v == 0 { 0 } else { field[3 * predictor.before(v) + a] };
                out.push(zigzag(field[3 * v + a].wrapping_sub(predicted)));
            }
        }
    };
    if f.is_multiple_of(key_interval) {
        spatial(frame, out);
    } else {
        let before = &q[f - 1];
        // Constant velocity needs the frame before that inside the same run from the key frame.
        let older = (predictor.order2 && f % key_interval >= 2).then(|| &q[f - 2]);
        let motion: Vec<i32> = (0..frame.len())
            .map(|c| {
                let m = older.map_or(0, |o| before[c].wrapping_sub(o[c]));
                frame[c].wrapping_sub(before[c]).wrapping_sub(m)
            })
            .collect();
        if predictor.neighbour {
            spatial(&motion, out);
        } else {
            out.extend(motion.iter().map(|&d| zigzag(d)));
        }
    }
}

/// Codes `seq` on `grid` with key frames every `key_interval` frames, trying the inter
/// predictors (with and without the neighbour, with and without constant velocity) and keeping
/// the smallest; with `parents` (one per vertex, each below its vertex), every prediction from
/// "the vertex before" is from the vertex's parent instead. Also returns the largest coordinate
/// error.
pub fn encode_clip(
    seq: &Sequence,
    grid: &Grid,
    key_interval: u32,
    parents: Option<&[u32]>,
) -> (PredictivePositions, f32) {
    encode_clip_with(seq, grid, key_interval, parents, false)
}

/// [`encode_clip`] with the frames from each key frame to the next in one stream
/// ([`surfpack_formats::coding::FLAG_RUNS`]: a skinned clip's joints, whose small frames would
/// pay four states and an offset each), never from vertex parents.
pub fn encode_clip_in_runs(seq: &Sequence, grid: &Grid, key_interval: u32) -> (PredictivePositions, f32) {
    encode_clip_with(seq, grid, key_interval, None, true)
}

fn encode_clip_with(
    seq: &Sequence,
    grid: &Grid,
    key_interval: u32,
    parents: Option<&[u32]>,
    runs: bool,
) -> (PredictivePositions, f32) {
    let (q, max_error, [min, max]) = quantize(seq, grid);
    let k = key_interval.max(1) as usize;
    let parents = parents.filter(|p| p.len() == seq.frames.first().map_or(0, Vec::len));
    let best = [(true, true), (true, false), (false, true), (false, false)]
        .into_iter()
        .map(|(neighbour, order2)| {
            let predictor = Predictor {
                neighbour,
                order2,
                parents,
            };
            encode_with(&q, grid, k, predictor, runs)
        })
        .min_by_key(|p| p.data.len())
        .expect("four candidates");
    (PredictivePositions { min, max, ..best }, max_error)
}

/// What predicting `character`'s clips on `grid` from each candidate parent costs: the positions
/// of key frames (every [`DEFAULT_KEY_INTERVAL`]) and the motion of the others, what the clip
/// codec predicts ([`parents::ParentCosts::choose`] gives the clips' vertex parents).
pub fn clip_parent_costs(character: &Character, grid: &Grid) -> parents::ParentCosts {
    let mut costs = parents::ParentCosts::new(character.vertex_count, &character.triangles);
    let k = DEFAULT_KEY_INTERVAL as usize;
    for seq in &character.sequences {
        let (q, _, _) = quantize(seq, grid);
        for f in 0..q.len() {
            if f % k == 0 {
                costs.add(&q[f]);
            } else {
                let motion: Vec<i32> = q[f].iter().zip(&q[f - 1]).map(|(a, b)| a.wrapping_sub(*b)).collect();
                costs.add(&motion);
            }
        }
    }
    costs
}

fn encode_with(q: &[Vec<i32>], grid: &Grid, k: usize, predictor: Predictor, runs: bool) -> PredictivePositions {
    let mut values = Vec::new();
    let mut data = Vec::new();
    let mut frame_offsets = vec![0u32];
    let (key_frequencies, inter_frequencies, coding_flag) = if runs {
        let mut counts = [[0u64; SYMBOLS]; 2];
        for f in 0..q.len() {
            residuals(q, f, k, predictor, &mut values);
            rans::count(&values, &mut counts[usize::from(!f.is_multiple_of(k))]);
        }
        // One rANS stream a run: its frames' values in order, the key frame's with the key table.
        let tables = counts.each_ref().map(Table::from_counts);
        for start in (0..q.len()).step_by(k) {
            let (mut run, mut kinds) = (Vec::new(), Vec::new());
            for f in start..(start + k).min(q.len()) {
                residuals(q, f, k, predictor, &mut values);
                kinds.extend(std::iter::repeat_n(u8::from(f != start), values.len()));
                run.extend_from_slice(&values);
            }
            rans::encode_with_tables(&run, &kinds, &tables, &mut data);
            frame_offsets.push(data.len() as u32);
        }
        let [key, inter] = tables;
        (key.frequencies.to_vec(), inter.frequencies.to_vec(), coding::FLAG_RUNS)
    } else {
        // Prefix codes: several residuals a table lookup in the runtime, where rANS takes a
        // lookup and a multiply each (docs/BENCHMARKS.md).
        // Every pair limit's symbols counted in one pass over the frames, the smallest kept.
        let mut counts = vec![[[0u64; coding::PREFIX_SYMBOLS]; 2]; prefix::PAIR_LIMITS.len()];
        for f in 0..q.len() {
            residuals(q, f, k, predictor, &mut values);
            for (limit, counts) in prefix::PAIR_LIMITS.iter().zip(&mut counts) {
                prefix::count_symbols(&values, *limit, &mut counts[usize::from(!f.is_multiple_of(k))]);
            }
        }
        let (pair_limit, tables) = prefix::PAIR_LIMITS
            .iter()
            .zip(&counts)
            .map(|(&limit, counts)| (limit, counts.each_ref().map(PrefixTable::from_counts), counts))
            .min_by_key(|(_, tables, counts)| {
                tables
                    .iter()
                    .zip(counts.iter())
                    .map(|(t, c)| t.code_bits(c))
                    .sum::<u64>()
            })
            .map(|(limit, tables, _)| (limit, tables))
            .expect("pair limits to try");
        for f in 0..q.len() {
            residuals(q, f, k, predictor, &mut values);
            prefix::encode_frame(
                &values,
                &tables[usize::from(!f.is_multiple_of(k))],
                pair_limit,
                &mut data,
            );
            frame_offsets.push(data.len() as u32);
        }
        let [key, inter] = tables;
        (key.packed_lengths(), inter.packed_lengths(), coding::FLAG_PREFIX)
    };
    PredictivePositions {
        min: grid.origin,
        max: grid.origin,
        origin: grid.origin,
        step: grid.step,
        key_interval: k as u32,
        flags: predictor.flags() | coding_flag,
        key_frequencies,
        inter_frequencies,
        frame_offsets,
        data,
    }
}

/// Bytes an encoding takes in a pack (its arrays; the fixed fields are the same for all).
pub fn encoded_bytes(encoding: &PositionEncoding) -> usize {
    match encoding {
        PositionEncoding::QuantizedU16(q) => q.data.len() * 2,
        PositionEncoding::Predictive(p) => predictive_bytes(p),
        PositionEncoding::Skinned(s) => predictive_bytes(&s.points),
        // The clip's arrays; its basis is counted with the pack's displacements.
        PositionEncoding::Modal(m) => predictive_bytes(&m.mean) + m.weights.len() * 2,
    }
}

/// Bytes of a predictive clip's arrays.
pub fn predictive_bytes(p: &PredictivePositions) -> usize {
    p.data.len() * 2 + p.frame_offsets.len() * 4 + (p.key_frequencies.len() + p.inter_frequencies.len()) * 2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::limb::{limb_character, LimbSpec};
    use surfpack_formats::write::{aligned_copy, encode_pack, quantize_clip};
    use surfpack_formats::{PackContents, Topology};
    use surfpack_runtime::{Pack, ScratchBuffer};

    #[test]
    fn every_predictor_with_and_without_parents_decodes_to_the_grid_in_the_runtime() {
        let character = limb_character(&LimbSpec::with_vertex_count(300, 40));
        let seq = &character.sequences[0];
        let g = grid(&character, 1e-4).unwrap();
        let (q, _, _) = quantize(seq, &g);
        let parents = clip_parent_costs(&character, &g).choose();
        let refs: Vec<&[[f32; 3]]> = seq.frames.iter().map(|f| f.as_slice()).collect();
        let n = character.vertex_count;
        for (neighbour, order2, listed) in (0..8).map(|k| (k & 1 != 0, k & 2 != 0, k & 4 != 0)) {
            let predictor = Predictor {
                neighbour,
                order2,
                parents: listed.then_some(parents.as_slice()),
            };
            // Key frames every 7 frames: every path (key, one after, order 2) many times.
            let coded = encode_with(&q, &g, 7, predictor, false);
            let mut clip = quantize_clip(&seq.name, seq.fps, false, n, &refs, None).unwrap().clip;
            clip.positions = PositionEncoding::Predictive(PredictivePositions {
                min: [-1e3; 3],
                max: [1e3; 3],
                ..coded
            });
            let pack = PackContents {
                name: "limb".into(),
                topology: Topology::new(n as u32, character.triangles.clone(), None),
                clips: vec![clip],
                vertex_parents: if listed { parents.clone() } else { Vec::new() },
                ..Default::default()
            };
            let bytes = aligned_copy(&encode_pack(&pack));
            let pack = Pack::from_bytes(&bytes).unwrap();
            let mut scratch = ScratchBuffer::for_pack(&pack);
            let mut out = vec![[0.0f32; 3]; n];
            for (f, frame) in q.iter().enumerate() {
                pack.clip(0)
                    .unwrap()
                    .decode_frame(f, &mut scratch.get(), &mut out)
                    .unwrap();
                for (c, &want) in frame.iter().enumerate() {
                    let got = ((out[c / 3][c % 3] - g.origin[c % 3]) / g.step).round() as i32;
                    assert_eq!(got, want, "{:?}: frame {f} coordinate {c}", (neighbour, order2, listed));
                }
            }
        }
    }
}
