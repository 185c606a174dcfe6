//! Compact lists for the topology and the render layout (format version 8), lossless.
//!
//! Indices (triangle corners, the render vertices' position map) are stored in the fewest bytes
//! that hold the list's largest entry, or in none when entry `i` is `i` (a triangle soup's
//! corners). Texture coordinates and colours are stored as a palette of distinct values and an
//! index per render vertex when that is smaller (captured characters are often painted in a
//! handful of flat colours); values are compared bit for bit, so what comes back is what went in.
//!
//! Lists read only in order (the triangles, the palettes' indices; format version 12) may
//! instead be **coded** (`width = 3`, [`CODED`]): each entry is either one of the last
//! [`RECENT`] distinct entries (its place in that most-recently-used list) or its difference
//! from one past the largest entry so far, and those values are rANS-coded with the clips' alphabet
//! ([`crate::coding`]). A mesh's triangles reuse the vertices of the triangles just before, so
//! this takes about a third of two bytes a corner. A coded list is read with
//! [`ArchivedIndexList::iter`]; [`ArchivedIndexList::get`] decodes from the start.
//!
//! Triangle lists may also be **triangle-coded** (`width = 5`, [`TRIANGLES`], "coded by edges";
//! [`IndexList::triangles`]): per triangle an op says which of the last [`EDGES`] directed edges
//! it shares with a recent triangle (then a rotation keeps its corner order, and only its third
//! vertex is coded) or that it shares none (then three vertices), and a vertex is the next new
//! one, one of the last [`VERTICES`], or a difference; ops, rotations and vertices each have
//! their own frequency table. A strip-ordered grid takes about 2.5 bits a triangle. The state is
//! bounded and decoding allocates nothing; a corrupt list decodes to `u32::MAX` entries.
//!
//! In the owned types the fields stay plain vectors; [`Compact`] and [`Paletted`] are the rkyv
//! wrappers that archive them compactly, and deserialize them back to the same vectors.

#[cfg(not(feature = "alloc"))]
use crate::absent::Vec;
#[cfg(feature = "alloc")]
use alloc::vec::Vec;
use rkyv::with::ArchiveWith;
use rkyv::{Archive, Place};

/// The width of a coded list (see the module docs).
pub const CODED: u8 = 3;
/// Distinct entries a coded list's most-recently-used list holds.
pub const RECENT: usize = 8;
/// The width of a first-use list (format 13; see [`IndexList::random_access`]).
pub const FIRST_USE: u8 = 6;
/// The width of a triangle-coded list ("coded by edges", see [`IndexList::triangles`]).
pub const TRIANGLES: u8 = 5;
/// Directed edges a triangle-coded list's edge FIFO holds.
pub const EDGES: usize = 15;
/// Vertices a triangle-coded list's vertex FIFO holds.
pub const VERTICES: usize = 12;
/// The op of a triangle that shares no edge of the edge FIFO (ops below it are FIFO slots).
const NO_EDGE: u32 = EDGES as u32;
/// The kinds of values of a triangle-coded list, each with its own frequency table, in the
/// order the tables are stored.
const OP: u8 = 0;
const ROTATION: u8 = 1;
const VERTEX: u8 = 2;
const KINDS: usize = 3;

