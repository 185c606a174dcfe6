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

mod chunks;

use chunks::{chunk_kernel, chunk_words, chunks_pay, next_lane, plan, put_in_chunk, table_sets, SET_WORDS};
#[cfg(target_arch = "x86_64")]
use chunks::{chunks_avx2, chunks_avx512};
use glam::Vec4;
use surfpack_formats::{ArchivedIndexList, ArchivedJointTree, ArchivedSkin, ArchivedSkinnedPositions};

/// `u16` bind coordinates and weights are fractions of this.
const UNIT: f32 = 1.0 / 65535.0;

/// Words of scratch a joint's map takes: `base, col_0, col_1, col_2`, four lanes each (the
/// fourth 0), so that a vertex's four multiply-adds per joint are vector operations.
pub(crate) const MAP_WORDS: usize = 16;

/// Groups of prepared influences: the vertices taking one, two, three and four influences.
const GROUPS: usize = 4;

/// Words of a prepared vertex of `k` influences: the vertex, `k` weights (`f32`) and `k` map
/// offsets (`u16`, two a word, the first in the low half): seven words at most, so a skin whose
/// vertices all take four fits where its clip does (`9 n` words of the slot).
const fn entry_words(k: usize) -> usize {
    1 + k + k.div_ceil(2)
}

/// Words of the prepared influences' head: the tag, then per count the vertices with entries of
/// their own and the chunks.
const HEAD_WORDS: usize = 1 + 2 * GROUPS;

/// How the prepared influences are laid out: per count (one to four influences) how many
/// vertices have entries of their own ([`entry_words`]) and how many chunks there are
/// ([`chunk_words`]).
#[derive(Clone, Copy, PartialEq, Debug)]
struct Layout {
    entries: [usize; GROUPS],
    chunks: [usize; GROUPS],
}

impl Layout {
    /// The scratch words the prepared influences take: the head, the entries group by group,
    /// then the chunks.
    fn words(&self) -> usize {
        HEAD_WORDS
            + (0..GROUPS)
                .map(|g| self.entries[g] * entry_words(g + 1) + self.chunks[g] * chunk_words(g + 1))
                .sum::<usize>()
    }

    /// Every one of `n` vertices in an entry of its own, by count (a pass over the counts).
    fn entries_only(skin: &ArchivedSkin, n: usize) -> Self {
        let mut entries = [0usize; GROUPS];
        let mut influences = Influences::new(skin, 0);
        for v in 0..n {
            entries[influences.next(v).0 - 1] += 1;
        }
        Layout {
            entries,
            chunks: [0; GROUPS],
        }
    }
}

/// The scratch words `skin`'s prepared influences take for its `n` vertices (with room for
/// the table as they are prepared).
#[cfg(test)]
pub(crate) fn prepared_len(skin: &ArchivedSkin, n: usize) -> usize {
    let joints = skin.joint_count.to_native() as usize;
    let mut table = std::vec![0u32; SET_WORDS * table_sets(n)];
    let layout = plan(skin, joints, n, &mut table).expect("a table with room for the sets");
    layout.words() + table.len()
}

/// The tag of prepared influences (`spare[0]`).
pub(crate) const PREPARED: u32 = 0x534b_494e;

/// The tag of a spare found too small for them: the counts are not passed over again each frame
/// (the caller clears the tag with the slot's clip, as [`PREPARED`]).
const NO_ROOM: u32 = 0x4e4f_524d;

/// What the maps are multiplied by as they are made ([`points_to_maps`], [`tree_maps`]): the
/// weights are summed as whole u16s and the bind coordinates taken as whole u16s, so the maps
/// carry both units (and the base is weighed by 65535), leaving no multiply on each vertex's
/// chain.
const UNIT_SQUARED: f32 = UNIT * UNIT;

/// `out (+)= ` the skinned vertices for the joints' maps `maps` ([`MAP_WORDS`] each, already
/// times `weight`). Every vertex is clamped into the clip's bounds (times `weight`), so corrupt
/// points or bind coordinates still decode inside them.
///
/// A vertex takes its count's influences, at most four ([`moved`]): its joints' maps, weighted,
/// summed in pairs, then the vertex moved once by the sum. With room in `spare`
/// ([`Layout::words`]), the skin's influences are prepared there once and kept while `spare[0]`
/// holds the tag (the caller clears it when the words may have been used for something else):
/// the vertices that share their joints (the same ones in the same order) in chunks of
/// [`chunks::LANES`], skinned side by side ([`chunk_kernel`]), the others grouped by how many
/// influences they take (so that each group's loop does only its own work, with no branch on
/// the count), with AVX2 eight lanes of a vertex at once, with AVX-512 a whole map (sixteen).
/// The same operations in the same order on every path, so the same bits.
pub(crate) fn skin_maps<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    clip: &ArchivedSkinnedPositions,
    weight: f32,
    maps: &[f32],
    spare: &mut [u32],
    out: &mut [[f32; 3]],
) {
    let joints = (skin.joint_count.to_native() as usize).min(maps.len() / MAP_WORDS);
    let maps = &maps[..joints * MAP_WORDS];
    let bounds = bounds(clip, weight);
    // Sized by the skin's vertices, not by `out`: the prepared influences stay laid out the
    // same whatever buffer a call passes.
    let n = skin.bind.len() / 3;
    // Whether the influences fit is decided once a binding of the slot (at least a tag, the
    // sizes and three words a vertex, else no count is needed to tell).
    let tag = spare.first().copied();
    if tag != Some(PREPARED) && tag != Some(NO_ROOM) && spare.len() >= HEAD_WORDS + entry_words(1) * n {
        // In chunks where they pay, the sets counted in a table at the spare's end; else (or
        // without room for the table and the chunks before it) in entries alone.
        let in_chunks = match spare.len().checked_sub(SET_WORDS * table_sets(n)) {
            Some(at) if chunks_pay() => {
                let (front, table) = spare.split_at_mut(at);
                match plan(skin, joints, n, table) {
                    Some(layout) if layout.words() <= front.len() => {
                        prepare(skin, joints, layout, front, Some(table));
                        true
                    }
                    _ => false,
                }
            }
            _ => false,
        };
        if !in_chunks {
            let layout = Layout::entries_only(skin, n);
            if spare.len() >= layout.words() {
                prepare(skin, joints, layout, spare, None);
            } else {
                spare[0] = NO_ROOM;
            }
        }
    }
    if spare.first() == Some(&PREPARED) {
        let prepared = prepared(spare);
        #[cfg(target_arch = "x86_64")]
        if crate::decode::has_avx512() {
            // SAFETY: the CPU has AVX-512F and AVX2 (checked just above).
            return unsafe { skin_prepared_avx512::<ACCUMULATE>(skin, maps, bounds, prepared, out) };
        }
        #[cfg(target_arch = "x86_64")]
        if crate::decode::has_avx2() {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { skin_prepared_avx2::<ACCUMULATE>(skin, maps, bounds, prepared, out) };
        }
        return skin_prepared::<ACCUMULATE, PORTABLE>(skin, maps, bounds, prepared, out);
    }
    let mut influences = Influences::new(skin, joints);
    skin_portable::<ACCUMULATE>(skin, maps, bounds, out.len(), |v| influences.next(v), out);
}

