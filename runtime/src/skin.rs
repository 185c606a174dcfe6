//! Skinned clips (format version 9): linear blend skinning of the pack's bind pose by the
//! joints a clip's frame stores (`surfpack_formats::Skin`, docs/FORMAT.md "Skinned clips").
//!
//! Each joint's affine map is given by the images `P_j0..P_j3` of four reference points; a
//! vertex with bind coordinates `c` goes to `P_j0 + sum_i c_i (P_ji - P_j0)` under joint `j`.
//! Skinning is linear in the points, so the caller blends two frames' points (and the source's
//! weight) first and this skins once: the blend of the two frames' vertices, for the cost of one.
//!
//! Format 14 adds clips stored as turns down a tree of joints ([`tree_maps`]): three numbers a
//! joint and frame instead of twelve; the caller blends the two frames' turns and this composes
//! the maps down the tree, then skins the same way.

use glam::{Vec3A, Vec4};
use surfpack_formats::{ArchivedIndexList, ArchivedJointTree, ArchivedSkin, ArchivedSkinnedPositions};

/// `u16` bind coordinates and weights are fractions of this.
const UNIT: f32 = 1.0 / 65535.0;

/// Words of scratch a joint's map takes: `base, col_0, col_1, col_2`, four lanes each (the
/// fourth 0), so that a vertex's four multiply-adds per joint are vector operations.
pub(crate) const MAP_WORDS: usize = 16;

/// `out (+)= ` the skinned vertices for the joints' maps `maps` ([`MAP_WORDS`] each, already
/// times `weight`). Every vertex is clamped into the clip's bounds (times `weight`), so corrupt
/// points or bind coordinates still decode inside them.
pub(crate) fn skin_maps<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    clip: &ArchivedSkinnedPositions,
    weight: f32,
    maps: &[f32],
    out: &mut [[f32; 3]],
) {
    #[cfg(target_arch = "x86_64")]
    if crate::decode::has_avx2() {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { skin_maps_avx2::<ACCUMULATE>(skin, clip, weight, maps, out) };
    }
    skin_maps_portable::<ACCUMULATE>(skin, clip, weight, maps, out)
}

/// [`skin_maps`] compiled for AVX2 (three-operand forms of the same 4-lane operations: the
/// same values, 8% faster at 10k vertices).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn skin_maps_avx2<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    clip: &ArchivedSkinnedPositions,
    weight: f32,
    maps: &[f32],
    out: &mut [[f32; 3]],
) {
    skin_maps_portable::<ACCUMULATE>(skin, clip, weight, maps, out)
}

/// Rewrites the first `12 * joints` words of `points`, each joint's `P_j0..P_j3` (as blended and
/// weighted), in place to
/// the joints' maps of bind coordinates ([`MAP_WORDS`] each: `base, b_0 D_0, b_1 D_1, b_2 D_2`).
pub(crate) fn points_to_maps(skin: &ArchivedSkin, points: &mut [f32]) {
    let joints = skin.joint_count.to_native() as usize;
    let boxes = skin.joint_boxes.as_slice();
    // Backwards, so that a joint's 16 words never overwrite points not yet read (joint `j`'s
    // map starts at 16 j, at or after its own points at 12 j, past every earlier joint's).
    for j in (0..joints.min(points.len() / MAP_WORDS)).rev() {
        let p: [f32; 12] = core::array::from_fn(|i| points[12 * j + i]);
        let f = boxes.get(j).map_or([0.0; 6], |f| f.map(|v| v.to_native()));
        let map = &mut points[MAP_WORDS * j..MAP_WORDS * (j + 1)];
        for a in 0..3 {
            let d = [p[3 + a] - p[a], p[6 + a] - p[a], p[9 + a] - p[a]];
            map[a] = p[a] + f[0] * d[0] + f[1] * d[1] + f[2] * d[2];
            for i in 0..3 {
                map[4 * (i + 1) + a] = f[3 + i] * d[i];
            }
        }
        for i in 0..4 {
            map[4 * i + 3] = 0.0;
        }
    }
}

