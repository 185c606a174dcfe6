//! Skinning in chunks: the vertices that take the same joints in the same order, sixteen to a
//! chunk, skinned side by side (docs/BENCHMARKS.md "skinning in chunks"). Where [`super`] moves
//! a vertex at a time, a vertex's maps in one register, a chunk takes one register an axis and
//! broadcasts each of its joints' map elements once for all sixteen: about half the time on
//! the bench's walk with AVX-512. The same operations as `moved`, lane by lane, so the same bits.
//!
//! [`plan`] counts the joint sets while the influences are prepared (`super::prepare` lays
//! them out); [`chunks_avx512`] and [`chunks_avx2`] skin them, [`chunk_kernel`] is the portable
//! reading of any prepared scratch.

use super::{map_at, Influences, Layout, GROUPS, MAP_WORDS};
#[cfg(target_arch = "x86_64")]
use super::{maps_or_none, store_vertex};
use glam::Vec4;
use surfpack_formats::ArchivedSkin;

/// Vertices of a chunk: vertices that take the same joints in the same order, skinned side by
/// side ([`chunk_kernel`]), each lane one vertex.
pub(super) const LANES: usize = 16;

/// Words of a chunk of vertices of `k` influences: the joints' `k` map offsets (four words,
/// those past `k` 0), the [`LANES`] vertices ([`VERTICES_AT`]), their weights (`f32`, influence
/// by influence, [`weights_at`]) and their bind coordinates (`u16`, two a word: the x of every
/// vertex, then y, then z, [`bind_at`]). At most seven words a vertex, as a vertex's own entry
/// ([`super::entry_words`]).
pub(super) const fn chunk_words(k: usize) -> usize {
    bind_at(k) + 3 * LANES / 2
}

/// Word of a chunk where its vertices start, after the four map offsets.
const VERTICES_AT: usize = 4;

/// Word of a chunk where its vertices' weights of influence `i` start.
const fn weights_at(i: usize) -> usize {
    VERTICES_AT + LANES + i * LANES
}

/// Word of a chunk of `k` influences where its bind coordinates start.
const fn bind_at(k: usize) -> usize {
    weights_at(k)
}

/// Vertex `v` into lane `l` of `chunk` (of `k` influences, zeroed before its first vertex: the
/// bind coordinates are or-ed in): the chunk's map offsets `o` (the same for every lane), the
/// vertex's weights `w` and its bind coordinates `c`.
pub(super) fn put_in_chunk(chunk: &mut [u32], k: usize, l: usize, v: usize, (w, o): ([f32; 4], [u32; 4]), c: [u16; 3]) {
    chunk[..k].copy_from_slice(&o[..k]);
    chunk[VERTICES_AT + l] = v as u32;
    for i in 0..k {
        chunk[weights_at(i) + l] = w[i].to_bits();
    }
    for (a, &c) in c.iter().enumerate() {
        let i = a * LANES + l;
        chunk[bind_at(k) + i / 2] |= (c as u32) << (16 * (i % 2));
    }
}