/// Unsigned integers in `width` bytes each (little-endian), or none when entry `i` is `i`, or
/// coded ([`CODED`]).
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(rkyv::Serialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct IndexList {
    /// Bytes per entry: 0 (entry `i` is `i`), 1, 2 or 4; or [`CODED`] or [`FIRST_USE`].
    pub width: u8,
    /// Number of entries.
    pub count: u32,
    /// `count * width` bytes; for a coded list its frequencies and rANS words.
    pub bytes: Vec<u8>,
}

/// Distinct values and, per entry, which one it is.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(rkyv::Serialize, Debug, Clone, PartialEq))]
pub struct PaletteList<const N: usize> {
    /// The distinct values (all of them, in order, when the index is the identity).
    pub values: Vec<[f32; N]>,
    /// Per entry, its value's place in `values`.
    pub index: IndexList,
}

#[cfg(feature = "alloc")]
impl IndexList {
    /// The list of `values` in the fewest bytes per entry.
    pub fn new(values: &[u32]) -> Self {
        let count = u32::try_from(values.len()).expect("index lists hold fewer than 2^32 entries");
        if values.iter().enumerate().all(|(i, &v)| v as usize == i) {
            return IndexList {
                width: 0,
                count,
                bytes: Vec::new(),
            };
        }
        let largest = values.iter().copied().max().unwrap_or(0);
        let width: usize = match largest {
            0..=0xff => 1,
            0x100..=0xffff => 2,
            _ => 4,
        };
        let mut bytes = Vec::with_capacity(values.len() * width);
        for v in values {
            bytes.extend_from_slice(&v.to_le_bytes()[..width]);
        }
        IndexList {
            width: width as u8,
            count,
            bytes,
        }
    }
}

#[cfg(feature = "alloc")]
impl IndexList {
    /// The list of `values` for a field read at any place: [`IndexList::new`], or a
    /// **first-use list** ([`FIRST_USE`], format 13) when that is smaller. A first-use list
    /// suits a map whose entries mostly take the next value not taken yet (a render layout's
    /// position map when the vertices are numbered in the order the render vertices first show
    /// them): one bit per entry says whether it does (then its value is the number of such
    /// entries before it, a popcount), and only the other entries are stored, in `w` bytes.
    /// Layout: `w` (1, 2 or 4), then per block of 64 entries a little-endian u64 of those bits
    /// (bit `i % 64` of block `i / 64`), then per block the count of set bits before it (`w`
    /// bytes each), then the other entries in order (`w` bytes each).
    pub fn random_access(values: &[u32]) -> Self {
        let plain = IndexList::new(values);
        if plain.width == 0 {
            return plain;
        }
        let first_use = IndexList::first_use(values);
        if first_use.bytes.len() < plain.bytes.len() {
            first_use
        } else {
            plain
        }
    }

    /// `values` as a first-use list ([`IndexList::random_access`]).
    fn first_use(values: &[u32]) -> Self {
        let blocks = values.len().div_ceil(64);
        let mut bits = alloc::vec![0u64; blocks];
        let mut before = Vec::with_capacity(blocks);
        let mut others = Vec::new();
        let mut taken = 0u32;
        for (i, &v) in values.iter().enumerate() {
            if i % 64 == 0 {
                before.push(taken);
            }
            if v == taken {
                bits[i / 64] |= 1 << (i % 64);
                taken += 1;
            } else {
                others.push(v);
            }
        }
        let largest = others.iter().chain(&before).copied().max().unwrap_or(0);
        let width: usize = match largest {
            0..=0xff => 1,
            0x100..=0xffff => 2,
            _ => 4,
        };
        let mut bytes = Vec::with_capacity(1 + blocks * (8 + width) + others.len() * width);
        bytes.push(width as u8);
        for b in bits {
            bytes.extend_from_slice(&b.to_le_bytes());
        }
        for v in before.iter().chain(&others) {
            bytes.extend_from_slice(&v.to_le_bytes()[..width]);
        }
        IndexList {
            width: FIRST_USE,
            count: values.len() as u32,
            bytes,
        }
    }

    /// The list of `values` for a field read only in order: coded when that is smaller than
    /// [`IndexList::new`]'s fewest bytes (never for the identity, which takes none).
    pub fn sequential(values: &[u32]) -> Self {
        let plain = IndexList::new(values);
        if plain.width == 0 {
            return plain;
        }
        match coded_bytes(values) {
            Some(bytes) if bytes.len() < plain.bytes.len() => IndexList {
                width: CODED,
                count: plain.count,
                bytes,
            },
            _ => plain,
        }
    }
}

#[cfg(feature = "alloc")]
impl IndexList {
    /// The list of triangles `triangles` (corners flattened, read only in order): the smallest
    /// of [`IndexList::sequential`]'s and the triangle-coded one ([`TRIANGLES`]): per
    /// triangle, whether it shares an edge with a recent triangle (and which, and how its
    /// corners turn), and its other vertices as new, recent or a difference (docs/FORMAT.md,
    /// "Triangle-coded IndexList").
    pub fn triangles(triangles: &[[u32; 3]]) -> Self {
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let best = IndexList::sequential(&flat);
        if best.width == 0 {
            return best;
        }
        match triangle_bytes(triangles) {
            Some(bytes) if bytes.len() < best.bytes.len() => IndexList {
                width: TRIANGLES,
                count: best.count,
                bytes,
            },
            _ => best,
        }
    }
}

/// The values of a triangle-coded list's stream for `triangles` and each one's kind ([`OP`],
/// [`ROTATION`], [`VERTEX`]), or `None` when a vertex's difference does not fit the alphabet.
#[cfg(feature = "alloc")]
fn triangle_values(triangles: &[[u32; 3]]) -> Option<(Vec<u32>, Vec<u8>)> {
    let mut state = EdgeState::default();
    let mut values = Vec::with_capacity(2 * triangles.len());
    let mut kinds = Vec::with_capacity(2 * triangles.len());
    for &[a, b, c] in triangles {
        // The corners as (p, q, t) turned by r: r = 0 is (p, q, t), 1 is (q, t, p), 2 is
        // (t, p, q). The most recent shared edge is the likeliest, so the cheapest.
        let shared = [(a, b, c), (c, a, b), (b, c, a)]
            .into_iter()
            .enumerate()
            .filter_map(|(r, (p, q, t))| state.slot_of(p, q).map(|e| (e, r as u32, p, q, t)))
            .min_by_key(|&(e, ..)| e);
        match shared {
            Some((e, r, p, q, t)) => {
                values.extend([e as u32, r]);
                kinds.extend([OP, ROTATION]);
                let z = state.vertex_code(t)?;
                state.take_vertex(z, t);
                values.push(z);
                kinds.push(VERTEX);
                state.after_shared(p, q, t);
            }
            None => {
                values.push(NO_EDGE);
                kinds.push(OP);
                for v in [a, b, c] {
                    let z = state.vertex_code(v)?;
                    state.take_vertex(z, v);
                    values.push(z);
                    kinds.push(VERTEX);
                }
                state.after_unshared(a, b, c);
            }
        }
    }
    Some((values, kinds))
}

/// A frequency table as a list stores it: the number `n` of frequencies, then those of symbols
/// `0..n` (u16, little-endian; the others 0).
#[cfg(feature = "alloc")]
fn push_table(table: &crate::rans::Table, bytes: &mut Vec<u8>) {
    let n = table.frequencies.iter().rposition(|&f| f > 0).map_or(1, |s| s + 1);
    bytes.push(n as u8);
    for f in &table.frequencies[..n] {
        bytes.extend_from_slice(&f.to_le_bytes());
    }
}

/// A triangle-coded list's bytes: the tables of ops, rotations and vertices ([`push_table`]),
/// then the rANS words.
#[cfg(feature = "alloc")]
fn triangle_bytes(triangles: &[[u32; 3]]) -> Option<Vec<u8>> {
    let (values, kinds) = triangle_values(triangles)?;
    let mut counts = [[0u64; crate::coding::SYMBOLS]; KINDS];
    for (&z, &k) in values.iter().zip(&kinds) {
        counts[k as usize][crate::coding::symbol_of(z).0 as usize] += 1;
    }
    let tables = counts.map(|c| crate::rans::Table::from_counts(&c));
    let mut words = Vec::new();
    crate::rans::encode_with_tables(&values, &kinds, &tables, &mut words);
    let mut bytes = Vec::with_capacity(3 * 40 + 2 * words.len());
    for t in &tables {
        push_table(t, &mut bytes);
    }
    for w in words {
        bytes.extend_from_slice(&w.to_le_bytes());
    }
    Some(bytes)
}

/// The state a triangle-coded list's decoder and encoder share: the last [`EDGES`] directed
/// edges a next triangle of the same winding would hold, most recent first; the last
/// [`VERTICES`] vertices coded new or by difference, most recent first; one past the largest
/// entry so far; and the last vertex coded by difference (differences are taken from the one
/// after it: a mesh's rows come back in order).
#[derive(Clone, Copy)]
struct EdgeState {
    edges: [[u32; 2]; EDGES],
    edge_len: usize,
    vertices: [u32; VERTICES],
    vertex_len: usize,
    next_new: u64,
    last: u32,
}

impl Default for EdgeState {
    fn default() -> Self {
        EdgeState {
            edges: [[0; 2]; EDGES],
            edge_len: 0,
            vertices: [0; VERTICES],
            vertex_len: 0,
            next_new: 0,
            last: u32::MAX,
        }
    }
}

impl EdgeState {
    /// The FIFO slot of edge `(p, q)`.
    #[cfg(feature = "alloc")]
    fn slot_of(&self, p: u32, q: u32) -> Option<usize> {
        self.edges[..self.edge_len].iter().position(|&e| e == [p, q])
    }

    /// The value that codes vertex `v` (`None`: a difference the alphabet cannot hold).
    #[cfg(feature = "alloc")]
    fn vertex_code(&self, v: u32) -> Option<u32> {
        if v as u64 == self.next_new {
            return Some(0);
        }
        if let Some(k) = self.vertices[..self.vertex_len].iter().position(|&u| u == v) {
            return Some(1 + k as u32);
        }
        let d = v.wrapping_sub(self.last.wrapping_add(1)) as i32;
        (VERTICES as u32 + 1).checked_add(crate::coding::zigzag(d))
    }

    /// The vertex value `z` codes (`None`: only in a corrupt list).
    fn vertex(&mut self, z: u32) -> Option<u32> {
        let v = match z as usize {
            0 => u32::try_from(self.next_new).ok()?,
            k @ 1..=VERTICES => *self.vertices[..self.vertex_len].get(k - 1)?,
            _ => {
                let d = crate::coding::unzigzag(z - VERTICES as u32 - 1);
                self.last.wrapping_add(1).wrapping_add(d as u32)
            }
        };
        self.take_vertex(z, v);
        Some(v)
    }

    /// Vertex `v`, coded as `z`, is decoded: a new or differenced one joins the vertex FIFO.
    fn take_vertex(&mut self, z: u32, v: u32) {
        if z == 0 || z as usize > VERTICES {
            self.vertices.copy_within(0..VERTICES - 1, 1);
            self.vertices[0] = v;
            self.vertex_len = (self.vertex_len + 1).min(VERTICES);
        }
        if z as usize > VERTICES {
            self.last = v;
        }
        self.next_new = self.next_new.max(v as u64 + 1);
    }

    fn push_edge(&mut self, p: u32, q: u32) {
        self.edges.copy_within(0..EDGES - 1, 1);
        self.edges[0] = [p, q];
        self.edge_len = (self.edge_len + 1).min(EDGES);
    }

    /// Triangle `(p, q, t)` came from edge `(p, q)`: its two other edges, reversed, join the
    /// FIFO (`(p, t)` last, so most recent).
    fn after_shared(&mut self, p: u32, q: u32, t: u32) {
        self.push_edge(t, q);
        self.push_edge(p, t);
    }

    /// Triangle `(a, b, c)` shared no edge: its three edges, reversed, join the FIFO.
    fn after_unshared(&mut self, a: u32, b: u32, c: u32) {
        self.push_edge(b, a);
        self.push_edge(c, b);
        self.push_edge(a, c);
    }
}

/// The values a coded list's rANS stream carries for `values` (see [`Recent`]), or `None` when
/// one does not fit (entries more than 2^31 apart).
#[cfg(feature = "alloc")]
fn recent_values(values: &[u32]) -> Option<Vec<u32>> {
    let mut recent = Recent::default();
    values
        .iter()
        .map(|&v| {
            let z = match recent.place_of(v) {
                Some(r) => r as u32,
                None => {
                    let d = i32::try_from(v as i64 - recent.next_new as i64).ok()?;
                    (RECENT as u32).checked_add(crate::coding::zigzag(d))?
                }
            };
            recent.take(z, v);
            Some(z)
        })
        .collect()
}

/// A coded list's bytes: the number `n` of frequencies stored, the frequencies of symbols
/// `0..n` (u16, little-endian; the others 0), then the rANS words.
#[cfg(feature = "alloc")]
fn coded_bytes(values: &[u32]) -> Option<Vec<u8>> {
    let z = recent_values(values)?;
    let mut counts = [0u64; crate::coding::SYMBOLS];
    crate::rans::count(&z, &mut counts);
    let table = crate::rans::Table::from_counts(&counts);
    let n = table.frequencies.iter().rposition(|&f| f > 0).map_or(1, |s| s + 1);
    let mut words = Vec::new();
    crate::rans::encode_frame(&z, &table, &mut words);
    let mut bytes = Vec::with_capacity(1 + 2 * n + 2 * words.len());
    bytes.push(n as u8);
    for f in &table.frequencies[..n] {
        bytes.extend_from_slice(&f.to_le_bytes());
    }
    for w in words {
        bytes.extend_from_slice(&w.to_le_bytes());
    }
    Some(bytes)
}

/// The most-recently-used list of a coded list's decoder and encoder: the last [`RECENT`]
/// distinct entries, most recent first, and one past the largest entry so far.
#[derive(Default, Clone, Copy)]
struct Recent {
    entries: [u32; RECENT],
    len: usize,
    next_new: u64,
}

impl Recent {
    #[cfg(feature = "alloc")]
    fn place_of(&self, v: u32) -> Option<usize> {
        self.entries[..self.len].iter().position(|&e| e == v)
    }

    /// The entry value `z` codes (`None`: a place past the list's end or a difference out of
    /// range, only in a corrupt list), and the list updated.
    fn decode(&mut self, z: u32) -> Option<u32> {
        let v = if (z as usize) < RECENT {
            *self.entries[..self.len].get(z as usize)?
        } else {
            let d = crate::coding::unzigzag(z - RECENT as u32) as i64;
            u32::try_from(self.next_new as i64 + d).ok()?
        };
        self.take(z, v);
        Some(v)
    }

    /// `v` (coded as `z`) becomes the most recent entry.
    fn take(&mut self, z: u32, v: u32) {
        let from = if (z as usize) < RECENT {
            z as usize
        } else {
            self.len = (self.len + 1).min(RECENT);
            self.len - 1
        };
        self.entries.copy_within(0..from, 1);
        self.entries[0] = v;
        self.next_new = self.next_new.max(v as u64 + 1);
    }
}

#[cfg(feature = "alloc")]
impl<const N: usize> PaletteList<N> {
    /// `values` as a palette and an index when that is smaller, else as they are.
    pub fn new(values: &[[f32; N]]) -> Self {
        let mut places = alloc::collections::BTreeMap::new();
        let mut distinct = Vec::new();
        let index: Vec<u32> = values
            .iter()
            .map(|v| {
                *places.entry(v.map(f32::to_bits)).or_insert_with(|| {
                    distinct.push(*v);
                    (distinct.len() - 1) as u32
                })
            })
            .collect();
        let paletted = IndexList::sequential(&index);
        let palette_bytes = distinct.len() * 4 * N + paletted.bytes.len();
        if palette_bytes < values.len() * 4 * N {
            PaletteList {
                values: distinct,
                index: paletted,
            }
        } else {
            PaletteList {
                values: values.to_vec(),
                index: IndexList {
                    width: 0,
                    count: paletted.count,
                    bytes: Vec::new(),
                },
            }
        }
    }
}

impl ArchivedIndexList {
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.count.to_native() as usize
    }

    /// Whether there are no entries.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether the width is one of 0, 1, 2, 4 and the bytes hold exactly `count` entries of it,
    /// or the list is coded with a valid frequency table, or triangle-coded with valid tables
    /// and whole triangles (validation checks this before any [`get`](Self::get)).
    pub fn is_well_formed(&self) -> bool {
        if self.width == CODED {
            return self.coded_table().is_some();
        }
        if self.width == FIRST_USE {
            return self.first_use_is_well_formed();
        }
        if self.width == TRIANGLES {
            return self.triangle_tables().is_some();
        }
        matches!(self.width, 0 | 1 | 2 | 4)
            && self.bytes.len() as u64 == self.width as u64 * self.count.to_native() as u64
    }

    /// Whether the list is coded ([`CODED`] or [`TRIANGLES`]; read it in order:
    /// [`iter`](Self::iter)).
    pub fn is_coded(&self) -> bool {
        self.width == CODED || self.width == TRIANGLES
    }

    /// Entry `i` (below [`len`](Self::len), of a well-formed list). A coded list decodes from
    /// its start: read those with [`iter`](Self::iter).
    #[inline]
    pub fn get(&self, i: usize) -> u32 {
        let b = self.bytes.as_slice();
        match self.width {
            0 => i as u32,
            1 => b[i] as u32,
            2 => u16::from_le_bytes([b[2 * i], b[2 * i + 1]]) as u32,
            CODED | TRIANGLES => self.iter().nth(i).unwrap_or(u32::MAX),
            FIRST_USE => self.first_use_get(i),
            _ => u32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]]),
        }
    }

    /// Every entry in order. An entry a corrupt coded list cannot give is `u32::MAX`, which
    /// validation's bounds refuse.
    pub fn iter(&self) -> Entries<'_> {
        let stream = match self.width {
            CODED => self.coded_table().map_or(Stream::Broken, |(start, words)| {
                Stream::Coded(Decoder::new(start, words))
            }),
            TRIANGLES => self.triangle_tables().map_or(Stream::Broken, |(tables, words)| {
                Stream::Triangles(TriangleDecoder::new(tables, words))
            }),
            _ => Stream::Plain,
        };
        Entries {
            list: self,
            at: 0,
            stream,
        }
    }

    /// Entry `i` of a well-formed first-use list ([`IndexList::random_access`]): the count of
    /// first uses before it when it is one, else the next of the other entries.
    #[inline]
    fn first_use_get(&self, i: usize) -> u32 {
        let b = self.bytes.as_slice();
        let w = b[0] as usize;
        let blocks = self.len().div_ceil(64);
        let (block, bit) = (i / 64, i % 64);
        let word = u64::from_le_bytes(core::array::from_fn(|k| b[1 + 8 * block + k]));
        let counts = 1 + 8 * blocks;
        let before = read_width(b, counts + w * block, w) + (word & ((1u64 << bit) - 1)).count_ones();
        if word >> bit & 1 == 1 {
            before
        } else {
            read_width(b, counts + w * blocks + w * (i - before as usize), w)
        }
    }

    /// Whether a first-use list's bytes are exactly its width, bits, counts and other entries,
    /// with no bits past its count and each block's count the set bits before it (so that
    /// [`get`](Self::get) stays in bounds).
    fn first_use_is_well_formed(&self) -> bool {
        let b = self.bytes.as_slice();
        let Some(&w) = b.first() else { return false };
        let (w, n) = (w as usize, self.len());
        let blocks = n.div_ceil(64);
        if !matches!(w, 1 | 2 | 4) || b.len() < 1 + blocks * (8 + w) {
            return false;
        }
        let mut taken = 0u64;
        for block in 0..blocks {
            let word = u64::from_le_bytes(core::array::from_fn(|k| b[1 + 8 * block + k]));
            let used = (n - 64 * block).min(64);
            if (used < 64 && word >> used != 0) || read_width(b, 1 + 8 * blocks + w * block, w) as u64 != taken {
                return false;
            }
            taken += word.count_ones() as u64;
        }
        b.len() as u64 == (1 + blocks * (8 + w)) as u64 + (n as u64 - taken) * w as u64
    }

    /// A triangle-coded list's cumulative frequencies of ops, rotations and vertices and its
    /// words, when its tables are valid and its count is whole triangles.
    fn triangle_tables(&self) -> Option<([[u32; crate::coding::SYMBOLS + 1]; KINDS], &[u8])> {
        if !self.len().is_multiple_of(3) {
            return None;
        }
        let b = self.bytes.as_slice();
        let mut tables = [[0u32; crate::coding::SYMBOLS + 1]; KINDS];
        let mut at = 0;
        for table in &mut tables {
            let n = *b.get(at)? as usize;
            let frequencies = b.get(at + 1..at + 1 + 2 * n).filter(|_| n >= 1)?;
            *table =
                crate::coding::table_starts(frequencies.chunks_exact(2).map(|f| u16::from_le_bytes([f[0], f[1]])))?;
            at += 1 + 2 * n;
        }
        Some((tables, &b[at..]))
    }

    /// A coded list's cumulative frequencies ([`crate::coding::table_starts`]) and its words,
    /// when its table is valid.
    fn coded_table(&self) -> Option<([u32; crate::coding::SYMBOLS + 1], &[u8])> {
        let b = self.bytes.as_slice();
        let n = *b.first()? as usize;
        let frequencies = b.get(1..1 + 2 * n).filter(|_| n >= 1)?;
        let start = crate::coding::table_starts(frequencies.chunks_exact(2).map(|f| u16::from_le_bytes([f[0], f[1]])))?;
        Some((start, &b[1 + 2 * n..]))
    }

    /// The largest entry (0 for an empty list).
    pub fn largest(&self) -> u32 {
        match self.width {
            0 => self.count.to_native().saturating_sub(1),
            _ => self.iter().max().unwrap_or(0),
        }
    }
}