/// The joints' maps of bind coordinates for a frame of turns down the skin's `tree` (format 14,
/// docs/FORMAT.md "Joint trees"), each times `weight`, into `maps` ([`MAP_WORDS`] a joint).
/// `values` holds the frame's points: joint `j`'s `lever_j * angle * axis`, then the shift of
/// each joint in `translated`. Joint `j`'s map is its parent's after the turn about its pivot,
/// `M_j x = M_p (R_j (x - c_j) + c_j + e_j)`; a joint's parent comes before it, so one pass in
/// order composes them (the maps first hold `b, A` of `M x = A x + b`, then, in a second pass,
/// the map of bind coordinates `M (corner + extent * c)`).
pub(crate) fn tree_maps(
    skin: &ArchivedSkin,
    tree: &ArchivedJointTree,
    translated: &ArchivedIndexList,
    values: &[f32],
    weight: f32,
    maps: &mut [f32],
) {
    let joints = (skin.joint_count.to_native() as usize).min(maps.len() / MAP_WORDS);
    let value = |i: usize| values.get(i).copied().unwrap_or(0.0);
    let corner = tree.corner.map(|c| c.to_native());
    let extent = tree.extent.map(|e| e.to_native());
    let (shifts, mut shift) = (translated.len(), 0usize);
    let next_shifted = |k: usize| {
        if k < shifts {
            translated.get(k) as usize
        } else {
            usize::MAX
        }
    };
    let mut shifted = next_shifted(0);
    for j in 0..joints {
        let lever = tree.levers.get(j).map_or(1.0, |l| l.to_native());
        let turn = turn(core::array::from_fn(|a| value(3 * j + a) / lever));
        let pivot: [f32; 3] = core::array::from_fn(|a| {
            let q = tree.pivots.get(3 * j + a).map_or(0, |q| q.to_native());
            corner[a] + extent[a] * (q as f32 * UNIT)
        });
        let mut e = [0.0f32; 3];
        if j == shifted {
            e = core::array::from_fn(|a| value(3 * (joints + shift) + a));
            shift += 1;
            shifted = next_shifted(shift);
        }
        // The turn about the pivot, then the shift: `R x + d`.
        let d: [f32; 3] = core::array::from_fn(|a| {
            pivot[a] + e[a] - (turn[0][a] * pivot[0] + turn[1][a] * pivot[1] + turn[2][a] * pivot[2])
        });
        let back = if j < tree.parents.len() {
            tree.parents.get(j) as usize
        } else {
            0
        };
        let (columns, b) = if back == 0 || back > j {
            (turn, d)
        } else {
            // After the parent's map: `A_p R x + A_p d + b_p`.
            let parent = &maps[MAP_WORDS * (j - back)..MAP_WORDS * (j - back + 1)];
            let ap = |k: usize, a: usize| parent[4 * (k + 1) + a];
            let columns: [[f32; 3]; 3] = core::array::from_fn(|i| {
                core::array::from_fn(|a| ap(0, a) * turn[i][0] + ap(1, a) * turn[i][1] + ap(2, a) * turn[i][2])
            });
            let b = core::array::from_fn(|a| ap(0, a) * d[0] + ap(1, a) * d[1] + ap(2, a) * d[2] + parent[a]);
            (columns, b)
        };
        let map = &mut maps[MAP_WORDS * j..MAP_WORDS * (j + 1)];
        for a in 0..3 {
            map[a] = b[a];
            for (i, column) in columns.iter().enumerate() {
                map[4 * (i + 1) + a] = column[a];
            }
        }
    }
    for map in maps[..joints * MAP_WORDS].chunks_exact_mut(MAP_WORDS) {
        for a in 0..3 {
            let base = map[a] + map[4 + a] * corner[0] + map[8 + a] * corner[1] + map[12 + a] * corner[2];
            map[a] = weight * base;
            for i in 0..3 {
                map[4 * (i + 1) + a] *= weight * extent[i];
            }
        }
        for i in 0..4 {
            map[4 * i + 3] = 0.0;
        }
    }
}

