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

/// Vertices of a chunk: vertices that take the same joints in the same order, skinned side by
/// side ([`chunk_kernel`]), each lane one vertex.
const LANES: usize = 16;

/// Words of a chunk of vertices of `k` influences: the joints' `k` map offsets (four words,
/// those past `k` 0), the [`LANES`] vertices, their weights (`f32`, influence by influence)
/// and their bind coordinates (`u16`, two a word: the x of every vertex, then y, then z). At
/// most seven words a vertex, as a vertex's own entry ([`entry_words`]).
const fn chunk_words(k: usize) -> usize {
    4 + LANES + k * LANES + 3 * LANES / 2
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

/// Whether chunks are planned: where their kernel is [`chunks_avx512`] (half the time of the
/// vertices one by one on the bench's walk) or [`chunks_avx2`] (three quarters of it;
/// docs/BENCHMARKS.md). Compiled for baseline x86-64, [`chunk_kernel`] took twice their time:
/// it is there to read any prepared scratch (the caller's), not for speed.
fn chunks_pay() -> bool {
    #[cfg(target_arch = "x86_64")]
    return crate::decode::has_avx2();
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Words a joint set of the table [`plan`] keeps while it prepares: its key (two words of map
/// offsets and the count), its vertices, its first chunk and the vertices placed so far.
const SET_WORDS: usize = 8;

/// The joint sets' table for `n` vertices: a power of two of [`SET_WORDS`]-word sets, at least
/// twice as many as `n / 16` (more distinct sets than that leave few whole chunks).
fn table_sets(n: usize) -> usize {
    (n / 8).max(16).next_power_of_two()
}

/// The influences of `n` vertices, `(count, map offsets)`, as a set's key.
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
        if set[2] == 0 {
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

/// The layout of `skin`'s `n` vertices in `spare`: the vertices of each joint set (the same
/// joints in the same order) in whole chunks, the rest in entries of their own. Counts the
/// sets in a table at the end of `spare`, where it stays for [`prepare`]; `None` (entries
/// only) when the table or the layout with it does not fit.
fn plan(skin: &ArchivedSkin, joints: usize, n: usize, spare: &mut [u32]) -> Option<Layout> {
    let sets = table_sets(n);
    let at = spare.len().checked_sub(SET_WORDS * sets)?;
    let table = &mut spare[at..];
    table.fill(0);
    let mut influences = Influences::new(skin, joints);
    for v in 0..n {
        let (k, _, o) = influences.next(v);
        let s = find_set(table, sets, set_key(k, o))?;
        table[SET_WORDS * s + 3] += 1;
    }
    // Each set's whole chunks after those of the sets before it of its count; its other
    // vertices in entries.
    let mut layout = Layout {
        entries: [0; GROUPS],
        chunks: [0; GROUPS],
    };
    for set in table.chunks_exact_mut(SET_WORDS) {
        let (k, size) = (set[2] as usize, set[3] as usize);
        if k == 0 {
            continue;
        }
        set[4] = layout.chunks[k - 1] as u32;
        set[5] = 0;
        layout.chunks[k - 1] += size / LANES;
        layout.entries[k - 1] += size % LANES;
    }
    (layout.words() <= at).then_some(layout)
}

/// The scratch words `skin`'s prepared influences take for its `n` vertices (with room for
/// the table as they are prepared).
#[cfg(test)]
pub(crate) fn prepared_len(skin: &ArchivedSkin, n: usize) -> usize {
    let joints = skin.joint_count.to_native() as usize;
    let mut spare = std::vec![0u32; 9 * n + SET_WORDS * table_sets(n)];
    let layout = plan(skin, joints, n, &mut spare).expect("room for the plan");
    layout.words() + SET_WORDS * table_sets(n)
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
/// [`LANES`], skinned side by side ([`chunk_kernel`]), the others grouped by how many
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
        let table = spare.len() - SET_WORDS * table_sets(n).min(spare.len() / SET_WORDS);
        match chunks_pay().then(|| plan(skin, joints, n, spare)).flatten() {
            Some(layout) => {
                let (spare, table) = spare.split_at_mut(table);
                prepare(skin, joints, layout, spare, Some(table));
            }
            None => {
                let layout = Layout::entries_only(skin, n);
                if spare.len() >= layout.words() {
                    prepare(skin, joints, layout, spare, None);
                } else {
                    spare[0] = NO_ROOM;
                }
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
/// chunks have room (`table`, the plan's sets), else in an entry of its own in its count's group.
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
    let sets = table.as_ref().map_or(0, |t| t.len() / SET_WORDS);
    let mut influences = Influences::new(skin, joints);
    for (v, coordinates) in bind.iter().enumerate() {
        let (k, w, o) = influences.next(v);
        // The set's next lane, while its whole chunks have room.
        let lane = table.as_deref_mut().and_then(|table| {
            let s = find_set(table, sets, set_key(k, o))?;
            let set = &mut table[SET_WORDS * s..SET_WORDS * (s + 1)];
            let placed = set[5] as usize;
            (placed < set[3] as usize / LANES * LANES).then(|| {
                set[5] += 1;
                (set[4] as usize + placed / LANES, placed % LANES)
            })
        });
        match lane {
            Some((c, l)) => {
                let chunk = &mut words[chunks_at[k - 1] + c * chunk_words(k)..][..chunk_words(k)];
                chunk[..k].copy_from_slice(&o[..k]);
                chunk[4 + l] = v as u32;
                for i in 0..k {
                    chunk[4 + LANES + i * LANES + l] = w[i].to_bits();
                }
                for (a, &c) in coordinates.iter().enumerate() {
                    let i = a * LANES + l;
                    chunk[4 + LANES + k * LANES + i / 2] |= (c.to_native() as u32) << (16 * (i % 2));
                }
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
    // The chunks, clamped on the way where no pass clamps after (below).
    let clamp = ACCUMULATE || SIMD == PORTABLE;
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
            } else if clamp {
                chunk_kernel::<$k, ACCUMULATE, true>(skin, maps, bounds, $chunks, out)
            } else {
                chunk_kernel::<$k, ACCUMULATE, false>(skin, maps, bounds, $chunks, out)
            }
            #[cfg(not(target_arch = "x86_64"))]
            if clamp {
                chunk_kernel::<$k, ACCUMULATE, true>(skin, maps, bounds, $chunks, out)
            } else {
                chunk_kernel::<$k, ACCUMULATE, false>(skin, maps, bounds, $chunks, out)
            }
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

/// The chunks of vertices of `K` influences ([`chunk_words`]), [`LANES`] vertices side by
/// side: [`moved`]'s operations in its order, lane by lane, so the same bits. The joints' map
/// elements are the same in every lane (one broadcast each), so a chunk takes about a third of
/// the instructions of its vertices one by one. `CLAMP`: each vertex clamped before it is
/// stored (or added); otherwise left to [`clamp_all`]. A vertex or map past `out` or `maps`
/// (scratch the caller changed) is the last vertex, or no map.
#[inline(always)]
fn chunk_kernel<const K: usize, const ACCUMULATE: bool, const CLAMP: bool>(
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
    let none = [0.0f32; MAP_WORDS];
    let map = |o: u32| -> &[f32; MAP_WORDS] {
        maps.get(o as usize..)
            .and_then(|m| m.first_chunk::<MAP_WORDS>())
            .unwrap_or(&none)
    };
    let (lo, hi) = (Vec4::new(lo[0], lo[1], lo[2], 0.0), Vec4::new(hi[0], hi[1], hi[2], 0.0));
    for chunk in chunks.chunks_exact(chunk_words(K)) {
        let m: [&[f32; MAP_WORDS]; K] = core::array::from_fn(|i| map(chunk[i]));
        let (vertices, rest) = chunk[4..].split_at(LANES);
        let (weights, bind) = rest.split_at(K * LANES);
        let w: [&[u32; LANES]; K] =
            core::array::from_fn(|i| weights[i * LANES..].first_chunk().expect("a chunk's weights"));
        // SAFETY: u16 has half u32's alignment and every bit pattern is valid; the crate builds
        // for little-endian targets only, so u16 `i` is the half `i % 2` of word `i / 2`.
        let bind: &[u16] = unsafe { core::slice::from_raw_parts(bind.as_ptr().cast::<u16>(), 2 * bind.len()) };
        let c: [&[u16; LANES]; 3] = core::array::from_fn(|a| bind[a * LANES..].first_chunk().expect("a chunk's bind"));
        // Lane by lane, a loop the compiler runs a register of lanes at a time.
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
            let q = if CLAMP { q.max(lo).min(hi) } else { q };
            let o = &mut out[v];
            *o = if ACCUMULATE {
                [o[0] + q.x, o[1] + q.y, o[2] + q.z]
            } else {
                [q.x, q.y, q.z]
            };
        }
    }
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
#[cfg(target_arch = "x86_64")]
static NO_MAP: [f32; MAP_WORDS] = [0.0; MAP_WORDS];

/// Axis `$a` of a chunk's vertices, a register of lanes (the chunk kernels' one formula, as
/// [`chunk_kernel`]): the `$k` weighted maps' components summed in `moved`'s pairs
/// (`chunk_sum!`), then `(base 65535 + col_1 c_1) + (col_0 c_0 + col_2 c_2)`. `$mul`, `$add`
/// and `$set1` are the register width's multiply, add and broadcast; `$m` the joints' maps, `$w`
/// their weights, `$c` the bind coordinates, `$unit` 65535 in every lane. (Macros, not
/// closures: closures are not compiled for the kernels' target features.)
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
fn chunks_avx512<const K: usize, const ACCUMULATE: bool>(
    skin: &ArchivedSkin,
    maps: &[f32],
    bounds: ([f32; 3], [f32; 3]),
    chunks: &[u32],
    out: &mut [[f32; 3]],
) {
    use core::arch::x86_64::*;
    let unit = _mm512_set1_ps(65535.0);
    chunks_x86::<K, ACCUMULATE>(skin, maps, bounds, chunks, out, |e, m| {
        let mut p = [zero_512(); 3];
        // SAFETY: the chunk's `chunk_words(K)` words from `e` hold its weights (16 a joint from
        // word 20) and its bind coordinates (48 u16s after); each `m[i < K]` starts a map.
        unsafe {
            let mut w = [zero_512(); 4];
            for (i, w) in w.iter_mut().enumerate().take(K) {
                *w = _mm512_loadu_ps(e.add(4 + LANES + i * LANES).cast());
            }
            let bind = e.add(4 + LANES + K * LANES).cast::<u16>();
            let mut c = [zero_512(); 3];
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
fn chunks_avx2<const K: usize, const ACCUMULATE: bool>(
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
                    *w = _mm256_loadu_ps(e.add(4 + LANES + i * LANES + 8 * half).cast());
                }
                let bind = e.add(4 + LANES + K * LANES).cast::<u16>();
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
/// [`clamp_all`]), eight bytes and four: the chunk's vertices are not in order, so no store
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
        for (l, &q) in vertex.iter().enumerate() {
            // SAFETY: `out` has `n >= 1` vertices from `at`.
            unsafe { store_vertex::<ACCUMULATE>(at, n, chunk[4 + l], q, (lo, hi)) };
        }
    }
}

/// Stores `q`'s first three lanes as vertex `v` (the last of `n` if past them) of the output
/// at `at`: clamped into `(lo, hi)` (`max` then `min`) and added to what is there when
/// `ACCUMULATE`. Eight bytes and four, so that no store reaches past the vertex.
///
/// # Safety
/// `at` points to `n >= 1` vertices of three `f32`s.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn store_vertex<const ACCUMULATE: bool>(
    at: *mut f32,
    n: usize,
    v: u32,
    q: core::arch::x86_64::__m128,
    (lo, hi): (core::arch::x86_64::__m128, core::arch::x86_64::__m128),
) {
    use core::arch::x86_64::*;
    let v = (v as usize).min(n - 1);
    // SAFETY: `v < n`: vertex v's three floats are at `at + 3 v` (the caller's).
    unsafe {
        let o = at.add(3 * v);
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

/// A zeroed AVX-512 register's value (for arrays filled after).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn zero_512() -> core::arch::x86_64::__m512 {
    // SAFETY: an all-zero bit pattern is a valid `__m512`.
    unsafe { core::mem::zeroed() }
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
    let none = [0.0f32; MAP_WORDS];
    let (bind, _) = skin.bind.as_slice().as_chunks::<3>();
    let n = out.len().min(bind.len());
    if n == 0 {
        return;
    }
    let map = |o: u32| -> &[f32; MAP_WORDS] {
        maps.get(o as usize..)
            .and_then(|m| m.first_chunk::<MAP_WORDS>())
            .unwrap_or(&none)
    };
    for e in entries.as_chunks::<E>().0 {
        let (v, w, o) = entry::<K, E>(e);
        let v = v.min(n - 1);
        let q = moved::<K>(bind[v].map(|c| c.to_native()), w, o.map(map), bounds);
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
    let none = [0.0f32; MAP_WORDS];
    let (bind, _) = skin.bind.as_slice().as_chunks::<3>();
    let n = n.min(out.len()).min(bind.len());
    let (out, bind) = (&mut out[..n], &bind[..n]);
    // A map past `maps` (scratch the caller changed) is none.
    let map = |o: u32| -> &[f32; MAP_WORDS] {
        maps.get(o as usize..)
            .and_then(|m| m.first_chunk::<MAP_WORDS>())
            .unwrap_or(&none)
    };
    for v in 0..n {
        let (k, w, o) = influences(v);
        let (c, m) = (bind[v].map(|c| c.to_native()), o.map(map));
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
        // `max` then `min`, as `moved`, before the vertex is added to `out` (overwriting, by
        // [`clamp_all`] once every group is done). The fourth lane is 0.
        let q = if ACCUMULATE {
            _mm_min_ps(_mm_max_ps(p, lo), hi)
        } else {
            p
        };
        // SAFETY: `v < n <= out.len()`: vertex v's three floats are in `out`. Eight bytes and
        // four: the groups' vertices are not in order, so no store reaches past the vertex.
        unsafe {
            let o = at.add(3 * v);
            let q = if ACCUMULATE {
                let xy = _mm_castpd_ps(_mm_load_sd(o.cast::<f64>()));
                _mm_add_ps(_mm_movelh_ps(xy, _mm_load_ss(o.add(2))), q)
            } else {
                q
            };
            _mm_store_sd(o.cast::<f64>(), _mm_castps_pd(q));
            _mm_store_ss(o.add(2), _mm_movehl_ps(q, q));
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
        let mut maps: std::vec::Vec<f32> = (0..joints * MAP_WORDS)
            .map(|i| ((i * 7919) % 211) as f32 * 0.01 - 1.0)
            .collect();
        points_to_maps(skin, &mut maps);
        let bounds = ([-1e3f32; 3], [1e3f32; 3]);
        let influences = |k: usize, v: usize| -> ([f32; 4], [u32; 4]) {
            let w = core::array::from_fn(|i| {
                if i < k {
                    (1 + (v * 31 + i * 17) % 40000) as f32
                } else {
                    0.0
                }
            });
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
        let taken = |at: usize| table[SET_WORDS * (at % sets) + 2] != 0;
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
        let mut maps: std::vec::Vec<f32> = (0..joints * MAP_WORDS)
            .map(|i| ((i * 7919) % 211) as f32 * 0.01 - 1.0)
            .collect();
        points_to_maps(skin, &mut maps);
        let bounds = ([-1e3f32, -2.0, -1e3], [1e3f32, 1e3, 3.0]);
        // Vertex `v`'s weights, and its chunk's joints.
        let influences = |k: usize, v: usize| -> ([f32; 4], [u32; 4]) {
            let w = core::array::from_fn(|i| {
                if i < k {
                    (1 + (v * 31 + i * 17) % 40000) as f32
                } else {
                    0.0
                }
            });
            let o = core::array::from_fn(|i| {
                if i < k {
                    (MAP_WORDS * ((v / LANES + 5 * i) % joints)) as u32
                } else {
                    0
                }
            });
            (w, o)
        };
        let bind = skin.bind.as_slice();
        let bits = |o: &[[f32; 3]]| o.iter().flatten().map(|v| v.to_bits()).collect::<std::vec::Vec<_>>();
        for k in 1..=GROUPS {
            // The chunks of every `LANES` vertices in turn, the vertices backwards in each.
            let mut words = std::vec![0u32; n / LANES * chunk_words(k)];
            for (c, chunk) in words.chunks_exact_mut(chunk_words(k)).enumerate() {
                chunk[..k].copy_from_slice(&influences(k, LANES * c).1[..k]);
                for l in 0..LANES {
                    let v = LANES * c + LANES - 1 - l;
                    chunk[4 + l] = v as u32;
                    for i in 0..k {
                        chunk[4 + LANES + i * LANES + l] = influences(k, v).0[i].to_bits();
                    }
                    for a in 0..3 {
                        let i = a * LANES + l;
                        chunk[4 + LANES + k * LANES + i / 2] |= (bind[3 * v + a].to_native() as u32) << (16 * (i % 2));
                    }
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
            assert_eq!(entries.iter().sum::<usize>() + LANES * chunks.iter().sum::<usize>(), n);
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