/// The `w`-byte (1, 2 or 4) little-endian integer at `b[at..]`.
#[inline]
fn read_width(b: &[u8], at: usize, w: usize) -> u32 {
    match w {
        1 => b[at] as u32,
        2 => u16::from_le_bytes([b[at], b[at + 1]]) as u32,
        _ => u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]),
    }
}

/// The entries of an [`ArchivedIndexList`] in order ([`ArchivedIndexList::iter`]).
pub struct Entries<'a> {
    list: &'a ArchivedIndexList,
    at: usize,
    stream: Stream<'a>,
}

/// Where [`Entries`] takes its entries from.
// A triangle decoder's tables make its variant the largest; without `alloc` there is no box,
// and an iterator holds one stream.
#[allow(clippy::large_enum_variant)]
enum Stream<'a> {
    /// The bytes, at any place.
    Plain,
    /// A coded list's decoder.
    Coded(Decoder<'a>),
    /// A triangle-coded list's decoder.
    Triangles(TriangleDecoder<'a>),
    /// A coded list without valid tables: every entry is `u32::MAX`.
    Broken,
}

impl Iterator for Entries<'_> {
    type Item = u32;

    #[inline]
    fn next(&mut self) -> Option<u32> {
        if self.at >= self.list.len() {
            return None;
        }
        let v = match &mut self.stream {
            Stream::Plain => self.list.get(self.at),
            Stream::Coded(d) => d.next(),
            Stream::Triangles(d) => d.corner(self.at % 3),
            Stream::Broken => u32::MAX,
        };
        self.at += 1;
        Some(v)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.list.len() - self.at.min(self.list.len());
        (left, Some(left))
    }
}

