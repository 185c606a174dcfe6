//! From a manifest to a pack: import every clip, check they share one topology, weld, encode,
//! check the decoded pack against the source, and write the file atomically.
//!
//! The stages run in order in [`build_character`]; a later manifest section (edits, parametric
//! spaces, transitions) is one more stage there, working on the [`Character`].

use crate::build::manifest::{ClipEntry, Manifest, Source};
use crate::character::Character;
use crate::codec::texture::Kept;
use crate::drive::spec::ReferenceSpec;
use crate::drive::stage::{DriveJob, DriveSummary};
use crate::encode::{encode_character_with, PackReport};
use crate::error::{Context, Error, IoContext, OrFail, Result};
use crate::import::{self, gltf::GltfOptions, weld::WeldReport};
use crate::motion::stage::{encode_motion_sections_at, MotionSummary};
use crate::progress::Progress;
use std::path::Path;
use surfpack_formats::{write, ArchivedPositionEncoding};
use surfpack_runtime::{Pack, ScratchBuffer};

/// What a build produced.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildSummary {
    pub report: PackReport,
    /// Present when the manifest welds.
    pub weld: Option<WeldReport>,
    pub clips: Vec<ClipSummary>,
    /// Present when the manifest has parametric spaces or transitions.
    pub motion: Option<MotionSummary>,
    /// Present when the manifest has skeleton-driven clips.
    pub driven: Option<DriveSummary>,
}

/// One clip of a built pack.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipSummary {
    pub name: String,
    pub frames: usize,
    pub fps: f32,
    pub looping: bool,
    /// Largest |decoded by the runtime - source| over every coordinate of the clip.
    pub max_error: f32,
    /// How the pack stores the clip: `u16`, `predictive` or `skinned`.
    pub encoding: &'static str,
}

/// Builds the pack `manifest` describes and writes it to `out`. On any error `out` is left as
/// it was.
pub fn build_manifest(manifest: &Manifest, out: &Path, progress: &dyn Progress) -> Result<BuildSummary> {
    let (mut character, weld, driven) = build_character_with(manifest, progress)?;
    // A PNG texture is encoded as lossless WebP on a thread of its own while the clips are
    // encoded (libwebp at its greatest effort takes most of a second on the Fox's 1024 x 1024),
    // and goes into the pack after, when it is smaller with the same pixels.
    let png = match character.render.as_ref().and_then(|r| r.texture.as_ref()) {
        Some(t) if t.mime_type == "image/png" && !manifest.keep_texture_encoding() => Some(t.clone()),
        _ => None,
    };
    std::thread::scope(|scope| {
        let recoding = png
            .as_ref()
            .map(|t| scope.spawn(move || crate::codec::texture::lossless_webp(t)));
        let bases = crate::edit::stage::apply_edits(&mut character, &manifest.edits, progress)?;
        let (bytes, mut report, motion) = if manifest.spaces.is_empty() && manifest.transitions.is_none() {
            progress.stage("encode", 1);
            let (bytes, report) = encode_character_with(&character, manifest.tolerance())?;
            progress.step("encoded");
            progress.finish();
            (bytes, report, None)
        } else {
            // Spaces and transitions are computed on the pack as it will play.
            let (bytes, report, motion) = encode_motion_sections_at(
                &mut character,
                &manifest.spaces,
                manifest.transitions.as_ref(),
                manifest.tolerance(),
                progress,
            )?;
            (bytes, report, Some(motion))
        };
        // Bases are only for later offline edits (`surfpack edit`): stored when asked.
        let mut bytes = if manifest.keep_bases() {
            let bases = bases
                .iter()
                .map(|b| crate::build::bases::to_pack(b.clip, b.frame, &b.basis))
                .collect();
            crate::encode::add_bases(&bytes, bases)?
        } else {
            bytes
        };
        if let (Some(recoding), Some(png)) = (recoding, &png) {
            progress.stage("texture", 1);
            let recoded = recoding
                .join()
                .unwrap_or_else(|_| Err(Kept::EncoderFailed("the encoding thread panicked".into())));
            match recoded {
                Ok(webp) => {
                    progress.step(&format!(
                        "PNG {} -> lossless WebP {} bytes",
                        png.data.len(),
                        webp.data.len()
                    ));
                    bytes = crate::encode::replace_texture(&bytes, webp)?;
                    report.bytes = bytes.len();
                }
                Err(kept) => progress.step(&kept.to_string()),
            }
            progress.finish();
        }
        let clips = decoded_errors(&character, &bytes)?;
        write::write_atomic(out, &bytes).at("cannot write", out)?;
        Ok(BuildSummary {
            report,
            weld,
            clips,
            motion,
            driven,
        })
    })
}