/// Whether chunks are planned: where their kernel is [`chunks_avx512`] (half the time of the
/// vertices one by one on the bench's walk) or [`chunks_avx2`] (three quarters of it;
/// docs/BENCHMARKS.md). Plain lane loops like [`chunk_kernel`]'s, even compiled for AVX-512,
/// took twice the time of the vertices one by one: it is there to read any prepared scratch
/// (the caller's), not for speed.
pub(super) fn chunks_pay() -> bool {
    #[cfg(target_arch = "x86_64")]
    return crate::decode::has_avx2();
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Words a joint set of the table [`plan`] keeps while the influences are prepared: its key
/// (two words of map offsets, then the count: 0 for a free place), its vertices ([`SIZE`]), its
/// first chunk among its count's ([`FIRST_CHUNK`]) and its vertices placed so far ([`PLACED`]).
pub(super) const SET_WORDS: usize = 8;
/// Word of a set: the key's count (0: the place is free).
const COUNT: usize = 2;
/// Word of a set: how many vertices take it.
const SIZE: usize = 3;
/// Word of a set: its first chunk among those of its count.
const FIRST_CHUNK: usize = 4;
/// Word of a set: how many of its vertices [`next_lane`] has placed.
const PLACED: usize = 5;

/// The joint sets' table for `n` vertices: a power of two of [`SET_WORDS`]-word sets, at least
/// twice as many as `n / 16` (more distinct sets than that leave few whole chunks).
pub(super) fn table_sets(n: usize) -> usize {
    (n / 8).max(16).next_power_of_two()
}

/// A vertex's influences, its count `k` and its map offsets `o`, as a set's key.
fn set_key(k: usize, o: [u32; 4]) -> [u32; 3] {
    [o[0] | o[1] << 16, o[2] | o[3] << 16, k as u32]
}

/// Places [`find_set`] looks at for a key before it gives up: the work of planning stays
/// linear in the vertices whatever the joints (a skin whose sets crowd the table is skinned
/// from entries alone).
const MOST_PROBES: usize = 32;

/// The set of `key` in `table` (`sets` of [`SET_WORDS`] words, a power of two): its place,
/// found or claimed (a set of count 0 is free). `None` when [`MOST_PROBES`] places are others'.
fn find_set(table: &mut [u32], sets: usize, key: [u32; 3]) -> Option<usize> {
    let hash = (key[0].wrapping_mul(0x9e37_79b1) ^ key[1].wrapping_mul(0x85eb_ca77) ^ key[2]).wrapping_mul(0xc2b2_ae3d);
    let mut at = (hash >> 7) as usize & (sets - 1);
    for _ in 0..sets.min(MOST_PROBES) {
        let set = &mut table[SET_WORDS * at..SET_WORDS * (at + 1)];
        if set[COUNT] == 0 {
            set[..3].copy_from_slice(&key);
            return Some(at);
        }
        if set[..3] == key {
            return Some(at);
        }
        at = (at + 1) & (sets - 1);
    }
    None
}

/// The layout of `skin`'s `n` vertices: the vertices of each joint set (the same joints in the
/// same order) in whole chunks, the rest in entries of their own. Counts the sets in `table`
/// ([`table_sets`]`(n)` sets of [`SET_WORDS`]), where they stay for [`next_lane`] as the
/// influences are prepared; `None` (entries alone) when the sets crowd it.
pub(super) fn plan(skin: &ArchivedSkin, joints: usize, n: usize, table: &mut [u32]) -> Option<Layout> {
    let sets = table.len() / SET_WORDS;
    table.fill(0);
    let mut influences = Influences::new(skin, joints);
    for v in 0..n {
        let (k, _, o) = influences.next(v);
        let s = find_set(table, sets, set_key(k, o))?;
        table[SET_WORDS * s + SIZE] += 1;
    }
    // Each set's whole chunks after those of the sets before it of its count; its other
    // vertices in entries.
    let mut layout = Layout {
        entries: [0; GROUPS],
        chunks: [0; GROUPS],
    };
    for set in table.chunks_exact_mut(SET_WORDS) {
        let (k, size) = (set[COUNT] as usize, set[SIZE] as usize);
        if k == 0 {
            continue;
        }
        set[FIRST_CHUNK] = layout.chunks[k - 1] as u32;
        set[PLACED] = 0;
        layout.chunks[k - 1] += size / LANES;
        layout.entries[k - 1] += size % LANES;
    }
    Some(layout)
}

/// Where the next vertex of influences `(k, o)` goes, `table` being [`plan`]'s: `(chunk,
/// lane)` among its count's chunks while its set's whole chunks have room; `None` then (an
/// entry of its own).
pub(super) fn next_lane(table: &mut [u32], k: usize, o: [u32; 4]) -> Option<(usize, usize)> {
    let s = find_set(table, table.len() / SET_WORDS, set_key(k, o))?;
    let set = &mut table[SET_WORDS * s..SET_WORDS * (s + 1)];
    let placed = set[PLACED] as usize;
    (placed < set[SIZE] as usize / LANES * LANES).then(|| {
        set[PLACED] += 1;
        (set[FIRST_CHUNK] as usize + placed / LANES, placed % LANES)
    })
}

/// The chunks of vertices of `K` influences ([`chunk_words`]), portable: [`super::moved`]'s
/// operations in its order, lane by lane, so the same bits, each vertex clamped before it is
/// stored (or added). A vertex or map past `out` or `maps` (scratch the caller changed) is the
/// last vertex, or no map. (Where chunks are planned, [`chunks_avx512`] or [`chunks_avx2`] skin
/// them; this reads whatever prepared scratch the portable build is given.)
#[inline(always)]
pub(super) fn chunk_kernel<const K: usize, const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    (lo, hi): ([f32; 3], [f32; 3]),
    chunks: &[u32],
    out: &mut [[f32; 3]],
) {
    let n = out.len().min(skin.bind.len() / 3);
    if n == 0 {
        return;
    }
    let (lo, hi) = (Vec4::new(lo[0], lo[1], lo[2], 0.0), Vec4::new(hi[0], hi[1], hi[2], 0.0));
    for chunk in chunks.chunks_exact(chunk_words(K)) {
        let m: [&[f32; MAP_WORDS]; K] = core::array::from_fn(|i| map_at(maps, chunk[i]));
        let vertices = &chunk[VERTICES_AT..weights_at(0)];
        let bind = &chunk[bind_at(K)..];
        let w: [&[u32; LANES]; K] =
            core::array::from_fn(|i| chunk[weights_at(i)..].first_chunk().expect("a chunk's weights"));
        // SAFETY: u16 has half u32's alignment and every bit pattern is valid; the crate builds
        // for little-endian targets only, so u16 `i` is the half `i % 2` of word `i / 2`.
        let bind: &[u16] = unsafe { core::slice::from_raw_parts(bind.as_ptr().cast::<u16>(), 2 * bind.len()) };
        let c: [&[u16; LANES]; 3] = core::array::from_fn(|a| bind[a * LANES..].first_chunk().expect("a chunk's bind"));
        // Lane by lane.
        let mut p = [[0.0f32; LANES]; 3];
        for l in 0..LANES {
            let c = [c[0][l] as f32, c[1][l] as f32, c[2][l] as f32];
            for (a, p) in p.iter_mut().enumerate() {
                // Component `k` (base, col_0, col_1, col_2) of axis `a` of the weighted maps' sum.
                let sum = |k: usize| {
                    let t = |i: usize| m[i][4 * k + a] * f32::from_bits(w[i][l]);
                    match K {
                        1 => t(0),
                        2 => t(0) + t(1),
                        3 => (t(0) + t(1)) + t(2),
                        _ => (t(0) + t(1)) + (t(2) + t(3)),
                    }
                };
                p[l] = (sum(0) * 65535.0 + sum(2) * c[1]) + (sum(1) * c[0] + sum(3) * c[2]);
            }
        }
        for (l, &v) in vertices.iter().enumerate() {
            let v = (v as usize).min(n - 1);
            let q = Vec4::new(p[0][l], p[1][l], p[2][l], 0.0);
            let q = q.max(lo).min(hi);
            let o = &mut out[v];
            *o = if ACCUMULATE {
                [o[0] + q.x, o[1] + q.y, o[2] + q.z]
            } else {
                [q.x, q.y, q.z]
            };
        }
    }
}