impl ExactSizeIterator for Entries<'_> {}

/// The sequential decoder of a coded list: its rANS stream ([`crate::coding::ReferenceDecoder`]
/// of the words after the table), then [`Recent`].
struct Decoder<'a> {
    stream: crate::coding::ReferenceDecoder<crate::coding::LeWords<'a>>,
    recent: Recent,
}

impl<'a> Decoder<'a> {
    fn new(start: [u32; crate::coding::SYMBOLS + 1], words: &'a [u8]) -> Self {
        Decoder {
            stream: crate::coding::ReferenceDecoder::new(crate::coding::LeWords(words), start),
            recent: Recent::default(),
        }
    }

    /// The next entry.
    fn next(&mut self) -> u32 {
        self.recent.decode(self.stream.value()).unwrap_or(u32::MAX)
    }
}

/// The sequential decoder of a triangle-coded list: its rANS stream (the words after the
/// tables, each value with its kind's table) and [`EdgeState`]. After a corrupt value every
/// corner is `u32::MAX`.
struct TriangleDecoder<'a> {
    stream: crate::coding::ReferenceDecoder<crate::coding::LeWords<'a>>,
    tables: [[u32; crate::coding::SYMBOLS + 1]; KINDS],
    state: EdgeState,
    triangle: [u32; 3],
    broken: bool,
}

impl<'a> TriangleDecoder<'a> {
    fn new(tables: [[u32; crate::coding::SYMBOLS + 1]; KINDS], words: &'a [u8]) -> Self {
        TriangleDecoder {
            stream: crate::coding::ReferenceDecoder::new(crate::coding::LeWords(words), tables[OP as usize]),
            tables,
            state: EdgeState::default(),
            triangle: [u32::MAX; 3],
            broken: false,
        }
    }

