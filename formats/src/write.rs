//! Building a pack: quantizing f32 frames, serializing, framing with the header, and (with
//! `std`) writing the file atomically.

use crate::header::Header;
use crate::pack::{Clip, PackContents, PositionEncoding, QuantizedPositions, RootKey};
use alloc::string::String;
use alloc::vec::Vec;

/// Why a clip cannot be encoded.
#[derive(Debug, Clone, PartialEq)]
pub enum EncodeError {
    /// A coordinate is NaN or infinite.
    NonFinite { clip: String, frame: usize, vertex: usize },
    /// A frame has the wrong number of vertices.
    WrongVertexCount {
        clip: String,
        frame: usize,
        found: usize,
        expected: usize,
    },
    /// The clip has no frames.
    Empty { clip: String },
    /// The frame rate is not a positive number.
    BadFrameRate { clip: String, fps: f32 },
    /// Root motion does not have one key per frame.
    RootMotionLength { clip: String, keys: usize, frames: usize },
}

impl core::fmt::Display for EncodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EncodeError::NonFinite { clip, frame, vertex } => {
                write!(
                    f,
                    "clip '{clip}': frame {frame}, vertex {vertex} has a NaN or infinite coordinate"
                )
            }
            EncodeError::WrongVertexCount {
                clip,
                frame,
                found,
                expected,
            } => {
                write!(
                    f,
                    "clip '{clip}': frame {frame} has {found} vertices, expected {expected}"
                )
            }
            EncodeError::Empty { clip } => write!(f, "clip '{clip}' has no frames"),
            EncodeError::BadFrameRate { clip, fps } => {
                write!(f, "clip '{clip}': frame rate {fps} is not a positive number")
            }
            EncodeError::RootMotionLength { clip, keys, frames } => {
                write!(f, "clip '{clip}': {keys} root-motion keys for {frames} frames")
            }
        }
    }
}

impl core::error::Error for EncodeError {}

/// A quantized clip and the largest error quantization introduced.
#[derive(Debug, Clone)]
pub struct EncodedClip {
    pub clip: Clip,
    /// Largest |decoded - source| over all coordinates.
    pub max_error: f32,
}

/// Quantizes `frames` (each `vertex_count` positions) to u16 against the clip's bounds.
pub fn quantize_clip(
    name: &str,
    fps: f32,
    looping: bool,
    vertex_count: usize,
    frames: &[&[[f32; 3]]],
    root_motion: Option<&[RootKey]>,
) -> Result<EncodedClip, EncodeError> {
    let clip_name = || String::from(name);
    if !(fps.is_finite() && fps > 0.0) {
        return Err(EncodeError::BadFrameRate { clip: clip_name(), fps });
    }
    if frames.is_empty() {
        return Err(EncodeError::Empty { clip: clip_name() });
    }
    if let Some(keys) = root_motion {
        if keys.len() != frames.len() {
            return Err(EncodeError::RootMotionLength {
                clip: clip_name(),
                keys: keys.len(),
                frames: frames.len(),
            });
        }
    }
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for (f, frame) in frames.iter().enumerate() {
        if frame.len() != vertex_count {
            return Err(EncodeError::WrongVertexCount {
                clip: clip_name(),
                frame: f,
                found: frame.len(),
                expected: vertex_count,
            });
        }
        for (v, p) in frame.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(EncodeError::NonFinite {
                    clip: clip_name(),
                    frame: f,
                    vertex: v,
                });
            }
            for a in 0..3 {
                min[a] = min[a].min(p[a]);
                max[a] = max[a].max(p[a]);
            }
        }
    }
    let step: [f32; 3] = core::array::from_fn(|a| (max[a] - min[a]) / 65535.0);
    let mut data = Vec::with_capacity(frames.len() * vertex_count * 3);
    let mut max_error = 0.0f32;
    for frame in frames {
        for p in frame.iter() {
            for a in 0..3 {
                let q = if step[a] > 0.0 {
                    ((p[a] - min[a]) / step[a] + 0.5) as u32
                } else {
                    0
                };
                let q = q.min(65535) as u16;
                max_error = max_error.max((min[a] + q as f32 * step[a] - p[a]).abs());
                data.push(q);
            }
        }
    }
    Ok(EncodedClip {
        clip: Clip {
            name: clip_name(),
            fps,
            frame_count: frames.len() as u32,
            looping,
            root_motion: root_motion.map(|k| k.to_vec()),
            positions: PositionEncoding::QuantizedU16(QuantizedPositions { min, step, data }),
        },
        max_error,
    })
}

