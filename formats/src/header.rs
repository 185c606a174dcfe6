//! The fixed 32-byte little-endian header in front of every pack.
//!
//! ```text
//! offset size field
//!      0    8 magic          b"SURFPACK"
//!      8    4 version        u32, FORMAT_VERSION
//!     12    4 flags          u32, must be 0 (none defined yet)
//!     16    8 payload_len    u64, bytes of the rkyv archive that follows
//!     24    8 checksum       u64, xxh3-64 (seed 0) of the payload
//! ```
//! The payload starts at byte 32, so a page-aligned mapping gives it the 16-byte alignment the
//! archive needs.

use crate::PackError;

/// The eight bytes every pack starts with.
pub const MAGIC: [u8; 8] = *b"SURFPACK";
/// The only format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 6;
/// Size of the header in bytes (a multiple of 16).
pub const HEADER_LEN: usize = 32;
/// Alignment the payload must have in memory.
pub const PAYLOAD_ALIGN: usize = 16;

/// A decoded pack header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub version: u32,
    pub flags: u32,
    pub payload_len: u64,
    pub checksum: u64,
}

impl Header {
    /// A header of the current version for `payload`.
    pub fn for_payload(payload: &[u8]) -> Header {
        Header {
            version: FORMAT_VERSION,
            flags: 0,
            payload_len: payload.len() as u64,
            checksum: checksum(payload),
        }
    }

    /// The 32 header bytes.
    pub fn to_bytes(&self) -> [u8; HEADER_LEN] {
        let mut out = [0u8; HEADER_LEN];
        out[0..8].copy_from_slice(&MAGIC);
        out[8..12].copy_from_slice(&self.version.to_le_bytes());
        out[12..16].copy_from_slice(&self.flags.to_le_bytes());
        out[16..24].copy_from_slice(&self.payload_len.to_le_bytes());
        out[24..32].copy_from_slice(&self.checksum.to_le_bytes());
        out
    }

    /// Parses and checks the header fields against the whole file `bytes`: magic, version,
    /// flags and exact length. Does not look at the payload.
    pub fn parse(bytes: &[u8]) -> Result<Header, PackError> {
        if bytes.len() < 8 || bytes[0..8] != MAGIC {
            let mut found = [0u8; 8];
            let n = bytes.len().min(8);
            found[..n].copy_from_slice(&bytes[..n]);
            return Err(PackError::BadMagic { found, len: n });
        }
        if bytes.len() < HEADER_LEN {
            return Err(PackError::Truncated {
                expected: HEADER_LEN as u64,
                found: bytes.len() as u64,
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
        let expected = (HEADER_LEN as u64).saturating_add(header.payload_len);
        let found = bytes.len() as u64;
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
