//! Time alignment of the sources of a parametric space to one common cycle (paper section IV and
//! its refs. \[8\]-\[10\]): cycle detection for captures that hold several cycles, dynamic time
//! warping (DTW) of every source against the first on the shape + motion distance, and the tables
//! a pack stores: `phase_to_frame`, cycle durations and root paths.
//!
//! The common phase runs linearly over the first source's cycle. A looping source's cycle may
//! begin at any frame; when DTW says it begins at frame `o`, the source is rotated so that frame
//! `o` comes first (a loop has no natural first frame), which keeps its phase table inside the
//! clip as the pack requires.

use crate::character::{RootKey, Sequence};
use crate::error::{Error, Result};
use surfpack_runtime::root;

/// Where one source's cycle is, in whole frames: frames `start..=start + length` (the last one
/// equals `start` again for a looping source, wrapped).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cycle {
    pub start: usize,
    pub length: usize,
}

/// One source after alignment.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignedSource {
    /// Frames to rotate a looping source by before it is stored (see [`rotate_loop`]); 0 for a
    /// non-looping one.
    pub rotate_by: usize,
    /// `P + 1` increasing fractional frames (of the rotated source).
    pub phase_to_frame: Vec<f32>,
    /// Seconds per cycle.
    pub cycle_duration: f32,
    /// The mean DTW cost per path step against the first source (0 for the first).
    pub warp_cost: f32,
}

/// The alignment of a whole space.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    pub phase_samples: u32,
    pub sources: Vec<AlignedSource>,
}

/// Weight of the per-cycle velocity in the DTW distance: a velocity per cycle of a sinusoid is
/// 2 pi times its amplitude, so this weighs both terms alike.
const DTW_VELOCITY_WEIGHT: f64 = 1.0 / (4.0 * core::f64::consts::PI * core::f64::consts::PI);

fn squared_distance(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|i| ((p[i] - q[i]) as f64).powi(2)).sum::<f64>())
        .sum::<f64>()
        / a.len().max(1) as f64
}

/// The cycle of a sequence. A looping sequence is one whole cycle. For a non-looping one the
/// period is the shortest lag at which the poses repeat (mean distance between frames `f` and
/// `f + T` well under the clip's typical distance) and the cycle the best-closing window of that
/// length; a clip that does not repeat (a jump) is its own cycle, first to last frame.
pub fn detect_cycle(seq: &Sequence) -> Cycle {
    let n = seq.frames.len();
    if seq.looping || n < 8 {
        return Cycle {
            start: 0,
            length: if seq.looping { n } else { n.saturating_sub(1) },
        };
    }
    let d = |a: usize, b: usize| squared_distance(&seq.frames[a], &seq.frames[b]);
    let min_lag = (n / 10).max(2);
    let scores: Vec<(usize, f64)> = (min_lag..n - 1)
        .map(|t| {
            let pairs = n - t;
            (t, (0..pairs).map(|f| d(f, f + t)).sum::<f64>() / pairs as f64)
        })
        .collect();
    // The period: the first lag where the poses come back, i.e. a local minimum of the score
    // far below the largest score of the shorter lags (the poses moved apart, then returned).
    let mut running_max = 0.0f64;
    let mut period = None;
    for i in 1..scores.len().saturating_sub(1) {
        running_max = running_max.max(scores[i - 1].1);
        let s = scores[i].1;
        if s <= scores[i - 1].1 && s <= scores[i + 1].1 && s < 0.1 * running_max {
            period = Some(scores[i].0);
            break;
        }
    }
    let repeats = period.is_some();
    match period {
        Some(t) if repeats => {
            let start = (0..n - t)
                .min_by(|&a, &b| d(a, a + t).total_cmp(&d(b, b + t)))
                .unwrap_or(0);
            Cycle { start, length: t }
        }
        _ => Cycle {
            start: 0,
            length: n - 1,
        },
    }
}

/// Root-relative poses of a cycle and their velocities per cycle (frame differences times the
/// cycle length), the curves DTW aligns. `start` may be any frame of a looping source.
/// Poses and velocities of a cycle, one pair per frame.
type Curve = Vec<(Vec<[f32; 3]>, Vec<[f32; 3]>)>;

