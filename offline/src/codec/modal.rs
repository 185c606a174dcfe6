//! Modal clips (format 11): a clip of low rank stored as its mean frame plus, per frame, a few
//! weights over a displacement basis of its own, coded the way correction tables and bridges
//! are ([`super::displacements`]). A morph-target source is exactly such a clip: every frame
//! mixes the same few target shapes, so a dozen modes span a clip whose frames the predictive
//! codec would each code in full (the three.js Horse: 21,660 bytes as a predictive clip, about
//! 15 KB as a mean, 14 modes and their weights). On real captures the rank runs to the frame
//! count (noise), so the clip stays predictive; the builder keeps whichever is smaller.
//!
//! Error bound: the rows are each frame less the *decoded* mean, so the mean's grid error is
//! absorbed by the modes and the only error is the basis's (measured on every frame).

use super::displacements::{
    quantize_blocks_up_to, GridSearch, QuantizedBlocks, RawBlock, MODAL_GRIDS, TABLE_TRUNCATION_SHARE,
};
use super::Grid;
use crate::character::Sequence;
use crate::error::Result;
use surfpack_formats::{ModalPositions, PositionEncoding, PredictivePositions};

/// Most modes a modal clip may have: decoding a new frame applies every mode once (`3n`
/// multiply-adds each). The codec bench's morph clip (13 modes, 10,266 vertices) decodes a new
/// frame in 64 us where the predictive walk takes 94 us (release, 2026-12-23); 32 modes bound
/// the work at about two and a half times the 13 modes'.
pub const MAX_MODAL_RANK: usize = 32;

/// The weights' shares of a row's error a modal clip tries ([`GridSearch::weight_share`]),
/// keeping the one that codes smallest: the three.js Horse codes smallest at 0.1, the Parrot at
/// 0.05.
const MODAL_WEIGHT_SHARES: [f64; 3] = [0.05, 0.1, 0.2];

/// The mean frame's grid step over the clip grid's: finer, so the mean's rounding (the same in
/// every row, a component of its own) stays well inside the truncation's share.
const MEAN_GRID_FRACTION: f32 = 0.25;

/// A clip coded against a basis of its own, before the pack's vertex parents are known (the
/// mean's and the modes' prediction waits for them; [`ModalClip::finish`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ModalClip {
    /// The mean frame, a clip of one frame (coded on `mean_grid`).
    pub mean: Sequence,
    pub mean_grid: Grid,
    /// The frames less the decoded mean, quantized against their basis.
    pub blocks: QuantizedBlocks,
    /// Largest vertex distance between a decoded frame and the source.
    pub max_error: f32,
    /// Bounds of the source frames.
    pub bounds: [[f32; 3]; 2],
}