/// Axis `$a` of a chunk's vertices, a register of lanes (the chunk kernels' one formula, as
/// [`chunk_kernel`]): the `$k` weighted maps' components summed in `moved`'s pairs
/// (`chunk_sum!`), then `(base 65535 + col_1 c_1) + (col_0 c_0 + col_2 c_2)`. `$mul`, `$add`
/// and `$set1` are the register width's multiply, add and broadcast; `$m` the joints' maps, `$w`
/// their weights, `$c` the bind coordinates, `$unit` 65535 in every lane. (A macro: the two
/// register widths share the formula, each with its own intrinsics.)
#[cfg(target_arch = "x86_64")]
macro_rules! chunk_axis {
    ($mul:ident, $add:ident, $set1:ident, $k:expr, $m:expr, $w:expr, $c:expr, $unit:expr, $a:expr) => {{
        let low = $add(
            $mul(chunk_sum!($mul, $add, $set1, $k, $m, $w, 0, $a), $unit),
            $mul(chunk_sum!($mul, $add, $set1, $k, $m, $w, 2, $a), $c[1]),
        );
        let high = $add(
            $mul(chunk_sum!($mul, $add, $set1, $k, $m, $w, 1, $a), $c[0]),
            $mul(chunk_sum!($mul, $add, $set1, $k, $m, $w, 3, $a), $c[2]),
        );
        $add(low, high)
    }};
}