/// Prepares the skin's influences in `spare` as `layout` says ([`plan`]; at least
/// [`Layout::words`] words): each vertex in its set's next chunk lane while the set's whole
/// chunks have room (`table`, the plan's sets: [`next_lane`]), else in an entry of its own in
/// its count's group.
fn prepare(skin: &ArchivedSkin, joints: usize, layout: Layout, spare: &mut [u32], mut table: Option<&mut [u32]>) {
    let (head, words) = spare.split_at_mut(HEAD_WORDS);
    let (bind, _) = skin.bind.as_slice().as_chunks::<3>();
    // Where each count's entries and chunks start: the entries group by group, then the chunks.
    let (mut entry_at, mut chunks_at) = ([0usize; GROUPS], [0usize; GROUPS]);
    let mut at = 0;
    for (g, start) in entry_at.iter_mut().enumerate() {
        *start = at;
        at += layout.entries[g] * entry_words(g + 1);
    }
    for (g, start) in chunks_at.iter_mut().enumerate() {
        *start = at;
        at += layout.chunks[g] * chunk_words(g + 1);
    }
    // The chunks' bind coordinates are or-ed in, two a word.
    words[chunks_at[0]..at].fill(0);
    let mut influences = Influences::new(skin, joints);
    for (v, coordinates) in bind.iter().enumerate() {
        let (k, w, o) = influences.next(v);
        match table.as_deref_mut().and_then(|table| next_lane(table, k, o)) {
            Some((c, l)) => {
                let chunk = &mut words[chunks_at[k - 1] + c * chunk_words(k)..][..chunk_words(k)];
                put_in_chunk(chunk, k, l, v, (w, o), coordinates.map(|c| c.to_native()));
            }
            None => {
                let e = &mut words[entry_at[k - 1]..entry_at[k - 1] + entry_words(k)];
                entry_at[k - 1] += entry_words(k);
                e[0] = v as u32;
                e[1 + k..].fill(0);
                for i in 0..k {
                    e[1 + i] = w[i].to_bits();
                    e[1 + k + i / 2] |= o[i] << (16 * (i % 2));
                }
            }
        }
    }
    for g in 0..GROUPS {
        head[1 + g] = layout.entries[g] as u32;
        head[1 + GROUPS + g] = layout.chunks[g] as u32;
    }
    head[0] = PREPARED;
}

/// The prepared influences ([`prepare`]): each count's entries, then each count's chunks, as
/// many whole ones as the head says and the words hold (the caller owns the scratch).
fn prepared(spare: &[u32]) -> Prepared<'_> {
    let (head, mut words) = spare.split_at(HEAD_WORDS.min(spare.len()));
    let mut take = |count: u32, size: usize| {
        let n = (count as usize).saturating_mul(size).min(words.len());
        let taken;
        (taken, words) = words.split_at(n - n % size);
        taken
    };
    let count = |i: usize| head.get(i).copied().unwrap_or(0);
    let entries = core::array::from_fn(|g| take(count(1 + g), entry_words(g + 1)));
    let chunks = core::array::from_fn(|g| take(count(1 + GROUPS + g), chunk_words(g + 1)));
    Prepared { entries, chunks }
}

