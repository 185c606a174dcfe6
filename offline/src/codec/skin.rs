//! Skinned clips (issue 12, "skinned sources stay skinned"): a clip of a skinned source stored
//! as its joints per frame, which the runtime skins, instead of its vertices.
//!
//! Each joint's affine map `M` is stored as the images `P_i = M r_i` of four reference points
//! around the vertices the joint moves: their bounding-box corner `r0` and `r_i = r0 + extent_i
//! e_i` (a joint turning moves points near it less than points across the body). A vertex's bind
//! coordinates `c` are its place in the whole bind pose's box (`[0, 1]` per axis, a u16 each);
//! the joint's box in those coordinates (`Skin::joint_boxes`) turns them into the joint's own,
//! `c_j`, and `M bind = P_0 + sum_i c_ji (P_i - P_0)`. The points of every frame are a predictive
//! clip of `4 * joints` points (`super::encode_clip`), on a grid fine enough that the skinned
//! vertices stay within the tolerance. A point error `e` moves a vertex by at most
//! `(|1 - sum c_j| + sum c_j) e` (at most `5 e` inside the joint's box), but errors rarely line up
//! so: the grid starts at the tolerance and gets finer until the decoded clip, skinned the
//! runtime's way, is within the tolerance of every source frame (or the clip keeps its vertices).

use super::joint_tree::Tree;
use super::{encode_clip_in_runs, Grid};
use crate::character::{Character, JointPose, Sequence, Skinning};
use surfpack_formats::coding::{skinned_words, MAX_INFLUENCES, MAX_JOINTS};
use surfpack_formats::{Skin, SkinnedPositions, MAX_MAGNITUDE};

/// The pack's [`Skin`] and, per sequence, its skinned encoding and largest coordinate error
/// (`None` for a sequence without joints, or one skinning cannot reproduce within the
/// tolerance).
#[derive(Debug, Clone, PartialEq)]
pub struct SkinnedClips {
    pub skin: Skin,
    pub clips: Vec<Option<(SkinnedPositions, f32)>>,
    /// Bytes the skin's joint tree takes (0 without one).
    tree_bytes: usize,
}

impl SkinnedClips {
    /// Bytes the skin takes in a pack (paid once, whichever clips use it).
    pub fn skin_bytes(&self) -> usize {
        let width = match self.skin.joint_count {
            0..=255 => 1,
            256..=65535 => 2,
            _ => 4,
        };
        let counts = if self.skin.influences > 1 {
            self.skin.counts.len()
        } else {
            0
        };
        let tree = if self.skin.tree.is_some() { self.tree_bytes } else { 0 };
        2 * (self.skin.bind.len() + self.skin.weights.len()) + width * self.skin.joints.len() + counts + tree
    }
}

/// Frames between key frames of a skinned clip's points for `joints` joints: as many as keep a
/// jump (which decodes from the key frame before it) within about 32,768 coordinates, what one
/// frame of a 10,000-vertex clip decodes, from [`super::DEFAULT_KEY_INTERVAL`] to 128. A frame
/// of points is `12 * joints` coordinates, so the Fox (22 joints) gets 124: 2% of its pack
/// against every 32 frames.
pub fn key_interval(joints: usize) -> u32 {
    key_interval_for(12 * joints)
}

/// Frames between key frames for `coordinates` a frame (as [`key_interval`]).
fn key_interval_for(coordinates: usize) -> u32 {
    (32_768 / coordinates.max(1)).clamp(super::DEFAULT_KEY_INTERVAL as usize, 128) as u32
}

/// Grids tried, each `REFINE` times the one before, before a clip keeps its vertices (the
/// last is finer than the worst case, `1 / 5` of the tolerance, needs).
const ATTEMPTS: usize = 10;
const REFINE: f32 = 0.75;