/// Serializes `pack` and frames it with a header: the bytes of a pack file (header, archive,
/// padding, bulk section).
///
/// Does not check the contents; a reader's [`crate::validate`] does. Tests use that to build
/// inconsistent packs on purpose.
pub fn encode_pack(pack: &PackContents) -> Vec<u8> {
    let parts = rkyv::api::high::to_bytes_in::<_, rkyv::rancor::Error>(pack, PackWriter::default())
        .expect("serializing into memory cannot fail");
    let mut payload = Vec::with_capacity(parts.archive.len() + 16 + 2 * parts.bulk.len());
    payload.extend_from_slice(&parts.archive);
    payload.resize(payload.len().div_ceil(crate::PAYLOAD_ALIGN) * crate::PAYLOAD_ALIGN, 0);
    payload.extend(parts.bulk.iter().flat_map(|w| w.to_le_bytes()));
    frame_payload(&payload, parts.archive.len())
}

/// The writer [`encode_pack`] serializes into: the archive, and the bulk section that
/// [`crate::bulk::InBulk`] fields append their words to as they are serialized (in field order,
/// so each clip's frames are one run).
#[derive(Default)]
struct PackWriter {
    archive: Vec<u8>,
    bulk: Vec<u16>,
}

impl rkyv::ser::Positional for PackWriter {
    fn pos(&self) -> usize {
        self.archive.len()
    }
}

impl<E> rkyv::ser::Writer<E> for PackWriter {
    fn write(&mut self, bytes: &[u8]) -> Result<(), E> {
        self.archive.extend_from_slice(bytes);
        Ok(())
    }
}

impl<A, S, E> crate::bulk::BulkSink for rkyv::rancor::Strategy<rkyv::ser::Serializer<PackWriter, A, S>, E> {
    fn append_bulk(&mut self, words: &[u16]) -> usize {
        let at = self.writer.bulk.len();
        self.writer.bulk.extend_from_slice(words);
        at
    }
}

/// Prepends the header to a payload whose first `archive_len` bytes are the archive.
pub fn frame_payload(payload: &[u8], archive_len: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(crate::HEADER_LEN + payload.len());
    out.extend_from_slice(&Header::for_payload(payload, archive_len).to_bytes());
    out.extend_from_slice(payload);
    out
}

/// A heap buffer whose start is 16-byte aligned, as [`crate::validate`] needs.
pub type AlignedBytes = rkyv::util::AlignedVec<16>;

/// Copies pack bytes into a 16-byte aligned buffer.
pub fn aligned_copy(bytes: &[u8]) -> AlignedBytes {
    let mut v = rkyv::util::AlignedVec::<16>::with_capacity(bytes.len());
    v.extend_from_slice(bytes);
    v
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, fsync, rename,
/// then fsync of the folder. A crash leaves either the old file or the new one, never a mix,
/// and a reader that has the old file mapped keeps a valid mapping (rename does not touch the
/// old inode).
///
/// The temporary file (`.surfpack-*.tmp`) is locked while it is written. A killed writer's lock
/// goes with it, so the next write into the same folder removes every unlocked temporary file
/// older than [`STALE_AFTER`] (the age keeps a file another writer has created but not yet
/// locked).
#[cfg(feature = "std")]
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(TEMP_PREFIX)
        .suffix(TEMP_SUFFIX)
        .tempfile_in(dir)?;
    tmp.as_file().lock()?;
    remove_stale_temporaries(dir, tmp.path());
    // Temporary files are private (0600); a pack takes over the old file's permissions, or
    // gets the usual 0644 when it is new.
    let permissions = std::fs::metadata(path)
        .map(|old| old.permissions())
        .ok()
        .or_else(default_permissions);
    if let Some(permissions) = permissions {
        tmp.as_file().set_permissions(permissions)?;
    }
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    // Make the rename itself durable.
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(feature = "std")]
const TEMP_PREFIX: &str = ".surfpack-";
#[cfg(feature = "std")]
const TEMP_SUFFIX: &str = ".tmp";

/// How old an unlocked temporary file must be before [`write_atomic`] removes it.
#[cfg(feature = "std")]
pub const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(10);

/// Removes the temporary files of killed writers in `dir` (see [`write_atomic`]); best effort.
#[cfg(feature = "std")]
fn remove_stale_temporaries(dir: &std::path::Path, own: &std::path::Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if path == own || !name.starts_with(TEMP_PREFIX) || !name.ends_with(TEMP_SUFFIX) {
            continue;
        }
        let old = entry
            .metadata()
            .and_then(|m| m.modified())
            .is_ok_and(|t| t.elapsed().is_ok_and(|age| age >= STALE_AFTER));
        if !old || !entry.file_type().is_ok_and(|t| t.is_file()) {
            continue;
        }
        // A live writer holds the lock; only a dead one's file can be locked here.
        if let Ok(file) = std::fs::File::open(&path) {
            if file.try_lock().is_ok() {
                let _ = std::fs::remove_file(&path);
            }
        }
    }
}

