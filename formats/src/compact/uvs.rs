//! Texture coordinates on a power-of-two grid (format 14, docs/FORMAT.md "Texture coordinate
//! lists"): when every coordinate is a multiple of `2^-bits` (the builder puts them on a grid of
//! a fraction of a texel), each is an integer, and render vertices numbered in the order the
//! triangles first use them sit next to the one before: the differences are small, coded with
//! the rANS stream. Otherwise, or when that is not smaller, the list is a [`PaletteList`].

#[cfg(not(feature = "alloc"))]
use crate::absent::Vec;
use crate::coding::{self, ReferenceDecoder, SYMBOLS};
use crate::compact::{ArchivedPaletteList, Entries, PaletteList};
#[cfg(feature = "alloc")]
use alloc::vec::Vec;
use rkyv::rend::u16_le;
use rkyv::with::ArchiveWith;
use rkyv::{Archive, Place};

/// [`UvList::kind`]: the entries are the palette's.
pub const PALETTE: u8 = 0;
/// [`UvList::kind`]: the entries are on the grid of `2^-bits`, coded.
pub const GRID: u8 = 1;
/// Finest grid a list may be on (`2^-MAX_BITS`).
pub const MAX_BITS: u8 = 24;
/// A grid list's decoded coordinates are clamped to this magnitude.
const LIMIT: f32 = 1.0e6;

/// Texture coordinates, one pair per render vertex.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(rkyv::Serialize, Debug, Clone, PartialEq))]
pub struct UvList {
    /// [`PALETTE`] or [`GRID`].
    pub kind: u8,
    /// For [`GRID`]: coordinate `(r, a)` is `q[r][a] * 2^-bits`, at most [`MAX_BITS`].
    pub bits: u8,
    /// For [`PALETTE`], the entries (empty otherwise).
    pub palette: PaletteList<2>,
    /// Entries.
    pub count: u32,
    /// For [`GRID`]: the rANS table ([`SYMBOLS`] entries) of the residuals.
    pub frequencies: Vec<u16>,
    /// For [`GRID`]: one rANS stream of `2 * count` residuals, value `2 r + a` being
    /// `q[r][a] - q[r - 1][a]` (`q[-1] = 0`), zigzag mapped.
    pub data: Vec<u16>,
}

#[cfg(feature = "alloc")]
impl UvList {
    /// `values` on the coarsest power-of-two grid that holds them exactly, coded, when that is
    /// smaller than their palette; else the palette.
    pub fn new(values: &[[f32; 2]]) -> Self {
        let palette = PaletteList::new(values);
        let palette_bytes = palette.values.len() * 8 + palette.index.bytes.len();
        let count = values.len() as u32;
        if let Some((bits, q)) = grid_of(values) {
            let residuals: Vec<u32> = (0..q.len())
                .map(|i| coding::zigzag(q[i].wrapping_sub(if i >= 2 { q[i - 2] } else { 0 })))
                .collect();
            let mut counts = [0u64; SYMBOLS];
            crate::rans::count(&residuals, &mut counts);
            let table = crate::rans::Table::from_counts(&counts);
            let mut data = Vec::new();
            crate::rans::encode_frame(&residuals, &table, &mut data);
            if data.len() * 2 + SYMBOLS * 2 < palette_bytes {
                return UvList {
                    kind: GRID,
                    bits,
                    palette: PaletteList::new(&[]),
                    count,
                    frequencies: table.frequencies.to_vec(),
                    data,
                };
            }
        }
        UvList {
            kind: PALETTE,
            bits: 0,
            palette,
            count,
            frequencies: Vec::new(),
            data: Vec::new(),
        }
    }
}

/// The coarsest grid `2^-bits` (`bits` at most [`MAX_BITS`]) every value is a multiple of, and
/// the values' integers (`x` then `y` of each), if any (within `2^30`).
#[cfg(feature = "alloc")]
fn grid_of(values: &[[f32; 2]]) -> Option<(u8, Vec<i32>)> {
    if values.is_empty() {
        return None;
    }
    (0..=MAX_BITS).find_map(|bits| {
        let scale = (1u64 << bits) as f64;
        values
            .iter()
            .flatten()
            .map(|&v| {
                let x = v as f64 * scale;
                (x.is_finite() && x.fract() == 0.0 && x.abs() < (1u64 << 30) as f64).then_some(x as i32)
            })
            .collect::<Option<Vec<i32>>>()
            .map(|q| (bits, q))
    })
}

impl core::fmt::Debug for ArchivedUvList {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("UvList")
            .field("kind", &self.kind)
            .field("bits", &self.bits)
            .field("palette", &self.palette)
            .field("count", &self.count.to_native())
            .field("data", &self.data.len())
            .finish()
    }
}