/// The skinned form of `character`'s sequences that have joints, each within `max_error` (a
/// vertex distance) of its frames, key frames every [`key_interval`] frames; `None` when the character has no skinning or the pack format
/// cannot hold it (more than [`MAX_JOINTS`] joints, or more than `9 / 52` of the vertex count,
/// or more than [`MAX_INFLUENCES`] influences).
pub fn skinned_clips(character: &Character, max_error: f32) -> Option<SkinnedClips> {
    let skinning = character.skinning.as_ref()?;
    let n = character.vertex_count;
    let joints = skinning.joint_count;
    let k = skinning.influences.iter().map(Vec::len).max().unwrap_or(0).max(1);
    if skinning.bind.len() != n
        || skinning.influences.len() != n
        || joints == 0
        || joints > MAX_JOINTS as usize
        || 52 * joints > 9 * n
        || k > MAX_INFLUENCES as usize
        || skinning
            .influences
            .iter()
            .flatten()
            .any(|&(j, w)| j as usize >= joints || !w.is_finite())
        || max_error.is_nan()
        || max_error <= 0.0
    {
        return None;
    }
    let frame = ReferenceBox::around(&skinning.bind)?;
    // Turns down a tree where every joint is rigid (format 14); the pack numbers the joints in
    // the tree's order, parents first.
    let tree = joint_tree(character, skinning, frame, max_error);
    let order: Vec<usize> = tree.as_ref().map_or_else(|| (0..joints).collect(), |t| t.order.clone());
    let mut pack_joint = vec![0u32; joints];
    for (k, &j) in order.iter().enumerate() {
        pack_joint[j] = k as u32;
    }
    let influences: Vec<Vec<(u32, f32)>> = skinning
        .influences
        .iter()
        .map(|list| list.iter().map(|&(j, w)| (pack_joint[j as usize], w)).collect())
        .collect();
    // Each joint's points around the vertices it moves: a joint turning moves points near it
    // less than points across the whole body.
    let mut moved: Vec<Vec<[f32; 3]>> = vec![Vec::new(); joints];
    for (b, list) in skinning.bind.iter().zip(&influences) {
        for &(j, w) in list {
            if w != 0.0 {
                moved[j as usize].push(*b);
            }
        }
    }
    let boxes: Vec<ReferenceBox> = moved.iter().map(|m| ReferenceBox::around(m).unwrap_or(frame)).collect();
    let skin = Skin {
        joint_count: joints as u32,
        influences: k as u32,
        bind: skinning
            .bind
            .iter()
            .flat_map(|b| {
                frame
                    .coordinates(*b)
                    .map(|c| (c * 65535.0).round().clamp(0.0, 65535.0) as u16)
            })
            .collect(),
        counts: influences.iter().map(|list| list.len().max(1) as u32).collect(),
        joints: influences
            .iter()
            .flat_map(|list| (0..list.len().max(1)).map(|i| list.get(i).map_or(0, |&(j, _)| j)))
            .collect(),
        weights: influences
            .iter()
            .flat_map(|list| {
                let mut w = quantized_weights(list, list.len().max(1));
                w.pop();
                w
            })
            .collect(),
        joint_boxes: boxes
            .iter()
            .map(|b| {
                let mut f = [0.0f32; 6];
                for a in 0..3 {
                    f[a] = (frame.corner[a] - b.corner[a]) / b.extent[a];
                    f[3 + a] = frame.extent[a] / b.extent[a];
                }
                f
            })
            .collect(),
        tree: None,
    };
    let decoder = Decoder::new(&skin);
    let clips: Vec<Option<(SkinnedPositions, f32)>> = character
        .sequences
        .iter()
        .map(|seq| {
            let poses = posed(seq, joints)?;
            let in_order: Vec<Vec<JointPose>> = poses.iter().map(|p| order.iter().map(|&j| p[j]).collect()).collect();
            let points = encode_points(seq, &in_order, &boxes, &decoder, max_error);
            // The turns where they are smaller.
            let turns = tree
                .as_ref()
                .and_then(|t| encode_turns(seq, poses, t, &decoder, max_error));
            match (points, turns) {
                (Some(p), Some(t)) if skinned_bytes(&p.0) <= skinned_bytes(&t.0) => Some(p),
                (p, t) => t.or(p),
            }
        })
        .collect();
    let tree_bytes = tree.as_ref().map_or(0, Tree::bytes);
    let skin = Skin {
        tree: tree
            .filter(|_| clips.iter().flatten().any(|(c, _)| c.translated.is_some()))
            .map(|t| t.stored()),
        ..skin
    };
    Some(SkinnedClips {
        skin,
        clips,
        tree_bytes,
    })
}

/// A sequence's joints per frame, when it has them for every frame and joint.
fn posed(seq: &Sequence, joints: usize) -> Option<&Vec<Vec<JointPose>>> {
    seq.joints
        .as_ref()
        .filter(|poses| poses.len() == seq.frames.len() && poses.iter().all(|p| p.len() == joints))
}

