//! Skinned clips (format version 9): linear blend skinning of the pack's bind pose by the
//! joints a clip's frame stores (`surfpack_formats::Skin`, docs/FORMAT.md "Skinned clips").
//!
//! Each joint's affine map is given by the images `P_j0..P_j3` of four reference points; a
//! vertex with bind coordinates `c` goes to `P_j0 + sum_i c_i (P_ji - P_j0)` under joint `j`.
//! Skinning is linear in the points, so the caller blends two frames' points (and the source's
//! weight) first and this skins once: the blend of the two frames' vertices, for the cost of one.

use surfpack_formats::{ArchivedSkin, ArchivedSkinnedPositions};

/// `u16` bind coordinates and weights are fractions of this.
const UNIT: f32 = 1.0 / 65535.0;

/// `out (+)= ` the skinned vertices for joint points `points` (12 per joint: `P_j0..P_j3`, as
/// blended and weighted by `weight`, rewritten in place to the map of bind coordinates:
/// `base, b_0 D_0, b_1 D_1, b_2 D_2`). Every
/// vertex is clamped into the clip's bounds (times `weight`), so corrupt points or bind
/// coordinates still decode inside them.
pub(crate) fn skin_vertices<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    clip: &ArchivedSkinnedPositions,
    weight: f32,
    points: &mut [f32],
    out: &mut [[f32; 3]],
) {
    for (joint, f) in points.chunks_exact_mut(12).zip(skin.joint_boxes.iter()) {
        let f = f.map(|v| v.to_native());
        for a in 0..3 {
            let d = [
                joint[3 + a] - joint[a],
                joint[6 + a] - joint[a],
                joint[9 + a] - joint[a],
            ];
            joint[a] += f[0] * d[0] + f[1] * d[1] + f[2] * d[2];
            for i in 0..3 {
                joint[3 * (i + 1) + a] = f[3 + i] * d[i];
            }
        }
    }
    let (lo, hi): ([f32; 3], [f32; 3]) = (
        core::array::from_fn(|a| (clip.min[a].to_native() * weight).min(clip.max[a].to_native() * weight)),
        core::array::from_fn(|a| (clip.min[a].to_native() * weight).max(clip.max[a].to_native() * weight)),
    );
    let (bind, weights, joints, counts) = (
        skin.bind.as_slice(),
        skin.weights.as_slice(),
        &skin.joints,
        &skin.counts,
    );
    let none = [0.0f32; 12];
    // Validation made the lists as long as the counts say: the fallbacks are never taken.
    let (mut at_joint, mut at_weight) = (0usize, 0usize);
    for (v, (o, c)) in out.iter_mut().zip(bind.chunks_exact(3)).enumerate() {
        let c = [
            c[0].to_native() as f32 * UNIT,
            c[1].to_native() as f32 * UNIT,
            c[2].to_native() as f32 * UNIT,
        ];
        let count = counts.get(v) as usize;
        let mut p = [0.0f32; 3];
        // The last weight is what the others leave of 65535.
        let mut rest = 65535u32;
        for k in 0..count {
            let w = if k + 1 < count {
                let w = weights.get(at_weight + k).map_or(0, |w| w.to_native()) as u32;
                rest = rest.saturating_sub(w);
                w
            } else {
                rest
            };
            let w = w as f32 * UNIT;
            let j = joints.get(at_joint + k) as usize;
            let m: &[f32; 12] = points
                .get(12 * j..12 * j + 12)
                .and_then(|m| m.try_into().ok())
                .unwrap_or(&none);
            for a in 0..3 {
                p[a] += w * (m[a] + c[0] * m[3 + a] + c[1] * m[6 + a] + c[2] * m[9 + a]);
            }
        }
        at_joint += count;
        at_weight += count.saturating_sub(1);
        for a in 0..3 {
            // `max` then `min`, not `clamp`: that panics on NaN bounds.
            let q = p[a].max(lo[a]).min(hi[a]);
            o[a] = if ACCUMULATE { o[a] + q } else { q };
        }
    }
}