impl ModalClip {
    /// Codes `seq` as a modal clip within `grid.max_error` of every frame, or `None` when that
    /// takes more than [`MAX_MODAL_RANK`] modes (or the clip has fewer than three frames).
    pub fn quantize(seq: &Sequence, grid: &Grid) -> Result<Option<ModalClip>> {
        let frames = &seq.frames;
        let n = frames.first().map_or(0, Vec::len);
        if frames.len() < 3 || n == 0 {
            return Ok(None);
        }
        let mut mean = vec![[0.0f64; 3]; n];
        for frame in frames {
            for (m, p) in mean.iter_mut().zip(frame) {
                for a in 0..3 {
                    m[a] += p[a] as f64;
                }
            }
        }
        let mean_grid = Grid {
            step: grid.step * MEAN_GRID_FRACTION,
            max_error: grid.max_error * MEAN_GRID_FRACTION,
            ..*grid
        };
        let count = frames.len() as f64;
        let mean = Sequence {
            name: String::new(),
            fps: 1.0,
            looping: false,
            frames: vec![mean.iter().map(|m| m.map(|x| (x / count) as f32)).collect()],
            root_motion: None,
            joints: None,
        };
        // The mean as the runtime decodes it, on the codec's grid.
        let (grid_mean, _, _) = super::quantize(&mean, &mean_grid);
        let decoded_mean: Vec<[f32; 3]> = grid_mean[0]
            .chunks_exact(3)
            .map(|q| core::array::from_fn(|a| mean_grid.origin[a] + q[a] as f32 * mean_grid.step))
            .collect();
        let rows = frames
            .iter()
            .map(|frame| {
                frame
                    .iter()
                    .zip(&decoded_mean)
                    .flat_map(|(p, m)| [p[0] - m[0], p[1] - m[1], p[2] - m[2]])
                    .collect()
            })
            .collect();
        // A hair under the bound, for the runtime's f32 sums.
        let tolerance = 0.995 * grid.max_error;
        let block = RawBlock {
            rows,
            tolerance,
            truncation_share: TABLE_TRUNCATION_SHARE,
        };
        // The weights' share that codes smallest (sized with the vertex before as every
        // vertex's parent: the pack's parents are chosen later).
        let proxy = surfpack_formats::write::previous_vertex_parents(n);
        let mut smallest: Option<(usize, QuantizedBlocks)> = None;
        for weight_share in MODAL_WEIGHT_SHARES {
            let grids = GridSearch {
                weight_share,
                ..MODAL_GRIDS
            };
            let Some(blocks) =
                quantize_blocks_up_to(std::slice::from_ref(&block), 3 * n, Some(MAX_MODAL_RANK), &grids)?
            else {
                return Ok(None);
            };
            let coded = blocks.code(&proxy);
            let bytes = coded.mode_bytes() + coded.streams.iter().map(Vec::len).sum::<usize>() * 2;
            if smallest.as_ref().is_none_or(|(least, _)| bytes < *least) {
                smallest = Some((bytes, blocks));
            }
        }
        let Some((_, blocks)) = smallest else {
            return Ok(None);
        };
        let max_error = blocks.max_errors()[0];
        if max_error.is_nan() || max_error > tolerance {
            return Ok(None);
        }
        let mut bounds = [[f32::INFINITY; 3], [f32::NEG_INFINITY; 3]];
        for p in frames.iter().flatten() {
            for a in 0..3 {
                bounds[0][a] = bounds[0][a].min(p[a] - max_error);
                bounds[1][a] = bounds[1][a].max(p[a] + max_error);
            }
        }
        Ok(Some(ModalClip {
            mean,
            mean_grid,
            blocks,
            max_error,
            bounds,
        }))
    }

    /// The mean frame coded as a one-frame predictive clip, from `parents` where that is
    /// smaller.
    fn mean_positions(&self, parents: &[u32]) -> PredictivePositions {
        let (plain, _) = super::encode_clip(&self.mean, &self.mean_grid, 1, None);
        if parents.len() != self.mean.frames[0].len() {
            return plain;
        }
        let (parented, _) = super::encode_clip(&self.mean, &self.mean_grid, 1, Some(parents));
        if parented.data.len() < plain.data.len() {
            parented
        } else {
            plain
        }
    }

    /// Bytes the clip takes in a pack whose modes are predicted from `parents`: the mean, its
    /// basis and its weights.
    pub fn bytes(&self, parents: &[u32]) -> usize {
        let coded = self.blocks.code(parents);
        super::predictive_bytes(&self.mean_positions(parents)) + coded.mode_bytes() + coded.streams[0].len() * 2
    }

    /// The clip's positions on basis `basis` (of the pack's displacement bases) and that basis,
    /// predicted from the pack's `parents`.
    pub fn finish(&self, basis: u32, parents: &[u32]) -> (PositionEncoding, surfpack_formats::DisplacementModes) {
        let mut coded = self.blocks.code(parents);
        let positions = ModalPositions {
            min: self.bounds[0],
            max: self.bounds[1],
            max_error: self.max_error,
            mean: self.mean_positions(parents),
            basis,
            weights: coded.streams.swap_remove(0),
        };
        (PositionEncoding::Modal(positions), coded.modes)
    }

