//! Playing a pack without a memory map: storage read by position (an SD card, raw flash, a
//! file) and a caller-given page buffer. [`Pack::from_storage`] loads the archive (the index) into
//! a caller buffer and validates it; sampling then reads the bulk streams it needs through the
//! page buffer of its [`crate::Scratch`]. Each clip's frames are one run of the bulk section
//! and playback reads them in order, so the reads are sequential.

use crate::Pack;
use surfpack_formats::{ArchivedSpan, Checksum, Header, PackError, HEADER_LEN};

/// Storage read by position. `read_at` must fill all of `buf` or fail; it takes `&self` so a
/// pack can keep a shared reference (use a `Cell` or a lock for a driver that needs state).
pub trait ReadAt {
    /// The storage's size in bytes (the pack file's length).
    fn size(&self) -> u64;
    /// Fills `buf` with the bytes at `offset`.
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> Result<(), StorageError>;
}

/// A read that [`ReadAt`] could not do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StorageError;

/// Bytes in memory read as storage (tests, and packs already in RAM): pass `&bytes` of a
/// `bytes: &[u8]`.
impl ReadAt for &[u8] {
    fn size(&self) -> u64 {
        self.len() as u64
    }
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> Result<(), StorageError> {
        let start = usize::try_from(offset).map_err(|_| StorageError)?;
        let end = start.checked_add(buf.len()).ok_or(StorageError)?;
        buf.copy_from_slice(self.get(start..end).ok_or(StorageError)?);
        Ok(())
    }
}

/// A file read with positioned reads (no seek state, no map).
#[cfg(all(feature = "std", unix))]
impl ReadAt for std::fs::File {
    fn size(&self) -> u64 {
        self.metadata().map_or(0, |m| m.len())
    }
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> Result<(), StorageError> {
        std::os::unix::fs::FileExt::read_exact_at(self, buf, offset).map_err(|_| StorageError)
    }
}

/// Where a pack's bulk section is.
#[derive(Clone, Copy)]
pub(crate) enum Bulk<'a> {
    /// In memory (a map or a buffer): the section's words.
    Mapped(&'a [u16]),
    /// In storage from byte `at` (its spans were checked against its length at open).
    Streamed { store: &'a dyn ReadAt, at: u64 },
}

/// The words of one stream, wherever they are.
pub(crate) enum Stream<'a, 'p> {
    Mapped(&'a [u16]),
    Paged(Paged<'a, 'p>),
}

impl<'a> Bulk<'a> {
    /// Words `range` of `span` (relative to its start, clipped to it) when the section is in
    /// memory; `None` when it is in storage.
    pub(crate) fn in_memory(&self, span: &ArchivedSpan, range: core::ops::Range<usize>) -> Option<&'a [u16]> {
        let (first, len) = clipped(span, range);
        match *self {
            // Spans were checked against the section at open; `get` keeps a caller's odd slice
            // (no words at all) in bounds too.
            Bulk::Mapped(words) => Some(words.get(first..first + len).unwrap_or(&[])),
            Bulk::Streamed { .. } => None,
        }
    }

    /// Words `range` of `span` (relative to its start, clipped to it), read through `page` when
    /// the section is in storage.
    pub(crate) fn stream<'p>(
        &self,
        span: &ArchivedSpan,
        range: core::ops::Range<usize>,
        page: &'p mut [u16],
    ) -> Stream<'a, 'p> {
        if let Some(words) = self.in_memory(span, range.clone()) {
            return Stream::Mapped(words);
        }
        let (first, len) = clipped(span, range);
        let Bulk::Streamed { store, at } = *self else {
            unreachable!("a section not in memory is in storage")
        };
        Stream::Paged(Paged {
            store,
            at: at + 2 * first as u64,
            len,
            page,
            first: 0,
            filled: 0,
            failed: None,
        })
    }

    /// Reads words `start..start + out.len()` of `span` into `out` (zeros past its end).
    pub(crate) fn read_into(
        &self,
        span: &ArchivedSpan,
        start: usize,
        out: &mut [u16],
    ) -> Result<(), crate::SampleError> {
        let (first, n) = clipped(span, start..start + out.len());
        out[n..].fill(0);
        match *self {
            Bulk::Mapped(words) => {
                let src = words.get(first..first + n).unwrap_or(&[]);
                out[..src.len()].copy_from_slice(src);
                Ok(())
            }
            Bulk::Streamed { store, at } => read_words(store, at + 2 * first as u64, &mut out[..n])
                .map_err(|(offset, len)| crate::SampleError::Storage { offset, len }),
        }
    }
}