/// The prepared influences' words: per count, the entries and the chunks.
#[derive(Clone, Copy)]
struct Prepared<'a> {
    entries: [&'a [u32]; GROUPS],
    chunks: [&'a [u32]; GROUPS],
}

/// The clip's bounds times `weight`, low and high per axis.
fn bounds(clip: &ArchivedSkinnedPositions, weight: f32) -> ([f32; 3], [f32; 3]) {
    let bound = |f: fn(f32, f32) -> f32| -> [f32; 3] {
        core::array::from_fn(|a| f(clip.min[a].to_native() * weight, clip.max[a].to_native() * weight))
    };
    (bound(f32::min), bound(f32::max))
}

/// Vertex `c` (its u16 bind coordinates) moved by its `K` weighted maps `m` (whole u16 weights
/// `w`; slots past `K` unused): lane by lane `sum = w_0 m_0`, `w_0 m_0 + w_1 m_1`,
/// `(w_0 m_0 + w_1 m_1) + w_2 m_2` or `(w_0 m_0 + w_1 m_1) + (w_2 m_2 + w_3 m_3)`, then lane
/// `l < 8` of `sum * [65535, c_0, c_1, c_2]` (each spread over four lanes; the maps carry
/// [`UNIT_SQUARED`]) plus lane `8 + l`, then lanes `a` and `4 + a` added, clamped (`max` then
/// `min`: a NaN becomes the low bound). [`skin_prepared`] does the same operations eight lanes
/// at a time.
#[inline(always)]
fn moved<const K: usize>(
    c: [u16; 3],
    w: [f32; 4],
    m: [&[f32; MAP_WORDS]; 4],
    (lo, hi): ([f32; 3], [f32; 3]),
) -> [f32; 3] {
    let spread = [65535, c[0], c[1], c[2]].map(|c| c as f32);
    // Four lanes of the sum at a time: `sum[k]` is lanes `4 k .. 4 k + 4`.
    let sum: [Vec4; 4] = core::array::from_fn(|k| {
        let lanes = |i: usize| Vec4::from_slice(&m[i][4 * k..4 * k + 4]) * w[i];
        match K {
            1 => lanes(0),
            2 => lanes(0) + lanes(1),
            3 => (lanes(0) + lanes(1)) + lanes(2),
            _ => (lanes(0) + lanes(1)) + (lanes(2) + lanes(3)),
        }
    });
    let low = sum[0] * spread[0] + sum[2] * spread[2];
    let high = sum[1] * spread[1] + sum[3] * spread[3];
    let p = low + high;
    let (lo, hi) = (Vec4::new(lo[0], lo[1], lo[2], 0.0), Vec4::new(hi[0], hi[1], hi[2], 0.0));
    let q = p.max(lo).min(hi);
    [q.x, q.y, q.z]
}

/// Each vertex's influences in turn ([`Influences::next`]): how many it takes (its count, at
/// most four; a vertex of none takes one of weight 0), as whole u16 weights (`f32`) and map
/// offsets (`MAP_WORDS * joint`): the last of its count's weights what the others leave of
/// 65535, joints without a map weight 0 at offset 0, slots past the count weight 0 at offset 0.
struct Influences<'a> {
    skin: &'a ArchivedSkin,
    /// One-byte counts and joints (up to 256 joints), read straight from their bytes; any
    /// other widths through the lists.
    bytes: Option<(&'a [u8], &'a [u8])>,
    joints: usize,
    at_joint: usize,
    at_weight: usize,
}

impl<'a> Influences<'a> {
    fn new(skin: &'a ArchivedSkin, joints: usize) -> Self {
        let (counts, list) = (&skin.counts, &skin.joints);
        let bytes = (counts.width == 1 && list.width == 1).then(|| (counts.bytes.as_slice(), list.bytes.as_slice()));
        Influences {
            skin,
            bytes,
            joints,
            at_joint: 0,
            at_weight: 0,
        }
    }

    /// Vertex `v`'s, the vertices before it taken.
    #[inline(always)]
    fn next(&mut self, v: usize) -> (usize, [f32; 4], [u32; 4]) {
        let (counts, list) = (&self.skin.counts, &self.skin.joints);
        let k = match self.bytes {
            Some((c, _)) => c.get(v).map_or(0, |&c| c as usize),
            None if v < counts.len() => counts.get(v) as usize,
            None => 0,
        };
        let used = k.min(4);
        let mut rest = 65535u32;
        let (mut w, mut o) = ([0.0f32; 4], [0u32; 4]);
        // Four slots, each chosen without a branch on the count (it changes from vertex to
        // vertex): the values stay in registers.
        for i in 0..4 {
            let listed = i + 1 < used;
            let x = self
                .skin
                .weights
                .get(self.at_weight + i)
                .map_or(0, |x| x.to_native() as u32)
                .min(rest);
            let x = if listed { x } else { rest };
            rest -= if listed { x } else { 0 };
            let at = self.at_joint + i;
            let j = match self.bytes {
                Some((_, j)) => j.get(at).map_or(usize::MAX, |&j| j as usize),
                None if at < list.len() => list.get(at) as usize,
                None => usize::MAX,
            };
            let ok = i < used && j < self.joints;
            w[i] = if ok { x as f32 } else { 0.0 };
            o[i] = if ok { (MAP_WORDS * j) as u32 } else { 0 };
        }
        self.at_joint += k;
        self.at_weight += k.saturating_sub(1);
        (used.max(1), w, o)
    }
}

/// Vertex `v`, its weights and its map offsets, from a prepared entry of `K` influences
/// ([`entry_words`]`(K)` = `E` words).
#[inline(always)]
fn entry<const K: usize, const E: usize>(e: &[u32; E]) -> (usize, [f32; 4], [u32; 4]) {
    let (mut w, mut o) = ([0.0f32; 4], [0u32; 4]);
    for i in 0..K {
        w[i] = f32::from_bits(e[1 + i]);
        // A half word of its own (a 16-bit load, no shift).
        o[i] = u16::from_le_bytes(
            e[1 + K + i / 2].to_le_bytes()[2 * (i % 2)..][..2]
                .try_into()
                .expect("2 bytes"),
        ) as u32;
    }
    (e[0] as usize, w, o)
}

/// The kernels [`skin_prepared`] runs: baseline, AVX2 or AVX-512 (from code compiled for it).
const PORTABLE: u8 = 0;
#[cfg(target_arch = "x86_64")]
const AVX2: u8 = 1;
#[cfg(target_arch = "x86_64")]
const AVX512: u8 = 2;