/// The joint tree of `character`'s skinned sequences (in the bind pose's box `frame`), when its
/// joints are rigid in every frame.
fn joint_tree(character: &Character, skinning: &Skinning, frame: ReferenceBox, max_error: f32) -> Option<Tree> {
    let posed: Vec<&[Vec<JointPose>]> = character
        .sequences
        .iter()
        .filter_map(|s| posed(s, skinning.joint_count))
        .map(Vec::as_slice)
        .collect();
    Tree::find(
        &skinning.bind,
        &skinning.influences,
        &posed,
        (frame.corner, frame.extent),
        max_error as f64,
    )
}

/// Bytes a skinned clip's poses take (its stream and tables, and its translated joints).
pub fn skinned_bytes(s: &SkinnedPositions) -> usize {
    super::predictive_bytes(&s.points) + s.translated.as_ref().map_or(0, |t| 16 + t.len())
}

/// The four reference points: the bounding box's min corner and one step of its extent along
/// each axis from it.
#[derive(Debug, Clone, Copy)]
struct ReferenceBox {
    corner: [f32; 3],
    extent: [f32; 3],
}

impl ReferenceBox {
    fn around(points: &[[f32; 3]]) -> Option<ReferenceBox> {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in points {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let largest = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f32, f32::max);
        if !(largest.is_finite() && lo.iter().all(|l| l.is_finite())) {
            return None;
        }
        // A flat axis still needs a point off it (any positive extent maps it exactly).
        let floor = if largest > 0.0 { largest * 1e-3 } else { 1.0 };
        Some(ReferenceBox {
            corner: lo,
            extent: core::array::from_fn(|a| (hi[a] - lo[a]).max(floor)),
        })
    }

    /// `b`'s place in the box, per axis.
    fn coordinates(&self, b: [f32; 3]) -> [f32; 3] {
        core::array::from_fn(|a| (b[a] - self.corner[a]) / self.extent[a])
    }

    /// Reference point `i`: the corner, then one extent along x, y, z.
    fn point(&self, i: usize) -> [f32; 3] {
        let mut p = self.corner;
        if i > 0 {
            p[i - 1] += self.extent[i - 1];
        }
        p
    }
}

/// `k` weights of `list` in 65535ths summing to 65535 (the format stores all but the last):
/// each rounded down, the rest given to the largest remainders. A source whose weights do not
/// sum to 1 decodes a little off and the tolerance check decides.
fn quantized_weights(list: &[(u32, f32)], k: usize) -> Vec<u16> {
    let raw: Vec<f64> = (0..k)
        .map(|i| list.get(i).map_or(0.0, |&(_, w)| w.max(0.0) as f64))
        .collect();
    let sum: f64 = raw.iter().sum();
    let scaled: Vec<f64> = if sum > 0.0 {
        raw.iter().map(|w| w / sum * 65535.0).collect()
    } else {
        (0..k).map(|i| if i == 0 { 65535.0 } else { 0.0 }).collect()
    };
    let mut q: Vec<i64> = scaled.iter().map(|s| s.floor() as i64).collect();
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| (scaled[b] - scaled[b].floor()).total_cmp(&(scaled[a] - scaled[a].floor())));
    let mut rest = 65535 - q.iter().sum::<i64>();
    for &i in order.iter().cycle().take(4 * k) {
        if rest <= 0 {
            break;
        }
        q[i] += 1;
        rest -= 1;
    }
    q.into_iter().map(|w| w.clamp(0, 65535) as u16).collect()
}

/// The skin as the runtime reads it (`runtime/src/skin.rs`), to decode candidates the same way.
struct Decoder {
    bind: Vec<[f32; 3]>,
    /// Per vertex its joints and weights (the last weight made up to 65535 as the runtime does).
    influences: Vec<Vec<(usize, f32)>>,
    joint_boxes: Vec<[f32; 6]>,
}

impl Decoder {
    fn new(skin: &Skin) -> Decoder {
        const UNIT: f32 = 1.0 / 65535.0;
        let (mut joints, mut weights) = (skin.joints.iter(), skin.weights.iter());
        let influences = skin
            .counts
            .iter()
            .map(|&count| {
                let mut rest = 65535u32;
                (0..count)
                    .map(|k| {
                        let w = if k + 1 < count {
                            let w = *weights.next().expect("counts - 1 weights") as u32;
                            rest = rest.saturating_sub(w);
                            w
                        } else {
                            rest
                        };
                        (*joints.next().expect("counts joints") as usize, w as f32 * UNIT)
                    })
                    .collect()
            })
            .collect();
        Decoder {
            bind: skin
                .bind
                .chunks_exact(3)
                .map(|c| [c[0] as f32 * UNIT, c[1] as f32 * UNIT, c[2] as f32 * UNIT])
                .collect(),
            influences,
            joint_boxes: skin.joint_boxes.clone(),
        }
    }

