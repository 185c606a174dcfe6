//! Opening a pack file by memory map (`std` feature).

use crate::Pack;
use std::borrow::ToOwned;
use std::fmt;
use std::path::{Path, PathBuf};
use surfpack_formats::PackError;

/// A pack file mapped read-only into memory and validated once.
pub struct MappedPack {
    map: memmap2::Mmap,
}

/// Why a pack file could not be opened.
#[derive(Debug)]
pub enum OpenError {
    Io { path: PathBuf, error: std::io::Error },
    Invalid { path: PathBuf, error: PackError },
}

impl fmt::Display for OpenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OpenError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            OpenError::Invalid { path, error } => write!(f, "{}: {error}", path.display()),
        }
    }
}

impl std::error::Error for OpenError {}

impl MappedPack {
    /// Maps `path` and validates it (header, checksum, archive, semantics).
    pub fn open(path: impl AsRef<Path>) -> Result<Self, OpenError> {
        let path = path.as_ref();
        let io = |error| OpenError::Io {
            path: path.to_owned(),
            error,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        // SAFETY: the builder never rewrites a pack in place (it writes a new file and renames
        // it over the old one), so the mapped bytes do not change under us.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
        Pack::from_bytes(&map).map_err(|error| OpenError::Invalid {
            path: path.to_owned(),
            error,
        })?;
        Ok(MappedPack { map })
    }

    /// The validated pack.
    pub fn pack(&self) -> Pack<'_> {
        // SAFETY: `open` validated exactly these bytes, and a read-only map does not change.
        unsafe { Pack::from_validated(&self.map) }
    }

    /// The raw bytes of the file.
    pub fn bytes(&self) -> &[u8] {
        &self.map
    }
}