#[cfg(all(feature = "std", unix))]
fn default_permissions() -> Option<std::fs::Permissions> {
    use std::os::unix::fs::PermissionsExt;
    Some(std::fs::Permissions::from_mode(0o644))
}

/// Elsewhere a new file's default permissions are already the usual ones.
#[cfg(all(feature = "std", not(unix)))]
fn default_permissions() -> Option<std::fs::Permissions> {
    None
}

/// Mode parents that predict each vertex from the vertex before ([`crate::PackContents::vertex_parents`]
/// for a pack whose builder knows no mesh).
pub fn previous_vertex_parents(vertex_count: usize) -> Vec<u32> {
    (0..vertex_count as u32).map(|v| v.saturating_sub(1)).collect()
}

/// The zigzag residuals of `modes` (`3n` integers a mode) predicted from each vertex's parent
/// (see [`crate::coding::parented_modes`]; the values must lie within its clamp).
pub fn parented_residuals(modes: &[i32], n3: usize, parents: &[u32]) -> Vec<u32> {
    (0..modes.len())
        .map(|i| {
            let predicted = crate::coding::mode_prediction(modes, i, n3, |v| parents[v] as usize);
            crate::coding::zigzag(modes[i].wrapping_sub(predicted))
        })
        .collect()
}

/// The zigzag residuals of `values` predicted from the value `stride` before (see
/// [`crate::coding::strided_values`]; the values must lie within its clamp).
pub fn strided_residuals(values: &[i32], stride: usize) -> Vec<u32> {
    (0..values.len())
        .map(|i| {
            let predicted = if i >= stride { values[i - stride] } else { 0 };
            crate::coding::zigzag(values[i].wrapping_sub(predicted))
        })
        .collect()
}

/// Codes a pack's displacement basis: `modes` (`rank * 3n` integers, within
/// `+-MODE_LIMIT`), predicted from the pack's `parents` (one per vertex,
/// [`crate::PackContents::vertex_parents`]), and one block of `rows * rank` integer weights per
/// correction table and bridge, in pack order. Returns the basis and each block's stream.
pub fn code_displacements(
    rank: usize,
    mode_steps: &[f32],
    weight_step: f32,
    (modes, parents): (&[i32], &[u32]),
    blocks: &[Vec<i32>],
) -> (crate::DisplacementModes, Vec<Vec<u16>>) {
    use crate::rans::{count, encode_frame, Table};
    let n3 = 3 * parents.len();
    assert_eq!(modes.len(), rank * n3, "rank modes of 3 integers per parent");
    let mode_residuals = parented_residuals(modes, n3, parents);
    let mut counts = [0u64; crate::coding::SYMBOLS];
    count(&mode_residuals, &mut counts);
    let mode_table = Table::from_counts(&counts);
    let mut mode_data = Vec::new();
    encode_frame(&mode_residuals, &mode_table, &mut mode_data);
    let residuals: Vec<Vec<u32>> = blocks.iter().map(|b| strided_residuals(b, rank.max(1))).collect();
    let mut counts = [0u64; crate::coding::SYMBOLS];
    for r in &residuals {
        count(r, &mut counts);
    }
    let weight_table = Table::from_counts(&counts);
    let streams = residuals
        .iter()
        .map(|r| {
            let mut data = Vec::new();
            encode_frame(r, &weight_table, &mut data);
            data
        })
        .collect();
    let weight_limit = blocks.iter().flatten().map(|w| w.unsigned_abs()).max().unwrap_or(0);
    let mode_limits = (0..rank)
        .map(|j| {
            let m = modes[j * n3..(j + 1) * n3]
                .iter()
                .map(|q| q.unsigned_abs())
                .max()
                .unwrap_or(0);
            m.min(crate::coding::MODE_LIMIT as u32) as u16
        })
        .collect();
    (
        crate::DisplacementModes {
            rank: rank as u32,
            mode_steps: mode_steps.to_vec(),
            mode_limits,
            weight_step,
            weight_limit,
            mode_frequencies: mode_table.frequencies.to_vec(),
            weight_frequencies: weight_table.frequencies.to_vec(),
            modes: mode_data,
        },
        streams,
    )
}
