//! The library's error type: a kind a caller can match, a message for people, and the chain of
//! places it happened in ("manifest fox.toml: clip 'walk': frame 12: ...").
//!
//! Like `std::io::Error`, one type serves every stage: what a caller decides on is the
//! [`ErrorKind`] (a bad file, an unsupported feature, a wrong setting, inconsistent data, a solve
//! that failed, a pack that cannot be read); the message and context say exactly what and where.

use std::fmt;
use std::path::Path;

/// What kind of failure an [`Error`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// A file or folder could not be read, written or created.
    Io,
    /// A source file (OBJ, glTF, BVH, a frame file) is malformed.
    Malformed,
    /// A source uses a feature surfpack does not support.
    Unsupported,
    /// A manifest, edit file or control script is invalid: syntax, an unknown key, a setting out
    /// of range, a name that refers to nothing.
    Invalid,
    /// The data do not fit together: clips of different topologies, non-finite coordinates, a
    /// selection that picks no vertex.
    Inconsistent,
    /// An algorithm found no answer for sound input (e.g. no cycle in a clip, a singular system).
    Solve,
    /// A pack could not be encoded, opened or checked.
    Pack,
}

/// An error of the offline library.
#[derive(Debug)]
pub struct Error {
    kind: ErrorKind,
    message: String,
    /// Outermost last: each [`Context::context`] pushes one.
    context: Vec<String>,
    source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An error of `kind` saying `message`.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Error {
        Error {
            kind,
            message: message.into(),
            context: Vec::new(),
            source: None,
        }
    }

    /// A malformed source file.
    pub fn malformed(message: impl Into<String>) -> Error {
        Error::new(ErrorKind::Malformed, message)
    }

    /// An unsupported feature of a source.
    pub fn unsupported(message: impl Into<String>) -> Error {
        Error::new(ErrorKind::Unsupported, message)
    }

    /// An invalid manifest, edit or script setting.
    pub fn invalid(message: impl Into<String>) -> Error {
        Error::new(ErrorKind::Invalid, message)
    }

    /// Data that do not fit together.
    pub fn inconsistent(message: impl Into<String>) -> Error {
        Error::new(ErrorKind::Inconsistent, message)
    }

    /// An algorithm that found no answer.
    pub fn solve(message: impl Into<String>) -> Error {
        Error::new(ErrorKind::Solve, message)
    }

    /// A pack that could not be encoded, opened or checked; `source` is the reader's error.
    pub fn pack(source: impl std::error::Error + Send + Sync + 'static) -> Error {
        Error {
            message: source.to_string(),
            source: Some(Box::new(source)),
            ..Error::new(ErrorKind::Pack, "")
        }
    }

    /// `what` failed on `path` (e.g. "cannot read", "cannot write").
    pub fn io(what: &str, path: &Path, source: std::io::Error) -> Error {
        Error {
            message: format!("{what} {}: {source}", path.display()),
            source: Some(Box::new(source)),
            ..Error::new(ErrorKind::Io, "")
        }
    }

    /// What kind of failure this is.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The innermost message, without the context.
    pub fn message(&self) -> &str {
        &self.message
    }

    /// Adds a place the error happened in (shown before the message).
    pub fn context(mut self, context: impl Into<String>) -> Error {
        self.context.push(context.into());
        self
    }
}

impl fmt::Display for Error {
    /// One line: the context, outermost first, then the message.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for c in self.context.iter().rev() {
            write!(f, "{c}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source.as_deref().map(|e| e as _)
    }
}

impl From<surfpack_formats::Error> for Error {
    fn from(e: surfpack_formats::Error) -> Error {
        Error::pack(e)
    }
}

impl From<surfpack_runtime::Error> for Error {
    fn from(e: surfpack_runtime::Error) -> Error {
        Error::pack(e)
    }
}

/// Context for results and options, like `anyhow::Context` but keeping the [`ErrorKind`].
pub trait Context<T> {
    /// Adds `context` to the error.
    fn context(self, context: impl Into<String>) -> Result<T>;
    /// Adds the context `f` makes, only on error.
    fn with_context<C: Into<String>>(self, f: impl FnOnce() -> C) -> Result<T>;
}

impl<T> Context<T> for Result<T> {
    fn context(self, context: impl Into<String>) -> Result<T> {
        self.map_err(|e| e.context(context))
    }

    fn with_context<C: Into<String>>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.map_err(|e| e.context(f()))
    }
}

/// Returns early with an [`Error`] of the given kind: `fail!(invalid, "window = {w} ...")`.
#[macro_export]
#[doc(hidden)]
macro_rules! fail {
    ($kind:ident, $($arg:tt)+) => {
        return Err($crate::error::Error::$kind(format!($($arg)+)))
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_reads_outermost_first_and_keeps_the_kind() {
        let e: Result<()> = Err(Error::invalid("window must be at least 1"));
        let e = e.context("[transitions]").context("manifest fox.toml").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Invalid);
        assert_eq!(e.to_string(), "manifest fox.toml: [transitions]: window must be at least 1");
        assert_eq!(e.message(), "window must be at least 1");
    }

    #[test]
    fn io_errors_name_the_file_and_keep_the_cause() {
        let cause = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let e = Error::io("cannot read", Path::new("a/b.obj"), cause);
        assert_eq!(e.kind(), ErrorKind::Io);
        assert!(e.to_string().contains("a/b.obj"), "{e}");
        assert!(std::error::Error::source(&e).is_some());
    }
}