/// Imports, welds and drives the skeleton-driven clips ([`crate::drive::stage`]): the
/// character before the `[[edit]]` stage ([`crate::edit::stage`]), its clips in manifest order.
pub fn build_character(manifest: &Manifest, progress: &dyn Progress) -> Result<(Character, Option<WeldReport>)> {
    build_character_with(manifest, progress).map(|(c, w, _)| (c, w))
}

/// [`build_character`], with what the skeleton-driven stage made (when the manifest has any
/// bvh clip).
pub fn build_character_with(
    manifest: &Manifest,
    progress: &dyn Progress,
) -> Result<(Character, Option<WeldReport>, Option<DriveSummary>)> {
    let (mut character, slots) = import_clips(manifest, progress)?;
    let weld = if manifest.weld() {
        progress.stage("weld", 1);
        let tolerance = manifest
            .character
            .weld_tolerance
            .unwrap_or_else(|| import::weld::default_tolerance(&character));
        let report = import::weld::weld(&mut character, tolerance);
        progress.step(&format!(
            "{} -> {} vertices",
            report.vertices_before, report.vertices_after
        ));
        progress.finish();
        Some(report)
    } else {
        None
    };
    compact_render_layout(
        &mut character,
        manifest.keep_uvs(),
        manifest.keep_source_vertices(),
        manifest.weld(),
    );
    snap_texture_coordinates(&mut character, manifest.uv_step());
    let driven = drive_clips(manifest, &mut character, &slots, progress)?;
    Ok((character, weld, driven))
}

/// The skeleton-driven stage: makes every bvh clip and inserts it at its place in the manifest's
/// order (`slots[k]`: how many sequences come before the k-th bvh clip).
fn drive_clips(
    manifest: &Manifest,
    character: &mut Character,
    slots: &[usize],
    progress: &dyn Progress,
) -> Result<Option<DriveSummary>> {
    let Some(rig) = &manifest.rig else {
        return Ok(None);
    };
    let jobs: Vec<DriveJob> = manifest
        .clips
        .iter()
        .enumerate()
        .filter_map(|(i, entry)| match &entry.source {
            Source::Bvh(source) => Some(DriveJob {
                label: clip_label(i, entry),
                name: entry.name.clone().unwrap_or_default(),
                source: source.clone(),
                path: manifest.resolve(&source.bvh),
                deform: entry.deform.unwrap_or_default(),
                fps: entry.fps(),
                looping: entry.looping,
                frames: entry.frames,
            }),
            _ => None,
        })
        .collect();
    if jobs.is_empty() {
        return Ok(None);
    }
    for job in &jobs {
        if character.sequence(&job.name).is_some() {
            return Err(Error::inconsistent(format!(
                "{}: a clip named '{}' already exists",
                job.label, job.name
            )));
        }
    }
    let resolve = |written: &str| manifest.resolve(written);
    let (mut sequences, summary) = crate::drive::stage::drive_clips(rig, character, &resolve, &jobs, progress)?;
    // `deform = "lbs"` clips keep the rig's joints, unless the captured clips are skinned
    // differently (one skinning per pack).
    match (&character.skinning, &summary.skinning) {
        (None, Some(skinning)) => character.skinning = Some(skinning.clone()),
        (Some(own), Some(rig)) if own != rig => sequences.iter_mut().for_each(|s| s.joints = None),
        _ => {}
    }
    for (k, seq) in sequences.into_iter().enumerate().rev() {
        character.sequences.insert(slots[k], seq);
    }
    Ok(Some(summary))
}