    /// Corner `c` of the current triangle; corner 0 decodes the next triangle.
    fn corner(&mut self, c: usize) -> u32 {
        if c == 0 {
            self.triangle = match self.next_triangle() {
                Some(t) => t,
                None => {
                    self.broken = true;
                    [u32::MAX; 3]
                }
            };
        }
        self.triangle[c]
    }

    fn value(&mut self, kind: u8) -> u32 {
        self.stream.value_with(&self.tables[kind as usize])
    }

    /// The next triangle (`None`: a corrupt list).
    fn next_triangle(&mut self) -> Option<[u32; 3]> {
        if self.broken {
            return None;
        }
        let op = self.value(OP);
        if op < NO_EDGE {
            let [p, q] = *self.state.edges[..self.state.edge_len].get(op as usize)?;
            let r = self.value(ROTATION);
            let z = self.value(VERTEX);
            let t = self.state.vertex(z)?;
            self.state.after_shared(p, q, t);
            match r {
                0 => Some([p, q, t]),
                1 => Some([q, t, p]),
                2 => Some([t, p, q]),
                _ => None,
            }
        } else if op == NO_EDGE {
            let mut corners = [0; 3];
            for c in &mut corners {
                let z = self.value(VERTEX);
                *c = self.state.vertex(z)?;
            }
            let [a, b, c] = corners;
            self.state.after_unshared(a, b, c);
            Some(corners)
        } else {
            None
        }
    }
}

impl<const N: usize> core::fmt::Debug for ArchivedPaletteList<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("PaletteList")
            .field("values", &self.values.as_slice())
            .field("index", &self.index)
            .finish()
    }
}

impl<const N: usize> ArchivedPaletteList<N> {
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// Whether there are no entries.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Entry `i` (below [`len`](Self::len), of a validated list). The index may be coded:
    /// read every entry with [`iter`](Self::iter).
    #[inline]
    pub fn get(&self, i: usize) -> [f32; N] {
        self.value(self.index.get(i))
    }

    /// Every entry in order (of a validated list).
    pub fn iter(&self) -> impl ExactSizeIterator<Item = [f32; N]> + '_ {
        self.index.iter().map(|p| self.value(p))
    }

    /// Palette value `p` (the first for a place out of range, which validation refuses).
    fn value(&self, p: u32) -> [f32; N] {
        let values = self.values.as_slice();
        values
            .get(p as usize)
            .or(values.first())
            .map_or([0.0; N], |v| v.map(|c| c.to_native()))
    }
}

/// rkyv wrapper: a `Vec<u32>` or `Vec<[u32; 3]>` archived as an [`IndexList`] (corners
/// flattened), coded ([`IndexList::sequential`]) when `IN_ORDER` (a field read only in order).
pub struct CompactList<const IN_ORDER: bool>;

/// [`CompactList`] for a field read at any place: plain widths, or a first-use list when smaller.
pub type Compact = CompactList<false>;

/// [`CompactList`] for a field read only in order: coded when smaller.
pub type InOrder = CompactList<true>;

/// rkyv wrapper: a `Vec<[f32; N]>` archived as a [`PaletteList`].
pub struct Paletted;

/// rkyv wrapper: the vertex parents (`parents[v] < v`, `parents[0] = 0`) archived as an
/// [`IndexList`] of how far back each is, `v - parents[v]` (format 12; entry 0 is 0): nearby
/// parents fit a byte where the vertices do not.
pub struct ParentDeltas;

#[cfg(feature = "alloc")]
impl ParentDeltas {
    /// The list the pack stores for `parents`. A parent at or after its vertex wraps to a huge
    /// distance, which validation refuses.
    pub fn list(parents: &[u32]) -> IndexList {
        let back: Vec<u32> = parents
            .iter()
            .enumerate()
            .map(|(v, &p)| (v as u32).wrapping_sub(p))
            .collect();
        IndexList::new(&back)
    }
}

impl ArchiveWith<Vec<u32>> for ParentDeltas {
    type Archived = ArchivedIndexList;
    type Resolver = (IndexList, IndexListResolver);

    fn resolve_with(_: &Vec<u32>, (list, resolver): Self::Resolver, out: Place<ArchivedIndexList>) {
        list.resolve(resolver, out);
    }
}

#[cfg(feature = "alloc")]
impl<S> rkyv::with::SerializeWith<Vec<u32>, S> for ParentDeltas
where
    S: rkyv::rancor::Fallible + ?Sized,
    IndexList: rkyv::Serialize<S>,
{
    fn serialize_with(parents: &Vec<u32>, serializer: &mut S) -> Result<Self::Resolver, S::Error> {
        let list = ParentDeltas::list(parents);
        let resolver = rkyv::Serialize::serialize(&list, serializer)?;
        Ok((list, resolver))
    }
}

#[cfg(feature = "alloc")]
impl<D> rkyv::with::DeserializeWith<ArchivedIndexList, Vec<u32>, D> for ParentDeltas
where
    D: rkyv::rancor::Fallible + ?Sized,
{
    fn deserialize_with(field: &ArchivedIndexList, _: &mut D) -> Result<Vec<u32>, D::Error> {
        Ok(field
            .iter()
            .enumerate()
            .map(|(v, d)| (v as u32).wrapping_sub(d))
            .collect())
    }
}

/// The flattened entries of an index field, and its list when read only in order.
trait Indices {
    #[cfg(feature = "alloc")]
    fn flat(&self) -> Vec<u32>;
    #[cfg(feature = "alloc")]
    fn in_order(&self) -> IndexList;
}

#[cfg(feature = "alloc")]
impl Indices for Vec<u32> {
    fn flat(&self) -> Vec<u32> {
        self.clone()
    }

    fn in_order(&self) -> IndexList {
        IndexList::sequential(self)
    }
}

#[cfg(feature = "alloc")]
impl Indices for Vec<[u32; 3]> {
    fn flat(&self) -> Vec<u32> {
        self.iter().flatten().copied().collect()
    }

    // Only triangles may be triangle-coded.
    fn in_order(&self) -> IndexList {
        IndexList::triangles(self)
    }
}

#[cfg(not(feature = "alloc"))]
impl<T> Indices for Vec<T> {}

// The resolver keeps the list serialization built, so resolving needs no second pass (and
// without `alloc`, where nothing serializes, the list and so the resolver cannot exist).
impl<F: Indices, const IN_ORDER: bool> ArchiveWith<F> for CompactList<IN_ORDER> {
    type Archived = ArchivedIndexList;
    type Resolver = (IndexList, IndexListResolver);

    fn resolve_with(_: &F, (list, resolver): Self::Resolver, out: Place<ArchivedIndexList>) {
        list.resolve(resolver, out);
    }
}

#[cfg(feature = "alloc")]
impl<F: Indices, S, const IN_ORDER: bool> rkyv::with::SerializeWith<F, S> for CompactList<IN_ORDER>
where
    S: rkyv::rancor::Fallible + ?Sized,
    IndexList: rkyv::Serialize<S>,
{
    fn serialize_with(field: &F, serializer: &mut S) -> Result<Self::Resolver, S::Error> {
        let list = if IN_ORDER {
            field.in_order()
        } else {
            IndexList::random_access(&field.flat())
        };
        let resolver = rkyv::Serialize::serialize(&list, serializer)?;
        Ok((list, resolver))
    }
}

