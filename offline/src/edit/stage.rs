//! The `[[edit]]` stage of a build: runs each edit ([`crate::edit::spec`]) on the imported
//! clips with [`crate::edit::sequence_edit`] and appends the edited clips.

use std::collections::HashMap;
use std::sync::Arc;

use crate::error::{Context, Error, Result};
use glam::DVec3;

use crate::character::{Character, Sequence};
use crate::edit::basis::{BasisCache, LearnedBasis, DEFAULT_VARIANCE};
use crate::edit::sequence_edit::{edit_sequence, HandleMotion, KeyEdit};
use crate::edit::spec::{check_entries, EditEntry, KeyEntry, DEFAULT_WINDOW};
use crate::geometry::selection;
use crate::progress::Progress;

/// A learned basis an edit used: reference clip (index in the character) and frame.
#[derive(Debug, Clone)]
pub struct UsedBasis {
    pub clip: usize,
    pub frame: usize,
    pub basis: Arc<LearnedBasis>,
}

/// Runs every edit on `character`, appending the new clips, and returns the learned bases the
/// edits used (one per reference frame), for the pack.
pub fn apply_edits(character: &mut Character, edits: &[EditEntry], progress: &dyn Progress) -> Result<Vec<UsedBasis>> {
    apply_edits_with(character, edits, progress, &[])
}

/// As [`apply_edits`], starting from bases learned earlier (e.g. read from a pack); they serve
/// edits that use the default variance.
pub fn apply_edits_with(
    character: &mut Character,
    edits: &[EditEntry],
    progress: &dyn Progress,
    stored: &[UsedBasis],
) -> Result<Vec<UsedBasis>> {
    if edits.is_empty() {
        return Ok(Vec::new());
    }
    check_entries(edits)?;
    progress.stage("edit", edits.len());
    // Bases come from the imported clips only, whatever the edits add.
    let imported = character.clone();
    let mut caches: HashMap<u64, BasisCache> = HashMap::new();
    let mut preloaded = BasisCache::new(DEFAULT_VARIANCE);
    for b in stored
        .iter()
        .filter(|b| b.basis.vertex_count() == character.vertex_count)
    {
        preloaded.insert(b.clip, b.frame, b.basis.clone());
    }
    caches.insert(DEFAULT_VARIANCE.to_bits(), preloaded);
    for edit in edits {
        let label = edit.label();
        let sequence = imported
            .sequences
            .iter()
            .position(|s| s.name == edit.clip)
            .ok_or_else(|| {
                Error::invalid(format!(
                    "{label}: clip '{}' not found (edits apply to imported clips)",
                    edit.clip
                ))
            })?;
        if character.sequence(&edit.output).is_some() {
            return Err(Error::invalid(format!(
                "{label}: a clip named '{}' already exists",
                edit.output
            )));
        }
        let source = &imported.sequences[sequence];
        let keys = edit
            .keys()?
            .iter()
            .map(|k| key_edit(edit, k, source))
            .collect::<Result<Vec<_>>>()?;
        let cache = caches
            .entry(edit.variance()?.to_bits())
            .or_insert_with(|| BasisCache::new(edit.variance().unwrap_or(DEFAULT_VARIANCE)));
        let frames =
            edit_sequence(&imported, sequence, &keys, &edit.settings()?, cache).with_context(|| label.clone())?;
        character.sequences.push(Sequence {
            joints: None,
            name: edit.output.clone(),
            fps: source.fps,
            looping: source.looping,
            frames,
            root_motion: source.root_motion.clone(),
        });
        progress.step(&format!("{label}: {} key frame(s) on '{}'", keys.len(), edit.clip));
    }
    progress.finish();
    let mut used: Vec<UsedBasis> = caches
        .values()
        .flat_map(|c| {
            c.iter().map(|(&(clip, frame), b)| UsedBasis {
                clip,
                frame,
                basis: b.clone(),
            })
        })
        .collect();
    used.sort_by_key(|u| (u.clip, u.frame));
    Ok(used)
}

/// Evaluates one key's selections on its frame.
fn key_edit(edit: &EditEntry, key: &KeyEntry, source: &Sequence) -> Result<KeyEdit> {
    let name = edit.output.as_str();
    let Some(positions) = source.frames.get(key.frame) else {
        return Err(Error::invalid(format!(
            "{}: key frame {} is past the end of clip '{}' ({} frames)",
            edit.label(),
            key.frame,
            source.name,
            source.frames.len()
        )));
    };
    let fixed = match &key.fixed {
        Some(shapes) => selection::select(shapes, positions, name, "fixed")?,
        None => Vec::new(),
    };
    let handles = selection::select(&key.handle, positions, name, "handle")?;
    let to_d = |p: &[f32; 3]| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let motion = match (&key.offset, &key.targets) {
        (Some(o), None) => HandleMotion::Offset(to_d(o)),
        (None, Some(t)) => {
            if t.len() != handles.len() {
                return Err(Error::invalid(format!(
                    "{}: key frame {}: {} targets for {} handle vertices",
                    edit.label(),
                    key.frame,
                    t.len(),
                    handles.len()
                )));
            }
            HandleMotion::Targets(t.iter().map(to_d).collect())
        }
        _ => {
            return Err(Error::invalid(format!(
                "{}: key frame {} needs exactly one of 'offset' or 'targets'",
                edit.label(),
                key.frame
            )))
        }
    };
    Ok(KeyEdit {
        frame: key.frame,
        window: key.window.unwrap_or(DEFAULT_WINDOW),
        fixed,
        handles,
        motion,
    })
}