fn cycle_curve(seq: &Sequence, start: usize, length: usize) -> Curve {
    let n = seq.frames.len();
    let frame = |k: usize| {
        &seq.frames[if seq.looping {
            (start + k) % n
        } else {
            (start + k).min(n - 1)
        }]
    };
    (0..=length)
        .map(|k| {
            let now = frame(k);
            let prev = if k > 0 {
                frame(k - 1)
            } else if seq.looping {
                frame(length - 1)
            } else {
                frame(0)
            };
            let vel = now
                .iter()
                .zip(prev)
                .map(|(p, q)| core::array::from_fn(|a| (p[a] - q[a]) * length as f32))
                .collect();
            (now.clone(), vel)
        })
        .collect()
}

/// Dynamic time warping between two curves with fixed ends: the path (pairs of indices) and its
/// mean cost per step.
fn dtw(cost: &dyn Fn(usize, usize) -> f64, rows: usize, cols: usize) -> (Vec<(usize, usize)>, f64) {
    let mut acc = vec![f64::INFINITY; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            let best_prev = if i == 0 && j == 0 {
                0.0
            } else {
                let mut b = f64::INFINITY;
                if i > 0 {
                    b = b.min(acc[(i - 1) * cols + j]);
                }
                if j > 0 {
                    b = b.min(acc[i * cols + j - 1]);
                }
                if i > 0 && j > 0 {
                    b = b.min(acc[(i - 1) * cols + j - 1]);
                }
                b
            };
            acc[i * cols + j] = best_prev + cost(i, j);
        }
    }
    let (mut i, mut j) = (rows - 1, cols - 1);
    let mut path = vec![(i, j)];
    while i > 0 || j > 0 {
        let candidates = [
            (i > 0 && j > 0).then(|| (i - 1, j - 1)),
            (i > 0).then(|| (i - 1, j)),
            (j > 0).then(|| (i, j - 1)),
        ];
        let (ni, nj) = candidates
            .into_iter()
            .flatten()
            .min_by(|a, b| acc[a.0 * cols + a.1].total_cmp(&acc[b.0 * cols + b.1]))
            .expect("a predecessor exists");
        i = ni;
        j = nj;
        path.push((i, j));
    }
    path.reverse();
    let total = acc[rows * cols - 1];
    (path.clone(), total / path.len() as f64)
}

/// For each reference index `i`, the mean matched index of `path`, smoothed (monotone).
fn warp_function(path: &[(usize, usize)], rows: usize) -> Vec<f64> {
    let mut sum = vec![0.0; rows];
    let mut count = vec![0usize; rows];
    for &(i, j) in path {
        sum[i] += j as f64;
        count[i] += 1;
    }
    let mut g: Vec<f64> = sum.iter().zip(&count).map(|(s, &c)| s / c.max(1) as f64).collect();
    // Two passes of neighbour averaging soften DTW's staircase (the ends stay fixed); averaging
    // keeps a non-decreasing sequence non-decreasing.
    for _ in 0..2 {
        let prev = g.clone();
        for i in 1..rows.saturating_sub(1) {
            g[i] = 0.25 * prev[i - 1] + 0.5 * prev[i] + 0.25 * prev[i + 1];
        }
    }
    g
}