fn clip_label(i: usize, entry: &ClipEntry) -> String {
    match &entry.name {
        Some(name) => format!("[[clip]] #{} (clip '{name}', source '{}')", i + 1, entry.source.path()),
        None => format!("[[clip]] #{} (source '{}')", i + 1, entry.source.path()),
    }
}

/// What the build does to a (welded) character's render layout before encoding: drops its
/// texture coordinates when there is no texture for them to sample, unless `keep_uvs` (nothing
/// the pack draws uses them), and merges the render vertices that repeat a vertex and its
/// attributes, unless `keep_source_vertices`
/// ([`crate::encode::merge_identical_render_vertices`]); and then, when the character was
/// `welded` (so its numbering is not the file's anyway), reorders its triangles for the pack's
/// edge codec ([`crate::encode::triangle_order`]) and numbers its vertices in the order the
/// render vertices first show them ([`Character::number_vertices_by_first_use`]). Unwelded
/// sources keep the file's numbering, which edit handles may use. Returns each vertex's new
/// number.
pub fn compact_render_layout(
    character: &mut Character,
    keep_uvs: bool,
    keep_source_vertices: bool,
    welded: bool,
) -> Vec<u32> {
    let identity = (0..character.vertex_count as u32).collect();
    let Some(render) = character.render.as_mut() else {
        return identity;
    };
    if render.texture.is_none() && !keep_uvs {
        render.uvs = None;
    }
    if keep_source_vertices {
        return identity;
    }
    *render = crate::encode::merge_identical_render_vertices(std::mem::take(render));
    if !welded {
        return identity;
    }
    // Walk the merged render vertices' surface for the edge codec, then number the render
    // vertices and the vertices again in the walk's order of first use.
    let walk = crate::encode::triangle_order::edge_walk(&render.triangles);
    let turned = |t: [u32; 3], k: usize| [t[k], t[(k + 1) % 3], t[(k + 2) % 3]];
    if render.triangles.len() == character.triangles.len() {
        render.triangles = walk.iter().map(|&(t, k)| turned(render.triangles[t], k)).collect();
        character.triangles = walk.iter().map(|&(t, k)| turned(character.triangles[t], k)).collect();
        *render = crate::encode::merge_identical_render_vertices(std::mem::take(render));
    }
    character.number_vertices_by_first_use()
}

/// Puts the character's texture coordinates on the grid of `uv_step` texels of its texture
/// ([`crate::encode::texture_coordinates::snap_to_texels`]; 0 keeps them exact), as the build
/// does after [`compact_render_layout`].
pub fn snap_texture_coordinates(character: &mut Character, uv_step: f32) {
    if let Some(render) = character.render.as_mut() {
        crate::encode::texture_coordinates::snap_to_texels(render, uv_step);
    }
}