#[cfg(feature = "alloc")]
impl<D, const IN_ORDER: bool> rkyv::with::DeserializeWith<ArchivedIndexList, Vec<u32>, D> for CompactList<IN_ORDER>
where
    D: rkyv::rancor::Fallible + ?Sized,
{
    fn deserialize_with(field: &ArchivedIndexList, _: &mut D) -> Result<Vec<u32>, D::Error> {
        Ok(field.iter().collect())
    }
}

#[cfg(feature = "alloc")]
impl<D, const IN_ORDER: bool> rkyv::with::DeserializeWith<ArchivedIndexList, Vec<[u32; 3]>, D> for CompactList<IN_ORDER>
where
    D: rkyv::rancor::Fallible + ?Sized,
{
    fn deserialize_with(field: &ArchivedIndexList, _: &mut D) -> Result<Vec<[u32; 3]>, D::Error> {
        let flat: Vec<u32> = field.iter().collect();
        Ok(flat.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect())
    }
}

impl<const N: usize> ArchiveWith<Vec<[f32; N]>> for Paletted {
    type Archived = ArchivedPaletteList<N>;
    type Resolver = (PaletteList<N>, <PaletteList<N> as Archive>::Resolver);

    fn resolve_with(_: &Vec<[f32; N]>, (list, resolver): Self::Resolver, out: Place<ArchivedPaletteList<N>>) {
        list.resolve(resolver, out);
    }
}

#[cfg(feature = "alloc")]
impl<const N: usize, S> rkyv::with::SerializeWith<Vec<[f32; N]>, S> for Paletted
where
    S: rkyv::rancor::Fallible + ?Sized,
    PaletteList<N>: rkyv::Serialize<S>,
{
    fn serialize_with(field: &Vec<[f32; N]>, serializer: &mut S) -> Result<Self::Resolver, S::Error> {
        let list = PaletteList::new(field);
        let resolver = rkyv::Serialize::serialize(&list, serializer)?;
        Ok((list, resolver))
    }
}

