//! The streaming kernels of the per-frame path: decoding quantized frames (u16 or decoded
//! integer grid) and adding corrections. They walk 12 coordinates (4 vertices) at a time so
//! per-axis constants line up with SIMD lanes; fixed-size views drop bounds checks and the compiler vectorizes the body.

use surfpack_formats::rkyv::rend::{i16_le, u16_le};
use surfpack_formats::ArchivedQuantizedPositions;

#[cfg(target_endian = "big")]
compile_error!("surfpack-runtime reads little-endian packs in place; big-endian targets are not supported");

const LANES: usize = 12;

/// `out (+)= weight * ((1 - t) * frame a + t * frame b)`, decoded from u16. With `ACCUMULATE`
/// false `out` is overwritten, otherwise added to.
pub(crate) fn blend_frames<const ACCUMULATE: bool>(
    q: &ArchivedQuantizedPositions,
    vertex_count: usize,
    a: usize,
    b: usize,
    t: f32,
    weight: f32,
    out: &mut [[f32; 3]],
) {
    let len = vertex_count * 3;
    let data = native_u16(q.data.as_slice());
    let fa = &data[a * len..(a + 1) * len];
    let fb = &data[b * len..(b + 1) * len];
    let out = &mut out.as_flattened_mut()[..len];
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

/// `out (+)= weight * (origin + step * ((1 - t) * a + t * b))` over frames of integer grid
/// coordinates (xyz interleaved), as decoded from a predictive clip, each coordinate first
/// clamped to `range`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn blend_grid<const ACCUMULATE: bool>(
    fa: &[i32],
    fb: &[i32],
    origin: [f32; 3],
    step: f32,
    range: crate::codec::GridRange,
    t: f32,
    weight: f32,
    out: &mut [[f32; 3]],
) {
    let len = fa.len().min(fb.len());
    let out = &mut out.as_flattened_mut()[..len];
    let min: [f32; LANES] = core::array::from_fn(|i| origin[i % 3] * weight);
    let lo: [f32; LANES] = core::array::from_fn(|i| range.lo[i % 3]);
    let hi: [f32; LANES] = core::array::from_fn(|i| range.hi[i % 3]);
    let (wa, wb) = (step * (1.0 - t) * weight, step * t * weight);
    let mut o = out.chunks_exact_mut(LANES);
    let mut ca = fa[..len].chunks_exact(LANES);
    let mut cb = fb[..len].chunks_exact(LANES);
    for ((o, qa), qb) in (&mut o).zip(&mut ca).zip(&mut cb) {
        let (o, qa, qb): (&mut [f32; LANES], &[i32; LANES], &[i32; LANES]) =
            (o.try_into().unwrap(), qa.try_into().unwrap(), qb.try_into().unwrap());
        for i in 0..LANES {
            let (a, b) = (
                (qa[i] as f32).max(lo[i]).min(hi[i]),
                (qb[i] as f32).max(lo[i]).min(hi[i]),
            );
            let v = min[i] + a * wa + b * wb;
            o[i] = if ACCUMULATE { o[i] + v } else { v };
        }
    }
    let (o, qa, qb) = (o.into_remainder(), ca.remainder(), cb.remainder());
    for i in 0..o.len() {
        let (a, b) = (
            (qa[i] as f32).max(lo[i]).min(hi[i]),
            (qb[i] as f32).max(lo[i]).min(hi[i]),
        );
        let v = min[i] + a * wa + b * wb;
        o[i] = if ACCUMULATE { o[i] + v } else { v };
    }
}

/// `out += factor * q` over interleaved i16 values (one entry per coordinate).
pub(crate) fn add_scaled_i16(data: &[i16_le], factor: f32, out: &mut [[f32; 3]]) {
    let data = native_i16(data);
    let out = &mut out.as_flattened_mut()[..data.len()];
    let mut o = out.chunks_exact_mut(LANES);
    let mut d = data.chunks_exact(LANES);
    for (o, q) in (&mut o).zip(&mut d) {
        let (o, q): (&mut [f32; LANES], &[i16; LANES]) = (o.try_into().unwrap(), q.try_into().unwrap());
        for i in 0..LANES {
            o[i] += q[i] as f32 * factor;
        }
    }
    for (o, &q) in o.into_remainder().iter_mut().zip(d.remainder()) {
        *o += q as f32 * factor;
    }
}

/// Views archived little-endian u16s as native u16s.
fn native_u16(data: &[u16_le]) -> &[u16] {
    // SAFETY: on a little-endian target (enforced above) `u16_le` is a transparent wrapper of
    // `u16` with the same size and alignment, so the slice reinterprets in place.
    unsafe { core::slice::from_raw_parts(data.as_ptr().cast::<u16>(), data.len()) }
}

/// Views archived little-endian i16s as native i16s.
fn native_i16(data: &[i16_le]) -> &[i16] {
    // SAFETY: as for `native_u16`.
    unsafe { core::slice::from_raw_parts(data.as_ptr().cast::<i16>(), data.len()) }
}
