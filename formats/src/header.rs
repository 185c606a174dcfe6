//! The fixed 48-byte little-endian header in front of every pack.
//!
//! ```text
//! offset size field
//!      0    8 magic          b"SURFPACK"
//!      8    4 version        u32, FORMAT_VERSION
//!     12    4 flags          u32, must be 0 (none defined yet)
//!     16    8 payload_len    u64, bytes after the header: archive, padding, bulk section
//!     24    8 checksum       u64, xxh3-64 (seed 0) of the payload
//!     32    8 archive_len    u64, bytes of the rkyv archive (the index) at byte 48
//!     40    8 reserved       u64, must be 0
//! ```
//! The archive starts at byte 48, so a page-aligned mapping gives it the 16-byte alignment it
//! needs. The bulk section ([`crate::bulk`]) follows at the next multiple of 16 (zero padding)
//! and runs to the end of the file; its length is even (`u16` words).

use crate::PackError;

/// The eight bytes every pack starts with.
pub const MAGIC: [u8; 8] = *b"SURFPACK";
/// The only format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 15;
/// Size of the header in bytes (a multiple of 16).
pub const HEADER_LEN: usize = 48;
/// Alignment the payload must have in memory.
pub const PAYLOAD_ALIGN: usize = 16;

/// A decoded pack header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub version: u32,
    pub flags: u32,
    pub payload_len: u64,
    pub checksum: u64,
    /// Bytes of the archive at the start of the payload.
    pub archive_len: u64,
}

impl Header {
    /// A header of the current version for `payload`, whose first `archive_len` bytes are the
    /// archive.
    pub fn for_payload(payload: &[u8], archive_len: usize) -> Header {
        Header {
            version: FORMAT_VERSION,
            flags: 0,
            payload_len: payload.len() as u64,
            checksum: checksum(payload),
            archive_len: archive_len as u64,
        }
    }

    /// Offset of the bulk section from the start of the payload: the archive rounded up to 16.
    pub fn bulk_offset(&self) -> u64 {
        self.archive_len
            .div_ceil(PAYLOAD_ALIGN as u64)
            .saturating_mul(PAYLOAD_ALIGN as u64)
    }

    /// Bytes of the bulk section.
    pub fn bulk_len(&self) -> u64 {
        self.payload_len.saturating_sub(self.bulk_offset())
    }

    /// The 32 header bytes.
    pub fn to_bytes(&self) -> [u8; HEADER_LEN] {
        let mut out = [0u8; HEADER_LEN];
        out[0..8].copy_from_slice(&MAGIC);
        out[8..12].copy_from_slice(&self.version.to_le_bytes());
        out[12..16].copy_from_slice(&self.flags.to_le_bytes());
        out[16..24].copy_from_slice(&self.payload_len.to_le_bytes());
        out[24..32].copy_from_slice(&self.checksum.to_le_bytes());
        out[32..40].copy_from_slice(&self.archive_len.to_le_bytes());
        out
    }

    /// Parses and checks the header fields against the whole file `bytes`: magic, version,
    /// flags, sections and exact length. Does not look at the payload.
    pub fn parse(bytes: &[u8]) -> Result<Header, PackError> {
        Self::parse_prefix(bytes, bytes.len() as u64)
    }

    /// Like [`Header::parse`] from the file's first bytes (`bytes`, at least [`HEADER_LEN`] of
    /// them unless the file is shorter) and its length `file_len`, for readers without the
    /// whole file in memory.
    pub fn parse_prefix(bytes: &[u8], file_len: u64) -> Result<Header, PackError> {
        if bytes.len() < 8 || bytes[0..8] != MAGIC {
            let mut found = [0u8; 8];
            let n = bytes.len().min(8);
            found[..n].copy_from_slice(&bytes[..n]);
            return Err(PackError::BadMagic { found, len: n });
        }
        if bytes.len() < HEADER_LEN || file_len < HEADER_LEN as u64 {
            return Err(PackError::Truncated {
                expected: HEADER_LEN as u64,
                found: file_len.min(bytes.len() as u64),
            });
        }
        let u32_at = |o: usize| u32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
        let u64_at = |o: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&bytes[o..o + 8]);
            u64::from_le_bytes(b)
        };
        let header = Header {
            version: u32_at(8),
            flags: u32_at(12),
            payload_len: u64_at(16),
            checksum: u64_at(24),
            archive_len: u64_at(32),
        };
        if header.version != FORMAT_VERSION {
            return Err(PackError::UnsupportedVersion {
                found: header.version,
                supported: FORMAT_VERSION,
            });
        }
        if header.flags != 0 {
            return Err(PackError::UnknownFlags { flags: header.flags });
        }
        let reserved = u64_at(40);
        if reserved != 0 {
            return Err(PackError::BadSections {
                reason: crate::message::message!("reserved header word is {reserved:#x}, must be 0"),
            });
        }
        let (archive, payload) = (header.archive_len, header.payload_len);
        if header.bulk_offset() > payload || !header.bulk_len().is_multiple_of(2) {
            return Err(PackError::BadSections {
                reason: crate::message::message!(
                    "archive of {archive} bytes does not leave an even bulk section in a payload of {payload}"
                ),
            });
        }
        let expected = (HEADER_LEN as u64).saturating_add(header.payload_len);
        let found = file_len;
        if found < expected {
            return Err(PackError::Truncated { expected, found });
        }
        if found > expected {
            return Err(PackError::TrailingBytes { expected, found });
        }
        Ok(header)
    }
}

/// The payload checksum: xxh3-64 with seed 0.
pub fn checksum(payload: &[u8]) -> u64 {
    xxhash_rust::xxh3::xxh3_64(payload)
}

/// [`checksum`] of a payload read in pieces (a reader without the whole file in memory).
#[derive(Clone)]
pub struct PayloadHasher(xxhash_rust::xxh3::Xxh3);

impl Default for PayloadHasher {
    fn default() -> Self {
        PayloadHasher(xxhash_rust::xxh3::Xxh3::new())
    }
}

impl PayloadHasher {
    /// Adds the next bytes of the payload.
    pub fn update(&mut self, bytes: &[u8]) {
        self.0.update(bytes);
    }
    /// The checksum of everything added.
    pub fn finish(&self) -> u64 {
        self.0.digest()
    }
}