/// Aligns `sources` (the first is the reference) and builds their phase tables with
/// `phase_samples` samples (default: twice the longest cycle in frames, at least 16).
pub fn align(sources: &[&Sequence], phase_samples: Option<u32>) -> Result<Alignment> {
    let Some(reference) = sources.first() else {
        return Err(Error::solve("a parametric space needs at least one source"));
    };
    for s in sources {
        if s.frames.len() < 2 {
            return Err(Error::solve(format!(
                "source '{}' has {} frame(s); a space needs at least 2",
                s.name,
                s.frames.len()
            )));
        }
    }
    // Loop or not comes from the clips: a space of looping clips loops; one of clips that play
    // once (jumps of several heights) plays once, each source whole, first frame to last.
    let once = !reference.looping;
    if let Some(odd) = sources.iter().find(|s| s.looping == once) {
        return Err(Error::solve(format!(
            "source '{}' {} but '{}' {}: a space's sources either all loop (it loops) or none does (it plays once)",
            odd.name,
            if odd.looping { "loops" } else { "does not loop" },
            reference.name,
            if reference.looping { "does" } else { "does not" }
        )));
    }
    let cycles: Vec<Cycle> = sources
        .iter()
        .map(|s| {
            if once {
                Cycle {
                    start: 0,
                    length: s.frames.len() - 1,
                }
            } else {
                detect_cycle(s)
            }
        })
        .collect();
    let longest = cycles.iter().map(|c| c.length).max().unwrap_or(1);
    let p = phase_samples.unwrap_or(((2 * longest) as u32).max(16));
    if p == 0 {
        return Err(Error::solve("phase_samples must be at least 1"));
    }
    let ref_cycle = cycles[0];
    let ref_curve = cycle_curve(reference, ref_cycle.start, ref_cycle.length);
    let mut out = Vec::with_capacity(sources.len());
    for (index, (seq, cycle)) in sources.iter().zip(&cycles).enumerate() {
        let n = seq.frames.len();
        let t = cycle.length;
        let (start, warp, cost) = if index == 0 {
            (cycle.start, (0..=t).map(|i| i as f64).collect::<Vec<_>>(), 0.0)
        } else {
            // Candidate starts: any frame of a loop; any window that fits in a non-looping clip.
            let starts: Vec<usize> = if seq.looping {
                (0..n).collect()
            } else {
                (0..n - t).collect()
            };
            type Warp = (usize, Vec<(usize, usize)>, f64);
            let mut best: Option<Warp> = None;
            for s in starts {
                let curve = cycle_curve(seq, s, t);
                let cost = |i: usize, j: usize| {
                    squared_distance(&ref_curve[i].0, &curve[j].0)
                        + DTW_VELOCITY_WEIGHT * squared_distance(&ref_curve[i].1, &curve[j].1)
                };
                let (path, c) = dtw(&cost, ref_curve.len(), curve.len());
                if best.as_ref().is_none_or(|b| c < b.2) {
                    best = Some((s, path, c));
                }
            }
            let (s, path, c) = best.expect("at least one start");
            (s, warp_function(&path, ref_curve.len()), c)
        };
        let (rotate_by, base) = if seq.looping { (start, 0usize) } else { (0, start) };
        let phase_to_frame: Vec<f32> = (0..=p)
            .map(|k| {
                let x = k as f64 / p as f64 * ref_cycle.length as f64;
                let i = (x.floor() as usize).min(warp.len() - 2);
                let f = warp[i] + (warp[i + 1] - warp[i]) * (x - i as f64);
                (base as f64 + f.clamp(0.0, t as f64)) as f32
            })
            .collect();
        out.push(AlignedSource {
            rotate_by,
            phase_to_frame,
            cycle_duration: t as f32 / seq.fps,
            warp_cost: cost as f32,
        });
    }
    Ok(Alignment {
        phase_samples: p,
        sources: out,
    })
}

/// Makes frame `start` of a looping sequence its first frame, continuing the root motion across
/// the old seam so the path stays continuous.
pub fn rotate_loop(seq: &mut Sequence, start: usize) {
    let n = seq.frames.len();
    if start == 0 || n < 2 || !seq.looping {
        return;
    }
    seq.frames.rotate_left(start);
    if let Some(joints) = &mut seq.joints {
        joints.rotate_left(start);
    }
    if let Some(keys) = &mut seq.root_motion {
        let end = root_at_frame_of(keys, true, n as f64);
        let rotated: Vec<RootKey> = (0..n)
            .map(|k| {
                let old = start + k;
                if old < n {
                    keys[old]
                } else {
                    root::compose(end, root::relative(keys[0], keys[old - n]))
                }
            })
            .collect();
        *keys = rotated;
    }
}

fn root_at_frame_of(keys: &[RootKey], looping: bool, f: f64) -> RootKey {
    root::path_at(keys.len(), looping, |i| keys[i], f)
}