#[cfg(feature = "alloc")]
impl<const N: usize, D> rkyv::with::DeserializeWith<ArchivedPaletteList<N>, Vec<[f32; N]>, D> for Paletted
where
    D: rkyv::rancor::Fallible + ?Sized,
{
    fn deserialize_with(field: &ArchivedPaletteList<N>, _: &mut D) -> Result<Vec<[f32; N]>, D::Error> {
        Ok(field.iter().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    #[test]
    fn index_lists_take_the_fewest_bytes_and_none_for_the_identity() {
        assert_eq!(IndexList::new(&[0, 1, 2, 3]).width, 0);
        assert_eq!(IndexList::new(&[3, 1, 2]).width, 1);
        assert_eq!(IndexList::new(&[3, 256]).width, 2);
        let wide = IndexList::new(&[70_000, 1]);
        assert_eq!((wide.width, wide.bytes.len()), (4, 8));
        assert_eq!(IndexList::new(&[]).width, 0);
    }

    /// A strip of `n` triangles over `n + 2` vertices, as a mesh's corners go.
    fn strip(n: u32) -> Vec<u32> {
        (0..n).flat_map(|i| [i, i + 1, i + 2]).collect()
    }

    fn archived(list: &IndexList) -> rkyv::util::AlignedVec {
        rkyv::to_bytes::<rkyv::rancor::Error>(list).unwrap()
    }

    #[test]
    fn coded_lists_give_back_every_entry_in_fewer_bytes() {
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut random = |n: u64| {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng % n) as u32
        };
        let lists: Vec<Vec<u32>> = vec![
            strip(500),
            (0..3000).map(|_| random(7)).collect(),
            (0..900).map(|_| random(70_000)).collect(),
            vec![5, 5, 5, 0, 4_000_000_000, 3, 4_000_000_000],
            vec![9],
        ];
        for values in &lists {
            let list = IndexList::sequential(values);
            let bytes = archived(&list);
            let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
            assert!(a.is_well_formed());
            assert_eq!(a.iter().collect::<Vec<_>>(), *values, "width {}", list.width);
            assert_eq!(a.iter().len(), values.len());
            assert_eq!(a.get(values.len() / 2), values[values.len() / 2]);
            assert!(list.bytes.len() <= IndexList::new(values).bytes.len());
        }
        let strip = IndexList::sequential(&strip(500));
        assert_eq!(strip.width, CODED, "a strip's corners are coded");
        assert!(strip.bytes.len() * 4 < 1500 * 2, "{} bytes", strip.bytes.len());
        assert_eq!(
            IndexList::sequential(&[0, 1, 2]).width,
            0,
            "the identity takes no bytes"
        );
    }

    /// A position map as a welded mesh numbered by first use has it: mostly the next vertex,
    /// every `every`-th render vertex repeating an earlier one.
    fn seam_map(n: usize, every: usize) -> Vec<u32> {
        let mut next = 0u32;
        (0..n)
            .map(|r| {
                if r % every == every - 1 && next > 0 {
                    (r as u32 * 7919) % next
                } else {
                    next += 1;
                    next - 1
                }
            })
            .collect()
    }

    #[test]
    fn first_use_lists_give_back_every_entry_at_any_place_when_smaller() {
        let lists: Vec<Vec<u32>> = vec![
            seam_map(595, 6),
            seam_map(64, 5),
            seam_map(65, 3),
            seam_map(70_000, 4),
            seam_map(1, 2),
            vec![0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 2],
            vec![
                300, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19,
            ],
        ];
        for values in &lists {
            let first_use = IndexList::first_use(values);
            let bytes = archived(&first_use);
            let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
            assert!(a.is_well_formed() && !a.is_coded());
            for (i, &v) in values.iter().enumerate() {
                assert_eq!(a.get(i), v, "entry {i} of {}", values.len());
            }
            assert_eq!(a.iter().collect::<Vec<_>>(), *values);
            assert_eq!(a.largest(), values.iter().copied().max().unwrap_or(0));
            let chosen = IndexList::random_access(values);
            let plain = IndexList::new(values);
            assert_eq!(chosen.bytes.len(), first_use.bytes.len().min(plain.bytes.len()));
        }
        // The Horse's shape (595 render vertices showing 496 vertices): about a quarter of two
        // bytes an entry.
        let horse = IndexList::random_access(&seam_map(595, 6));
        assert_eq!(horse.width, FIRST_USE);
        assert!(horse.bytes.len() * 3 < 595 * 2, "{} bytes", horse.bytes.len());
        // A permutation has no first uses to speak of: plain widths.
        let shuffled: Vec<u32> = (0..500u32).map(|i| (i * 263) % 500).collect();
        assert_eq!(IndexList::random_access(&shuffled).width, 2);
    }

    #[test]
    fn a_first_use_list_whose_parts_disagree_is_not_well_formed() {
        let list = IndexList::first_use(&seam_map(200, 3));
        let well_formed = |l: &IndexList| {
            let bytes = archived(l);
            rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&bytes)
                .unwrap()
                .is_well_formed()
        };
        assert!(well_formed(&list));
        // Any single byte changed or cut breaks the agreement of bits, counts and length (a
        // flipped bit moves an entry between the first uses and the others).
        for at in 0..list.bytes.len() {
            let mut broken = list.clone();
            broken.bytes[at] ^= 0x01;
            let flipped_other = at >= 1 + 4 * 8 + 4 && broken.bytes[0] == 1;
            if !flipped_other {
                assert!(!well_formed(&broken), "byte {at} flipped");
            }
            let mut cut = list.clone();
            cut.bytes.truncate(at);
            assert!(!well_formed(&cut), "cut at {at}");
        }
        let mut wrong_width = list.clone();
        wrong_width.bytes[0] = 3;
        assert!(!well_formed(&wrong_width));
        let mut long = list.clone();
        long.count += 1;
        assert!(!well_formed(&long));
    }

    #[test]
    fn a_corrupt_coded_list_gives_out_of_range_entries_and_never_panics() {
        let list = IndexList::sequential(&strip(200));
        for cut in 0..list.bytes.len() {
            for flip in [0u8, 0x5a, 0xff] {
                let mut broken = list.clone();
                broken.bytes.truncate(cut.max(1));
                if let Some(b) = broken.bytes.get_mut(cut / 2) {
                    *b ^= flip;
                }
                let bytes = archived(&broken);
                let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
                // Decoded or refused, but in bounds and as long as the count says.
                if a.is_well_formed() {
                    assert_eq!(a.iter().count(), 600);
                } else {
                    assert!(a.iter().all(|v| v == u32::MAX));
                }
            }
        }
    }

    /// A `w` x `h` grid of quads, row by row, each quad's two triangles sharing their diagonal
    /// and each quad sharing an edge with the one before (a strip-like order).
    fn grid(w: u32, h: u32) -> Vec<[u32; 3]> {
        let mut triangles = Vec::new();
        for r in 0..h {
            for c in 0..w {
                let (a, b) = (r * (w + 1) + c, r * (w + 1) + c + 1);
                let (d, e) = (a + w + 1, b + w + 1);
                triangles.extend([[a, b, d], [b, e, d]]);
            }
        }
        triangles
    }

    /// A xorshift generator of numbers below `n`.
    fn rng(seed: u64) -> impl FnMut(u64) -> u64 {
        let mut x = seed;
        move |n| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % n
        }
    }

    /// `triangles` in a random order, each turned by a random rotation.
    fn shuffled(triangles: &[[u32; 3]], seed: u64) -> Vec<[u32; 3]> {
        let mut random = rng(seed);
        let mut t = triangles.to_vec();
        for i in (1..t.len()).rev() {
            t.swap(i, random(i as u64 + 1) as usize);
        }
        t.iter_mut().for_each(|x| x.rotate_left(random(3) as usize));
        t
    }

    type Triangles = Vec<[u32; 3]>;

    /// The three.js Horse's triangles, when /work/shared/data has it: its index buffer, and
    /// the same with corners welded by position (as the topology has them, vertices numbered in
    /// the order they are first used).
    fn horse() -> Option<(Triangles, Triangles)> {
        let glb = std::fs::read("/work/shared/data/threejs-horse-morph/Horse.glb").ok()?;
        let u32_at = |o: usize| u32::from_le_bytes(glb[o..o + 4].try_into().unwrap()) as usize;
        let json = core::str::from_utf8(&glb[20..20 + u32_at(12)]).ok()?;
        let bin = 20 + u32_at(12) + 8;
        let json = json::parse(json)?;
        let primitive = json.get("meshes")?.at(0)?.get("primitives")?.at(0)?;
        let accessor = |i: usize| json.get("accessors")?.at(i);
        let view_start = |a: &json::Value| {
            let view = json.get("bufferViews")?.at(a.get("bufferView")?.num()?)?;
            Some(bin + view.get("byteOffset").and_then(json::Value::num).unwrap_or(0))
        };
        let indices = accessor(primitive.get("indices")?.num()?)?;
        assert_eq!(indices.get("componentType")?.num()?, 5123, "u16 indices");
        let at = view_start(indices)?;
        let corners: Vec<u32> = (0..indices.get("count")?.num()?)
            .map(|i| u16::from_le_bytes([glb[at + 2 * i], glb[at + 2 * i + 1]]) as u32)
            .collect();
        let positions = accessor(primitive.get("attributes")?.get("POSITION")?.num()?)?;
        let at = view_start(positions)?;
        let position = |v: u32| &glb[at + 12 * v as usize..at + 12 * v as usize + 12];
        let mut welded = alloc::collections::BTreeMap::new();
        let welded: Vec<u32> = corners
            .iter()
            .map(|&v| {
                let n = welded.len() as u32;
                *welded.entry(position(v)).or_insert(n)
            })
            .collect();
        let triangles = |c: &[u32]| c.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        Some((triangles(&corners), triangles(&welded)))
    }

    /// Just enough JSON for a glTF's accessors.
    mod json {
        use alloc::string::String;
        use alloc::vec::Vec;

        pub enum Value {
            Number(f64),
            Text,
            Other,
            List(Vec<Value>),
            Object(Vec<(String, Value)>),
        }

        impl Value {
            pub fn get(&self, key: &str) -> Option<&Value> {
                match self {
                    Value::Object(o) => o.iter().find(|(k, _)| k == key).map(|(_, v)| v),
                    _ => None,
                }
            }

            pub fn at(&self, i: usize) -> Option<&Value> {
                match self {
                    Value::List(l) => l.get(i),
                    _ => None,
                }
            }

            pub fn num(&self) -> Option<usize> {
                match self {
                    Value::Number(n) => Some(*n as usize),
                    _ => None,
                }
            }
        }

        pub fn parse(text: &str) -> Option<Value> {
            value(&mut text.as_bytes())
        }

        fn skip(s: &mut &[u8]) {
            while s.first().is_some_and(|c| c.is_ascii_whitespace()) {
                *s = &s[1..];
            }
        }

        fn string(s: &mut &[u8]) -> Option<String> {
            *s = &s[1..];
            let mut out = Vec::new();
            while *s.first()? != b'"' {
                if s[0] == b'\\' {
                    *s = &s[1..];
                }
                out.push(s[0]);
                *s = &s[1..];
            }
            *s = &s[1..];
            String::from_utf8(out).ok()
        }

        fn value(s: &mut &[u8]) -> Option<Value> {
            skip(s);
            let v = match *s.first()? {
                b'{' | b'[' => {
                    let object = s[0] == b'{';
                    *s = &s[1..];
                    let (mut items, mut fields) = (Vec::new(), Vec::new());
                    loop {
                        skip(s);
                        match *s.first()? {
                            b'}' | b']' => break,
                            b',' => *s = &s[1..],
                            _ if object => {
                                let key = string(s)?;
                                skip(s);
                                *s = &s[1..]; // ':'
                                fields.push((key, value(s)?));
                            }
                            _ => items.push(value(s)?),
                        }
                    }
                    *s = &s[1..];
                    if object {
                        Value::Object(fields)
                    } else {
                        Value::List(items)
                    }
                }
                b'"' => {
                    string(s)?;
                    Value::Text
                }
                c if c == b'-' || c.is_ascii_digit() => {
                    let n = s
                        .iter()
                        .position(|c| !(c.is_ascii_digit() || b"+-.eE".contains(c)))
                        .unwrap_or(s.len());
                    let v = core::str::from_utf8(&s[..n]).ok()?.parse().ok()?;
                    *s = &s[n..];
                    Value::Number(v)
                }
                _ => {
                    let n = s.iter().position(|c| !c.is_ascii_alphabetic()).unwrap_or(s.len());
                    *s = &s[n..];
                    Value::Other
                }
            };
            Some(v)
        }
    }

    /// `triangles` through [`IndexList::triangles`] and back, checked.
    fn round_trip(triangles: &[[u32; 3]]) -> IndexList {
        let list = IndexList::triangles(triangles);
        let bytes = archived(&list);
        let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
        assert!(a.is_well_formed(), "width {}", list.width);
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        assert_eq!(a.iter().collect::<Vec<_>>(), flat, "width {}", list.width);
        assert_eq!(a.iter().len(), flat.len());
        if let Some(&mid) = flat.get(flat.len() / 2) {
            assert_eq!(a.get(flat.len() / 2), mid);
        }
        assert_eq!(a.largest(), flat.iter().copied().max().unwrap_or(0));
        // The triangle codec itself gives them back, chosen or not.
        if let Some(bytes) = triangle_bytes(triangles) {
            let forced = IndexList {
                width: TRIANGLES,
                count: flat.len() as u32,
                bytes,
            };
            let archived = archived(&forced);
            let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&archived).unwrap();
            assert!(a.is_well_formed() && a.is_coded());
            assert_eq!(a.iter().collect::<Vec<_>>(), flat);
        }
        list
    }

    #[test]
    fn triangle_coded_lists_give_back_every_triangle_with_its_corner_order() {
        let mut random = rng(0x2545_f491_4f6c_dd1d);
        let big = u32::MAX - 20;
        let lists: Vec<Vec<[u32; 3]>> = vec![
            grid(20, 15),
            shuffled(&grid(20, 15), 7),
            (0..400).map(|_| [0; 3].map(|_| random(50) as u32)).collect(),
            (0..300).map(|_| [0; 3].map(|_| random(1 << 32) as u32)).collect(),
            vec![[3, 3, 3], [3, 3, 3], [3, 4, 3], [4, 3, 3], [0, 0, 1], [1, 0, 0]],
            grid(4, 4).iter().map(|t| t.map(|v| big + v % 20)).collect(),
            vec![[u32::MAX, 0, u32::MAX - 1], [0, u32::MAX, 7], [u32::MAX; 3]],
            vec![[5, 9, 2]],
            vec![],
        ];
        for triangles in &lists {
            round_trip(triangles);
        }
        // Every rotation and both windings of shared edges.
        let rotations: Vec<[u32; 3]> = grid(6, 6)
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let mut t = t;
                t.rotate_left(i % 3);
                if i % 5 == 0 {
                    t.swap(0, 1);
                }
                t
            })
            .collect();
        round_trip(&rotations);
    }

    #[test]
    fn the_triangle_codec_is_chosen_only_when_smaller() {
        let g = grid(30, 30);
        let list = round_trip(&g);
        assert_eq!(list.width, TRIANGLES);
        let flat: Vec<u32> = g.iter().flatten().copied().collect();
        assert!(list.bytes.len() < IndexList::sequential(&flat).bytes.len());
        // A soup's identity takes no bytes; a single triangle is plain; random triangles code
        // no edges and stay as the other widths pick.
        assert_eq!(round_trip(&[[0, 1, 2], [3, 4, 5]]).width, 0);
        assert_eq!(round_trip(&[[5, 9, 2]]).width, 1);
        let mut random = rng(99);
        let noise: Vec<[u32; 3]> = (0..500).map(|_| [0; 3].map(|_| random(60_000) as u32)).collect();
        let list = round_trip(&noise);
        let flat: Vec<u32> = noise.iter().flatten().copied().collect();
        let other = IndexList::sequential(&flat);
        assert!(list.bytes.len() <= other.bytes.len());
        if list.width == TRIANGLES {
            assert!(list.bytes.len() < other.bytes.len());
        }
    }

    #[test]
    fn a_corrupt_triangle_coded_list_gives_out_of_range_entries_and_never_panics() {
        let triangles = grid(12, 8);
        let list = IndexList::triangles(&triangles);
        assert_eq!(list.width, TRIANGLES);
        let count = list.count as usize;
        let mut random = rng(0xdead_beef);
        for round in 0..4000 {
            let mut broken = list.clone();
            match round % 4 {
                0 => broken.bytes.truncate(random(list.bytes.len() as u64) as usize),
                1 => {
                    let at = random(list.bytes.len() as u64) as usize;
                    broken.bytes[at] ^= 1 << random(8);
                }
                2 => {
                    for _ in 0..1 + random(8) {
                        let at = random(list.bytes.len() as u64) as usize;
                        broken.bytes[at] = random(256) as u8;
                    }
                }
                _ => broken.count = random(3 * count as u64) as u32,
            }
            let bytes = archived(&broken);
            let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
            let entries: Vec<u32> = a.iter().collect();
            assert_eq!(entries.len(), broken.count as usize);
            if !a.is_well_formed() {
                assert!(entries.iter().all(|&v| v == u32::MAX));
            }
            let _ = (a.largest(), a.get(a.len().saturating_sub(1)));
        }
    }

    /// Prints bits per triangle of the coded and the triangle-coded lists (run with
    /// `--nocapture`): a grid in strip order, shuffled, and the Horse when present.
    #[test]
    fn triangle_coded_sizes() {
        let mut meshes = vec![
            ("grid 40x25, strip order", grid(40, 25)),
            ("grid 40x25, shuffled", shuffled(&grid(40, 25), 3)),
        ];
        if let Some((render, welded)) = horse() {
            assert_eq!(render.len(), 984);
            meshes.push(("Horse, glTF indices", render));
            meshes.push(("Horse, welded by position", welded));
        }
        for (name, triangles) in &meshes {
            let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
            let coded = IndexList::sequential(&flat);
            let edges = round_trip(triangles);
            let n = triangles.len() as f64;
            std::println!(
                "{name}: {} triangles, width {} {} bytes ({:.2} bits/triangle) -> width {} {} bytes ({:.2} bits/triangle)",
                triangles.len(),
                coded.width,
                coded.bytes.len(),
                coded.bytes.len() as f64 * 8.0 / n,
                edges.width,
                edges.bytes.len(),
                edges.bytes.len() as f64 * 8.0 / n
            );
        }
    }

    #[test]
    fn palettes_are_used_only_when_smaller() {
        let flat = vec![[0.25f32, 0.5, 0.75, 1.0]; 10];
        let p = PaletteList::new(&flat);
        assert_eq!((p.values.len(), p.index.width), (1, 1));
        let distinct: Vec<[f32; 2]> = (0..10).map(|i| [i as f32, 0.0]).collect();
        let p = PaletteList::new(&distinct);
        assert_eq!((p.values.len(), p.index.width), (10, 0));
        // -0.0 and 0.0 are different values: bit for bit.
        let p = PaletteList::new(&[[0.0f32], [-0.0], [0.0], [0.0], [0.0], [0.0]]);
        assert_eq!(p.values.len(), 2);
    }
}
