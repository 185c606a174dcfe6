//! Encoding a [`Character`] into pack bytes and writing the pack file.

use crate::character::Character;
use crate::error::{Context, Error, IoContext, Result};
use std::path::Path;
use surfpack_formats::{
    write, Clip, PackContents, ParametricSpace, PositionEncoding, RenderLayout, Topology, Transition,
};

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

/// Encodes every sequence of `character` as a clip at the default tolerance
/// ([`crate::codec::DEFAULT_TOLERANCE`]). Refuses inconsistent topology and non-finite
/// coordinates with a message naming the clip, frame and vertex.
pub fn encode_character(character: &Character) -> Result<(Vec<u8>, PackReport)> {
    encode_character_with(character, crate::codec::DEFAULT_TOLERANCE)
}

/// [`encode_character`] at `tolerance` (largest vertex error over the bounding-box diagonal of
/// all frames; 0 keeps the lossless u16 grid).
pub fn encode_character_with(character: &Character, tolerance: f32) -> Result<(Vec<u8>, PackReport)> {
    let clips = quantize_character(character, tolerance)?;
    encode_pack_contents(character, clips, Vec::new(), Vec::new(), CodedDisplacements::default())
}

/// The clips of `character`, quantized, and the largest quantization error.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantizedClips {
    pub clips: Vec<Clip>,
    pub max_error: f32,
    /// The skin of the clips stored skinned ([`surfpack_formats::PositionEncoding::Skinned`]).
    pub skin: Option<surfpack_formats::Skin>,
    /// The vertex parents the clips with [`surfpack_formats::coding::FLAG_PARENTS`] are
    /// predicted from (empty when none is); displacement modes are predicted from them too.
    pub parents: Vec<u32>,
    /// What each candidate parent costs the clips, when they use parents (the motion stage adds
    /// the modes' costs and chooses again, [`reparent_clips`]).
    pub parent_costs: Option<crate::codec::parents::ParentCosts>,
    /// The clips stored modal (by index; their positions are placeholders until the pack's
    /// vertex parents are final and [`encode_pack_contents`] codes them).
    pub modal: Vec<(usize, crate::codec::modal::ModalClip)>,
}

