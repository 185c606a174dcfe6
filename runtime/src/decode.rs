//! The streaming kernels of the per-frame path: decoding quantized frames (u16 or decoded
//! integer grid) and adding corrections. They walk 12 coordinates (4 vertices) at a time so
//! per-axis constants line up with SIMD lanes; fixed-size views drop bounds checks and the compiler vectorizes the body.

use surfpack_formats::ArchivedQuantizedPositions;

#[cfg(target_endian = "big")]
compile_error!("surfpack-runtime reads little-endian packs in place; big-endian targets are not supported");

const LANES: usize = 12;

/// `out (+)= weight * ((1 - t) * fa + t * fb)`, decoded from u16 grid values of `q` (the same
/// coordinates of two frames; `out` starts at a multiple of 12 coordinates, so lane `i` is axis
/// `i % 3`). With `ACCUMULATE` false `out` is overwritten, otherwise added to.
pub(crate) fn blend_frames<const ACCUMULATE: bool>(
    q: &ArchivedQuantizedPositions,
    fa: &[u16],
    fb: &[u16],
    t: f32,
    weight: f32,
    out: &mut [f32],
) {
    let len = out.len().min(fa.len()).min(fb.len());
    let (fa, fb, out) = (&fa[..len], &fb[..len], &mut out[..len]);
    let min: [f32; LANES] = core::array::from_fn(|i| q.min[i % 3].to_native() * weight);
    let wa: [f32; LANES] = core::array::from_fn(|i| q.step[i % 3].to_native() * (1.0 - t) * weight);
    let wb: [f32; LANES] = core::array::from_fn(|i| q.step[i % 3].to_native() * t * weight);
    let mut o = out.chunks_exact_mut(LANES);
    let mut ca = fa.chunks_exact(LANES);
    let mut cb = fb.chunks_exact(LANES);
    for ((o, qa), qb) in (&mut o).zip(&mut ca).zip(&mut cb) {
        let (o, qa, qb): (&mut [f32; LANES], &[u16; LANES], &[u16; LANES]) =
            (o.try_into().unwrap(), qa.try_into().unwrap(), qb.try_into().unwrap());
        for i in 0..LANES {
            let v = min[i] + qa[i] as f32 * wa[i] + qb[i] as f32 * wb[i];
            o[i] = if ACCUMULATE { o[i] + v } else { v };
        }
    }
    // The last vertices (vertex_count % 4); chunks start at multiples of 12, so lane i is axis i % 3.
    let (o, qa, qb) = (o.into_remainder(), ca.remainder(), cb.remainder());
    for i in 0..o.len() {
        let v = min[i] + qa[i] as f32 * wa[i] + qb[i] as f32 * wb[i];
        o[i] = if ACCUMULATE { o[i] + v } else { v };
    }
}

/// The blend of two grid frames `weight * (origin + step * ((1 - t) * a + t * b))` as
/// `base + a * wa + b * wb` per coordinate, lane `i` of a 12-coordinate block being axis `i % 3`.
/// Grid coordinates are first clamped to the clip's range, so that a stream that decodes to
/// garbage still gives positions inside the clip's bounds (docs/FORMAT.md).
#[derive(Debug, Clone, Copy)]
pub(crate) struct GridWeights {
    // Four blocks' lanes (the pattern repeats every three), for the four-block form.
    base: [f32; 4 * LANES],
    lo: [f32; 4 * LANES],
    hi: [f32; 4 * LANES],
    wa: f32,
    wb: f32,
}

impl GridWeights {
    pub(crate) fn new(origin: [f32; 3], step: f32, range: crate::codec::GridRange, t: f32, weight: f32) -> Self {
        GridWeights {
            base: core::array::from_fn(|i| origin[i % 3] * weight),
            lo: core::array::from_fn(|i| range.lo[i % 3]),
            hi: core::array::from_fn(|i| range.hi[i % 3]),
            wa: step * (1.0 - t) * weight,
            wb: step * t * weight,
        }
    }

    /// `out (+)=` the blend of one block: at most 48 coordinates, starting at a vertex's first
    /// (a multiple of 3: lane `i` is axis `i % 3`).
    #[inline(always)]
    pub(crate) fn blend<const ACCUMULATE: bool>(&self, qa: &[i32], qb: &[i32], out: &mut [f32]) {
        // Whole blocks of 48 (three AVX-512 registers), 24 (three AVX2 ones) or 12 as fixed-size
        // views: no bounds checks, vectorized; any other length lane by lane. The same
        // operations on each lane.
        if self.blend_whole::<ACCUMULATE, { 4 * LANES }>(qa, qb, out)
            || self.blend_whole::<ACCUMULATE, { 2 * LANES }>(qa, qb, out)
            || self.blend_whole::<ACCUMULATE, LANES>(qa, qb, out)
        {
            return;
        }
        for (i, ((o, &qa), &qb)) in out.iter_mut().zip(qa).zip(qb).enumerate() {
            *o = self.lane::<ACCUMULATE>(i, qa, qb, *o);
        }
    }