    /// A placeholder with the clip's bounds and error until [`ModalClip::finish`] (nothing
    /// coded: the mean's streams wait for the pack's parents).
    pub fn placeholder(&self) -> PositionEncoding {
        let g = &self.mean_grid;
        PositionEncoding::Modal(ModalPositions {
            min: self.bounds[0],
            max: self.bounds[1],
            max_error: self.max_error,
            mean: PredictivePositions {
                min: self.bounds[0],
                max: self.bounds[1],
                origin: g.origin,
                step: g.step,
                key_interval: 1,
                flags: 0,
                key_frequencies: Vec::new(),
                inter_frequencies: Vec::new(),
                frame_offsets: Vec::new(),
                data: Vec::new(),
            },
            basis: u32::MAX,
            weights: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::character::Character;
    use crate::encode::{encode_pack_contents, quantize_character, CodedDisplacements};
    use crate::fixtures::limb::{limb_character, LimbSpec};
    use surfpack_formats::{ArchivedPositionEncoding, PositionEncoding};
    use surfpack_runtime::{Pack, ScratchBuffer};

    /// The limb's rest frame plus three smooth shapes mixed by per-frame weights: a clip of
    /// rank 3 about its mean, as a morph-target source is.
    fn morph_character(frames: usize, noise: f32) -> Character {
        let mut c = limb_character(&LimbSpec::with_vertex_count(400, 2));
        let rest = c.sequences[0].frames[0].clone();
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 40) as f32 / (1u64 << 24) as f32) - 0.5
        };
        let shapes: Vec<Vec<[f32; 3]>> = (0..3)
            .map(|k| {
                rest.iter()
                    .map(|p| {
                        let s = (p[1] * (k + 1) as f32 * 2.0).sin();
                        [0.1 * s, 0.05 * (p[0] * 3.0 + k as f32).cos(), 0.08 * s * p[2]]
                    })
                    .collect()
            })
            .collect();
        c.sequences[0].frames = (0..frames)
            .map(|f| {
                let t = f as f32 / frames as f32 * std::f32::consts::TAU;
                let w = [t.sin(), (2.0 * t).cos(), (0.5 * t).sin().powi(2)];
                rest.iter()
                    .enumerate()
                    .map(|(v, p)| {
                        core::array::from_fn(|a| {
                            p[a] + (0..3).map(|k| w[k] * shapes[k][v][a]).sum::<f32>() + noise * next()
                        })
                    })
                    .collect()
            })
            .collect();
        c.sequences.truncate(1);
        c
    }

    fn distance(a: [f32; 3], b: [f32; 3]) -> f32 {
        (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f32>().sqrt()
    }

    #[test]
    fn a_low_rank_clip_is_stored_modal_and_the_runtime_plays_it_within_the_tolerance() {
        let character = morph_character(40, 0.0);
        let tolerance = 1e-4;
        let clips = quantize_character(&character, tolerance).unwrap();
        assert_eq!(clips.modal.len(), 1, "the morph clip is modal");
        let rank = clips.modal[0].1.blocks.rank();
        assert!((3..=4).contains(&rank), "rank {rank} for three shapes about the mean");
        let (bytes, _) =
            encode_pack_contents(&character, clips, Vec::new(), Vec::new(), CodedDisplacements::default()).unwrap();
        let bytes = surfpack_formats::write::aligned_copy(&bytes);
        let pack = Pack::from_bytes(&bytes).unwrap();
        let clip = pack.clip(0).unwrap();
        assert!(matches!(clip.encoding(), ArchivedPositionEncoding::Modal(_)));
        let bound = tolerance * crate::codec::bounds(&character).1;
        let source = &character.sequences[0].frames;
        let n = character.vertex_count;
        let mut scratch = ScratchBuffer::for_pack(&pack);
        let (mut out, mut next) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
        let mut largest = 0.0f32;
        for (f, frame) in source.iter().enumerate() {
            clip.decode_frame(f, &mut scratch.get(), &mut out).unwrap();
            largest = largest.max(out.iter().zip(frame).map(|(&a, &b)| distance(a, b)).fold(0.0, f32::max));
        }
        assert!(largest <= bound, "largest error {largest:e} over the bound {bound:e}");
        // Between frames: the blend of the two decoded frames.
        for f in 0..source.len() - 1 {
            clip.decode_frame(f, &mut scratch.get(), &mut out).unwrap();
            clip.decode_frame(f + 1, &mut scratch.get(), &mut next).unwrap();
            let mut between = vec![[0.0f32; 3]; n];
            clip.sample_frames((f, f + 1, 0.3), &mut scratch.get(), &mut between)
                .unwrap();
            for v in 0..n {
                let want: [f32; 3] = core::array::from_fn(|a| 0.7 * out[v][a] + 0.3 * next[v][a]);
                assert!(distance(between[v], want) <= 1e-5, "frame {f} vertex {v}");
            }
        }
    }

    #[test]
    fn a_noisy_clip_stays_predictive() {
        // Noise of 20 times the bound on every coordinate: the rank runs to the frame count.
        let mut character = morph_character(40, 0.0);
        let bound = 1e-4 * crate::codec::bounds(&character).1;
        character = morph_character(40, 20.0 * bound);
        let clips = quantize_character(&character, 1e-4).unwrap();
        assert!(clips.modal.is_empty());
        assert!(matches!(clips.clips[0].positions, PositionEncoding::Predictive(_)));
    }
}