/// The rotation by `|v|` about `v` (Rodrigues' formula, `R = (1 - b t^2) I + a K + b v v^T`
/// with `t = |v|`, `a = sin t / t`, `b = (1 - cos t) / t^2`, `K` the cross product by `v`), as
/// its columns; finite for every finite `v`. (Public so that the builder checks its clips with
/// the same arithmetic.)
pub fn turn(v: [f32; 3]) -> [[f32; 3]; 3] {
    let t2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let (a, b) = if t2 < 1e-12 {
        (1.0, 0.5)
    } else {
        // One sine and cosine of the half angle: sin t = 2 sin(t/2) cos(t/2), 1 - cos t =
        // 2 sin^2(t/2) (no cancellation for small t).
        let t = libm::sqrtf(t2);
        let (sh, ch) = libm::sincosf(0.5 * t);
        (2.0 * sh * ch / t, 2.0 * sh * sh / t2)
    };
    let diagonal = 1.0 - b * t2;
    // Column i, row r: diagonal [r == i] + a K[r][i] + b v_r v_i, K[r][i] = -eps_{r i k} v_k.
    let k = |r: usize, i: usize| match (r, i) {
        (1, 0) => v[2],
        (2, 0) => -v[1],
        (0, 1) => -v[2],
        (2, 1) => v[0],
        (0, 2) => v[1],
        (1, 2) => -v[0],
        _ => 0.0,
    };
    core::array::from_fn(|i| {
        core::array::from_fn(|r| (if r == i { diagonal } else { 0.0 }) + a * k(r, i) + b * v[r] * v[i])
    })
}

#[inline(always)]
fn skin_maps_portable<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    clip: &ArchivedSkinnedPositions,
    weight: f32,
    maps: &[f32],
    out: &mut [[f32; 3]],
) {
    let joints = skin.joint_count.to_native() as usize;
    let maps: &[f32] = &maps[..(joints * MAP_WORDS).min(maps.len())];
    let bound = |f: fn(f32, f32) -> f32| {
        Vec3A::from_array(core::array::from_fn(|a| {
            f(clip.min[a].to_native() * weight, clip.max[a].to_native() * weight)
        }))
    };
    let (lo, hi) = (bound(f32::min), bound(f32::max));
    // One-byte counts and joints (up to 256 joints) read straight from their bytes; any other
    // widths through the lists.
    let (counts, joints) = (&skin.counts, &skin.joints);
    if counts.width == 1 && joints.width == 1 {
        let (c, j) = (counts.bytes.as_slice(), joints.bytes.as_slice());
        skin_each::<ACCUMULATE>(
            skin,
            maps,
            (lo, hi),
            |v| c.get(v).map_or(0, |&c| c as u32),
            |i| j.get(i).map_or(0, |&j| j as u32),
            out,
        );
    } else {
        let (nc, nj) = (counts.len(), joints.len());
        skin_each::<ACCUMULATE>(
            skin,
            maps,
            (lo, hi),
            |v| if v < nc { counts.get(v) } else { 0 },
            |i| if i < nj { joints.get(i) } else { 0 },
            out,
        );
    }
}

/// The vertex loop of [`skin_vertices`], with vertex `v`'s joint count `count(v)` and the
/// `i`-th joint of the skin `joint(i)`.
#[inline(always)]
fn skin_each<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    (lo, hi): (Vec3A, Vec3A),
    count: impl Fn(usize) -> u32,
    joint: impl Fn(usize) -> u32,
    out: &mut [[f32; 3]],
) {
    let none = [0.0f32; MAP_WORDS];
    // Validation made the lists as long as the counts say: the fallbacks are never taken.
    let weights = skin.weights.as_slice();
    let (mut at_joint, mut at_weight) = (0usize, 0usize);
    let bind = skin.bind.as_slice().chunks_exact(3);
    for (v, (o, c)) in out.iter_mut().zip(bind).enumerate() {
        let c = [c[0], c[1], c[2]].map(|c| c.to_native() as f32 * UNIT);
        let n = count(v) as usize;
        let influences = Influences {
            weights,
            at_weight,
            joint: &joint,
            at_joint,
            maps,
            none: &none,
        };
        // A constant count per arm, each loop unrolled (docs/BENCHMARKS.md: 12-14% faster at
        // 10k vertices). The count picks the arm, and it is the same for runs of vertices, so
        // the branch predicts well.
        let p = match n {
            1 => influences.moved::<1>(1, c),
            2 => influences.moved::<2>(2, c),
            3 => influences.moved::<3>(3, c),
            4 => influences.moved::<4>(4, c),
            // None in a validated pack.
            _ => influences.moved::<4>(n, c),
        };
        at_joint += n;
        at_weight += n.saturating_sub(1);
        // `max` then `min`, not `clamp`: that asserts on NaN bounds.
        let q = Vec3A::from_vec4(p).max(lo).min(hi);
        *o = if ACCUMULATE {
            (Vec3A::from_array(*o) + q).to_array()
        } else {
            q.to_array()
        };
    }
}

