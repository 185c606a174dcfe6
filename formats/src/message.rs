//! Error text without an allocator: a short message in a fixed buffer, and the rkyv (rancor)
//! error type that records what bytecheck found and where, so a rejected archive names the field
//! and value even on a target with no heap.

use core::fmt;

/// Bytes a [`Message`] holds; longer text is cut at a character boundary and ends in `...`.
pub const MESSAGE_CAPACITY: usize = 232;

/// A short UTF-8 message in a fixed buffer (no allocation). Write to it with `write!`.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Message {
    bytes: [u8; MESSAGE_CAPACITY],
    len: u8,
    truncated: bool,
}

impl Message {
    /// An empty message.
    pub const fn new() -> Message {
        Message {
            bytes: [0; MESSAGE_CAPACITY],
            len: 0,
            truncated: false,
        }
    }

    /// The message formatted from `args` (see the crate's `message!` uses).
    pub fn from_fmt(args: fmt::Arguments<'_>) -> Message {
        let mut m = Message::new();
        let _ = fmt::Write::write_fmt(&mut m, args);
        m
    }

    /// The text, `...` at the end when it was cut.
    pub fn as_str(&self) -> &str {
        // Only whole characters are ever copied in (`write_str`).
        core::str::from_utf8(&self.bytes[..self.len as usize]).unwrap_or("")
    }

    /// Whether it holds no text.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether text was cut off.
    pub fn truncated(&self) -> bool {
        self.truncated
    }
}

impl Default for Message {
    fn default() -> Self {
        Message::new()
    }
}

impl fmt::Write for Message {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        if self.truncated {
            return Ok(());
        }
        const ELLIPSIS: &str = "...";
        let len = self.len as usize;
        if len + s.len() <= MESSAGE_CAPACITY {
            self.bytes[len..len + s.len()].copy_from_slice(s.as_bytes());
            self.len = (len + s.len()) as u8;
            return Ok(());
        }
        // Keep what fits of `s` (whole characters), then the ellipsis.
        let room = MESSAGE_CAPACITY - ELLIPSIS.len();
        let mut keep = room.saturating_sub(len).min(s.len());
        while !s.is_char_boundary(keep) {
            keep -= 1;
        }
        let mut at = len.min(room);
        while at > 0 && core::str::from_utf8(&self.bytes[..at]).is_err() {
            at -= 1;
        }
        self.bytes[at..at + keep].copy_from_slice(&s.as_bytes()[..keep]);
        at += keep;
        self.bytes[at..at + ELLIPSIS.len()].copy_from_slice(ELLIPSIS.as_bytes());
        self.len = (at + ELLIPSIS.len()) as u8;
        self.truncated = true;
        Ok(())
    }
}

impl fmt::Display for Message {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Debug for Message {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl PartialEq<str> for Message {
    fn eq(&self, other: &str) -> bool {
        self.as_str() == other
    }
}

impl PartialEq<&str> for Message {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

/// Formats into a [`Message`].
macro_rules! message {
    ($($arg:tt)*) => {
        $crate::message::Message::from_fmt(format_args!($($arg)*))
    };
}
pub(crate) use message;

/// The error rkyv's validation reports through (a [`rkyv::rancor::Source`]): what check failed
/// and the trace of fields, indices and types around it, innermost first (`bool: invalid value
/// 2; field 'looping' of struct ArchivedClip; index 0 of ...`). No allocation, so archive
/// failures are explained on any target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArchiveError(pub Message);

impl fmt::Display for ArchiveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl core::error::Error for ArchiveError {}

impl rkyv::rancor::Trace for ArchiveError {
    fn trace<R>(mut self, trace: R) -> Self
    where
        R: fmt::Debug + fmt::Display + Send + Sync + 'static,
    {
        let _ = fmt::Write::write_fmt(&mut self.0, format_args!("; {}", Shorter(&trace)));
        self
    }
}

impl rkyv::rancor::Source for ArchiveError {
    fn new<T: core::error::Error + Send + Sync + 'static>(source: T) -> Self {
        ArchiveError(message!("{source}"))
    }
}

/// Drops bytecheck's "while checking " in front of each trace: the trace reads as a path.
struct Shorter<'a, T>(&'a T);

impl<T: fmt::Display> fmt::Display for Shorter<'_, T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut skip = Skip {
            out: f,
            prefix: "while checking ",
            matched: 0,
            passing: false,
        };
        fmt::Write::write_fmt(&mut skip, format_args!("{}", self.0))?;
        skip.flush()
    }
}

/// Writes through, leaving out `prefix` where the text starts with it.
struct Skip<'a, 'b> {
    out: &'a mut fmt::Formatter<'b>,
    prefix: &'static str,
    matched: usize,
    passing: bool,
}

impl Skip<'_, '_> {
    fn flush(&mut self) -> fmt::Result {
        if !self.passing && self.matched > 0 {
            self.out.write_str(&self.prefix[..self.matched])?;
        }
        Ok(())
    }
}

impl fmt::Write for Skip<'_, '_> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        if self.passing {
            return self.out.write_str(s);
        }
        let want = &self.prefix[self.matched..];
        let n = want.len().min(s.len());
        if s.as_bytes()[..n] == want.as_bytes()[..n] {
            self.matched += n;
            if self.matched < self.prefix.len() {
                return Ok(());
            }
            self.passing = true;
            return self.out.write_str(&s[n..]);
        }
        self.flush()?;
        self.passing = true;
        self.out.write_str(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::fmt::Write;

    #[test]
    fn long_text_is_cut_at_a_character_boundary_with_an_ellipsis() {
        let mut m = Message::new();
        for _ in 0..100 {
            write!(m, "ééé ").unwrap();
        }
        assert!(m.truncated());
        assert!(m.as_str().ends_with("..."));
        assert!(m.as_str().len() <= MESSAGE_CAPACITY);
        assert!(m.as_str().starts_with("ééé ééé"));
    }

    #[test]
    fn traces_read_as_a_path() {
        use rkyv::rancor::{Source, Trace};
        #[derive(Debug)]
        struct Bad;
        impl fmt::Display for Bad {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("invalid value 2")
            }
        }
        impl core::error::Error for Bad {}
        let e = ArchiveError::new(Bad)
            .trace("while checking field 'looping' of struct Clip")
            .trace("while checking index 3 of slice");
        assert_eq!(
            e.0.as_str(),
            "invalid value 2; field 'looping' of struct Clip; index 3 of slice"
        );
    }
}