impl ArchivedUvList {
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.count.to_native() as usize
    }

    /// Whether there are no entries.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bytes the list's arrays take.
    pub fn bytes(&self) -> usize {
        self.palette.values.len() * 8 + self.palette.index.bytes.len() + 2 * (self.frequencies.len() + self.data.len())
    }

    /// Every entry in order (of a validated list; a corrupt grid stream decodes to wrong
    /// coordinates of at most `1e6`).
    pub fn iter(&self) -> UvEntries<'_> {
        if self.kind != GRID {
            return UvEntries {
                from: From::Palette(self.palette.index.iter(), &self.palette),
            };
        }
        let from = match coding::table_starts(self.frequencies.iter().map(|f| f.to_native())) {
            Some(start) => From::Grid {
                decoder: ReferenceDecoder::new(self.data.as_slice(), start),
                left: self.len(),
                last: [0; 2],
                scale: 1.0 / (1u32 << self.bits.min(MAX_BITS)) as f32,
            },
            None => From::Grid {
                decoder: ReferenceDecoder::new(&[][..], [0; SYMBOLS + 1]),
                left: 0,
                last: [0; 2],
                scale: 1.0,
            },
        };
        UvEntries { from }
    }
}

/// The entries of an [`ArchivedUvList`] in order.
pub struct UvEntries<'a> {
    from: From<'a>,
}

// Like `Entries`: a coded index's decoder makes the palette variant the larger; without `alloc`
// there is no box, and an iterator holds one of the two.
#[allow(clippy::large_enum_variant)]
enum From<'a> {
    Palette(Entries<'a>, &'a ArchivedPaletteList<2>),
    Grid {
        decoder: ReferenceDecoder<&'a [u16_le]>,
        left: usize,
        last: [i32; 2],
        scale: f32,
    },
}

impl Iterator for UvEntries<'_> {
    type Item = [f32; 2];

    fn next(&mut self) -> Option<[f32; 2]> {
        match &mut self.from {
            From::Palette(index, palette) => index.next().map(|p| palette.value(p)),
            From::Grid {
                decoder,
                left,
                last,
                scale,
            } => {
                *left = left.checked_sub(1)?;
                for q in last.iter_mut() {
                    *q = q.wrapping_add(coding::unzigzag(decoder.value()));
                }
                Some(last.map(|q| (q as f32 * *scale).clamp(-LIMIT, LIMIT)))
            }
        }
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = match &self.from {
            From::Palette(index, _) => index.len(),
            From::Grid { left, .. } => *left,
        };
        (left, Some(left))
    }
}

impl ExactSizeIterator for UvEntries<'_> {}

/// rkyv wrapper: a `Vec<[f32; 2]>` of texture coordinates archived as a [`UvList`].
pub struct UvCoded;

impl ArchiveWith<Vec<[f32; 2]>> for UvCoded {
    type Archived = ArchivedUvList;
    type Resolver = (UvList, <UvList as Archive>::Resolver);

    fn resolve_with(_: &Vec<[f32; 2]>, (list, resolver): Self::Resolver, out: Place<ArchivedUvList>) {
        list.resolve(resolver, out);
    }
}

#[cfg(feature = "alloc")]
impl<S> rkyv::with::SerializeWith<Vec<[f32; 2]>, S> for UvCoded
where
    S: rkyv::rancor::Fallible + ?Sized,
    UvList: rkyv::Serialize<S>,
{
    fn serialize_with(field: &Vec<[f32; 2]>, serializer: &mut S) -> Result<Self::Resolver, S::Error> {
        let list = UvList::new(field);
        let resolver = rkyv::Serialize::serialize(&list, serializer)?;
        Ok((list, resolver))
    }
}

#[cfg(feature = "alloc")]
impl<D> rkyv::with::DeserializeWith<ArchivedUvList, Vec<[f32; 2]>, D> for UvCoded
where
    D: rkyv::rancor::Fallible + ?Sized,
{
    fn deserialize_with(field: &ArchivedUvList, _: &mut D) -> Result<Vec<[f32; 2]>, D::Error> {
        Ok(field.iter().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;

    fn archived(values: &[[f32; 2]]) -> rkyv::util::AlignedVec {
        rkyv::to_bytes::<rkyv::rancor::Error>(&UvList::new(values)).unwrap()
    }

    #[test]
    fn coordinates_on_a_grid_are_coded_and_come_back_exactly() {
        // A chart of neighbours on a grid of 1/8192, as the builder snaps a 1024 texture's.
        let values: Vec<[f32; 2]> = (0..300)
            .map(|i| [(4000 + 3 * i) as f32 / 8192.0, (2000 + (i * 7) % 40) as f32 / 8192.0])
            .collect();
        let list = UvList::new(&values);
        assert_eq!((list.kind, list.bits), (GRID, 13));
        let bytes = archived(&values);
        let archived = rkyv::access::<ArchivedUvList, rkyv::rancor::Error>(&bytes).unwrap();
        assert!(archived.bytes() < values.len() * 8 / 2, "{} bytes", archived.bytes());
        assert_eq!(archived.iter().collect::<Vec<_>>(), values);
        assert_eq!(archived.iter().len(), values.len());
    }

    #[test]
    fn coordinates_off_any_grid_stay_a_palette() {
        let values = vec![[0.1f32, 0.2], [0.3, 1.0 / 3.0], [0.1, 0.2]];
        let list = UvList::new(&values);
        assert_eq!(list.kind, PALETTE);
        let bytes = archived(&values);
        let archived = rkyv::access::<ArchivedUvList, rkyv::rancor::Error>(&bytes).unwrap();
        assert_eq!(archived.iter().collect::<Vec<_>>(), values);
        // A few integers on a coarse grid are fewer bytes as a palette than a table and a stream.
        assert_eq!(UvList::new(&[[0.0, 1.0], [1.0, 1.0]]).kind, PALETTE);
    }
}