/// The root placement of `seq` at fractional frame `f` (a looping sequence continues one step
/// past its last frame, like the runtime), in the sequence's own coordinates.
pub fn root_at_frame(seq: &Sequence, f: f64) -> RootKey {
    match &seq.root_motion {
        Some(keys) if !keys.is_empty() => root_at_frame_of(keys, seq.looping, f),
        _ => RootKey::default(),
    }
}

/// The root path of a source along its phase table: placements relative to the cycle start.
pub fn root_path(seq: &Sequence, phase_to_frame: &[f32]) -> Vec<RootKey> {
    let start = root_at_frame(seq, phase_to_frame[0] as f64);
    phase_to_frame
        .iter()
        .map(|&f| root::relative(start, root_at_frame(seq, f as f64)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A column whose shape swings with `phase`; `offset` shifts the gait phase.
    fn gait(name: &str, frames: usize, cycles: f32, offset: f32, looping: bool, speed: f32) -> Sequence {
        let fps = 30.0;
        let frames_data = (0..frames)
            .map(|f| {
                let phase = (f as f32 / frames as f32 * cycles + offset) * core::f32::consts::TAU;
                (0..12)
                    .map(|v| {
                        let h = v as f32 * 0.15;
                        [
                            0.3 * (phase + h).sin(),
                            h + 0.05 * (2.0 * phase).cos(),
                            0.1 * (v % 2) as f32,
                        ]
                    })
                    .collect()
            })
            .collect();
        let root_motion = (0..frames)
            .map(|f| RootKey {
                translation: [0.0, 0.0, speed * f as f32 / fps],
                yaw: 0.0,
            })
            .collect();
        Sequence {
            joints: None,
            name: name.into(),
            fps,
            looping,
            frames: frames_data,
            root_motion: Some(root_motion),
        }
    }

    #[test]
    fn finds_the_period_of_a_multi_cycle_capture() {
        let seq = gait("walk", 100, 100.0 / 24.0, 0.0, false, 1.0);
        let c = detect_cycle(&seq);
        assert_eq!(c.length, 24, "{c:?}");
        // A clip that never repeats is one cycle, first to last frame.
        let mut once = gait("jump", 30, 0.4, 0.0, false, 0.0);
        once.looping = false;
        assert_eq!(detect_cycle(&once), Cycle { start: 0, length: 29 });
    }

    #[test]
    fn dtw_recovers_a_phase_offset_and_a_different_cycle_length() {
        let walk = gait("walk", 30, 1.0, 0.0, true, 1.2);
        // The run has 20 frames per cycle and starts a quarter cycle later.
        let run = gait("run", 20, 1.0, 0.25, true, 3.5);
        let a = align(&[&walk, &run], Some(40)).unwrap();
        assert_eq!(a.sources[0].phase_to_frame[0], 0.0);
        assert!((a.sources[0].phase_to_frame[40] - 30.0).abs() < 1e-5);
        // Run frame 15 is gait phase 0 (15/20 + 0.25 = 1): rotated to the front.
        assert_eq!(a.sources[1].rotate_by, 15, "{:?}", a.sources[1]);
        let table = &a.sources[1].phase_to_frame;
        assert!(table.windows(2).all(|w| w[1] >= w[0]));
        assert_eq!((table[0], table[40]), (0.0, 20.0));
        // Phase 0.5 of the walk (frame 15) matches run frame 10 after the rotation.
        assert!((table[20] - 10.0).abs() < 1.0, "{table:?}");
        assert!((a.sources[1].cycle_duration - 20.0 / 30.0).abs() < 1e-6);
    }

    #[test]
    fn rotation_keeps_root_motion_continuous() {
        let mut run = gait("run", 20, 1.0, 0.25, true, 3.0);
        let before = root_at_frame(&run, 20.0);
        rotate_loop(&mut run, 5);
        let keys = run.root_motion.as_ref().unwrap();
        for w in keys.windows(2) {
            assert!((w[1].translation[2] - w[0].translation[2] - 0.1).abs() < 1e-5, "{w:?}");
        }
        let path = root_path(&run, &[0.0, 10.0, 20.0]);
        assert!((path[2].translation[2] - before.translation[2]).abs() < 1e-5);
        assert!((path[1].translation[2] - 1.0).abs() < 1e-5);
    }
}