    /// Each joint's map of bind coordinates from its points (12 per joint, `P_0..P_3`).
    fn maps(&self, points: &[f32]) -> Vec<[f32; 12]> {
        points
            .chunks_exact(12)
            .zip(&self.joint_boxes)
            .map(|(m, f)| joint_map(m.try_into().expect("12 per joint"), f))
            .collect()
    }

    /// Every vertex of a frame from its joints' maps of bind coordinates.
    fn skin(&self, maps: &[[f32; 12]], out: &mut Vec<[f32; 3]>) {
        out.clear();
        for (c, list) in self.bind.iter().zip(&self.influences) {
            let mut p = [0.0f32; 3];
            for &(j, w) in list {
                let m = &maps[j];
                for a in 0..3 {
                    p[a] += w * (m[a] + c[0] * m[3 + a] + c[1] * m[6 + a] + c[2] * m[9 + a]);
                }
            }
            out.push(p);
        }
    }
}

/// A joint's points `P_0..P_3` (around its own box) as the map of the skin's bind coordinates:
/// `base, col_0, col_1, col_2` with `M bind = base + sum_i c_i col_i`
/// (`runtime/src/skin.rs::joint_map`, the same arithmetic).
fn joint_map(p: &[f32; 12], f: &[f32; 6]) -> [f32; 12] {
    let mut m = [0.0f32; 12];
    for a in 0..3 {
        let d = [p[3 + a] - p[a], p[6 + a] - p[a], p[9 + a] - p[a]];
        m[a] = p[a] + f[0] * d[0] + f[1] * d[1] + f[2] * d[2];
        for i in 0..3 {
            m[3 * (i + 1) + a] = f[3 + i] * d[i];
        }
    }
    m
}

fn transform(m: &JointPose, p: [f32; 3]) -> [f32; 3] {
    core::array::from_fn(|a| {
        (m[a] as f64 * p[0] as f64 + m[3 + a] as f64 * p[1] as f64 + m[6 + a] as f64 * p[2] as f64 + m[9 + a] as f64)
            as f32
    })
}

/// One sequence's joints as their four points each (`poses` in the pack's joint order), on the
/// coarsest grid that keeps its skinned frames within `max_error` of the source's.
fn encode_points(
    seq: &Sequence,
    poses: &[Vec<JointPose>],
    boxes: &[ReferenceBox],
    decoder: &Decoder,
    max_error: f32,
) -> Option<(SkinnedPositions, f32)> {
    let points: Vec<Vec<[f32; 3]>> = poses
        .iter()
        .map(|pose| {
            pose.iter()
                .zip(boxes)
                .flat_map(|(m, b)| [0, 1, 2, 3].map(|i| transform(m, b.point(i))))
                .collect()
        })
        .collect();
    // Run-coded points (their reader states) must fit a source's scratch too.
    if skinned_words(boxes.len() as u64, None, true) > 9 * decoder.bind.len() as u64 {
        return None;
    }
    let key = key_interval(boxes.len());
    let (coded, error) = fit_grid(seq, points, |_, _| None, key, max_error, decoder, |d| decoder.maps(d))?;
    Some((coded.with_translated(None), error))
}

/// One sequence's joints as turns down `tree` (`poses` in source joints), on the coarsest grid
/// that keeps its skinned frames within `max_error` of the source's.
fn encode_turns(
    seq: &Sequence,
    poses: &[Vec<JointPose>],
    tree: &Tree,
    decoder: &Decoder,
    max_error: f32,
) -> Option<(SkinnedPositions, f32)> {
    // A shift below a fiftieth of the tolerance is left out (the error check sees it).
    let (points, shifted) = tree.turns(poses, 0.02 * max_error as f64)?;
    if skinned_words(tree.order.len() as u64, Some(shifted.len() as u64), true) > 9 * decoder.bind.len() as u64 {
        return None;
    }
    let key = key_interval_for(3 * points.first().map_or(0, Vec::len));
    let closed = |origin, step| tree.quantized_turns(poses, &shifted, (origin, step));
    let (coded, error) = fit_grid(seq, points, closed, key, max_error, decoder, |d| tree.maps(d, &shifted))?;
    Some((coded.with_translated(Some(shifted)), error))
}

/// A skinned clip without its form (`SkinnedPositions::translated`) yet.
struct Fitted(SkinnedPositions);

