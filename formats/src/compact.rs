//! Compact lists for the topology and the render layout (format version 8; coded forms 12 and
//! 13), lossless.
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
//! Triangle lists may also be **triangle-coded** (`width = 5`, [`TRIANGLES`], "coded by edges",
//! format 13; [`IndexList::triangles`], in `compact/triangles.rs`): a triangle across one of the
//! last [`EDGES`] edges codes only its turn and third vertex.
//!
//! Lists read at any place may be **first-use lists** (`width = 6`, [`FIRST_USE`], format 13;
//! [`IndexList::random_access`]): one bit per entry says whether it is the next value not taken
//! yet, and only the others are stored (a position map of vertices numbered by first use).
//!
//! In the owned types the fields stay plain vectors; [`Compact`] and [`Paletted`] are the rkyv
//! wrappers that archive them compactly, and deserialize them back to the same vectors.

#[cfg(not(feature = "alloc"))]
use crate::absent::Vec;
#[cfg(feature = "alloc")]
use alloc::vec::Vec;
use rkyv::with::ArchiveWith;
use rkyv::{Archive, Place};

mod triangles;
pub mod uvs;
use triangles::TriangleDecoder;
pub use uvs::{ArchivedUvList, UvCoded, UvEntries, UvList};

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
/// Unsigned integers in `width` bytes each (little-endian), or none when entry `i` is `i`, or
/// coded ([`CODED`], [`TRIANGLES`]), or a first-use list ([`FIRST_USE`]).
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(rkyv::Serialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct IndexList {
    /// Bytes per entry: 0 (entry `i` is `i`), 1, 2 or 4; or [`CODED`], [`TRIANGLES`] or
    /// [`FIRST_USE`].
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
        let width = width_for(values.iter().copied().max().unwrap_or(0));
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
        let width = width_for(others.iter().chain(&before).copied().max().unwrap_or(0));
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
    let mut words = Vec::new();
    crate::rans::encode_frame(&z, &table, &mut words);
    Some(coded_list_bytes(core::slice::from_ref(&table), &words))
}

/// The fewest bytes (1, 2 or 4) that hold `largest`.
#[cfg(feature = "alloc")]
fn width_for(largest: u32) -> usize {
    match largest {
        0..=0xff => 1,
        0x100..=0xffff => 2,
        _ => 4,
    }
}

/// A coded or triangle-coded list's bytes: each table as the number `n` of frequencies stored
/// and the frequencies of symbols `0..n` (u16, little-endian; the others 0), then the rANS
/// words ([`read_table`] reads them back).
#[cfg(feature = "alloc")]
fn coded_list_bytes(tables: &[crate::rans::Table], words: &[u16]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(tables.len() * (1 + 2 * crate::coding::SYMBOLS) + 2 * words.len());
    for table in tables {
        let n = table.frequencies.iter().rposition(|&f| f > 0).map_or(1, |s| s + 1);
        bytes.push(n as u8);
        for f in &table.frequencies[..n] {
            bytes.extend_from_slice(&f.to_le_bytes());
        }
    }
    for w in words {
        bytes.extend_from_slice(&w.to_le_bytes());
    }
    bytes
}

/// The table [`coded_list_bytes`] stored at `b[at..]` as cumulative frequencies
/// ([`crate::coding::table_starts`]), and where the bytes after it start, when it is valid.
fn read_table(b: &[u8], at: usize) -> Option<([u32; crate::coding::SYMBOLS + 1], usize)> {
    let n = *b.get(at)? as usize;
    let frequencies = b.get(at + 1..at + 1 + 2 * n).filter(|_| n >= 1)?;
    let start = crate::coding::table_starts(frequencies.chunks_exact(2).map(|f| u16::from_le_bytes([f[0], f[1]])))?;
    Some((start, at + 1 + 2 * n))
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
            CODED | TRIANGLES => self.iter().nth(i).unwrap_or(u32::MAX),
            FIRST_USE => self.first_use_get(i),
            w => read_width(b, w as usize * i, w as usize),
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

    /// A coded list's cumulative frequencies ([`crate::coding::table_starts`]) and its words,
    /// when its table is valid.
    fn coded_table(&self) -> Option<([u32; crate::coding::SYMBOLS + 1], &[u8])> {
        let b = self.bytes.as_slice();
        let (start, words) = read_table(b, 0)?;
        Some((start, &b[words..]))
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