/// Quantizes every sequence of `character` to `tolerance` (see [`encode_character_with`]) and
/// codes it (the expensive part of encoding, done once when a build assembles several packs
/// from the same clips). Each clip keeps the u16 grid where that is smaller.
pub fn quantize_character(character: &Character, tolerance: f32) -> Result<QuantizedClips> {
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(Error::invalid(format!(
            "character '{}': tolerance {tolerance} is not a number >= 0",
            character.name
        )));
    }
    let grid = crate::codec::grid(character, tolerance);
    let n = character.vertex_count;
    if let Some((i, t)) = character
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&v| v as usize >= n))
    {
        return Err(Error::invalid(format!(
            "character '{}': triangle {i} {t:?} indexes past {n} vertices",
            character.name
        )));
    }
    // Vertex parents where predicting from a mesh neighbour instead of the vertex before saves
    // more than the list costs.
    let costs = grid.as_ref().map(|g| crate::codec::clip_parent_costs(character, g));
    let parents = costs.as_ref().map(|c| c.choose());
    let mut clips = Vec::with_capacity(character.sequences.len());
    let mut errors = Vec::with_capacity(character.sequences.len());
    let mut parented = Vec::with_capacity(character.sequences.len());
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
        let mut clip = encoded.clip;
        let mut clip_error = encoded.max_error;
        let mut with_parents = None;
        if let Some(grid) = &grid {
            let key = crate::codec::DEFAULT_KEY_INTERVAL;
            let (coded, error) = crate::codec::encode_clip(seq, grid, key, None);
            let coded = PositionEncoding::Predictive(coded);
            if crate::codec::encoded_bytes(&coded) < crate::codec::encoded_bytes(&clip.positions) {
                clip.positions = coded;
                clip_error = error;
            }
            if let Some(parents) = &parents {
                let (coded, error) = crate::codec::encode_clip(seq, grid, key, Some(parents));
                let coded = PositionEncoding::Predictive(coded);
                if crate::codec::encoded_bytes(&coded) < crate::codec::encoded_bytes(&clip.positions) {
                    with_parents = Some((coded, error));
                }
            }
        }
        errors.push(clip_error);
        clips.push(clip);
        parented.push(with_parents);
    }
    // Skinned clips where they save more than the skin costs.
    let skinned = grid
        .as_ref()
        .and_then(|g| crate::codec::skin::skinned_clips(character, g.max_error));
    let mut skin = None;
    if let Some(skinned) = skinned {
        // What skinning saves per clip (0 where it does not).
        let savings: Vec<usize> = skinned
            .clips
            .iter()
            .zip(&clips)
            .map(|(s, clip)| {
                s.as_ref().map_or(0, |(s, _)| {
                    let skinned = crate::codec::skin::skinned_bytes(s);
                    crate::codec::encoded_bytes(&clip.positions).saturating_sub(skinned)
                })
            })
            .collect();
        if savings.iter().sum::<usize>() > skinned.skin_bytes() {
            for (((s, clip), error), saved) in skinned.clips.into_iter().zip(&mut clips).zip(&mut errors).zip(savings) {
                if let (Some((positions, e)), true) = (s, saved > 0) {
                    clip.positions = PositionEncoding::Skinned(positions);
                    *error = e;
                }
            }
            skin = Some(skinned.skin);
        }
    }
    // Then modal clips (morph targets) where a mean and modes of their own are smaller than the
    // clip's best other encoding (their modes predicted from the candidate parents).
    let mut modal = Vec::new();
    if let (Some(grid), Some(candidate)) = (&grid, &parents) {
        for (i, seq) in character.sequences.iter().enumerate() {
            if matches!(clips[i].positions, PositionEncoding::Skinned(_)) {
                continue;
            }
            let Some(m) = crate::codec::modal::ModalClip::quantize(seq, grid)
                .with_context(|| format!("character '{}': clip '{}'", character.name, seq.name))?
            else {
                continue;
            };
            let best = parented[i]
                .as_ref()
                .map_or(usize::MAX, |(p, _)| crate::codec::encoded_bytes(p))
                .min(crate::codec::encoded_bytes(&clips[i].positions));
            // A quarter smaller at least: its modes stay decoded in the runtime's scratch (6
            // bytes a vertex a mode), so a clip of high rank (a capture) that saves a little
            // stays predictive (without this margin the demo's walk went modal: 928,036 bytes
            // more scratch, and the pack 1,968 bytes larger with the parents it then chose);
            // morph targets save a third or more (the three.js Horse's and Parrot's clips).
            if 4 * m.bytes(candidate) < 3 * best {
                clips[i].positions = m.placeholder();
                errors[i] = m.max_error;
                parented[i] = None;
                modal.push((i, m));
            }
        }
    }
    // Then vertex parents, for the clips not skinned (a modal clip's modes need them).
    let saved: usize = parented
        .iter()
        .zip(&clips)
        .filter(|(_, c)| !matches!(c.positions, PositionEncoding::Skinned(_)))
        .filter_map(|(p, c)| {
            p.as_ref()
                .map(|(p, _)| crate::codec::encoded_bytes(&c.positions) - crate::codec::encoded_bytes(p))
        })
        .sum();
    let list_bytes = parents
        .as_ref()
        .map_or(0, |p| surfpack_formats::compact::ParentDeltas::list(p).bytes.len());
    let (parents, parent_costs) = match parents {
        Some(parents) if saved > list_bytes || !modal.is_empty() => {
            for ((clip, error), p) in clips.iter_mut().zip(&mut errors).zip(parented) {
                if let (Some((positions, e)), false) = (p, matches!(clip.positions, PositionEncoding::Skinned(_))) {
                    clip.positions = positions;
                    *error = e;
                }
            }
            (parents, costs)
        }
        _ => (Vec::new(), None),
    };
    let max_error = errors.into_iter().fold(0.0f32, f32::max);
    Ok(QuantizedClips {
        clips,
        max_error,
        skin,
        parents,
        parent_costs,
        modal,
    })
}