impl Fitted {
    fn with_translated(self, translated: Option<Vec<u32>>) -> SkinnedPositions {
        SkinnedPositions { translated, ..self.0 }
    }
}

/// `points` (per frame, the joints' poses as the pack stores them) as a predictive clip on
/// successively finer grids until the frames they skin to (`maps` of the decoded points) are
/// within `max_error` of `seq`'s. `on_grid(origin, step)`, when it gives points, gives them on
/// that grid to code instead (points quantized in closed loop).
fn fit_grid(
    seq: &Sequence,
    points: Vec<Vec<[f32; 3]>>,
    on_grid: impl Fn([f32; 3], f32) -> Option<Vec<Vec<[f32; 3]>>>,
    key_interval: u32,
    max_error: f32,
    decoder: &Decoder,
    maps: impl Fn(&[f32]) -> Vec<[f32; 12]>,
) -> Option<(Fitted, f32)> {
    let mut origin = [f32::INFINITY; 3];
    for p in points.iter().flatten() {
        if !p.iter().all(|c| c.is_finite() && c.abs() <= MAX_MAGNITUDE) {
            return None;
        }
        for a in 0..3 {
            origin[a] = origin[a].min(p[a]);
        }
    }
    let mut points_seq = Sequence {
        name: seq.name.clone(),
        fps: seq.fps,
        looping: seq.looping,
        frames: points,
        root_motion: None,
        joints: None,
    };
    // Rounding errors rarely line up the worst way: start at the tolerance itself and refine.
    let mut error = max_error;
    let mut decoded = Vec::new();
    let mut vertices = Vec::new();
    for _ in 0..ATTEMPTS {
        let step = 2.0 * error / 3f32.sqrt() * 0.999;
        let grid = Grid {
            origin,
            step,
            max_error: error,
        };
        if let Some(frames) = on_grid(origin, step) {
            points_seq.frames = frames;
        }
        let (coded, _) = encode_clip_in_runs(&points_seq, &grid, key_interval);
        let (mut worst, mut worst_coordinate) = (0.0f32, 0.0f32);
        let (mut min, mut max) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for (f, source) in points_seq.frames.iter().enumerate() {
            decoded.clear();
            for p in source {
                for a in 0..3 {
                    let q = ((p[a] - origin[a]) / step).round();
                    decoded.push(origin[a] + q * step);
                }
            }
            decoder.skin(&maps(&decoded), &mut vertices);
            for (v, s) in vertices.iter().zip(&seq.frames[f]) {
                let d2: f32 = (0..3).map(|a| (v[a] - s[a]).powi(2)).sum();
                worst = worst.max(d2.sqrt());
                for a in 0..3 {
                    worst_coordinate = worst_coordinate.max((v[a] - s[a]).abs());
                    min[a] = min[a].min(v[a]);
                    max[a] = max[a].max(v[a]);
                }
            }
        }
        if !worst.is_finite() {
            return None;
        }
        if worst <= max_error {
            return Some((
                Fitted(SkinnedPositions {
                    min,
                    max,
                    // The runtime blends the points in another order: a few ulps of the
                    // largest coordinate on top.
                    max_error: worst_coordinate + 8.0 * f32::EPSILON * magnitude(min, max),
                    points: coded,
                    translated: None,
                }),
                worst_coordinate,
            ));
        }
        error *= REFINE;
    }
    None
}

/// The largest coordinate magnitude within the bounds `min..max`.
fn magnitude(min: [f32; 3], max: [f32; 3]) -> f32 {
    (0..3).map(|a| min[a].abs().max(max[a].abs())).fold(0.0, f32::max)
}