/// [`skin_maps`] from prepared influences, group by group: each group's loop four lanes at a
/// time ([`group_portable`]), eight with [`AVX2`] ([`group_avx2`]) or sixteen with [`AVX512`]
/// ([`group_avx512`]).
#[inline(always)]
fn skin_prepared<const ACCUMULATE: bool, const SIMD: u8>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    prepared: Prepared<'_>,
    out: &mut [[f32; 3]],
) {
    const _: () = assert!(GROUPS == 4 && entry_words(1) == 3 && entry_words(4) == 7);
    let [g1, g2, g3, g4] = prepared.entries;
    macro_rules! group {
        ($k:literal, $e:literal, $entries:expr) => {{
            #[cfg(target_arch = "x86_64")]
            if SIMD == AVX512 {
                // SAFETY: `AVX512` only from `skin_prepared_avx512`, which the caller chose where
                // the CPU has AVX-512F and AVX2.
                unsafe { group_avx512::<$k, $e, ACCUMULATE>(skin, maps, bounds, $entries, out) };
            } else if SIMD == AVX2 {
                // SAFETY: `AVX2` only from `skin_prepared_avx2`, which the caller chose where the
                // CPU has AVX2.
                unsafe { group_avx2::<$k, $e, ACCUMULATE>(skin, maps, bounds, $entries, out) };
            } else {
                group_portable::<$k, $e, ACCUMULATE>(skin, maps, bounds, $entries, out);
            }
            #[cfg(not(target_arch = "x86_64"))]
            group_portable::<$k, $e, ACCUMULATE>(skin, maps, bounds, $entries, out);
        }};
    }
    group!(1, 3, g1);
    group!(2, 4, g2);
    group!(3, 6, g3);
    group!(4, 7, g4);
    // Then the chunks, the same way.
    let [c1, c2, c3, c4] = prepared.chunks;
    macro_rules! chunks {
        ($k:literal, $chunks:expr) => {
            #[cfg(target_arch = "x86_64")]
            if SIMD == AVX512 {
                // SAFETY: `AVX512` only from `skin_prepared_avx512`, which the caller chose where
                // the CPU has AVX-512F and AVX2.
                unsafe { chunks_avx512::<$k, ACCUMULATE>(skin, maps, bounds, $chunks, out) };
            } else if SIMD == AVX2 {
                // SAFETY: `AVX2` only from `skin_prepared_avx2`, which the caller chose where the
                // CPU has AVX2.
                unsafe { chunks_avx2::<$k, ACCUMULATE>(skin, maps, bounds, $chunks, out) };
            } else {
                chunk_kernel::<$k, ACCUMULATE>(skin, maps, bounds, $chunks, out)
            }
            #[cfg(not(target_arch = "x86_64"))]
            chunk_kernel::<$k, ACCUMULATE>(skin, maps, bounds, $chunks, out);
        };
    }
    chunks!(1, c1);
    chunks!(2, c2);
    chunks!(3, c3);
    chunks!(4, c4);
    // Overwriting, the SIMD kernels store the vertices unclamped and the clamp is one pass over
    // them all after (the same `max` then `min` of the same values, so the same bits): off each
    // vertex's chain. Adding to `out`, each vertex is clamped before it is added.
    #[cfg(target_arch = "x86_64")]
    if !ACCUMULATE && SIMD != PORTABLE {
        // The vertices the kernels write (`v < n`).
        let n = out.len().min(skin.bind.len() / 3);
        // SAFETY: `SIMD != PORTABLE` only from code compiled for AVX2 (or AVX-512), which the
        // caller chose where the CPU has it.
        unsafe { clamp_all(bounds, &mut out[..n]) };
    }
}

/// Every vertex of `out` clamped into `bounds`, `max` with the low bound then `min` with the
/// high one, lane by lane as [`moved`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn clamp_all((lo, hi): ([f32; 3], [f32; 3]), out: &mut [[f32; 3]]) {
    // Eight vertices a block (24 floats, three registers), the axes' pattern repeating every
    // three lanes; the rest one by one.
    use core::arch::x86_64::*;
    let lo24: [f32; 24] = core::array::from_fn(|i| lo[i % 3]);
    let hi24: [f32; 24] = core::array::from_fn(|i| hi[i % 3]);
    // SAFETY: each load reads eight of the 24 floats of an array, each store writes eight of
    // the block's 24.
    let (lo8, hi8): ([__m256; 3], [__m256; 3]) = unsafe {
        (
            core::array::from_fn(|k| _mm256_loadu_ps(lo24[8 * k..].as_ptr())),
            core::array::from_fn(|k| _mm256_loadu_ps(hi24[8 * k..].as_ptr())),
        )
    };
    let (blocks, rest) = out.as_flattened_mut().as_chunks_mut::<24>();
    for block in blocks {
        for k in 0..3 {
            // SAFETY: as above.
            unsafe {
                let at = block[8 * k..].as_mut_ptr();
                let v = _mm256_min_ps(_mm256_max_ps(_mm256_loadu_ps(at), lo8[k]), hi8[k]);
                _mm256_storeu_ps(at, v);
            }
        }
    }
    // The rest one by one, with the same instructions (`max` returns its second operand, the
    // bound, for a NaN).
    for (i, v) in rest.iter_mut().enumerate() {
        let x = _mm_set_ss(*v);
        *v = _mm_cvtss_f32(_mm_min_ss(_mm_max_ss(x, _mm_set_ss(lo24[i])), _mm_set_ss(hi24[i])));
    }
}

/// [`skin_prepared`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn skin_prepared_avx2<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    prepared: Prepared<'_>,
    out: &mut [[f32; 3]],
) {
    skin_prepared::<ACCUMULATE, AVX2>(skin, maps, bounds, prepared, out)
}

