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

/// Scratch words [`skin_maps`] keeps a pack's influences in, prepared for AVX2 and FMA, for
/// `vertex_count` vertices: a tag, then per vertex four weights (`f32`) and four map offsets
/// (`u16`).
pub(crate) const fn prepared_words(vertex_count: usize) -> usize {
    1 + 6 * vertex_count
}

/// The tag of prepared influences (`spare[0]`).
const PREPARED: u32 = 0x534b_494e;

/// `out (+)= ` the skinned vertices for the joints' maps `maps` ([`MAP_WORDS`] each, already
/// times `weight`). Every vertex is clamped into the clip's bounds (times `weight`), so corrupt
/// points or bind coordinates still decode inside them.
///
/// With AVX2 and FMA, and room in `spare` ([`prepared_words`]), the skin's influences are
/// prepared there once (four weights and map offsets a vertex, none left to work out per
/// frame) and kept while `spare[0]` holds the tag: the caller clears it when the words may
/// have been used for something else.
pub(crate) fn skin_maps<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    clip: &ArchivedSkinnedPositions,
    weight: f32,
    maps: &[f32],
    spare: &mut [u32],
    out: &mut [[f32; 3]],
) {
    #[cfg(target_arch = "x86_64")]
    if crate::decode::has_avx2_fma() && spare.len() >= prepared_words(out.len()) {
        let joints = (skin.joint_count.to_native() as usize).min(maps.len() / MAP_WORDS);
        let (tag, prepared) = spare.split_at_mut(1);
        let (weights, offsets) = prepared.split_at_mut(4 * out.len());
        let offsets = &mut offsets[..2 * out.len()];
        if tag[0] != PREPARED {
            prepare_influences(skin, joints, weights, offsets);
            tag[0] = PREPARED;
        }
        // SAFETY: the CPU has AVX2 and FMA (checked just above).
        return unsafe {
            skin_prepared::<ACCUMULATE>(skin, clip, weight, &maps[..joints * MAP_WORDS], weights, offsets, out)
        };
    }
    let _ = spare;
    skin_maps_portable::<ACCUMULATE>(skin, clip, weight, maps, out)
}

/// Each vertex's four influences as [`skin_each`] takes them (the last weight what the others
/// leave of 65535, a joint without a map weight 0, influences past the count weight 0) into
/// `weights` (four `f32` bit patterns a vertex, whole u16 weights) and `offsets` (four `u16` a
/// vertex, packed two a word: the influence's map at `MAP_WORDS * joint`).
fn prepare_influences(skin: &ArchivedSkin, joints: usize, weights: &mut [u32], offsets: &mut [u32]) {
    let listed = skin.weights.as_slice();
    let (counts, list) = (&skin.counts, &skin.joints);
    let (nc, nj) = (counts.len(), list.len());
    let (mut at_joint, mut at_weight) = (0usize, 0usize);
    let vertices = weights.chunks_exact_mut(4).zip(offsets.chunks_exact_mut(2));
    for (v, (w, o)) in vertices.enumerate() {
        let k = if v < nc { counts.get(v) as usize } else { 0 };
        let used = k.min(4);
        let mut rest = 65535u32;
        let mut four = [(0u32, 0u32); 4];
        for (i, slot) in four.iter_mut().enumerate().take(used) {
            let weight = if i + 1 < used {
                let w = listed.get(at_weight + i).map_or(0, |w| w.to_native() as u32).min(rest);
                rest -= w;
                w
            } else {
                rest
            };
            let j = if at_joint + i < nj {
                list.get(at_joint + i) as usize
            } else {
                usize::MAX
            };
            *slot = if j < joints {
                (weight, (MAP_WORDS * j) as u32)
            } else {
                (0, 0)
            };
        }
        at_joint += k;
        at_weight += k.saturating_sub(1);
        for i in 0..4 {
            w[i] = (four[i].0 as f32).to_bits();
        }
        o[0] = four[0].1 | four[1].1 << 16;
        o[1] = four[2].1 | four[3].1 << 16;
    }
}