/// Component `$j` (base, col_0, col_1, col_2) of axis `$a` of a chunk's `$k` weighted maps:
/// each term a map element broadcast times the joint's weights, summed in `moved`'s pairs.
#[cfg(target_arch = "x86_64")]
macro_rules! chunk_sum {
    ($mul:ident, $add:ident, $set1:ident, $k:expr, $m:expr, $w:expr, $j:expr, $a:expr) => {
        match $k {
            1 => $mul($set1(*$m[0].add(4 * $j + $a)), $w[0]),
            2 => $add(
                $mul($set1(*$m[0].add(4 * $j + $a)), $w[0]),
                $mul($set1(*$m[1].add(4 * $j + $a)), $w[1]),
            ),
            3 => $add(
                $add(
                    $mul($set1(*$m[0].add(4 * $j + $a)), $w[0]),
                    $mul($set1(*$m[1].add(4 * $j + $a)), $w[1]),
                ),
                $mul($set1(*$m[2].add(4 * $j + $a)), $w[2]),
            ),
            _ => $add(
                $add(
                    $mul($set1(*$m[0].add(4 * $j + $a)), $w[0]),
                    $mul($set1(*$m[1].add(4 * $j + $a)), $w[1]),
                ),
                $add(
                    $mul($set1(*$m[2].add(4 * $j + $a)), $w[2]),
                    $mul($set1(*$m[3].add(4 * $j + $a)), $w[3]),
                ),
            ),
        }
    };
}

/// A chunk's three axis registers `$p` as four registers of `[x, y, z, 0]` quads: lane `j` (of
/// the width's 128-bit lanes) of quad register `r` is the vertex `4 j + r` of the registers'
/// lanes (two unpacks of single floats, then two of pairs). `$zero` is the width's zero; the
/// idents are its unpacks and casts.
#[cfg(target_arch = "x86_64")]
macro_rules! vertex_quads {
    ($lo_ps:ident, $hi_ps:ident, $lo_pd:ident, $hi_pd:ident, $ps_pd:ident, $pd_ps:ident, $zero:expr, $p:expr) => {{
        let (p, zero) = ($p, $zero);
        let (xy_low, xy_high) = ($ps_pd($lo_ps(p[0], p[1])), $ps_pd($hi_ps(p[0], p[1])));
        let (z_low, z_high) = ($ps_pd($lo_ps(p[2], zero)), $ps_pd($hi_ps(p[2], zero)));
        [
            $pd_ps($lo_pd(xy_low, z_low)),
            $pd_ps($hi_pd(xy_low, z_low)),
            $pd_ps($lo_pd(xy_high, z_high)),
            $pd_ps($hi_pd(xy_high, z_high)),
        ]
    }};
}

