//! PC2 point caches (the format of 3ds Max's Point Cache 2, which Blender's Mesh Cache modifier
//! and most DCC tools read): a 32-byte header, then every frame's points as little-endian f32.
//!
//! | offset | size | field |
//! |---:|---:|---|
//! | 0 | 12 | `POINTCACHE2\0` |
//! | 12 | 4 | file version, `i32` 1 |
//! | 16 | 4 | point count, `i32` |
//! | 20 | 4 | start frame, `f32` |
//! | 24 | 4 | sample rate (frames between samples), `f32` |
//! | 28 | 4 | sample count, `i32` |
//! | 32 | | `samples * points * 3` `f32`, xyz per point, frame after frame |
//!
//! The points follow the vertex order of the OBJ written with the same [`VertexLayout`], so the
//! cache drops onto that OBJ's mesh (Blender's OBJ importer keeps the `v` order).

use super::{obj, ExportClip, VertexLayout};
use crate::error::{Error, IoContext, Result};
use std::path::Path;

/// The signature that opens every PC2 file.
pub const SIGNATURE: &[u8; 12] = b"POINTCACHE2\0";

/// The PC2 bytes of frames `frames` of `clip` (world space) in `layout`; the start frame is
/// `frames.start`, one sample per frame.
pub fn pc2_bytes(clip: &ExportClip, layout: VertexLayout, frames: std::ops::Range<usize>) -> Result<Vec<u8>> {
    let points = match layout {
        VertexLayout::Welded => clip.frames.first().map_or(0, Vec::len),
        VertexLayout::Render => clip.render.position.len(),
    };
    let too_big =
        |what: &str, n: usize| Error::invalid(format!("PC2 holds at most {} {what}, the clip has {n}", i32::MAX));
    let point_count = i32::try_from(points).map_err(|_| too_big("points", points))?;
    let sample_count = i32::try_from(frames.len()).map_err(|_| too_big("samples", frames.len()))?;
    let mut out = Vec::with_capacity(32 + frames.len() * points * 12);
    out.extend_from_slice(SIGNATURE);
    out.extend_from_slice(&1i32.to_le_bytes());
    out.extend_from_slice(&point_count.to_le_bytes());
    out.extend_from_slice(&(frames.start as f32).to_le_bytes());
    out.extend_from_slice(&1.0f32.to_le_bytes());
    out.extend_from_slice(&sample_count.to_le_bytes());
    for f in frames {
        for p in obj::layout_positions(clip, f, layout) {
            for c in p {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    Ok(out)
}

/// Writes [`pc2_bytes`] to `path` atomically.
pub fn write_pc2(clip: &ExportClip, layout: VertexLayout, frames: std::ops::Range<usize>, path: &Path) -> Result<()> {
    let bytes = pc2_bytes(clip, layout, frames)?;
    surfpack_formats::write::write_atomic(path, &bytes).at("cannot write", path)
}

/// Every sample's points, frame after frame.
pub type Samples = Vec<Vec<[f32; 3]>>;

/// A PC2 file read back: `(start frame, sample rate, samples)`. For tests and tools; errors say
/// what is wrong.
pub fn read_pc2(bytes: &[u8]) -> Result<(f32, f32, Samples)> {
    if bytes.len() < 32 || &bytes[..12] != SIGNATURE {
        return Err(Error::malformed("not a PC2 file (no POINTCACHE2 signature)"));
    }
    let i32_at = |o: usize| i32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
    let f32_at = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
    let (points, samples) = (i32_at(16), i32_at(28));
    if points < 0 || samples < 0 {
        return Err(Error::malformed("negative point or sample count"));
    }
    let (points, samples) = (points as usize, samples as usize);
    let expected = points
        .checked_mul(samples)
        .and_then(|n| n.checked_mul(12))
        .and_then(|n| n.checked_add(32));
    if expected != Some(bytes.len()) {
        return Err(Error::malformed(format!(
            "{points} points x {samples} samples need {expected:?} bytes, the file has {}",
            bytes.len()
        )));
    }
    let frames = (0..samples)
        .map(|s| {
            (0..points)
                .map(|p| std::array::from_fn(|a| f32_at(32 + ((s * points + p) * 3 + a) * 4)))
                .collect()
        })
        .collect();
    Ok((f32_at(20), f32_at(24), frames))
}
