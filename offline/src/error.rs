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
    /// The I/O error of [`ErrorKind::Io`].
    source: Option<Box<std::io::Error>>,
    /// The typed error this one was made from ([`Error::wrap`]), for [`Error::downcast_ref`].
    /// Its text is the message already, so it is not reported again as the `source()`.
    typed: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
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
            typed: None,
        }
    }

    /// An error of `kind` made from a module's typed error: its text is the message, and the
    /// error itself stays inspectable with [`Error::downcast_ref`].
    pub fn wrap(kind: ErrorKind, typed: impl std::error::Error + Send + Sync + 'static) -> Error {
        Error {
            typed: Some(Box::new(typed)),
            ..Error::new(kind, String::new())
        }
        .with_typed_message()
    }

    fn with_typed_message(mut self) -> Error {
        if let Some(t) = &self.typed {
            self.message = t.to_string();
        }
        self
    }

    /// The typed error this one was made from (e.g. a [`crate::geometry::selection::SelectionError`]
    /// or the I/O error), if it is an `E`.
    pub fn downcast_ref<E: std::error::Error + 'static>(&self) -> Option<&E> {
        if let Some(t) = &self.typed {
            return t.downcast_ref::<E>();
        }
        self.source
            .as_deref()
            .and_then(|e| (e as &(dyn std::error::Error + 'static)).downcast_ref::<E>())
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

    /// A pack that could not be encoded, opened or checked (the reader's error, as a message).
    pub fn pack(reader_error: impl fmt::Display) -> Error {
        Error::new(ErrorKind::Pack, reader_error.to_string())
    }

    /// `what` failed on `path` (e.g. "cannot read", "cannot write"). The I/O error is the
    /// [`source`](std::error::Error::source): `{:#}` in `anyhow` and the `surfpack` command
    /// print it after the message.
    pub fn io(what: &str, path: &Path, source: std::io::Error) -> Error {
        Error {
            source: Some(Box::new(source)),
            ..Error::new(ErrorKind::Io, format!("{what} {}", path.display()))
        }
    }

    /// What kind of failure this is.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The innermost message, without the context (and without the I/O error of
    /// [`ErrorKind::Io`], which is the source).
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
        self.source.as_deref().map(|e| e as &(dyn std::error::Error + 'static))
    }
}

impl From<surfpack_formats::PackError> for Error {
    fn from(e: surfpack_formats::PackError) -> Error {
        Error::wrap(ErrorKind::Pack, e)
    }
}

impl From<surfpack_formats::write::EncodeError> for Error {
    fn from(e: surfpack_formats::write::EncodeError) -> Error {
        Error::wrap(ErrorKind::Pack, e)
    }
}

impl From<surfpack_runtime::SampleError> for Error {
    fn from(e: surfpack_runtime::SampleError) -> Error {
        Error::wrap(ErrorKind::Pack, e)
    }
}

impl From<surfpack_runtime::OpenError> for Error {
    fn from(e: surfpack_runtime::OpenError) -> Error {
        Error::wrap(ErrorKind::Pack, e)
    }
}

/// Context for results and options, like `anyhow::Context` but keeping the [`ErrorKind`].
pub trait Context<T> {
    /// Adds `context` to the error.
    fn context(self, context: impl Into<String>) -> Result<T>;
    /// Adds the context `f` makes, only on error.
    fn with_context<C: Into<String>>(self, f: impl FnOnce() -> C) -> Result<T>;
}

impl<T, E: Into<Error>> Context<T> for Result<T, E> {
    fn context(self, context: impl Into<String>) -> Result<T> {
        self.map_err(|e| e.into().context(context))
    }

    fn with_context<C: Into<String>>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.map_err(|e| e.into().context(f()))
    }
}

/// Names the file of an I/O failure: `std::fs::read(path).at("cannot read", path)?`.
pub trait IoContext<T> {
    /// `what` failed on `path`.
    fn at(self, what: &str, path: &Path) -> Result<T>;
}

impl<T> IoContext<T> for std::io::Result<T> {
    fn at(self, what: &str, path: &Path) -> Result<T> {
        self.map_err(|e| Error::io(what, path, e))
    }
}

/// An absent value as an error of a kind: `pack.clip(i).or_fail(Error::inconsistent, "...")`.
pub trait OrFail<T> {
    /// `make(message)` when `None`.
    fn or_fail(self, make: fn(String) -> Error, message: impl Into<String>) -> Result<T>;
}

impl<T> OrFail<T> for Option<T> {
    fn or_fail(self, make: fn(String) -> Error, message: impl Into<String>) -> Result<T> {
        self.ok_or_else(|| make(message.into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_reads_outermost_first_and_keeps_the_kind() {
        let e: Result<()> = Err(Error::invalid("window must be at least 1"));
        let e = e.context("[transitions]").context("manifest fox.toml").unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Invalid);
        assert_eq!(
            e.to_string(),
            "manifest fox.toml: [transitions]: window must be at least 1"
        );
        assert_eq!(e.message(), "window must be at least 1");
    }

    #[test]
    fn io_errors_name_the_file_and_keep_the_cause() {
        let cause = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let e = Error::io("cannot read", Path::new("a/b.obj"), cause);
        assert_eq!(e.kind(), ErrorKind::Io);
        assert_eq!(e.to_string(), "cannot read a/b.obj");
        let cause = std::error::Error::source(&e).unwrap();
        assert_eq!(cause.to_string(), "gone");
        assert_eq!(
            e.downcast_ref::<std::io::Error>().unwrap().kind(),
            std::io::ErrorKind::NotFound
        );
    }

    #[test]
    fn wrapped_errors_keep_the_typed_error_and_print_once() {
        use crate::geometry::selection::SelectionError;
        let empty = || SelectionError::Empty {
            edit: "lift".into(),
            what: "handle".into(),
        };
        let e: Error = empty().into();
        assert_eq!(e.kind(), ErrorKind::Inconsistent);
        assert!(
            matches!(e.downcast_ref::<SelectionError>(), Some(SelectionError::Empty { edit, .. }) if edit == "lift")
        );
        assert_eq!(e.to_string(), empty().to_string());
        assert!(std::error::Error::source(&e).is_none());
        assert!(e.downcast_ref::<std::io::Error>().is_none());
    }
}