/// [`chunk_kernel`] with AVX-512: a chunk's sixteen vertices one register an axis (the same
/// operations lane by lane, so the same bits), turned into a register a vertex by eight
/// shuffles ([`chunks_x86`] stores them).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
#[inline]
pub(super) fn chunks_avx512<const K: usize, const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    chunks: &[u32],
    out: &mut [[f32; 3]],
) {
    use core::arch::x86_64::*;
    let unit = _mm512_set1_ps(65535.0);
    chunks_x86::<K, ACCUMULATE>(skin, maps, bounds, chunks, out, |e, m| {
        let mut p = [_mm512_setzero_ps(); 3];
        // SAFETY: the chunk's `chunk_words(K)` words from `e` hold its weights (`LANES` an
        // influence from `weights_at(0)`) and its bind coordinates (`3 LANES` u16s from
        // `bind_at(K)`); each `m[i < K]` starts a map.
        unsafe {
            let mut w = [_mm512_setzero_ps(); 4];
            for (i, w) in w.iter_mut().enumerate().take(K) {
                *w = _mm512_loadu_ps(e.add(weights_at(i)).cast());
            }
            let bind = e.add(bind_at(K)).cast::<u16>();
            let mut c = [_mm512_setzero_ps(); 3];
            for (a, c) in c.iter_mut().enumerate() {
                *c = _mm512_cvtepi32_ps(_mm512_cvtepu16_epi32(_mm256_loadu_si256(bind.add(a * LANES).cast())));
            }
            for (a, p) in p.iter_mut().enumerate() {
                *p = chunk_axis!(_mm512_mul_ps, _mm512_add_ps, _mm512_set1_ps, K, m, w, c, unit, a);
            }
        }
        // Lane `j` (of four) of `q[r]` is vertex `4 j + r`'s `[x, y, z, 0]`.
        let q = vertex_quads!(
            _mm512_unpacklo_ps,
            _mm512_unpackhi_ps,
            _mm512_unpacklo_pd,
            _mm512_unpackhi_pd,
            _mm512_castps_pd,
            _mm512_castpd_ps,
            _mm512_setzero_ps(),
            p
        );
        [
            _mm512_extractf32x4_ps::<0>(q[0]),
            _mm512_extractf32x4_ps::<0>(q[1]),
            _mm512_extractf32x4_ps::<0>(q[2]),
            _mm512_extractf32x4_ps::<0>(q[3]),
            _mm512_extractf32x4_ps::<1>(q[0]),
            _mm512_extractf32x4_ps::<1>(q[1]),
            _mm512_extractf32x4_ps::<1>(q[2]),
            _mm512_extractf32x4_ps::<1>(q[3]),
            _mm512_extractf32x4_ps::<2>(q[0]),
            _mm512_extractf32x4_ps::<2>(q[1]),
            _mm512_extractf32x4_ps::<2>(q[2]),
            _mm512_extractf32x4_ps::<2>(q[3]),
            _mm512_extractf32x4_ps::<3>(q[0]),
            _mm512_extractf32x4_ps::<3>(q[1]),
            _mm512_extractf32x4_ps::<3>(q[2]),
            _mm512_extractf32x4_ps::<3>(q[3]),
        ]
    })
}

/// [`chunks_avx512`] with AVX2: each chunk as two halves of eight vertices (the same
/// operations lane by lane, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn chunks_avx2<const K: usize, const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    chunks: &[u32],
    out: &mut [[f32; 3]],
) {
    use core::arch::x86_64::*;
    let unit = _mm256_set1_ps(65535.0);
    chunks_x86::<K, ACCUMULATE>(skin, maps, bounds, chunks, out, |e, m| {
        let mut vertex = [_mm_setzero_ps(); LANES];
        for (half, vertex) in vertex.chunks_exact_mut(8).enumerate() {
            let mut p = [_mm256_setzero_ps(); 3];
            // SAFETY: as `chunks_avx512`, eight lanes from lane `8 half`.
            unsafe {
                let mut w = [_mm256_setzero_ps(); 4];
                for (i, w) in w.iter_mut().enumerate().take(K) {
                    *w = _mm256_loadu_ps(e.add(weights_at(i) + 8 * half).cast());
                }
                let bind = e.add(bind_at(K)).cast::<u16>();
                let mut c = [_mm256_setzero_ps(); 3];
                for (a, c) in c.iter_mut().enumerate() {
                    let u = _mm_loadu_si128(bind.add(a * LANES + 8 * half).cast());
                    *c = _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(u));
                }
                for (a, p) in p.iter_mut().enumerate() {
                    *p = chunk_axis!(_mm256_mul_ps, _mm256_add_ps, _mm256_set1_ps, K, m, w, c, unit, a);
                }
            }
            // Lane `j` (of two) of `q[r]` is the half's vertex `4 j + r`.
            let q = vertex_quads!(
                _mm256_unpacklo_ps,
                _mm256_unpackhi_ps,
                _mm256_unpacklo_pd,
                _mm256_unpackhi_pd,
                _mm256_castps_pd,
                _mm256_castpd_ps,
                _mm256_setzero_ps(),
                p
            );
            for r in 0..4 {
                vertex[r] = _mm256_castps256_ps128(q[r]);
                vertex[4 + r] = _mm256_extractf128_ps::<1>(q[r]);
            }
        }
        vertex
    })
}