/// Imports every captured `[[clip]]` (OBJ, glTF) into one character and checks that they agree
/// on topology and hold only finite coordinates. Also returns, per bvh clip, how many sequences
/// come before it (where the skeleton-driven stage inserts it).
pub fn import_clips(manifest: &Manifest, progress: &dyn Progress) -> Result<(Character, Vec<usize>)> {
    progress.stage("import", manifest.clips.len());
    let mut merged: Option<(Character, String)> = None;
    let mut slots = Vec::new();
    for (i, entry) in manifest.clips.iter().enumerate() {
        if entry.source.is_bvh() {
            let before = merged.as_ref().map_or(0, |(c, _)| c.sequences.len()) + slots.len();
            slots.push(before);
            continue;
        }
        let label = clip_label(i, entry);
        let clip = import_clip(manifest, entry, progress).with_context(|| label.clone())?;
        check_finite(&clip).with_context(|| label.clone())?;
        progress.step(&label);
        match &mut merged {
            None => merged = Some((clip, entry.source.path().to_string())),
            Some((character, first_source)) => {
                check_same_topology(character, &clip)
                    .with_context(|| format!("{label} does not match the topology of '{first_source}'"))?;
                for seq in clip.sequences {
                    if character.sequence(&seq.name).is_some() {
                        return Err(Error::inconsistent(format!(
                            "{label}: a clip named '{}' already exists",
                            seq.name
                        )));
                    }
                    character.sequences.push(seq);
                }
                if character.render.is_none() {
                    character.render = clip.render;
                }
                // Joints mean something only under one skinning: sources skinned differently
                // (or not at all) keep their vertices.
                if character.skinning != clip.skinning {
                    character.skinning = None;
                }
            }
        }
    }
    progress.finish();
    let mut character = match merged {
        Some((character, _)) => character,
        None => character_of_reference(manifest)?,
    };
    character.name = manifest.character.name.clone();
    Ok((character, slots))
}

/// Only skeleton-driven clips: the topology is the rig's reference OBJ, no sequence yet.
fn character_of_reference(manifest: &Manifest) -> Result<Character> {
    let reference = manifest.rig.as_ref().map(|r| &r.reference);
    let Some(ReferenceSpec::Obj { obj }) = reference else {
        return Err(Error::invalid(
            "the manifest has no captured clip (OBJ or glTF): [rig] reference must then be { obj = \"...\" }",
        ));
    };
    let mesh = import::obj::load_frame(&manifest.resolve(obj)).with_context(|| format!("[rig] reference '{obj}'"))?;
    Ok(Character {
        skinning: None,
        name: String::new(),
        vertex_count: mesh.positions.len(),
        triangles: mesh.triangles,
        render: mesh.render,
        sequences: Vec::new(),
    })
}

fn import_clip(manifest: &Manifest, entry: &ClipEntry, progress: &dyn Progress) -> Result<Character> {
    let written = entry.source.path();
    let path = manifest.resolve(written);
    let mut character = match &entry.source {
        Source::Obj { .. } => {
            let is_glob = written.contains(['*', '?', '[']);
            if !is_glob && !path.exists() {
                return Err(Error::inconsistent(format!(
                    "'{written}' not found (looked for {})",
                    path.display()
                )));
            }
            let name = entry.name.as_deref().unwrap_or_default();
            let mut on_frame = |done, total| progress.detail(&format!("{written}: frame {done}/{total}"));
            import::obj::load_sequence_with_progress(&path, name, entry.fps(), entry.looping, &mut on_frame)?
        }
        Source::Bvh(_) => {
            return Err(Error::invalid(
                "internal error: a bvh clip is made by the skeleton-driven stage, not imported",
            ))
        }
        Source::Gltf { animation, .. } => {
            if !path.is_file() {
                return Err(Error::inconsistent(format!(
                    "'{written}' not found (looked for {})",
                    path.display()
                )));
            }
            let options = GltfOptions {
                fps: entry.fps(),
                looping: entry.looping,
                meshes: manifest.character.meshes.clone(),
                animation: animation.clone(),
                limits: manifest.limits,
            };
            let mut on_frame =
                |anim: &str, done, total| progress.detail(&format!("{written} '{anim}': frame {done}/{total}"));
            let mut c = import::gltf::load_with_progress(&path, &options, &mut on_frame)?;
            if let Some(name) = &entry.name {
                if c.sequences.len() != 1 {
                    let names: Vec<&str> = c.sequences.iter().map(|s| s.name.as_str()).collect();
                    return Err(Error::inconsistent(format!(
                        "name = '{name}' needs one animation, but the file has {} ({}); add animation = \"...\" or drop the name",
                        names.len(),
                        names.join(", ")
                    )));
                }
                c.sequences[0].name = name.clone();
            }
            c
        }
    };
    if let Some([first, last]) = entry.frames {
        for seq in &mut character.sequences {
            let n = seq.frames.len();
            if last >= n {
                return Err(Error::inconsistent(format!(
                    "frames = [{first}, {last}], but clip '{}' has {n} frames (0..={})",
                    seq.name,
                    n - 1
                )));
            }
            seq.frames = seq.frames[first..=last].to_vec();
            if let Some(root) = &mut seq.root_motion {
                *root = root[first..=last].to_vec();
            }
            if let Some(joints) = &mut seq.joints {
                *joints = joints[first..=last].to_vec();
            }
        }
    }
    Ok(character)
}