/// [`skin_prepared`] compiled for AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
fn skin_prepared_avx512<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    prepared: Prepared<'_>,
    out: &mut [[f32; 3]],
) {
    skin_prepared::<ACCUMULATE, AVX512>(skin, maps, bounds, prepared, out)
}

/// `maps` as the SIMD kernels read them: offsets past the maps (scratch the caller changed)
/// read no map, clamped to the last one (or to [`NO_MAP`] without maps). Gives the maps and the
/// last offset.
#[cfg(target_arch = "x86_64")]
fn maps_or_none(maps: &[f32]) -> (&[f32], usize) {
    match maps.len().checked_sub(MAP_WORDS) {
        Some(last) => (maps, last),
        None => (&NO_MAP[..], 0),
    }
}

/// The map of no joint.
static NO_MAP: [f32; MAP_WORDS] = [0.0; MAP_WORDS];

/// The map at offset `o` of `maps`, as the portable kernels read it: an offset past the maps
/// (scratch the caller changed) is no map.
#[inline(always)]
fn map_at(maps: &[f32], o: u32) -> &[f32; MAP_WORDS] {
    maps.get(o as usize..)
        .and_then(|m| m.first_chunk::<MAP_WORDS>())
        .unwrap_or(&NO_MAP)
}

/// One group of prepared influences ([`skin_prepared`]): vertices of `K` influences,
/// `E` words each. A vertex past `out` (scratch the caller changed) is the last one.
fn group_portable<const K: usize, const E: usize, const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    entries: &[u32],
    out: &mut [[f32; 3]],
) {
    let (bind, _) = skin.bind.as_slice().as_chunks::<3>();
    let n = out.len().min(bind.len());
    if n == 0 {
        return;
    }
    for e in entries.as_chunks::<E>().0 {
        let (v, w, o) = entry::<K, E>(e);
        let v = v.min(n - 1);
        let q = moved::<K>(bind[v].map(|c| c.to_native()), w, o.map(|o| map_at(maps, o)), bounds);
        for a in 0..3 {
            out[v][a] = if ACCUMULATE { out[v][a] + q[a] } else { q[a] };
        }
    }
}

/// The first `n` vertices of [`skin_maps`], vertex `v`'s count, four weights and map offsets
/// from `influences(v)`, in turn ([`moved`]).
#[inline(always)]
fn skin_portable<const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    n: usize,
    mut influences: impl FnMut(usize) -> (usize, [f32; 4], [u32; 4]),
    out: &mut [[f32; 3]],
) {
    let (bind, _) = skin.bind.as_slice().as_chunks::<3>();
    let n = n.min(out.len()).min(bind.len());
    let (out, bind) = (&mut out[..n], &bind[..n]);
    for v in 0..n {
        let (k, w, o) = influences(v);
        let (c, m) = (bind[v].map(|c| c.to_native()), o.map(|o| map_at(maps, o)));
        let q = match k {
            1 => moved::<1>(c, w, m, bounds),
            2 => moved::<2>(c, w, m, bounds),
            3 => moved::<3>(c, w, m, bounds),
            _ => moved::<4>(c, w, m, bounds),
        };
        for a in 0..3 {
            out[v][a] = if ACCUMULATE { out[v][a] + q[a] } else { q[a] };
        }
    }
}

/// [`group_portable`] with AVX2: [`moved`]'s operations eight lanes at a time (`base | col_0`
/// and `col_1 | col_2`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn group_avx2<const K: usize, const E: usize, const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    entries: &[u32],
    out: &mut [[f32; 3]],
) {
    use core::arch::x86_64::*;
    let (spread01, spread23) = (
        _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1),
        _mm256_setr_epi32(2, 2, 2, 2, 3, 3, 3, 3),
    );
    group_x86::<K, E, ACCUMULATE>(skin, maps, bounds, entries, out, |e, m, c| {
        let c = _mm256_castps128_ps256(c);
        let (c01, c23) = (
            _mm256_permutevar8x32_ps(c, spread01),
            _mm256_permutevar8x32_ps(c, spread23),
        );
        // SAFETY: each `m[i]` starts MAP_WORDS = 16 floats (`group_x86`); the loads read 0-7
        // and 8-15.
        let (sum01, sum23) = unsafe {
            // Each weight broadcast straight from the entry (a load, no shuffle).
            let w: [__m256; 4] =
                core::array::from_fn(|i| _mm256_broadcast_ss(&*e.as_ptr().add(1 + i.min(K - 1)).cast::<f32>()));
            let term = |i: usize, half: usize| _mm256_mul_ps(_mm256_loadu_ps(m[i].add(8 * half)), w[i]);
            // In pairs, as `moved`: half the latency of one chain.
            let half = |h: usize| match K {
                1 => term(0, h),
                2 => _mm256_add_ps(term(0, h), term(1, h)),
                3 => _mm256_add_ps(_mm256_add_ps(term(0, h), term(1, h)), term(2, h)),
                _ => _mm256_add_ps(
                    _mm256_add_ps(term(0, h), term(1, h)),
                    _mm256_add_ps(term(2, h), term(3, h)),
                ),
            };
            (half(0), half(1))
        };
        _mm256_add_ps(_mm256_mul_ps(sum01, c01), _mm256_mul_ps(sum23, c23))
    })
}

