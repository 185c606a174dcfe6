//! Opening a pack file by memory map (`std` feature).

use crate::Pack;
use std::borrow::ToOwned;
use std::boxed::Box;
use std::fmt;
use std::path::{Path, PathBuf};
use surfpack_formats::PackError;

self_cell::self_cell!(
    /// The map, and the pack validated from it that borrows it.
    struct MappedCell {
        owner: memmap2::Mmap,
        #[covariant]
        dependent: Pack,
    }
);

/// A pack file mapped read-only into memory and validated once.
pub struct MappedPack {
    cell: MappedCell,
}

/// Why a pack file could not be opened.
#[derive(Debug)]
pub enum OpenError {
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// (Boxed: the error's text lives in fixed buffers, hundreds of bytes.)
    Invalid {
        path: PathBuf,
        error: Box<PackError>,
    },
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
    /// Maps `path` read-only and validates it once (header, checksum, archive, semantics); the
    /// pack then reads the file's pages in place for as long as it lives.
    ///
    /// The file must not change while it is mapped. Replacing it is fine: surfpack's own builds
    /// write a new file and rename it over the old one, so an open map keeps reading the old,
    /// still valid pack. Rewriting it in place from another process is not: the bytes change
    /// under a pack that was validated, and if the file is truncated, reading a page past its
    /// new end raises SIGBUS on Linux, which ends the process instead of returning an error.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, OpenError> {
        let path = path.as_ref();
        let io = |error| OpenError::Io {
            path: path.to_owned(),
            error,
        };
        // Opening a FIFO would block until a writer comes, and a device has no fixed length to map.
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_file() {
            return Err(io(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "not a regular file",
            )));
        }
        let file = std::fs::File::open(path).map_err(io)?;
        // SAFETY: a map is only sound while no one modifies or truncates the file. surfpack never
        // rewrites a pack in place (builds write a new file and rename it over the old one);
        // what another process may do is the caller's to rule out, as the rustdoc above says.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io)?;
        let cell = MappedCell::try_new(map, |map| Pack::from_bytes(map)).map_err(|error| OpenError::Invalid {
            path: path.to_owned(),
            error: Box::new(error),
        })?;
        Ok(MappedPack { cell })
    }

    /// The validated pack.
    pub fn pack(&self) -> Pack<'_> {
        *self.cell.borrow_dependent()
    }

    /// The raw bytes of the file.
    pub fn bytes(&self) -> &[u8] {
        self.cell.borrow_owner()
    }
}