/// Codes the clips of `clips` that are predicted from vertex parents again from `parents` (a
/// choice that also weighs the displacement modes predicted from the same list).
pub fn reparent_clips(character: &Character, clips: &mut QuantizedClips, tolerance: f32, parents: Vec<u32>) {
    let Some(grid) = crate::codec::grid(character, tolerance) else {
        return;
    };
    for (clip, seq) in clips.clips.iter_mut().zip(&character.sequences) {
        if let PositionEncoding::Predictive(p) = &clip.positions {
            if p.flags & surfpack_formats::coding::FLAG_PARENTS != 0 {
                let (coded, _) = crate::codec::encode_clip(seq, &grid, p.key_interval, Some(&parents));
                clip.positions = PositionEncoding::Predictive(coded);
            }
        }
    }
    clips.parents = parents;
}

/// Codes the predictive clips that `transitions` enter again with the key interval that puts
/// their entries nearest after a key frame ([`crate::codec::key_frames`]); the decoded frames
/// stay the same. Returns the choice for each clip transitions enter (the default kept
/// included), by name.
pub fn key_clips_for_entries(
    character: &Character,
    clips: &mut QuantizedClips,
    tolerance: f32,
    spaces: &[ParametricSpace],
    transitions: &[Transition],
) -> Vec<(String, crate::codec::key_frames::KeyChoice<()>)> {
    use crate::codec::key_frames::{choose_interval, entries};
    let Some(grid) = crate::codec::grid(character, tolerance) else {
        return Vec::new();
    };
    let mut chosen = Vec::new();
    let entries = entries(&character.sequences, spaces, transitions);
    for ((clip, seq), e) in clips.clips.iter_mut().zip(&character.sequences).zip(&entries) {
        let PositionEncoding::Predictive(p) = &clip.positions else {
            continue;
        };
        // Vertex clips only (a skinned clip's joints are `Skinned`), once (a clip keyed here keeps
        // its interval).
        if e.frames.is_empty() || p.key_interval != crate::codec::DEFAULT_KEY_INTERVAL {
            continue;
        }
        let parents = (p.flags & surfpack_formats::coding::FLAG_PARENTS != 0).then_some(clips.parents.as_slice());
        let offsets = &p.frame_offsets;
        let frame_bytes = |f: usize| match (offsets.get(f), offsets.get(f + 1)) {
            (Some(&a), Some(&b)) => 2 * b.saturating_sub(a) as usize,
            _ => 0,
        };
        let default = (p.clone(), crate::codec::predictive_bytes(p));
        let choice = choose_interval(e, default, frame_bytes, |k| {
            let (coded, _) = crate::codec::encode_clip(seq, &grid, k, parents);
            let bytes = crate::codec::predictive_bytes(&coded);
            (coded, bytes)
        });
        let (coded, report) = choice.take_coded();
        clip.positions = PositionEncoding::Predictive(coded);
        chosen.push((seq.name.clone(), report));
    }
    chosen
}

/// A pack's displacement bases and the parents their modes are predicted from
/// ([`surfpack_formats::PackContents::vertex_parents`]; empty without bases).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CodedDisplacements {
    pub bases: Vec<surfpack_formats::DisplacementModes>,
    pub parents: Vec<u32>,
}