/// The loop [`chunks_avx512`] and [`chunks_avx2`] share: for each chunk, its joints' maps (an
/// offset past the maps, scratch the caller changed, reads the last one or none) given with the
/// chunk to `lanes`, which gives the chunk's vertices as `[x, y, z, 0]`; each then stored as its
/// vertex (clamped and added when `ACCUMULATE`; when overwriting, the clamp is left to
/// [`super::clamp_all`]), eight bytes and four: the chunk's vertices are not in order, so no store
/// reaches past its vertex.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn chunks_x86<const K: usize, const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    (lo, hi): ([f32; 3], [f32; 3]),
    chunks: &[u32],
    out: &mut [[f32; 3]],
    mut lanes: impl FnMut(*const u32, [*const f32; 4]) -> [core::arch::x86_64::__m128; LANES],
) {
    use core::arch::x86_64::*;
    let n = out.len().min(skin.bind.len() / 3);
    if n == 0 {
        return;
    }
    let (maps, last) = maps_or_none(maps);
    let (lo, hi) = (
        _mm_setr_ps(lo[0], lo[1], lo[2], 0.0),
        _mm_setr_ps(hi[0], hi[1], hi[2], 0.0),
    );
    let at = out.as_mut_ptr().cast::<f32>();
    for chunk in chunks.chunks_exact(chunk_words(K)) {
        let mut m = [maps.as_ptr(); 4];
        for (i, m) in m.iter_mut().enumerate().take(K) {
            // SAFETY: `o.min(last) + MAP_WORDS <= maps.len()`.
            *m = unsafe { maps.as_ptr().add((chunk[i] as usize).min(last)) };
        }
        let vertex = lanes(chunk.as_ptr(), m);
        for (&v, &q) in chunk[VERTICES_AT..].iter().zip(&vertex) {
            let v = (v as usize).min(n - 1);
            // SAFETY: `v < n <= out.len()`: vertex v's three floats are in `out`.
            unsafe { store_vertex::<ACCUMULATE>(at.add(3 * v), q, (lo, hi)) };
        }
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::super::tests::{arbitrary_maps, arbitrary_weights, skinned_fixture};
    use super::super::*;
    use super::*;

    /// The joint sets' table finds each set it claimed again, and gives up on a key once
    /// [`MOST_PROBES`] places are others' (a full table), rather than searching on.
    #[test]
    fn the_sets_table_finds_what_it_claimed_and_gives_up_when_crowded() {
        // Fewer places than `MOST_PROBES`: every one is looked at.
        let sets = 16;
        let mut table = std::vec![0u32; SET_WORDS * sets];
        let key = |j: u32| set_key(2, [16 * j, 16 * (j + 1), 0, 0]);
        let places: std::vec::Vec<usize> = (0..sets as u32)
            .map(|j| find_set(&mut table, sets, key(j)).expect("room"))
            .collect();
        let mut distinct = places.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), sets, "every set its own place");
        for (j, &at) in places.iter().enumerate() {
            assert_eq!(find_set(&mut table, sets, key(j as u32)), Some(at));
        }
        assert_eq!(find_set(&mut table, sets, key(1000)), None, "a full table");
        // A larger table filled until a key finds no place: only after `MOST_PROBES` places in
        // a row are taken, and what was claimed is found again.
        let sets = 4 * MOST_PROBES;
        let mut table = std::vec![0u32; SET_WORDS * sets];
        let mut claimed = std::vec::Vec::new();
        for j in 0.. {
            match find_set(&mut table, sets, key(j)) {
                Some(at) => claimed.push((j, at)),
                None => break,
            }
        }
        assert!(claimed.len() >= MOST_PROBES, "{} claimed", claimed.len());
        let taken = |at: usize| table[SET_WORDS * (at % sets) + COUNT] != 0;
        let run = (0..sets)
            .map(|start| (0..MOST_PROBES).take_while(|&i| taken(start + i)).count())
            .max();
        assert_eq!(run, Some(MOST_PROBES), "gave up only on a full run");
        for (j, at) in claimed {
            assert_eq!(find_set(&mut table, sets, key(j)), Some(at));
        }
    }

    /// The chunk kernel for one to four influences, portable, AVX2 and AVX-512 (where the CPU
    /// has them), overwriting and adding: chunks of the fixture's vertices with arbitrary
    /// weights and joints (a chunk's joints its own) give the per-vertex path's bits.
    #[test]
    fn every_chunk_kernel_gives_the_per_vertex_bits() {
        let bytes = skinned_fixture();
        let pack = crate::Pack::from_bytes(&bytes).unwrap();
        let skin = pack.archive().skin.as_ref().expect("skinned.pack has a skin");
        let joints = skin.joint_count.to_native() as usize;
        let n = pack.vertex_count() / LANES * LANES;
        let maps = arbitrary_maps(skin);
        let bounds = ([-1e3f32, -2.0, -1e3], [1e3f32, 1e3, 3.0]);
        // Vertex `v`'s weights, and its chunk's joints.
        let influences = |k: usize, v: usize| -> ([f32; 4], [u32; 4]) {
            let w = arbitrary_weights(k, v);
            let o = core::array::from_fn(|i| {
                if i < k {
                    (MAP_WORDS * ((v / LANES + 5 * i) % joints)) as u32
                } else {
                    0
                }
            });
            (w, o)
        };
        let (bind, _) = skin.bind.as_slice().as_chunks::<3>();
        let bits = |o: &[[f32; 3]]| o.iter().flatten().map(|v| v.to_bits()).collect::<std::vec::Vec<_>>();
        for k in 1..=GROUPS {
            // The chunks of every `LANES` vertices in turn, the vertices backwards in each.
            let mut words = std::vec![0u32; n / LANES * chunk_words(k)];
            for (c, chunk) in words.chunks_exact_mut(chunk_words(k)).enumerate() {
                for l in 0..LANES {
                    let v = LANES * c + LANES - 1 - l;
                    put_in_chunk(chunk, k, l, v, influences(k, v), bind[v].map(|c| c.to_native()));
                }
            }
            let mut chunks: [&[u32]; GROUPS] = [&[]; GROUPS];
            chunks[k - 1] = &words;
            let prepared = Prepared {
                entries: [&[]; GROUPS],
                chunks,
            };
            for accumulate in [false, true] {
                let start: std::vec::Vec<[f32; 3]> = (0..n).map(|v| [0.5, v as f32 * 0.01, -0.25]).collect();
                let mut each = start.clone();
                let per_vertex = |v: usize| {
                    let (w, o) = influences(k, v);
                    (k, w, o)
                };
                if accumulate {
                    skin_portable::<true>(skin, &maps, bounds, n, per_vertex, &mut each);
                } else {
                    skin_portable::<false>(skin, &maps, bounds, n, per_vertex, &mut each);
                }
                assert!(each != start, "{k} influences: nothing written");
                let mut builds: std::vec::Vec<(&str, std::vec::Vec<[f32; 3]>)> = std::vec::Vec::new();
                let mut run = |name: &'static str, f: &dyn Fn(&mut [[f32; 3]])| {
                    let mut out = start.clone();
                    f(&mut out);
                    builds.push((name, out));
                };
                if accumulate {
                    run("portable", &|o| {
                        skin_prepared::<true, PORTABLE>(skin, &maps, bounds, prepared, o)
                    });
                } else {
                    run("portable", &|o| {
                        skin_prepared::<false, PORTABLE>(skin, &maps, bounds, prepared, o)
                    });
                }
                #[cfg(target_arch = "x86_64")]
                if crate::decode::has_avx2() {
                    if accumulate {
                        // SAFETY: the CPU has AVX2 (checked above).
                        run("AVX2", &|o| unsafe {
                            skin_prepared_avx2::<true>(skin, &maps, bounds, prepared, o)
                        });
                    } else {
                        // SAFETY: the CPU has AVX2 (checked above).
                        run("AVX2", &|o| unsafe {
                            skin_prepared_avx2::<false>(skin, &maps, bounds, prepared, o)
                        });
                    }
                }
                #[cfg(target_arch = "x86_64")]
                if crate::decode::has_avx512() {
                    if accumulate {
                        // SAFETY: the CPU has AVX-512F and AVX2 (checked above).
                        run("AVX-512", &|o| unsafe {
                            skin_prepared_avx512::<true>(skin, &maps, bounds, prepared, o)
                        });
                    } else {
                        // SAFETY: the CPU has AVX-512F and AVX2 (checked above).
                        run("AVX-512", &|o| unsafe {
                            skin_prepared_avx512::<false>(skin, &maps, bounds, prepared, o)
                        });
                    }
                } else {
                    std::println!("skipped: AVX-512 chunk kernel (the CPU has no AVX-512F)");
                }
                for (name, out) in &builds {
                    assert_eq!(
                        bits(out),
                        bits(&each),
                        "{k} influences, {name}, accumulate {accumulate}"
                    );
                }
            }
        }
    }
}