/// Where a vertex's influences are read from: the skin's weights from `at_weight` on and
/// joints (`joint(i)`, the skin's `i`-th) from `at_joint` on, and the joints' maps (`none` for
/// a joint without one).
struct Influences<'a, J> {
    weights: &'a [surfpack_formats::rkyv::rend::u16_le],
    at_weight: usize,
    joint: &'a J,
    at_joint: usize,
    maps: &'a [f32],
    none: &'a [f32; MAP_WORDS],
}

impl<J: Fn(usize) -> u32> Influences<'_, J> {
    /// The vertex with bind coordinates `c` moved by its first `n` influences, at most `N`
    /// (`n` as a constant where it is one).
    #[inline(always)]
    fn moved<const N: usize>(&self, n: usize, c: [f32; 3]) -> Vec4 {
        let n = N.min(n);
        let mut p = Vec4::ZERO;
        // The last weight is what the others leave of 65535.
        let mut rest = 65535u32;
        for k in 0..n {
            let w = if k + 1 < n {
                let w = self
                    .weights
                    .get(self.at_weight + k)
                    .map_or(0, |w| w.to_native() as u32)
                    .min(rest);
                rest -= w;
                w
            } else {
                rest
            };
            let j = (self.joint)(self.at_joint + k) as usize;
            let m: &[f32; MAP_WORDS] = self
                .maps
                .get(MAP_WORDS * j..MAP_WORDS * (j + 1))
                .and_then(|m| m.try_into().ok())
                .unwrap_or(self.none);
            let column = |i: usize| Vec4::new(m[4 * i], m[4 * i + 1], m[4 * i + 2], m[4 * i + 3]);
            let moved = column(0) + c[0] * column(1) + c[1] * column(2) + c[2] * column(3);
            p += (w as f32 * UNIT) * moved;
        }
        p
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use surfpack_formats::ArchivedPositionEncoding;

    #[test]
    fn the_dispatched_skinning_gives_the_portable_values() {
        let bytes = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../formats/tests/data/skinned.pack"
        ))
        .unwrap();
        let bytes = surfpack_formats::write::aligned_copy(&bytes);
        let pack = crate::Pack::from_bytes(&bytes).unwrap();
        let skin = pack.archive().skin.as_ref().expect("skinned.pack has a skin");
        let ArchivedPositionEncoding::Skinned(clip) = pack.clip(0).unwrap().encoding() else {
            panic!("skinned.pack's clip is skinned");
        };
        let joints = skin.joint_count.to_native() as usize;
        let n = pack.vertex_count();
        // Arbitrary joint points: each joint's four reference points moved apart.
        let points: std::vec::Vec<f32> = (0..joints * MAP_WORDS)
            .map(|i| ((i * 7919) % 211) as f32 * 0.01 - 1.0)
            .collect();
        for accumulate in [false, true] {
            let (mut a, mut b) = (points.clone(), points.clone());
            let (mut out_a, mut out_b) = (std::vec![[0.5f32; 3]; n], std::vec![[0.5f32; 3]; n]);
            if accumulate {
                points_to_maps(skin, &mut a);
                skin_maps::<true>(skin, clip, 0.7, &a, &mut out_a);
                points_to_maps(skin, &mut b);
                skin_maps_portable::<true>(skin, clip, 0.7, &b, &mut out_b);
            } else {
                points_to_maps(skin, &mut a);
                skin_maps::<false>(skin, clip, 0.7, &a, &mut out_a);
                points_to_maps(skin, &mut b);
                skin_maps_portable::<false>(skin, clip, 0.7, &b, &mut out_b);
            }
            assert_eq!(out_a, out_b, "accumulate {accumulate}");
            assert!(out_a.iter().flatten().all(|v| v.is_finite()));
        }
    }
}