/// Assembles a pack from `character`'s topology, its quantized clips and the motion sections
/// (parametric spaces, transitions), and checks that the runtime would accept it.
pub fn encode_pack_contents(
    character: &Character,
    clips: QuantizedClips,
    spaces: Vec<ParametricSpace>,
    transitions: Vec<Transition>,
    displacements: CodedDisplacements,
) -> Result<(Vec<u8>, PackReport)> {
    let n = character.vertex_count;
    if !clips.parents.is_empty() && !displacements.parents.is_empty() && clips.parents != displacements.parents {
        return Err(Error::inconsistent(
            "internal error: the clips and the displacement modes are predicted from different vertex parents",
        ));
    }
    let vertex_parents = if clips.parents.is_empty() {
        displacements.parents
    } else {
        clips.parents
    };
    // Modal clips get their bases after the tables' and bridges'.
    let mut bases = displacements.bases;
    let mut clip_list = clips.clips;
    if !clips.modal.is_empty() && vertex_parents.len() != n {
        return Err(Error::inconsistent(
            "internal error: modal clips without vertex parents",
        ));
    }
    for (i, modal) in &clips.modal {
        let (positions, basis) = modal.finish(bases.len() as u32, &vertex_parents);
        clip_list[*i].positions = positions;
        bases.push(basis);
    }
    let pack = PackContents {
        name: character.name.clone(),
        topology: Topology::new(n as u32, character.triangles.clone(), character.render.clone()),
        clips: clip_list,
        spaces,
        transitions,
        displacements: bases,
        vertex_parents,
        skin: clips.skin,
        ..Default::default()
    };
    let bytes = write::encode_pack(&pack);
    // Never write a pack the runtime would refuse.
    surfpack_formats::validate(&write::aligned_copy(&bytes), surfpack_formats::Checksum::Verify)
        .map_err(|e| Error::invalid(format!("internal error: encoded pack does not validate: {e}")))?;
    let report = PackReport {
        bytes: bytes.len(),
        clips: character.sequences.len(),
        frames: character.sequences.iter().map(|s| s.frames.len()).sum(),
        vertices: n,
        triangles: character.triangles.len(),
        max_quantization_error: clips.max_error,
    };
    Ok((bytes, report))
}

/// Adds learned deformation bases (see [`crate::build::bases`]) to the optional bases section of
/// an encoded pack: the pack is read back, extended and encoded again, so every other stage can
/// stay unaware of bases.
pub fn add_bases(bytes: &[u8], bases: Vec<surfpack_formats::LearnedBasis>) -> Result<Vec<u8>> {
    if bases.is_empty() {
        return Ok(bytes.to_vec());
    }
    let aligned = write::aligned_copy(bytes);
    let mut contents: PackContents = surfpack_formats::contents(&aligned, surfpack_formats::Checksum::Verify)
        .map_err(|e| Error::invalid(format!("internal error: encoded pack does not validate: {e}")))?;
    contents.bases.extend(bases);
    let bytes = write::encode_pack(&contents);
    surfpack_formats::validate(&write::aligned_copy(&bytes), surfpack_formats::Checksum::Verify)
        .map_err(|e| Error::invalid(format!("internal error: pack with bases does not validate: {e}")))?;
    Ok(bytes)
}

/// `bytes` (an encoded pack) with `texture` in place of its texture: the pack is read back and
/// encoded again, so the clips can be encoded while the texture is.
pub fn replace_texture(bytes: &[u8], texture: surfpack_formats::Texture) -> Result<Vec<u8>> {
    let aligned = write::aligned_copy(bytes);
    let mut contents: PackContents = surfpack_formats::contents(&aligned, surfpack_formats::Checksum::Verify)
        .map_err(|e| Error::invalid(format!("internal error: encoded pack does not validate: {e}")))?;
    let Some(render) = contents.topology.render.as_mut().filter(|r| r.texture.is_some()) else {
        return Err(Error::invalid(
            "internal error: the encoded pack has no texture to replace",
        ));
    };
    render.texture = Some(texture);
    let bytes = write::encode_pack(&contents);
    surfpack_formats::validate(&write::aligned_copy(&bytes), surfpack_formats::Checksum::Verify).map_err(|e| {
        Error::invalid(format!(
            "internal error: pack with its WebP texture does not validate: {e}"
        ))
    })?;
    Ok(bytes)
}

/// Encodes `character` and writes it to `path` atomically (the old file, if any, stays intact
/// on any error).
pub fn write_character(character: &Character, path: &Path) -> Result<PackReport> {
    let (bytes, report) = encode_character(character)?;
    write::write_atomic(path, &bytes).at("cannot write", path)?;
    Ok(report)
}