    /// [`GridWeights::blend`] of a block of exactly `N` coordinates; `false` for another length.
    #[inline(always)]
    fn blend_whole<const ACCUMULATE: bool, const N: usize>(&self, qa: &[i32], qb: &[i32], out: &mut [f32]) -> bool {
        let (Ok(o), Ok(qa), Ok(qb)) = (
            <&mut [f32; N]>::try_from(out),
            <&[i32; N]>::try_from(qa),
            <&[i32; N]>::try_from(qb),
        ) else {
            return false;
        };
        for i in 0..N {
            o[i] = self.lane::<ACCUMULATE>(i, qa[i], qb[i], o[i]);
        }
        true
    }

    /// Lane `i` of a block: grid integers `qa`, `qb` clamped, blended, added to `o` or not.
    #[inline(always)]
    fn lane<const ACCUMULATE: bool>(&self, i: usize, qa: i32, qb: i32, o: f32) -> f32 {
        let a = (qa as f32).max(self.lo[i]).min(self.hi[i]);
        let b = (qb as f32).max(self.lo[i]).min(self.hi[i]);
        let v = self.base[i] + a * self.wa + b * self.wb;
        if ACCUMULATE {
            o + v
        } else {
            v
        }
    }
}

/// `out (+)= weight * (origin + step * ((1 - t) * a + t * b))` over frames of integer grid
/// coordinates (xyz interleaved), as decoded from a predictive clip.
pub(crate) fn blend_grid<const ACCUMULATE: bool>(fa: &[i32], fb: &[i32], weights: &GridWeights, out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx512() {
        // SAFETY: the CPU has AVX-512F and AVX2 (checked just above).
        return unsafe { blend_grid_avx512::<ACCUMULATE>(fa, fb, weights, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { blend_grid_avx2::<ACCUMULATE>(fa, fb, weights, out) };
    }
    blend_grid_in::<ACCUMULATE, LANES>(fa, fb, weights, out)
}

/// [`blend_grid`] compiled for AVX2, two blocks at a time (three whole registers): the same
/// operations on each lane, so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn blend_grid_avx2<const ACCUMULATE: bool>(fa: &[i32], fb: &[i32], weights: &GridWeights, out: &mut [f32]) {
    blend_grid_in::<ACCUMULATE, { 2 * LANES }>(fa, fb, weights, out)
}

/// [`blend_grid`] compiled for AVX-512F, four blocks at a time (three whole registers): the
/// same operations on each lane, so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
fn blend_grid_avx512<const ACCUMULATE: bool>(fa: &[i32], fb: &[i32], weights: &GridWeights, out: &mut [f32]) {
    blend_grid_in::<ACCUMULATE, { 4 * LANES }>(fa, fb, weights, out)
}

#[inline(always)]
fn blend_grid_in<const ACCUMULATE: bool, const BLOCK: usize>(
    fa: &[i32],
    fb: &[i32],
    weights: &GridWeights,
    out: &mut [f32],
) {
    let len = fa.len().min(fb.len()).min(out.len());
    // The blocks from where `out` starts a line (the frames start where it does: `bind_slot`).
    let head = to_line(out.as_ptr() as usize).min(len);
    let (out_head, out) = out[..len].split_at_mut(head);
    weights.blend::<ACCUMULATE>(&fa[..head], &fb[..head], out_head);
    let mut o = out.chunks_mut(BLOCK);
    for ((o, qa), qb) in (&mut o)
        .zip(fa[head..len].chunks(BLOCK))
        .zip(fb[head..len].chunks(BLOCK))
    {
        weights.blend::<ACCUMULATE>(qa, qb, o);
    }
}

/// Coordinates before the first at or after `at` (an address of 4-byte coordinates) that starts
/// a 64-byte line and a vertex (a multiple of 3, so that a block's lanes stay on their axes):
/// the passes over a frame go in whole lines from there, one load or store a register (a
/// register across two lines costs two). At most 47.
pub(crate) fn to_line(at: usize) -> usize {
    // `h = r (mod 16)`, the words to the line's start, and `h = 0 (mod 3)`: `h = r + 16 k` with
    // `k = -r (mod 3)`, as 16 is 1 (mod 3).
    let r = (64 - at % 64) % 64 / 4;
    r + 16 * ((3 - r % 3) % 3)
}

/// Modes [`add_scaled_group`] adds in one pass.
pub(crate) const MODE_GROUP: usize = 8;

/// Coordinates a pass of [`add_scaled_group`] keeps in registers: three AVX2 registers, or six
/// baseline ones.
const BLOCK: usize = 24;
/// [`BLOCK`] with AVX-512: three registers.
#[cfg(target_arch = "x86_64")]
const BLOCK_512: usize = 48;

/// `out = (base or out) + sum_j factor_j * q_j` over interleaved i16 values (one entry per
/// coordinate; each `q_j` covers `out`), the modes added in order to each coordinate held in
/// registers, so `out` is loaded and stored once a group instead of once a mode, and a new modal
/// frame (the mean plus its modes) is one pass. The same sums in the same order on every CPU;
/// compiled for AVX2 too where the CPU has it (one instruction widens eight i16 where baseline
/// x86-64 takes three for four), which the sum of 13 modes at 10k vertices is bound by, and
/// for AVX-512 (sixteen lanes: half the instructions again).
pub(crate) fn add_scaled_group(base: Option<&[[f32; 3]]>, modes: &[(&[i16], f32)], out: &mut [[f32; 3]]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx512() {
        // SAFETY: the CPU has AVX-512F and AVX2 (checked just above).
        return unsafe { add_scaled_group_avx512(base, modes, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { add_scaled_group_avx2(base, modes, out) };
    }
    add_scaled_group_portable::<BLOCK>(base, modes, out)
}

/// Whether the CPU runs AVX2: detected once (with `std`), or as compiled for (without). Never
/// with the `baseline-kernels` feature, which times the kernels a CPU without AVX2 runs.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2() -> bool {
    if cfg!(feature = "baseline-kernels") {
        return false;
    }
    #[cfg(feature = "std")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(feature = "std"))]
    {
        cfg!(target_feature = "avx2")
    }
}

/// Whether the CPU runs AVX-512F and AVX2, as [`has_avx2`] (so never with `baseline-kernels`).
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx512() -> bool {
    #[cfg(feature = "std")]
    {
        has_avx2() && std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(feature = "std"))]
    {
        has_avx2() && cfg!(target_feature = "avx512f")
    }
}

/// Whether the CPU runs AVX2 and BMI2, as [`has_avx2`] (so never with `baseline-kernels`).
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2_bmi2() -> bool {
    #[cfg(feature = "std")]
    {
        has_avx2() && std::arch::is_x86_feature_detected!("bmi2")
    }
    #[cfg(not(feature = "std"))]
    {
        has_avx2() && cfg!(target_feature = "bmi2")
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn add_scaled_group_avx2(base: Option<&[[f32; 3]]>, modes: &[(&[i16], f32)], out: &mut [[f32; 3]]) {
    add_scaled_group_portable::<BLOCK>(base, modes, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
fn add_scaled_group_avx512(base: Option<&[[f32; 3]]>, modes: &[(&[i16], f32)], out: &mut [[f32; 3]]) {
    add_scaled_group_portable::<BLOCK_512>(base, modes, out)
}

/// [`add_scaled_group`] `BLOCK` coordinates a block (each coordinate's sum the same whatever
/// the block: the base, then each mode in order).
#[inline(always)]
fn add_scaled_group_portable<const BLOCK: usize>(
    base: Option<&[[f32; 3]]>,
    modes: &[(&[i16], f32)],
    out: &mut [[f32; 3]],
) {
    let out = out.as_flattened_mut();
    let base = base.map(|b| b.as_flattened());
    let len = modes
        .iter()
        .map(|(q, _)| q.len())
        .chain(base.map(|b| b.len()))
        .fold(out.len(), usize::min);
    let out = &mut out[..len];
    let blocks = len / BLOCK;
    for (b, o) in out.chunks_exact_mut(BLOCK).enumerate() {
        let o: &mut [f32; BLOCK] = o.try_into().unwrap();
        let mut acc = match base {
            Some(base) => *<&[f32; BLOCK]>::try_from(&base[b * BLOCK..(b + 1) * BLOCK]).unwrap(),
            None => *o,
        };
        for &(q, factor) in modes {
            let q: &[i16; BLOCK] = q[b * BLOCK..(b + 1) * BLOCK].try_into().unwrap();
            for i in 0..BLOCK {
                acc[i] += q[i] as f32 * factor;
            }
        }
        *o = acc;
    }
    for (i, o) in out.iter_mut().enumerate().skip(blocks * BLOCK) {
        let mut acc = base.map_or(*o, |b| b[i]);
        for &(q, factor) in modes {
            acc += q[i] as f32 * factor;
        }
        *o = acc;
    }
}

/// Grid integers (a decoded frame, `i32` words) turned into positions (`f32` words) in place,
/// with [`GridWeights::blend`]'s arithmetic for the pair (frame, frame): the same values as
/// [`blend_grid`] of the frame with itself.
pub(crate) fn grid_to_positions_in_place(words: &mut [u32], weights: &GridWeights) {
    for chunk in words.chunks_mut(LANES) {
        let mut q = [0i32; LANES];
        let mut v = [0.0f32; LANES];
        let n = chunk.len();
        for (q, &w) in q.iter_mut().zip(&*chunk) {
            *q = w as i32;
        }
        weights.blend::<false>(&q[..n], &q[..n], &mut v[..n]);
        for (w, v) in chunk.iter_mut().zip(v) {
            *w = v.to_bits();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_group_of_modes_adds_the_same_values_as_one_mode_at_a_time() {
        // 13 modes over 1,001 vertices: full blocks and a remainder, zero and negative factors.
        let len = 3 * 1001;
        let modes: [[i16; 3 * 1001]; 13] =
            core::array::from_fn(|j| core::array::from_fn(|i| ((i * 7919 + j * 104_729) % 65_521) as i32 as i16));
        let factors: [f32; 13] = core::array::from_fn(|j| (j as f32 - 6.0) * 1.37e-4);
        let start: [[f32; 3]; 1001] = core::array::from_fn(|v| [v as f32, -(v as f32) * 0.5, 0.25]);
        // One mode at a time, as the runtime did before groups.
        let mut one_by_one = start;
        for (q, &f) in modes.iter().zip(&factors) {
            for (o, &q) in one_by_one.as_flattened_mut()[..len].iter_mut().zip(q) {
                *o += q as f32 * f;
            }
        }
        let pairs: [(&[i16], f32); 13] = core::array::from_fn(|j| (&modes[j][..], factors[j]));
        for group in [1, 5, MODE_GROUP] {
            let mut grouped = start;
            for chunk in pairs.chunks(group) {
                add_scaled_group(None, chunk, &mut grouped);
            }
            assert_eq!(grouped, one_by_one, "groups of {group}");
            let mut portable = start;
            for chunk in pairs.chunks(group) {
                add_scaled_group_portable::<BLOCK>(None, chunk, &mut portable);
            }
            assert_eq!(portable, one_by_one, "groups of {group}, portable");
            // Each x86 build the CPU runs, whichever the dispatch picks.
            #[cfg(target_arch = "x86_64")]
            for (name, build, runs) in [
                ("AVX2", add_scaled_group_avx2 as unsafe fn(_, _, &mut _), has_avx2()),
                ("AVX-512", add_scaled_group_avx512, has_avx512()),
            ] {
                if !runs {
                    std::println!("groups of {group}: no {name} on this CPU, its build not checked");
                    continue;
                }
                let mut built = start;
                for chunk in pairs.chunks(group) {
                    // SAFETY: the CPU runs the build (checked just above).
                    unsafe { build(None, chunk, &mut built) };
                }
                assert_eq!(built, one_by_one, "groups of {group}, {name}");
            }
            // From a base (a new modal frame: the mean plus its modes), whatever `out` held.
            let mut from_base = [[f32::NAN; 3]; 1001];
            let mut base = Some(&start[..]);
            for chunk in pairs.chunks(group) {
                add_scaled_group(base.take(), chunk, &mut from_base);
            }
            assert_eq!(from_base, one_by_one, "groups of {group}, from a base");
        }
        let mut copied = [[f32::NAN; 3]; 1001];
        add_scaled_group(Some(&start), &[], &mut copied);
        assert_eq!(copied, start, "no modes: the base");
    }

    #[test]
    fn the_dispatched_grid_blend_gives_the_portable_bits() {
        // 1,001 vertices: whole blocks of 24 and of 12, and a short one; some values past the
        // range (clamped), accumulating and not.
        let len: usize = 3 * 1001;
        let fa: std::vec::Vec<i32> = (0..len).map(|i| ((i * 7919) % 4001) as i32 - 2000).collect();
        let fb: std::vec::Vec<i32> = (0..len).map(|i| ((i * 104_729) % 3001) as i32 - 1400).collect();
        let range = crate::codec::GridRange {
            lo: [-1500.0, -1800.0, -900.0],
            hi: [1500.0, 1200.0, 1900.0],
        };
        let weights = GridWeights::new([0.5, -1.25, 3.0], 1.7e-3, range, 0.375, 0.8);
        for accumulate in [false, true] {
            let start: std::vec::Vec<f32> = (0..len).map(|i| i as f32 * 0.01).collect();
            let (mut dispatched, mut portable) = (start.clone(), start.clone());
            if accumulate {
                blend_grid::<true>(&fa, &fb, &weights, &mut dispatched);
                blend_grid_in::<true, LANES>(&fa, &fb, &weights, &mut portable);
            } else {
                blend_grid::<false>(&fa, &fb, &weights, &mut dispatched);
                blend_grid_in::<false, LANES>(&fa, &fb, &weights, &mut portable);
            }
            assert!(dispatched != start, "accumulate {accumulate}: nothing written");
            let same = dispatched
                .iter()
                .zip(&portable)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "accumulate {accumulate}");
        }
    }
}
