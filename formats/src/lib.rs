//! The surfpack pack format: a 32-byte header, then an rkyv archive read in place.
//!
//! - [`header`]: magic, version, flags, payload length and xxh3-64 checksum.
//! - [`pack`]: the archived contents (topology, clips, quantized or coded positions).
//! - [`coding`]: residuals, alphabet and rANS stream of coded positions, shared by coder and decoder.
//! - [`validate`]: checks any `&[u8]` once and hands back the zero-copy root.
//! - [`write`](mod@write): quantizes frames, serializes and (with `std`) writes files atomically.
//!
//! `docs/FORMAT.md` at the repository root specifies the bytes for readers in other languages.
#![no_std]
#![forbid(unsafe_code)]

extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub use rkyv;

pub mod coding;
pub mod header;
pub mod pack;
mod read;
pub mod write;

pub use header::{Header, FORMAT_VERSION, HEADER_LEN, MAGIC, PAYLOAD_ALIGN};
pub use pack::{
    ArchivedBlendCorrections, ArchivedBridge, ArchivedClip, ArchivedLearnedBasis, ArchivedMotion, ArchivedPackContents,
    ArchivedParametricSpace, ArchivedPositionEncoding, ArchivedPredictivePositions, ArchivedQuantizedPositions,
    ArchivedRenderLayout, ArchivedTexture, ArchivedTopology, ArchivedTransition, BlendCorrections, Bridge, Clip,
    LearnedBasis, Motion, PackContents, ParameterAxis, ParametricSpace, PositionEncoding, PredictivePositions,
    QuantizedPositions, RenderLayout, RootKey, Texture, Topology, Transition,
};
pub use read::{validate, Checksum};

use alloc::string::String;

/// Everything that can be wrong with a pack's bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PackError {
    /// The file does not start with [`MAGIC`]; `found` holds the first `len` bytes.
    BadMagic { found: [u8; 8], len: usize },
    /// A format version this build does not read.
    UnsupportedVersion { found: u32, supported: u32 },
    /// Header flags this build does not know.
    UnknownFlags { flags: u32 },
    /// Fewer bytes than the header announces.
    Truncated { expected: u64, found: u64 },
    /// More bytes than the header announces.
    TrailingBytes { expected: u64, found: u64 },
    /// The payload is not 16-byte aligned in memory (offset from alignment given).
    Misaligned { offset: u8 },
    /// The payload's xxh3-64 differs from the header's.
    ChecksumMismatch { stored: u64, computed: u64 },
    /// The archive is not a well-formed pack of this version.
    InvalidArchive { reason: String },
    /// The topology contradicts itself.
    InconsistentTopology { reason: String },
    /// A clip contradicts itself or the topology.
    InconsistentClip { clip: String, reason: String },
    /// A learned basis, parametric space or transition contradicts the rest of the pack.
    InconsistentSection { section: String, reason: String },
}

impl core::fmt::Display for PackError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            PackError::BadMagic { found, len } => {
                write!(
                    f,
                    "bad magic: not a surfpack pack (starts with {:02x?}, expected \"SURFPACK\")",
                    &found[..*len]
                )
            }
            PackError::UnsupportedVersion { found, supported } => {
                write!(f, "unsupported version {found}, this build reads {supported}")
            }
            PackError::UnknownFlags { flags } => write!(f, "unknown header flags {flags:#010x}"),
            PackError::Truncated { expected, found } => {
                write!(f, "truncated: expected {expected} bytes, found {found}")
            }
            PackError::TrailingBytes { expected, found } => {
                write!(f, "trailing bytes: expected {expected} bytes, found {found}")
            }
            PackError::Misaligned { offset } => {
                write!(
                    f,
                    "payload is not 16-byte aligned in memory (off by {offset}); copy it into an aligned buffer"
                )
            }
            PackError::ChecksumMismatch { stored, computed } => {
                write!(
                    f,
                    "checksum mismatch: header says {stored:016x}, payload hashes to {computed:016x}"
                )
            }
            PackError::InvalidArchive { reason } => write!(f, "invalid archive: {reason}"),
            PackError::InconsistentTopology { reason } => write!(f, "inconsistent topology: {reason}"),
            PackError::InconsistentClip { clip, reason } => write!(f, "inconsistent clip '{clip}': {reason}"),
            PackError::InconsistentSection { section, reason } => write!(f, "inconsistent {section}: {reason}"),
        }
    }
}

impl core::error::Error for PackError {}