/// Whether skinning `skinning` by `poses` gives `frames` (within `tolerance`, a vertex
/// distance): what a source's skinned form must satisfy.
pub fn reproduces(skinning: &Skinning, poses: &[Vec<JointPose>], frames: &[Vec<[f32; 3]>], tolerance: f32) -> bool {
    poses.len() == frames.len()
        && poses.iter().zip(frames).all(|(pose, frame)| {
            frame.len() == skinning.bind.len()
                && skinning
                    .bind
                    .iter()
                    .zip(&skinning.influences)
                    .zip(frame)
                    .all(|((b, list), s)| {
                        let mut p = [0.0f32; 3];
                        for &(j, w) in list {
                            let Some(m) = pose.get(j as usize) else { return false };
                            let t = transform(m, *b);
                            for a in 0..3 {
                                p[a] += w * t[a];
                            }
                        }
                        (0..3).map(|a| (p[a] - s[a]).powi(2)).sum::<f32>().sqrt() <= tolerance
                    })
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_quantize_to_65535ths_summing_to_one_each_within_one_of_exact() {
        for list in [
            vec![(0, 1.0)],
            vec![(0, 0.5), (3, 0.5)],
            vec![(1, 0.3333), (2, 0.3333), (5, 0.3334)],
            vec![(0, 0.1), (1, 0.2), (2, 0.3), (3, 0.4)],
            vec![(0, 0.7), (1, 0.2)],
        ] {
            let q = quantized_weights(&list, list.len());
            assert_eq!(q.iter().map(|&w| w as u32).sum::<u32>(), 65535, "{list:?}: {q:?}");
            let sum: f32 = list.iter().map(|(_, w)| w).sum();
            for ((_, w), &q) in list.iter().zip(&q) {
                assert!((w / sum * 65535.0 - q as f32).abs() <= 1.0, "{list:?}: {q:?}");
            }
        }
        // No weight at all: the first joint takes it.
        assert_eq!(quantized_weights(&[], 1), [65535]);
    }

    #[test]
    fn the_foxs_turns_take_fewer_bytes_than_its_joints_points_within_the_same_tolerance() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/Fox.glb");
        let mut fox = crate::import::gltf::load(&path, &Default::default()).unwrap();
        let weld = crate::import::weld::default_tolerance(&fox);
        crate::import::weld::weld(&mut fox, weld);
        let max_error = crate::codec::DEFAULT_TOLERANCE * crate::codec::bounds(&fox).1;
        let skinned = skinned_clips(&fox, max_error).unwrap();
        let tree = skinned.skin.tree.as_ref().expect("the Fox's joints are rigid");
        // The points form of the same clips, in the tree's joint order (the same search).
        let skinning = fox.skinning.as_ref().unwrap();
        let frame = ReferenceBox::around(&skinning.bind).unwrap();
        let found = joint_tree(&fox, skinning, frame, max_error).unwrap();
        assert_eq!(found.stored(), *tree);
        let order = found.order;
        let decoder = Decoder::new(&skinned.skin);
        for (seq, clip) in fox.sequences.iter().zip(&skinned.clips) {
            let (turns, _) = clip.as_ref().unwrap();
            assert!(turns.translated.is_some(), "{}: stored as turns", seq.name);
            let poses: Vec<Vec<JointPose>> = seq
                .joints
                .as_ref()
                .unwrap()
                .iter()
                .map(|p| order.iter().map(|&j| p[j]).collect())
                .collect();
            let own_boxes = joint_reference_boxes(&fox, &order);
            let (points, _) = encode_points(seq, &poses, &own_boxes, &decoder, max_error).unwrap();
            println!(
                "{}: turns {} bytes, four points {} bytes",
                seq.name,
                skinned_bytes(turns),
                skinned_bytes(&points)
            );
            assert!(skinned_bytes(turns) * 2 < skinned_bytes(&points), "{}", seq.name);
        }
    }

    /// The reference boxes `skinned_clips` gives the joints, numbered by `order`.
    fn joint_reference_boxes(character: &Character, order: &[usize]) -> Vec<ReferenceBox> {
        let skinning = character.skinning.as_ref().unwrap();
        let frame = ReferenceBox::around(&skinning.bind).unwrap();
        let mut pack_joint = vec![0usize; order.len()];
        for (k, &j) in order.iter().enumerate() {
            pack_joint[j] = k;
        }
        let mut moved: Vec<Vec<[f32; 3]>> = vec![Vec::new(); order.len()];
        for (b, list) in skinning.bind.iter().zip(&skinning.influences) {
            for &(j, w) in list {
                if w != 0.0 {
                    moved[pack_joint[j as usize]].push(*b);
                }
            }
        }
        moved.iter().map(|m| ReferenceBox::around(m).unwrap_or(frame)).collect()
    }

    #[test]
    fn a_flat_box_still_has_an_extent_on_every_axis() {
        let b = ReferenceBox::around(&[[0.0, 0.0, 5.0], [2.0, 1.0, 5.0]]).unwrap();
        assert_eq!(b.corner, [0.0, 0.0, 5.0]);
        assert!(b.extent[2] > 0.0 && b.extent[0] == 2.0 && b.extent[1] == 1.0);
        assert_eq!(b.coordinates([2.0, 0.5, 5.0]), [1.0, 0.5, 0.0]);
        assert!(ReferenceBox::around(&[[f32::NAN, 0.0, 0.0]]).is_none());
    }
}