/// The first section word and the number of words of `range` (relative to `span`'s start)
/// clipped to the span.
fn clipped(span: &ArchivedSpan, range: core::ops::Range<usize>) -> (usize, usize) {
    let len = span.words() as usize;
    let end = range.end.min(len);
    let start = range.start.min(end);
    (span.offset.to_native() as usize + start, end - start)
}

/// Fills `out` with the little-endian words at byte `offset` of `store` (the runtime only builds
/// for little-endian targets, see `decode.rs`, so the bytes are the words); on failure, the read's
/// offset and length.
fn read_words(store: &dyn ReadAt, offset: u64, out: &mut [u16]) -> Result<(), (u64, u64)> {
    let bytes = words_as_bytes_mut(out);
    store.read_at(offset, bytes).map_err(|_| (offset, bytes.len() as u64))
}

/// A stream read through a page buffer as it is decoded: a read of up to the page's length each
/// time the decoder passes the end of what is loaded.
pub(crate) struct Paged<'a, 'p> {
    store: &'a dyn ReadAt,
    /// Byte offset of the stream's first word in storage.
    at: u64,
    /// Words in the stream.
    len: usize,
    page: &'p mut [u16],
    /// Stream index of `page[0]`, and how many words are loaded.
    first: usize,
    filled: usize,
    /// The read that failed, if one did (its words then read as 0).
    failed: Option<(u64, u64)>,
}

impl<'a, 'p> Paged<'a, 'p> {
    /// The stream of the `len` words at byte 0 of `store`, read through `page` (for tests of
    /// the decoders that read through one).
    #[cfg(test)]
    pub(crate) fn of(store: &'a dyn ReadAt, len: usize, page: &'p mut [u16]) -> Self {
        Paged {
            store,
            at: 0,
            len,
            page,
            first: 0,
            filled: 0,
            failed: None,
        }
    }

    /// Word `i` of the stream (0 past its end).
    #[inline]
    pub(crate) fn word(&mut self, i: usize) -> u16 {
        if i.wrapping_sub(self.first) >= self.filled {
            if i >= self.len {
                return 0;
            }
            self.load(i);
        }
        self.page.get(i.wrapping_sub(self.first)).copied().unwrap_or(0)
    }

    /// Loads the page with words from `i` on.
    #[cold]
    fn load(&mut self, i: usize) {
        let n = self.page.len().min(self.len - i);
        let page = &mut self.page[..n];
        if let Err(failed) = read_words(self.store, self.at + 2 * i as u64, page) {
            self.failed.get_or_insert(failed);
            page.fill(0);
        }
        self.first = i;
        self.filled = n;
    }

    /// The whole stream in the page, read at once where it fits (one read, or none when the page
    /// holds it already); `None` where it does not fit. After a failed read its words are 0
    /// ([`Paged::result`] tells).
    pub(crate) fn whole(&mut self) -> Option<&[u16]> {
        if self.len > self.page.len() {
            return None;
        }
        if self.len > 0 && (self.first != 0 || self.filled < self.len) {
            self.load(0);
        }
        Some(&self.page[..self.len])
    }

    /// The first failed read as a sampling error.
    pub(crate) fn result(&self) -> Result<(), crate::SampleError> {
        match self.failed {
            Some((offset, len)) => Err(crate::SampleError::Storage { offset, len }),
            None => Ok(()),
        }
    }

    /// Whether the page holds no word at all.
    pub(crate) fn no_page(&self) -> bool {
        self.page.is_empty() && self.len > 0
    }
}