/// [`group_avx2`] with AVX-512: a map's 16 lanes (`base | col_0 | col_1 | col_2`) in one
/// register, so a term is one multiply where AVX2 takes two. The same operations lane by lane
/// (lanes `l` and `8 + l` of `sum * c` added as AVX2 adds `sum01 * c01` and `sum23 * c23`),
/// so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
#[inline]
fn group_avx512<const K: usize, const E: usize, const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    entries: &[u32],
    out: &mut [[f32; 3]],
) {
    use core::arch::x86_64::*;
    let spread = _mm512_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3);
    group_x86::<K, E, ACCUMULATE>(skin, maps, bounds, entries, out, |e, m, c| {
        let c = _mm512_permutexvar_ps(spread, _mm512_castps128_ps512(c));
        // SAFETY: each `m[i]` starts MAP_WORDS = 16 floats (`group_x86`); influence `i < K`'s
        // weight is word `1 + i` of the entry's `E = entry_words(K)` (only the terms `i < K` run).
        let sum = unsafe {
            macro_rules! term {
                ($i:literal) => {
                    _mm512_mul_ps(
                        broadcast_512::<{ 1 + $i }>(e.as_ptr()),
                        _mm512_loadu_ps(m[$i]),
                    )
                };
            }
            match K {
                1 => term!(0),
                2 => _mm512_add_ps(term!(0), term!(1)),
                3 => _mm512_add_ps(_mm512_add_ps(term!(0), term!(1)), term!(2)),
                _ => _mm512_add_ps(_mm512_add_ps(term!(0), term!(1)), _mm512_add_ps(term!(2), term!(3))),
            }
        };
        let p = _mm512_mul_ps(sum, c);
        let high = _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(p)));
        _mm256_add_ps(_mm512_castps512_ps256(p), high)
    })
}

/// Word `I` of entry `e` (an `f32`) in every lane: one `vbroadcastss` from memory. Written out
/// because LLVM merges the loads of neighbouring weights into one and then shuffles them apart,
/// two more instructions a pair on each vertex's way.
///
/// # Safety
/// Word `I` of `e` is readable; the CPU has AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn broadcast_512<const I: usize>(e: *const u32) -> core::arch::x86_64::__m512 {
    let w;
    // SAFETY: the caller's: word `I` of `e`, and AVX-512F.
    unsafe {
        core::arch::asm!(
            "vbroadcastss {w}, dword ptr [{e} + {at}]",
            w = lateout(zmm_reg) w,
            e = in(reg) e,
            at = const 4 * I,
            options(pure, readonly, nostack, preserves_flags)
        );
    }
    w
}

/// The loop [`group_avx2`] and [`group_avx512`] share: for each entry, its vertex's bind
/// coordinates as `[65535, c_0, c_1, c_2]` and its maps (16 floats each) given to `lanes`,
/// which gives lanes `0..8` of [`moved`]'s `sum * [65535, c_0, c_1, c_2]` plus lanes `8..16`;
/// then lanes `a` and `4 + a` added, clamped when adding to `out` (when overwriting it, that is
/// left to [`clamp_all`]), and stored.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn group_x86<const K: usize, const E: usize, const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    (lo, hi): ([f32; 3], [f32; 3]),
    entries: &[u32],
    out: &mut [[f32; 3]],
    mut lanes: impl FnMut(&[u32; E], [*const f32; 4], core::arch::x86_64::__m128) -> core::arch::x86_64::__m256,
) {
    use core::arch::x86_64::*;
    let lo = _mm_setr_ps(lo[0], lo[1], lo[2], 0.0);
    let hi = _mm_setr_ps(hi[0], hi[1], hi[2], 0.0);
    let (maps, last) = maps_or_none(maps);
    let (bind, _) = skin.bind.as_slice().as_chunks::<3>();
    let n = out.len().min(bind.len());
    if n == 0 {
        return;
    }
    let at = out.as_mut_ptr().cast::<f32>();
    // In `u32` (offsets are u16s, and a map past `u32::MAX` floats is never reached), so that
    // the clamp is a compare and a move, with no widening after.
    let last = last.min(u32::MAX as usize) as u32;
    // SAFETY: `o.min(last) + MAP_WORDS <= maps.len()`: the map's 16 floats are in `maps`.
    let map = |o: u32| -> *const f32 { unsafe { maps.as_ptr().add(o.min(last) as usize) } };
    let one = _mm_setr_epi32(65535, 0, 0, 0);
    for e in entries.as_chunks::<E>().0 {
        let (v, _, o) = entry::<K, E>(e);
        // The three u16s as `[65535, c_0, c_1, c_2]`: the eight bytes that end with them read at
        // once (the first u16 is the vertex before's, or-ed with 65535: 65535), but at the first
        // vertex and past the last (scratch the caller changed: the last vertex). The loads go
        // from the entry's vertex straight: the bounds are a branch, off the chain.
        let (v, c) = if v.wrapping_sub(1) < n - 1 {
            // SAFETY: `1 <= v < n <= bind.len()`: the eight bytes from vertex v - 1's last u16
            // are vertex v - 1's and v's.
            let c = unsafe {
                let at = bind.as_ptr().cast::<u16>().add(3 * v - 1);
                _mm_cvtepu16_epi32(_mm_loadl_epi64(at.cast::<__m128i>()))
            };
            (v, _mm_or_si128(c, one))
        } else {
            let v = v.min(n - 1);
            let c = bind[v].map(|c| c.to_native() as i32);
            (v, _mm_setr_epi32(65535, c[0], c[1], c[2]))
        };
        let c = _mm_cvtepi32_ps(c);
        let p = lanes(e, core::array::from_fn(|i| map(o[i])), c);
        let p = _mm_add_ps(_mm256_castps256_ps128(p), _mm256_extractf128_ps::<1>(p));
        // The fourth lane is 0.
        // SAFETY: `v < n <= out.len()`: vertex v's three floats are in `out`.
        unsafe { store_vertex::<ACCUMULATE>(at.add(3 * v), p, (lo, hi)) };
    }
}