/// [`skin_maps`] with AVX2 and FMA from prepared influences: a vertex's four weighted maps
/// summed (two fused multiply-adds of eight lanes a map, `base | col_0` and `col_1 | col_2`, in
/// two chains), then the vertex moved once by the sum. The portable path moves the vertex by
/// each joint and sums the moved points; the two agree to float rounding (the test below
/// bounds it).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn skin_prepared<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    clip: &ArchivedSkinnedPositions,
    weight: f32,
    maps: &[f32],
    weights: &[u32],
    offsets: &[u32],
    out: &mut [[f32; 3]],
) {
    use core::arch::x86_64::*;
    let bound =
        |f: fn(f32, f32) -> f32, a: usize| f(clip.min[a].to_native() * weight, clip.max[a].to_native() * weight);
    let lo = _mm_setr_ps(bound(f32::min, 0), bound(f32::min, 1), bound(f32::min, 2), 0.0);
    let hi = _mm_setr_ps(bound(f32::max, 0), bound(f32::max, 1), bound(f32::max, 2), 0.0);
    let none = [0.0f32; MAP_WORDS];
    // Offsets past the maps (scratch the caller changed) read no map: clamped to the last one
    // (or to `none` without maps).
    let (maps, last) = match maps.len().checked_sub(MAP_WORDS) {
        Some(last) => (maps, last),
        None => (&none[..], 0),
    };
    let (bind, _) = skin.bind.as_slice().as_chunks::<3>();
    let (weights, _) = weights.as_chunks::<4>();
    let (offsets, _) = offsets.as_chunks::<2>();
    let n = out.len().min(bind.len()).min(weights.len()).min(offsets.len());
    // The weights are whole u16s, so the bind coordinates carry both units: `[1, c_0, c_1,
    // c_2]` times UNIT, with `c_i = bind_i * UNIT`.
    let units = _mm_set1_ps(UNIT * UNIT);
    let (spread01, spread23) = (
        _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1),
        _mm256_setr_epi32(2, 2, 2, 2, 3, 3, 3, 3),
    );
    let at = out.as_mut_ptr().cast::<f32>();
    // `o.min(last) + MAP_WORDS <= maps.len()`: the map's 16 floats are in `maps`.
    let map = |o: u32| -> *const f32 { maps[(o as usize).min(last)..].as_ptr() };
    let (bind, weights, offsets) = (&bind[..n], &weights[..n], &offsets[..n]);
    let one = _mm_setr_epi32(65535, 0, 0, 0);
    for v in 0..n {
        let (w, [o01, o23]) = (weights[v], offsets[v]);
        // The three u16s as `[65535, c_0, c_1, c_2]`: eight bytes read at once (the fourth u16
        // is the next vertex's, shifted out) but at the last vertex.
        let c = match bind.get(v..v + 2) {
            // SAFETY: the eight bytes from vertex v's first u16 are within `bind` (v + 1 < n).
            Some(two) => unsafe {
                let c = _mm_cvtepu16_epi32(_mm_loadl_epi64(two.as_ptr().cast::<__m128i>()));
                _mm_or_si128(_mm_slli_si128::<4>(c), one)
            },
            None => {
                let c = bind[v].map(|c| c.to_native() as i32);
                _mm_setr_epi32(65535, c[0], c[1], c[2])
            }
        };
        let c = _mm_mul_ps(_mm_cvtepi32_ps(c), units);
        let c = _mm256_castps128_ps256(c);
        let (c01, c23) = (
            _mm256_permutevar8x32_ps(c, spread01),
            _mm256_permutevar8x32_ps(c, spread23),
        );
        let m = [map(o01 & 0xffff), map(o01 >> 16), map(o23 & 0xffff), map(o23 >> 16)];
        // SAFETY: each `m[i]` starts MAP_WORDS = 16 floats of `maps` (or `none`); the loads
        // read 0-7 and 8-15.
        let (sum01, sum23) = unsafe {
            let w = w.map(|w| _mm256_set1_ps(f32::from_bits(w)));
            let load = |i: usize, half: usize| _mm256_loadu_ps(m[i].add(8 * half));
            // Two chains of two maps each: half the latency of one chain of four.
            let half = |h: usize| {
                let a = _mm256_fmadd_ps(load(1, h), w[1], _mm256_mul_ps(load(0, h), w[0]));
                let b = _mm256_fmadd_ps(load(3, h), w[3], _mm256_mul_ps(load(2, h), w[2]));
                _mm256_add_ps(a, b)
            };
            (half(0), half(1))
        };
        let p = _mm256_fmadd_ps(sum23, c23, _mm256_mul_ps(sum01, c01));
        let p = _mm_add_ps(_mm256_castps256_ps128(p), _mm256_extractf128_ps::<1>(p));
        // `max` then `min`, as `skin_each` (a NaN becomes the low bound). The fourth lane is 0.
        let q = _mm_min_ps(_mm_max_ps(p, lo), hi);
        // SAFETY: `v < n <= out.len()`: vertex v's three floats are in `out`, and so is the
        // fourth a whole-register store writes when `v + 1 < n` (vertex v + 1's x, written next).
        unsafe {
            let o = at.add(3 * v);
            if ACCUMULATE {
                // Eight bytes and four: loads that never straddle the last vertex's stores.
                let xy = _mm_castpd_ps(_mm_load_sd(o.cast::<f64>()));
                let s = _mm_add_ps(_mm_movelh_ps(xy, _mm_load_ss(o.add(2))), q);
                _mm_store_sd(o.cast::<f64>(), _mm_castps_pd(s));
                _mm_store_ss(o.add(2), _mm_movehl_ps(s, s));
            } else if v + 1 < n {
                _mm_storeu_ps(o, q);
            } else {
                _mm_store_sd(o.cast::<f64>(), _mm_castps_pd(q));
                _mm_store_ss(o.add(2), _mm_movehl_ps(q, q));
            }
        }
    }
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
        let mut spare = std::vec![0u32; prepared_words(n)];
        for accumulate in [false, true] {
            let (mut a, mut b) = (points.clone(), points.clone());
            let (mut out_a, mut out_b) = (std::vec![[0.5f32; 3]; n], std::vec![[0.5f32; 3]; n]);
            if accumulate {
                points_to_maps(skin, &mut a);
                skin_maps::<true>(skin, clip, 0.7, &a, &mut spare, &mut out_a);
                points_to_maps(skin, &mut b);
                skin_maps_portable::<true>(skin, clip, 0.7, &b, &mut out_b);
            } else {
                points_to_maps(skin, &mut a);
                skin_maps::<false>(skin, clip, 0.7, &a, &mut spare, &mut out_a);
                points_to_maps(skin, &mut b);
                skin_maps_portable::<false>(skin, clip, 0.7, &b, &mut out_b);
            }
            // The same sums, rounded in another order: within a few float steps of the size.
            let size = out_b.iter().flatten().fold(1.0f32, |m, v| m.max(v.abs()));
            let apart = out_a
                .iter()
                .flatten()
                .zip(out_b.iter().flatten())
                .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                apart <= 4e-6 * size,
                "accumulate {accumulate}: {apart} apart at size {size}"
            );
            assert!(
                out_a != std::vec![[0.5f32; 3]; n],
                "accumulate {accumulate}: nothing written"
            );
            assert!(out_a.iter().flatten().all(|v| v.is_finite()));
        }
    }
}