/// `u16` words as their bytes (for reading into them).
fn words_as_bytes_mut(words: &mut [u16]) -> &mut [u8] {
    // SAFETY: u8 has alignment 1 and every bit pattern is a valid u8 and u16; the length is
    // exact and the borrow unique.
    unsafe { core::slice::from_raw_parts_mut(words.as_mut_ptr().cast(), words.len() * 2) }
}

/// `u16` words as their bytes (a stream's, for a decoder that reads bytes).
pub(crate) fn words_as_bytes(words: &[u16]) -> &[u8] {
    // SAFETY: u8 has alignment 1 and every bit pattern is a valid u8; the length is exact. The
    // pack is little-endian (the crate builds for little-endian targets only).
    unsafe { core::slice::from_raw_parts(words.as_ptr().cast(), words.len() * 2) }
}

impl<'a> Pack<'a> {
    /// Opens a pack from `store` without mapping it: reads the header and the archive (the
    /// index) into `index`, which must hold [`Header::archive_len`] bytes after its first 16-byte
    /// aligned address, and validates them as [`Pack::from_bytes`] does. With
    /// [`Checksum::Verify`] the rest of the payload is read once through `page` (any length;
    /// longer means fewer reads) and hashed with the archive. Sampling then reads the bulk streams through the page
    /// buffer of the scratch ([`crate::Scratch::with_page`]).
    pub fn from_storage(
        store: &'a dyn ReadAt,
        index: &'a mut [u8],
        page: &mut [u16],
        checksum: Checksum,
    ) -> Result<Pack<'a>, PackError> {
        let size = store.size();
        let mut head = [0u8; HEADER_LEN];
        let n = size.min(HEADER_LEN as u64) as usize;
        read(store, 0, &mut head[..n])?;
        let header = Header::parse_prefix(&head[..n], size)?;
        let skip = index
            .as_ptr()
            .align_offset(surfpack_formats::PAYLOAD_ALIGN)
            .min(index.len());
        let index = &mut index[skip..];
        let archive_len = header.archive_len;
        if (index.len() as u64) < archive_len {
            return Err(PackError::IndexBufferTooSmall {
                needed: archive_len + skip as u64,
                found: (index.len() + skip) as u64,
            });
        }
        let archive = &mut index[..archive_len as usize];
        read(store, HEADER_LEN as u64, archive)?;
        if checksum == Checksum::Verify {
            let computed = hash_payload(store, &header, archive, page)?;
            if computed != header.checksum {
                return Err(PackError::ChecksumMismatch {
                    stored: header.checksum,
                    computed,
                });
            }
        }
        let archive: &'a [u8] = archive;
        let root = surfpack_formats::validate_archive(archive, &header)?;
        let bulk = Bulk::Streamed {
            store,
            at: HEADER_LEN as u64 + header.bulk_offset(),
        };
        Ok(Pack::new(
            root,
            bulk,
            size as usize,
            header.checksum,
            archive_len as usize,
        ))
    }
}

fn read(store: &dyn ReadAt, offset: u64, buf: &mut [u8]) -> Result<(), PackError> {
    store.read_at(offset, buf).map_err(|_| PackError::Storage {
        offset,
        len: buf.len() as u64,
    })
}

/// xxh3-64 of the payload: the archive already in memory, the rest read through `page` (the
/// header's own 48 bytes when it is empty).
fn hash_payload(store: &dyn ReadAt, header: &Header, archive: &[u8], page: &mut [u16]) -> Result<u64, PackError> {
    let mut fallback = [0u8; HEADER_LEN];
    let buf: &mut [u8] = if page.is_empty() {
        &mut fallback
    } else {
        words_as_bytes_mut(page)
    };
    let mut hasher = surfpack_formats::header::PayloadHasher::default();
    hasher.update(archive);
    let mut at = archive.len() as u64;
    while at < header.payload_len {
        let n = (header.payload_len - at).min(buf.len() as u64) as usize;
        read(store, HEADER_LEN as u64 + at, &mut buf[..n])?;
        hasher.update(&buf[..n]);
        at += n as u64;
    }
    Ok(hasher.finish())
}
