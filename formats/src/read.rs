//! Reading a pack from any `&[u8]`: header, length, checksum, archive validation (bytecheck) and
//! semantic checks, in that order. After [`validate`] succeeds every later access is zero-copy
//! and cannot go out of bounds.

use crate::header::{Header, HEADER_LEN, PAYLOAD_ALIGN};
use crate::pack::{ArchivedClip, ArchivedPackV1, ArchivedTopology};
use crate::PackError;
use alloc::format;
use alloc::string::{String, ToString};

/// Whether to hash the payload. Validation proves memory safety either way; only the checksum
/// catches corruption that still forms a well-typed archive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Checksum {
    Verify,
    /// For callers that already trust the bytes (e.g. they verified the file once).
    Skip,
}

/// Checks `bytes` (a whole pack file) and returns its archived root.
pub fn validate(bytes: &[u8], checksum: Checksum) -> Result<&ArchivedPackV1, PackError> {
    let header = Header::parse(bytes)?;
    let payload = &bytes[HEADER_LEN..];
    if !(payload.as_ptr() as usize).is_multiple_of(PAYLOAD_ALIGN) {
        return Err(PackError::Misaligned {
            offset: (payload.as_ptr() as usize % PAYLOAD_ALIGN) as u8,
        });
    }
    if checksum == Checksum::Verify {
        let computed = crate::header::checksum(payload);
        if computed != header.checksum {
            return Err(PackError::ChecksumMismatch {
                stored: header.checksum,
                computed,
            });
        }
    }
    let root = rkyv::access::<ArchivedPackV1, rkyv::rancor::Error>(payload)
        .map_err(|e| PackError::InvalidArchive { reason: e.to_string() })?;
    check_semantics(root)?;
    Ok(root)
}

/// Returns the archived root of bytes that [`validate`] already accepted.
///
/// # Safety
/// `bytes` must be exactly a slice that `validate` returned `Ok` for, unchanged since.
pub unsafe fn access_validated(bytes: &[u8]) -> &ArchivedPackV1 {
    // SAFETY: the caller guarantees these bytes passed full validation.
    unsafe { rkyv::access_unchecked::<ArchivedPackV1>(&bytes[HEADER_LEN..]) }
}

fn check_semantics(root: &ArchivedPackV1) -> Result<(), PackError> {
    check_topology(&root.topology)?;
    let vertex_count = root.topology.vertex_count.to_native() as u64;
    for (i, clip) in root.clips.iter().enumerate() {
        check_clip(clip, vertex_count).map_err(|reason| PackError::InconsistentClip {
            clip: clip.name.as_str().into(),
            reason,
        })?;
        if root.clips[..i].iter().any(|c| c.name == clip.name) {
            return Err(PackError::InconsistentClip {
                clip: clip.name.as_str().into(),
                reason: "two clips have this name".into(),
            });
        }
    }
    Ok(())
}

fn check_topology(t: &ArchivedTopology) -> Result<(), PackError> {
    let n = t.vertex_count.to_native();
    let bad = |reason: String| Err(PackError::InconsistentTopology { reason });
    if n == 0 {
        return bad("vertex count is 0".into());
    }
    for (i, tri) in t.triangles.iter().enumerate() {
        if let Some(v) = tri.iter().map(|v| v.to_native()).find(|&v| v >= n) {
            return bad(format!("triangle {i} uses vertex {v}, but there are {n} vertices"));
        }
    }
    if let Some(uvs) = t.uvs.as_ref() {
        if uvs.len() as u64 != n as u64 {
            return bad(format!("{} texture coordinates for {n} vertices", uvs.len()));
        }
    }
    if let Some(map) = t.source_vertices.as_ref() {
        if let Some((i, v)) = map.iter().map(|v| v.to_native()).enumerate().find(|&(_, v)| v >= n) {
            return bad(format!(
                "source vertex {i} maps to vertex {v}, but there are {n} vertices"
            ));
        }
    }
    Ok(())
}

fn check_clip(clip: &ArchivedClip, vertex_count: u64) -> Result<(), String> {
    let fps = clip.fps.to_native();
    if !(fps.is_finite() && fps > 0.0) {
        return Err(format!("frame rate {fps} is not a positive number"));
    }
    let frames = clip.frame_count.to_native() as u64;
    if frames == 0 {
        return Err("no frames".into());
    }
    if let Some(keys) = clip.root_motion.as_ref() {
        if keys.len() as u64 != frames {
            return Err(format!("{} root-motion keys for {frames} frames", keys.len()));
        }
        let finite = keys
            .iter()
            .all(|k| k.yaw.to_native().is_finite() && k.translation.iter().all(|v| v.to_native().is_finite()));
        if !finite {
            return Err("root motion holds a non-finite value".into());
        }
    }
    let q = clip.quantized();
    let axes_ok = (0..3).all(|a| {
        let (min, step) = (q.min[a].to_native(), q.step[a].to_native());
        min.is_finite() && step.is_finite() && step >= 0.0
    });
    if !axes_ok {
        return Err("quantization bounds are not finite".into());
    }
    let expected = frames * vertex_count * 3;
    if q.data.len() as u64 != expected {
        return Err(format!(
            "{} quantized values, expected {expected} ({frames} frames x {vertex_count} vertices x 3)",
            q.data.len()
        ));
    }
    Ok(())
}
