//! The bulk section (format version 7): the big `u16` streams (clip frames, displacement modes,
//! correction and bridge weights) live after the archive instead of inside it, and the archive
//! holds a [`Span`] for each. A reader with a memory map reads them in place as before; a reader
//! without one loads only the archive (the index, a few kilobytes to a few hundred) and reads the
//! streams it plays through a small page buffer ([`crate::header`] has the layout).
//!
//! In the owned types these fields stay `Vec<u16>`; [`InBulk`] is the rkyv wrapper that writes
//! their words into the bulk section while the archive is serialized ([`crate::write`]) and
//! archives a [`Span`] in their place. Deserializing gives empty vectors; [`crate::contents`]
//! fills them from the bulk section.

#[cfg(not(feature = "alloc"))]
use crate::absent::Vec;
#[cfg(feature = "alloc")]
use alloc::vec::Vec;
use rkyv::with::ArchiveWith;
use rkyv::{Archive, Place};

/// Where a stream's `u16` words lie in the bulk section: `len` words from word `offset` (8 bytes,
/// aligned to 4: the size and alignment of the archived `Vec` it replaced).
#[derive(Archive, Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "alloc", derive(rkyv::Serialize))]
#[rkyv(derive(Debug, Clone, Copy, PartialEq, Eq))]
pub struct Span {
    /// First word, counted from the start of the bulk section.
    pub offset: u32,
    /// Number of words.
    pub len: u32,
}

impl ArchivedSpan {
    /// The words of this span as a range of the bulk section's words, if it lies inside a
    /// section of `words` words.
    pub fn range_in(&self, words: u64) -> Option<core::ops::Range<usize>> {
        let (offset, len) = (self.offset.to_native() as u64, self.len.to_native() as u64);
        let end = offset.checked_add(len).filter(|&e| e <= words)?;
        Some(usize::try_from(offset).ok()?..usize::try_from(end).ok()?)
    }

    /// Number of words.
    pub fn words(&self) -> u64 {
        self.len.to_native() as u64
    }
}

/// rkyv wrapper: a `Vec<u16>` field archived as a [`Span`] of the bulk section.
pub struct InBulk;

/// What [`InBulk`] needs from the serializer: somewhere to append the words.
#[cfg(feature = "alloc")]
pub trait BulkSink {
    /// Appends `words` to the bulk section and returns the word offset they start at.
    fn append_bulk(&mut self, words: &[u16]) -> usize;
}

impl ArchiveWith<Vec<u16>> for InBulk {
    type Archived = ArchivedSpan;
    type Resolver = (Span, SpanResolver);

    fn resolve_with(_: &Vec<u16>, (span, resolver): Self::Resolver, out: Place<ArchivedSpan>) {
        span.resolve(resolver, out);
    }
}

#[cfg(feature = "alloc")]
impl<S> rkyv::with::SerializeWith<Vec<u16>, S> for InBulk
where
    S: rkyv::rancor::Fallible + BulkSink + ?Sized,
{
    fn serialize_with(field: &Vec<u16>, serializer: &mut S) -> Result<Self::Resolver, S::Error> {
        // Spans are u32 words (the same layout as an archived Vec): packs are limited far below
        // 2^32 words (8 GiB) by the builder's limits.
        let words = |n: usize| u32::try_from(n).expect("a pack's bulk section holds at most 2^32 words");
        let offset = words(serializer.append_bulk(field));
        let span = Span {
            offset,
            len: words(field.len()),
        };
        let resolver = rkyv::Serialize::serialize(&span, serializer)?;
        Ok((span, resolver))
    }
}

/// Deserializing leaves the words behind (an empty vector): they are not in the archive.
/// [`crate::contents`] reads them from the bulk section.
#[cfg(feature = "alloc")]
impl<D> rkyv::with::DeserializeWith<ArchivedSpan, Vec<u16>, D> for InBulk
where
    D: rkyv::rancor::Fallible + ?Sized,
{
    fn deserialize_with(_: &ArchivedSpan, _: &mut D) -> Result<Vec<u16>, D::Error> {
        Ok(Vec::new())
    }
}

/// The owned contents of a pack file `bytes` (16-byte aligned), the bulk streams included:
/// validation, then rkyv's deserialization, then each [`InBulk`] field read from its span.
#[cfg(feature = "alloc")]
pub fn contents(bytes: &[u8], checksum: crate::Checksum) -> Result<crate::PackContents, crate::PackError> {
    use crate::pack::{ArchivedPositionEncoding, PositionEncoding};
    let (root, bulk) = crate::read::validate_parts(bytes, checksum)?;
    let mut pack =
        rkyv::deserialize::<crate::PackContents, rkyv::rancor::Error>(root).expect("a validated archive deserializes");
    // Validation checked every span against the bulk section.
    let words = |span: &ArchivedSpan| -> Vec<u16> {
        let range = span.range_in(bulk.len() as u64 / 2).unwrap_or(0..0);
        bulk[2 * range.start..2 * range.end]
            .chunks_exact(2)
            .map(|w| u16::from_le_bytes([w[0], w[1]]))
            .collect()
    };
    for (clip, archived) in pack.clips.iter_mut().zip(root.clips.iter()) {
        match (&mut clip.positions, &archived.positions) {
            (PositionEncoding::QuantizedU16(q), ArchivedPositionEncoding::QuantizedU16(a)) => q.data = words(&a.data),
            (PositionEncoding::Predictive(p), ArchivedPositionEncoding::Predictive(a)) => p.data = words(&a.data),
            (PositionEncoding::Skinned(s), ArchivedPositionEncoding::Skinned(a)) => {
                s.points.data = words(&a.points.data)
            }
            (PositionEncoding::Modal(m), ArchivedPositionEncoding::Modal(a)) => {
                m.mean.data = words(&a.mean.data);
                m.weights = words(&a.weights);
            }
            _ => unreachable!("deserialization keeps each clip's encoding"),
        }
    }
    for (d, archived) in pack.displacements.iter_mut().zip(root.displacements.iter()) {
        d.modes = words(&archived.modes);
    }
    for (space, archived) in pack.spaces.iter_mut().zip(root.spaces.iter()) {
        if let (Some(c), Some(a)) = (space.corrections.as_mut(), archived.corrections.as_ref()) {
            c.weights = words(&a.weights);
        }
    }
    for (t, archived) in pack.transitions.iter_mut().zip(root.transitions.iter()) {
        if let (Some(b), Some(a)) = (t.bridge.as_mut(), archived.bridge.as_ref()) {
            b.weights = words(&a.weights);
        }
    }
    Ok(pack)
}
