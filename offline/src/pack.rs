//! Encoding a [`Character`] into pack bytes and writing the pack file.

use crate::character::Character;
use anyhow::{bail, Context, Result};
use std::path::Path;
use surfpack_formats::{write, PackContents, Topology};

/// Figures about a pack just encoded.
#[derive(Debug, Clone, PartialEq)]
pub struct PackReport {
    pub bytes: usize,
    pub clips: usize,
    pub frames: usize,
    pub vertices: usize,
    pub triangles: usize,
    /// Largest |decoded - source| over every coordinate of every clip.
    pub max_quantization_error: f32,
}

/// Encodes every sequence of `character` as a clip. Refuses inconsistent topology and
/// non-finite coordinates with a message naming the clip, frame and vertex.
pub fn encode_character(character: &Character) -> Result<(Vec<u8>, PackReport)> {
    encode_character_with_bases(character, Vec::new())
}

/// As [`encode_character`], storing learned deformation bases (see [`crate::basis_store`]) in the
/// pack's optional bases section.
pub fn encode_character_with_bases(
    character: &Character,
    bases: Vec<surfpack_formats::LearnedBasis>,
) -> Result<(Vec<u8>, PackReport)> {
    let n = character.vertex_count;
    if let Some((i, t)) = character
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&v| v as usize >= n))
    {
        bail!(
            "character '{}': triangle {i} {t:?} indexes past {n} vertices",
            character.name
        );
    }
    let mut clips = Vec::with_capacity(character.sequences.len());
    let mut max_error = 0.0f32;
    let mut frames = 0;
    for seq in &character.sequences {
        let frame_refs: Vec<&[[f32; 3]]> = seq.frames.iter().map(|f| f.as_slice()).collect();
        let encoded = write::quantize_clip(
            &seq.name,
            seq.fps,
            seq.looping,
            n,
            &frame_refs,
            seq.root_motion.as_deref(),
        )
        .with_context(|| format!("character '{}'", character.name))?;
        max_error = max_error.max(encoded.max_error);
        frames += seq.frames.len();
        clips.push(encoded.clip);
    }
    let pack = PackContents {
        name: character.name.clone(),
        topology: Topology {
            vertex_count: n as u32,
            triangles: character.triangles.clone(),
            uvs: character.uvs.clone(),
            source_vertices: character.source_vertices.clone(),
        },
        clips,
        bases,
        ..Default::default()
    };
    let bytes = write::encode_pack(&pack);
    // Never write a pack the runtime would refuse.
    surfpack_formats::validate(&write::aligned_copy(&bytes), surfpack_formats::Checksum::Verify)
        .map_err(|e| anyhow::anyhow!("internal error: encoded pack does not validate: {e}"))?;
    let report = PackReport {
        bytes: bytes.len(),
        clips: character.sequences.len(),
        frames,
        vertices: n,
        triangles: character.triangles.len(),
        max_quantization_error: max_error,
    };
    Ok((bytes, report))
}

/// Encodes `character` and writes it to `path` atomically (the old file, if any, stays intact
/// on any error).
pub fn write_character(character: &Character, path: &Path) -> Result<PackReport> {
    let (bytes, report) = encode_character(character)?;
    write::write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))?;
    Ok(report)
}
