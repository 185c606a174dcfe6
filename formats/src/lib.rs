//! The surfpack pack format: a 48-byte header, an rkyv archive read in place (the index), then
//! the bulk section of big `u16` streams the archive points into.
//!
//! - [`header`]: magic, version, flags, payload length and xxh3-64 checksum.
//! - [`bulk`]: the bulk section and the spans the archive keeps of it.
//! - [`pack`]: the archived contents (topology, clips, quantized or coded positions).
//! - [`coding`]: residuals, alphabet and rANS stream of coded positions, shared by coder and decoder.
//! - [`validate`]: checks any `&[u8]` once and hands back the zero-copy root.
//! - [`write`](mod@write) (with `alloc`): quantizes frames, serializes and (with `std`) writes
//!   files atomically.
//! - [`message`]: error text in fixed buffers, so rejections are explained without an allocator.
//!
//! Features: `std` (default) adds file writing and implies `alloc`, which adds the owned types'
//! contents and serialization. With neither, reading and validation need no allocator at all.
//! `docs/FORMAT.md` at the repository root specifies the bytes for readers in other languages.
#![no_std]
// Errors carry their text in fixed buffers (no allocator), a few hundred bytes on the error path.
#![allow(clippy::result_large_err)]
#![forbid(unsafe_code)]

#[cfg(feature = "alloc")]
extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub use rkyv;

#[cfg(not(feature = "alloc"))]
mod absent;
pub mod bulk;
pub mod coding;
pub mod compact;
pub mod header;
pub mod message;
pub mod pack;
#[cfg(feature = "alloc")]
pub mod prefix;
#[cfg(feature = "alloc")]
pub mod rans;
mod read;
#[cfg(feature = "alloc")]
pub mod write;

#[cfg(feature = "alloc")]
pub use bulk::contents;
pub use bulk::{ArchivedSpan, Span};
pub use compact::{ArchivedIndexList, ArchivedPaletteList, IndexList, PaletteList};
pub use header::{Header, FORMAT_VERSION, HEADER_LEN, MAGIC, PAYLOAD_ALIGN};
pub use message::{ArchiveError, Message};
pub use pack::{
    ArchivedBlendCorrections, ArchivedBridge, ArchivedClip, ArchivedDisplacementModes, ArchivedJointTree,
    ArchivedLearnedBasis, ArchivedModalPositions, ArchivedMotion, ArchivedPackContents, ArchivedParametricSpace,
    ArchivedPositionEncoding, ArchivedPredictivePositions, ArchivedQuantizedPositions, ArchivedRenderLayout,
    ArchivedSkin, ArchivedSkinnedPositions, ArchivedTexture, ArchivedTopology, ArchivedTransition, BlendCorrections,
    Bridge, Clip, DisplacementModes, JointTree, LearnedBasis, ModalPositions, Motion, PackContents, ParameterAxis,
    ParametricSpace, PositionEncoding, PredictivePositions, QuantizedPositions, RenderLayout, RootKey, Skin,
    SkinnedPositions, Texture, Topology, Transition,
};
pub use read::{
    validate, validate_archive, validate_parts, Checksum, MAX_ANGLE, MAX_FPS, MAX_MAGNITUDE, MAX_SECONDS, MIN_FPS,
    MIN_LEVER,
};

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
    /// The header's archive and bulk section do not fit its payload.
    BadSections { reason: Message },
    /// The payload is not 16-byte aligned in memory (offset from alignment given).
    Misaligned { offset: u8 },
    /// A streaming reader's buffer for the archive is smaller than the archive.
    IndexBufferTooSmall { needed: u64, found: u64 },
    /// A streaming reader's storage failed to read `len` bytes at `offset`.
    Storage { offset: u64, len: u64 },
    /// The payload's xxh3-64 differs from the header's.
    ChecksumMismatch { stored: u64, computed: u64 },
    /// The archive is not a well-formed pack of this version; `reason` names the failed check
    /// and the path to it (fields, indices), innermost first.
    InvalidArchive { reason: Message },
    /// The topology contradicts itself.
    InconsistentTopology { reason: Message },
    /// A clip contradicts itself or the topology, or holds a value outside the bounds.
    InconsistentClip { clip: Message, reason: Message },
    /// A learned basis, parametric space or transition contradicts the rest of the pack, or
    /// holds a value outside the bounds.
    InconsistentSection { section: Message, reason: Message },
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
            PackError::BadSections { reason } => write!(f, "bad header sections: {reason}"),
            PackError::IndexBufferTooSmall { needed, found } => write!(
                f,
                "the archive (index) takes {needed} bytes, the buffer given for it has {found}"
            ),
            PackError::Storage { offset, len } => write!(f, "storage failed to read {len} bytes at offset {offset}"),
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
