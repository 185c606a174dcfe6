//! Importers: each turns a source format into a [`crate::Character`].
//!
//! - [`obj`]: a folder or glob of per-frame OBJ files (one frame per file, same faces in each).
//! - [`gltf`]: glTF 2.0 morph-target and skinned animations, baked to frames.
//! - [`weld`]: merges coincident vertices (UV seams, triangle soup) and keeps the map back.
//! - [`bvh`]: BVH motion capture (skeleton hierarchy and channels), for the performer's retargeting.

pub mod bvh;
pub mod gltf;
pub mod obj;
pub mod weld;

use crate::error::{Error, Result};
use serde::Deserialize;
use std::cmp::Ordering;

/// Reads a whole source file, refusing anything that is not a regular file (a FIFO would block
/// forever, a device or `/proc` file could be endless).
pub fn read_file(path: &std::path::Path) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io("cannot read", path, e))?;
    if !meta.is_file() {
        return Err(Error::invalid(format!("{} is not a regular file", path.display())));
    }
    std::fs::read(path).map_err(|e| Error::io("cannot read", path, e))
}

/// [`read_file`] as UTF-8 text.
pub fn read_text(path: &std::path::Path) -> Result<String> {
    String::from_utf8(read_file(path)?).map_err(|_| Error::malformed(format!("{} is not UTF-8 text", path.display())))
}

/// Upper bounds on what one source may make the builder allocate (the manifest's `[limits]`).
/// A source that would need more is refused before anything is allocated, with the key to raise.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Frames of one clip.
    pub frames: u64,
    /// Vertices of the character.
    pub vertices: u64,
    /// Bytes of one clip's frames in memory (12 per vertex per frame).
    pub bytes: u64,
}

impl Default for Limits {
    fn default() -> Limits {
        // A 42k-vertex capture of 400 frames is 200 MB; ten minutes at 60 fps is 36,000 frames.
        Limits {
            frames: 100_000,
            vertices: 4_000_000,
            bytes: 4 << 30,
        }
    }
}

impl Limits {
    /// Checks a clip of `frames` frames of `vertices` vertices, named `what` in the error.
    pub fn check_clip(&self, what: &str, frames: u64, vertices: u64) -> Result<()> {
        let bytes = frames.saturating_mul(vertices).saturating_mul(12);
        let over = |key: &str, need: u64, limit: u64| {
            Error::invalid(format!(
                "{what} needs {need} {key} (limit {limit}); raise [limits] {key} to import it"
            ))
        };
        if frames > self.frames {
            return Err(over("frames", frames, self.frames));
        }
        if vertices > self.vertices {
            return Err(over("vertices", vertices, self.vertices));
        }
        if bytes > self.bytes {
            return Err(over("bytes", bytes, self.bytes));
        }
        Ok(())
    }
}

/// Orders strings the way people number files: `frame2` before `frame10`. Runs of digits compare
/// by value, everything else by character.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let db = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let (na, nb) = (trim_zeros(&a[..da]), trim_zeros(&b[..db]));
                let by_value = na.len().cmp(&nb.len()).then_with(|| na.cmp(nb));
                // Equal values: fewer leading zeros first, so the order stays total.
                let ord = by_value.then_with(|| da.cmp(&db));
                if ord != Ordering::Equal {
                    return ord;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

fn trim_zeros(digits: &[u8]) -> &[u8] {
    let zeros = digits.iter().take_while(|&&c| c == b'0').count();
    &digits[zeros..]
}

#[cfg(test)]
mod tests {
    use super::natural_cmp;

    #[test]
    fn natural_order_numbers_by_value() {
        let mut names = vec![
            "frame10.obj",
            "frame2.obj",
            "frame1.obj",
            "frame02.obj",
            "frame100.obj",
            "a.obj",
        ];
        names.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(
            names,
            [
                "a.obj",
                "frame1.obj",
                "frame2.obj",
                "frame02.obj",
                "frame10.obj",
                "frame100.obj"
            ]
        );
    }
}
