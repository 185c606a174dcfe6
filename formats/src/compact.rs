//! Compact lists for the topology and the render layout (format version 8), lossless.
//!
//! Indices (triangle corners, the render vertices' position map) are stored in the fewest bytes
//! that hold the list's largest entry, or in none when entry `i` is `i` (a triangle soup's
//! corners). Texture coordinates and colours are stored as a palette of distinct values and an
//! index per render vertex when that is smaller (captured characters are often painted in a
//! handful of flat colours); values are compared bit for bit, so what comes back is what went in.
//!
//! In the owned types the fields stay plain vectors; [`Compact`] and [`Paletted`] are the rkyv
//! wrappers that archive them compactly, and deserialize them back to the same vectors.

#[cfg(not(feature = "alloc"))]
use crate::absent::Vec;
#[cfg(feature = "alloc")]
use alloc::vec::Vec;
use rkyv::with::ArchiveWith;
use rkyv::{Archive, Place};

/// Unsigned integers in `width` bytes each (little-endian), or none when entry `i` is `i`.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(rkyv::Serialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct IndexList {
    /// Bytes per entry: 0 (entry `i` is `i`), 1, 2 or 4.
    pub width: u8,
    /// Number of entries.
    pub count: u32,
    /// `count * width` bytes.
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
        let paletted = IndexList::new(&index);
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

    /// Whether the width is one of 0, 1, 2, 4 and the bytes hold exactly `count` entries of it
    /// (validation checks this before any [`get`](Self::get)).
    pub fn is_well_formed(&self) -> bool {
        matches!(self.width, 0 | 1 | 2 | 4)
            && self.bytes.len() as u64 == self.width as u64 * self.count.to_native() as u64
    }

    /// Entry `i` (below [`len`](Self::len), of a well-formed list).
    #[inline]
    pub fn get(&self, i: usize) -> u32 {
        let b = self.bytes.as_slice();
        match self.width {
            0 => i as u32,
            1 => b[i] as u32,
            2 => u16::from_le_bytes([b[2 * i], b[2 * i + 1]]) as u32,
            _ => u32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]]),
        }
    }

    /// Every entry in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = u32> + '_ {
        (0..self.len()).map(move |i| self.get(i))
    }

    /// The largest entry (0 for an empty list).
    pub fn largest(&self) -> u32 {
        match self.width {
            0 => self.count.to_native().saturating_sub(1),
            _ => self.iter().max().unwrap_or(0),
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

    /// Entry `i` (below [`len`](Self::len), of a validated list).
    #[inline]
    pub fn get(&self, i: usize) -> [f32; N] {
        self.values[self.index.get(i) as usize].map(|c| c.to_native())
    }
}

/// rkyv wrapper: a `Vec<u32>` or `Vec<[u32; 3]>` archived as an [`IndexList`] (corners flattened).
pub struct Compact;

/// rkyv wrapper: a `Vec<[f32; N]>` archived as a [`PaletteList`].
pub struct Paletted;

/// The flattened entries of an index field.
trait Indices {
    #[cfg(feature = "alloc")]
    fn flat(&self) -> Vec<u32>;
}

#[cfg(feature = "alloc")]
impl Indices for Vec<u32> {
    fn flat(&self) -> Vec<u32> {
        self.clone()
    }
}

#[cfg(feature = "alloc")]
impl Indices for Vec<[u32; 3]> {
    fn flat(&self) -> Vec<u32> {
        self.iter().flatten().copied().collect()
    }
}

#[cfg(not(feature = "alloc"))]
impl<T> Indices for Vec<T> {}

// The resolver keeps the list serialization built, so resolving needs no second pass (and
// without `alloc`, where nothing serializes, the list and so the resolver cannot exist).
impl<F: Indices> ArchiveWith<F> for Compact {
    type Archived = ArchivedIndexList;
    type Resolver = (IndexList, IndexListResolver);

    fn resolve_with(_: &F, (list, resolver): Self::Resolver, out: Place<ArchivedIndexList>) {
        list.resolve(resolver, out);
    }
}

#[cfg(feature = "alloc")]
impl<F: Indices, S> rkyv::with::SerializeWith<F, S> for Compact
where
    S: rkyv::rancor::Fallible + ?Sized,
    IndexList: rkyv::Serialize<S>,
{
    fn serialize_with(field: &F, serializer: &mut S) -> Result<Self::Resolver, S::Error> {
        let list = IndexList::new(&field.flat());
        let resolver = rkyv::Serialize::serialize(&list, serializer)?;
        Ok((list, resolver))
    }
}

#[cfg(feature = "alloc")]
impl<D> rkyv::with::DeserializeWith<ArchivedIndexList, Vec<u32>, D> for Compact
where
    D: rkyv::rancor::Fallible + ?Sized,
{
    fn deserialize_with(field: &ArchivedIndexList, _: &mut D) -> Result<Vec<u32>, D::Error> {
        Ok(field.iter().collect())
    }
}

#[cfg(feature = "alloc")]
impl<D> rkyv::with::DeserializeWith<ArchivedIndexList, Vec<[u32; 3]>, D> for Compact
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
        Ok((0..field.len()).map(|i| field.get(i)).collect())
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