/// Stores `q`'s first three lanes at `o` (a vertex of the output): clamped into `(lo, hi)`
/// (`max` then `min`, as `moved`) and added to what is there when `ACCUMULATE` (overwriting,
/// the clamp is left to [`clamp_all`]). Eight bytes and four: the groups' and the chunks'
/// vertices are not in order, so no store reaches past the vertex.
///
/// # Safety
/// `o` points to three `f32`s.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn store_vertex<const ACCUMULATE: bool>(
    o: *mut f32,
    q: core::arch::x86_64::__m128,
    (lo, hi): (core::arch::x86_64::__m128, core::arch::x86_64::__m128),
) {
    use core::arch::x86_64::*;
    // SAFETY: the caller's: three floats at `o`.
    unsafe {
        let q = if ACCUMULATE {
            let q = _mm_min_ps(_mm_max_ps(q, lo), hi);
            let xy = _mm_castpd_ps(_mm_load_sd(o.cast::<f64>()));
            _mm_add_ps(_mm_movelh_ps(xy, _mm_load_ss(o.add(2))), q)
        } else {
            q
        };
        _mm_store_sd(o.cast::<f64>(), _mm_castps_pd(q));
        _mm_store_ss(o.add(2), _mm_movehl_ps(q, q));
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
            map[a] = (p[a] + f[0] * d[0] + f[1] * d[1] + f[2] * d[2]) * UNIT_SQUARED;
            for i in 0..3 {
                map[4 * (i + 1) + a] = f[3 + i] * d[i] * UNIT_SQUARED;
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
            map[a] = weight * base * UNIT_SQUARED;
            for i in 0..3 {
                map[4 * (i + 1) + a] = map[4 * (i + 1) + a] * (weight * extent[i]) * UNIT_SQUARED;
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

#[cfg(all(test, feature = "std"))]
pub(crate) mod tests {
    use super::*;
    use surfpack_formats::ArchivedPositionEncoding;

    /// The bytes of formats/tests/data/skinned.pack, aligned for `Pack::from_bytes`.
    pub(crate) fn skinned_fixture() -> surfpack_formats::write::AlignedBytes {
        let bytes = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../formats/tests/data/skinned.pack"
        ))
        .unwrap();
        surfpack_formats::write::aligned_copy(&bytes)
    }

    /// Arbitrary maps for `skin`'s joints: each joint's four reference points moved apart.
    pub(crate) fn arbitrary_maps(skin: &ArchivedSkin) -> std::vec::Vec<f32> {
        let joints = skin.joint_count.to_native() as usize;
        let mut maps: std::vec::Vec<f32> = (0..joints * MAP_WORDS)
            .map(|i| ((i * 7919) % 211) as f32 * 0.01 - 1.0)
            .collect();
        points_to_maps(skin, &mut maps);
        maps
    }

    /// Arbitrary whole u16 weights of vertex `v`'s first `k` influences (0 past them).
    pub(crate) fn arbitrary_weights(k: usize, v: usize) -> [f32; 4] {
        core::array::from_fn(|i| {
            if i < k {
                (1 + (v * 31 + i * 17) % 40000) as f32
            } else {
                0.0
            }
        })
    }

    /// Each group's kernel, for one to four influences (the fixture's vertices take one or two):
    /// every vertex given `K` influences of arbitrary weights and joints, the AVX2 and AVX-512
    /// kernels (where the CPU has them), the portable one and the per-vertex path give the same
    /// bits (the SIMD kernels overwriting, so with `clamp_all` after them, as `skin_prepared` runs
    /// them).
    #[test]
    fn every_group_kernel_gives_the_portable_bits() {
        let bytes = skinned_fixture();
        let pack = crate::Pack::from_bytes(&bytes).unwrap();
        let skin = pack.archive().skin.as_ref().expect("skinned.pack has a skin");
        let joints = skin.joint_count.to_native() as usize;
        let n = pack.vertex_count();
        let maps = arbitrary_maps(skin);
        let bounds = ([-1e3f32; 3], [1e3f32; 3]);
        let influences = |k: usize, v: usize| -> ([f32; 4], [u32; 4]) {
            let w = arbitrary_weights(k, v);
            let o = core::array::from_fn(|i| {
                if i < k {
                    (MAP_WORDS * ((v + 5 * i) % joints)) as u32
                } else {
                    0
                }
            });
            (w, o)
        };
        fn run<const K: usize, const E: usize>(
            skin: &ArchivedSkin,
            maps: &[f32],
            bounds: ([f32; 3], [f32; 3]),
            n: usize,
            influences: impl Fn(usize, usize) -> ([f32; 4], [u32; 4]),
        ) {
            assert_eq!(E, entry_words(K));
            let mut entries = std::vec::Vec::new();
            for v in 0..n {
                let (w, o) = influences(K, v);
                entries.push(v as u32);
                entries.extend(w[..K].iter().map(|w| w.to_bits()));
                entries.extend(
                    (0..K.div_ceil(2))
                        .map(|i| o[2 * i] | o.get(2 * i + 1).filter(|_| 2 * i + 1 < K).map_or(0, |o| o << 16)),
                );
            }
            let bits = |o: &[[f32; 3]]| o.iter().flatten().map(|v| v.to_bits()).collect::<std::vec::Vec<_>>();
            let mut portable = std::vec![[0.0f32; 3]; n];
            group_portable::<K, E, false>(skin, maps, bounds, &entries, &mut portable);
            let mut each = std::vec![[0.0f32; 3]; n];
            skin_portable::<false>(
                skin,
                maps,
                bounds,
                n,
                |v| {
                    let (w, o) = influences(K, v);
                    (K, w, o)
                },
                &mut each,
            );
            assert_eq!(bits(&portable), bits(&each), "{K} influences: grouped and per vertex");
            assert!(
                portable.iter().flatten().any(|&x| x != 0.0),
                "{K} influences: nothing written"
            );
            #[cfg(target_arch = "x86_64")]
            if crate::decode::has_avx2() {
                let mut avx2 = std::vec![[0.0f32; 3]; n];
                // SAFETY: the CPU has AVX2 (checked just above).
                unsafe {
                    group_avx2::<K, E, false>(skin, maps, bounds, &entries, &mut avx2);
                    clamp_all(bounds, &mut avx2);
                }
                assert_eq!(bits(&avx2), bits(&portable), "{K} influences: AVX2");
            }
            #[cfg(target_arch = "x86_64")]
            if crate::decode::has_avx512() {
                let mut avx512 = std::vec![[0.0f32; 3]; n];
                // SAFETY: the CPU has AVX-512F and AVX2 (checked just above).
                unsafe {
                    group_avx512::<K, E, false>(skin, maps, bounds, &entries, &mut avx512);
                    clamp_all(bounds, &mut avx512);
                }
                assert_eq!(bits(&avx512), bits(&portable), "{K} influences: AVX-512");
            } else {
                std::println!("skipped: AVX-512 kernel (the CPU has no AVX-512F)");
            }
        }
        run::<1, 3>(skin, &maps, bounds, n, influences);
        run::<2, 4>(skin, &maps, bounds, n, influences);
        run::<3, 6>(skin, &maps, bounds, n, influences);
        run::<4, 7>(skin, &maps, bounds, n, influences);
    }

    #[test]
    fn the_dispatched_skinning_gives_the_portable_bits_prepared_or_not() {
        let bytes = skinned_fixture();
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
            let mut maps = points.clone();
            points_to_maps(skin, &mut maps);
            let start = std::vec![[0.5f32; 3]; n];
            let (mut out_a, mut out_b) = (start.clone(), start.clone());
            // With room for prepared influences (the AVX2 path where the CPU has it), and
            // without (the portable path).
            let mut spare = std::vec![0u32; prepared_len(skin, n)];
            if accumulate {
                skin_maps::<true>(skin, clip, 0.7, &maps, &mut spare, &mut out_a);
                skin_maps::<true>(skin, clip, 0.7, &maps, &mut [], &mut out_b);
            } else {
                skin_maps::<false>(skin, clip, 0.7, &maps, &mut spare, &mut out_a);
                skin_maps::<false>(skin, clip, 0.7, &maps, &mut [], &mut out_b);
            }
            let bits = |o: &[[f32; 3]]| o.iter().flatten().map(|v| v.to_bits()).collect::<std::vec::Vec<_>>();
            // A spare a word too small for the chunks (and the table they are planned in): the
            // influences in entries alone. A word too small for those: marked so (the counts not
            // passed over again). The per-vertex path's bits either way, on the first frame and
            // the next.
            let entries_len = Layout::entries_only(skin, n).words();
            assert!(entries_len < prepared_len(skin, n) - 1);
            for (len, tag) in [(prepared_len(skin, n) - 1, PREPARED), (entries_len - 1, NO_ROOM)] {
                let mut small = std::vec![0u32; len];
                for _ in 0..2 {
                    let mut out_d = start.clone();
                    if accumulate {
                        skin_maps::<true>(skin, clip, 0.7, &maps, &mut small, &mut out_d);
                    } else {
                        skin_maps::<false>(skin, clip, 0.7, &maps, &mut small, &mut out_d);
                    }
                    assert_eq!(small[0], tag);
                    assert_eq!(bits(&out_d), bits(&out_b), "accumulate {accumulate}, {len} words");
                }
                if tag == PREPARED {
                    assert!(prepared(&small).chunks.iter().all(|c| c.is_empty()), "no chunks");
                }
            }
            // And from the prepared influences, four lanes at a time.
            let mut out_c = start.clone();
            let prepared = prepared(&spare);
            // Every vertex in one entry or chunk lane; the fixture's vertices that take joint 0
            // alone, both or joint 1 alone (48, 22 and 50) in whole chunks (3, 1 and 3) and
            // entries (6 of two joints, 2 of one).
            let entries: std::vec::Vec<usize> = (0..GROUPS)
                .map(|g| prepared.entries[g].len() / entry_words(g + 1))
                .collect();
            let chunks: std::vec::Vec<usize> = (0..GROUPS)
                .map(|g| prepared.chunks[g].len() / chunk_words(g + 1))
                .collect();
            assert_eq!(
                entries.iter().sum::<usize>() + chunks::LANES * chunks.iter().sum::<usize>(),
                n
            );
            if chunks_pay() {
                assert_eq!((&entries[..2], &chunks[..2]), (&[2, 6][..], &[6, 1][..]));
            } else {
                std::println!("skipped: chunks (the CPU has no AVX2, so none are planned)");
                assert_eq!((&entries[..2], &chunks[..2]), (&[98, 22][..], &[0, 0][..]));
            }
            let bounds = bounds(clip, 0.7);
            if accumulate {
                skin_prepared::<true, PORTABLE>(skin, &maps, bounds, prepared, &mut out_c);
            } else {
                skin_prepared::<false, PORTABLE>(skin, &maps, bounds, prepared, &mut out_c);
            }
            assert_eq!(bits(&out_a), bits(&out_b), "accumulate {accumulate}");
            assert_eq!(
                bits(&out_a),
                bits(&out_c),
                "accumulate {accumulate}, prepared, portable"
            );
            assert!(out_a != start, "accumulate {accumulate}: nothing written");
            assert!(out_a.iter().flatten().all(|v| v.is_finite()));
        }
    }
}