/// `layout` with render vertices that show the same vertex with the same attributes (compared
/// bit for bit) merged into one, numbered in the order the triangles first use them (unused
/// ones last), as gltfpack reindexes: a triangle soup's corners that only repeated their vertex
/// and colour become shared render vertices, and a corner that takes a new render vertex takes
/// the next number, which the coded render triangles take few bits for. Every corner shows
/// what it showed.
pub fn merge_identical_render_vertices(layout: RenderLayout) -> RenderLayout {
    let n = layout.position.len();
    let key = |r: usize| {
        let uv = layout.uvs.as_ref().and_then(|u| u.get(r)).map(|v| v.map(f32::to_bits));
        let color = layout
            .colors
            .as_ref()
            .and_then(|c| c.get(r))
            .map(|v| v.map(f32::to_bits));
        (layout.position[r], uv, color)
    };
    let mut first = std::collections::HashMap::with_capacity(n);
    let mut kept = Vec::new();
    let mut renumber = vec![u32::MAX; n];
    let corners = layout.triangles.iter().flatten().map(|&c| c as usize);
    for r in corners.filter(|&r| r < n).chain(0..n) {
        if renumber[r] == u32::MAX {
            renumber[r] = *first.entry(key(r)).or_insert_with(|| {
                kept.push(r);
                (kept.len() - 1) as u32
            });
        }
    }
    if kept.iter().copied().eq(0..n) {
        return layout;
    }
    RenderLayout {
        position: kept.iter().map(|&r| layout.position[r]).collect(),
        triangles: layout
            .triangles
            .iter()
            .map(|t| t.map(|c| renumber.get(c as usize).copied().unwrap_or(c)))
            .collect(),
        uvs: layout.uvs.as_ref().map(|u| pick(u, &kept)),
        colors: layout.colors.as_ref().map(|c| pick(c, &kept)),
        ..layout
    }
}

/// The entries of `values` at `kept`.
fn pick<T: Copy>(values: &[T], kept: &[usize]) -> Vec<T> {
    kept.iter().map(|&r| values[r]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What corner `c` of `layout` shows: its vertex, texture coordinate and colour.
    fn shown(layout: &RenderLayout, c: usize) -> (u32, Option<[f32; 2]>, Option<[f32; 4]>) {
        let r = layout.triangles[c / 3][c % 3] as usize;
        let uv = layout.uvs.as_ref().map(|u| u[r]);
        let color = layout.colors.as_ref().map(|k| k[r]);
        (layout.position[r], uv, color)
    }

    #[test]
    fn merged_render_vertices_show_every_corner_as_before_in_order_of_use() {
        // A soup of four triangles over a quad's four vertices, two colours, one seam in the UVs.
        let position = vec![0, 1, 2, 0, 2, 3, 2, 1, 0, 3, 2, 0];
        let red = [1.0, 0.0, 0.0, 1.0];
        let blue = [0.0, 0.0, 1.0, 1.0];
        let colors: Vec<[f32; 4]> = (0..12).map(|c| if c < 6 { red } else { blue }).collect();
        let uvs: Vec<[f32; 2]> = (0..12).map(|c| [position[c] as f32, (c == 11) as u8 as f32]).collect();
        let layout = RenderLayout {
            position: position.clone(),
            triangles: (0..4).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect(),
            uvs: Some(uvs),
            colors: Some(colors),
            base_color: [1.0; 4],
            texture: None,
        };
        let merged = merge_identical_render_vertices(layout.clone());
        // Red 0, 1, 2, 3; blue 2, 1, 0, 3, and vertex 0 again with another texture coordinate.
        assert_eq!(merged.position, [0, 1, 2, 3, 2, 1, 0, 3, 0]);
        for c in 0..12 {
            assert_eq!(shown(&merged, c), shown(&layout, c), "corner {c}");
        }
        // Each corner that takes a new render vertex takes the next number.
        let mut next = 0;
        for &r in merged.triangles.iter().flatten() {
            assert!(r <= next);
            next = next.max(r + 1);
        }
        assert_eq!(
            merge_identical_render_vertices(merged.clone()),
            merged,
            "nothing left to merge"
        );
    }
}