/// Refuses NaN or infinite coordinates, naming the sequence, frame and vertex.
pub fn check_finite(character: &Character) -> Result<()> {
    for seq in &character.sequences {
        for (f, frame) in seq.frames.iter().enumerate() {
            if let Some(v) = frame.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
                return Err(Error::inconsistent(format!(
                    "clip '{}': frame {f}, vertex {v} has a NaN or infinite coordinate {:?}",
                    seq.name, frame[v]
                )));
            }
        }
    }
    Ok(())
}

fn check_same_topology(a: &Character, b: &Character) -> Result<()> {
    if a.vertex_count != b.vertex_count {
        return Err(Error::inconsistent(format!(
            "{} vertices, expected {}",
            b.vertex_count, a.vertex_count
        )));
    }
    if a.triangles.len() != b.triangles.len() {
        return Err(Error::inconsistent(format!(
            "{} triangles, expected {}",
            b.triangles.len(),
            a.triangles.len()
        )));
    }
    if let Some(t) = (0..a.triangles.len()).find(|&t| a.triangles[t] != b.triangles[t]) {
        return Err(Error::inconsistent(format!(
            "triangle {t} is {:?}, expected {:?}",
            b.triangles[t], a.triangles[t]
        )));
    }
    Ok(())
}

/// Opens the encoded pack with the runtime and measures, per clip, how far the decoded frames
/// are from the source frames: the error of what will actually play.
fn decoded_errors(character: &Character, bytes: &[u8]) -> Result<Vec<ClipSummary>> {
    let aligned = write::aligned_copy(bytes);
    let pack = Pack::from_bytes(&aligned)
        .map_err(|e| Error::inconsistent(format!("internal error: pack does not open: {e}")))?;
    let mut decoded = vec![[0.0f32; 3]; pack.vertex_count()];
    let mut scratch = ScratchBuffer::for_pack(&pack);
    let mut out = Vec::new();
    for (i, seq) in character.sequences.iter().enumerate() {
        let clip = pack
            .clip(i)
            .or_fail(Error::inconsistent, "internal error: clip missing from pack")?;
        let mut max_error = 0.0f32;
        for (f, frame) in seq.frames.iter().enumerate() {
            clip.decode_frame(f, &mut scratch.get(), &mut decoded)
                .map_err(|e| Error::inconsistent(format!("internal error: clip '{}' frame {f}: {e}", seq.name)))?;
            for (d, s) in decoded.iter().zip(frame) {
                for a in 0..3 {
                    max_error = max_error.max((d[a] - s[a]).abs());
                }
            }
        }
        out.push(ClipSummary {
            name: seq.name.clone(),
            frames: seq.frames.len(),
            fps: seq.fps,
            looping: seq.looping,
            max_error,
            encoding: match clip.encoding() {
                ArchivedPositionEncoding::QuantizedU16(_) => "u16",
                ArchivedPositionEncoding::Predictive(_) => "predictive",
                ArchivedPositionEncoding::Skinned(_) => "skinned",
                ArchivedPositionEncoding::Modal(_) => "modal",
            },
        });
    }
    Ok(out)
}
