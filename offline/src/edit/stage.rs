//! `[[edit]]` manifest entries: space-time edits of a clip that produce a new clip (paper
//! section III-C).
//!
//! ```toml
//! [[edit]]
//! clip = "gallop"              # source clip
//! output = "gallop_lifted"     # the new clip
//! frame = 20                   # key frame (or [[edit.key]] tables for several key frames)
//! fixed = [{ sphere = { center = [0.1, 0.0, 0.4], radius = 0.05 } }, { box = { min = [-1, -1, -1], max = [1, 0.02, 1] } }]
//! handle = [{ vertices = [120, 121, 140] }]
//! offset = [0.0, 0.3, 0.0]     # or targets = [[x, y, z], ...], one per handle vertex
//! window = 8                   # T_k, frames each side (default 6)
//! method = "nonlinear"         # "linear" | "nonlinear" (default) | "constraint"
//! learned = true               # learned basis (default) or plain Laplacian
//! variance = 0.95              # optional: variance the learned basis keeps
//! fixed_weight = 10.0          # optional constraint weights
//! handle_weight = 10.0
//! ```
//!
//! With several key frames, `frame`, `fixed`, `handle`, `offset`/`targets` and `window` move into
//! `[[edit.key]]` tables. Selections are evaluated on the key frame, in the clip's coordinates;
//! an empty selection or an out-of-range vertex is an error naming the edit. Edits apply to the
//! imported clips; the bases they learn come from the imported clips only.

use std::collections::HashMap;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use glam::DVec3;
use serde::Deserialize;

use crate::basis::{BasisCache, LearnedBasis, DEFAULT_VARIANCE};
use crate::build::Progress;
use crate::character::{Character, Sequence};
use crate::propagate::Propagation;
use crate::selection::{self, Shape};
use crate::sequence_edit::{edit_sequence, EditSettings, HandleMotion, KeyEdit};

/// Default T_k when an edit gives no window.
pub const DEFAULT_WINDOW: usize = 6;

/// One `[[edit]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EditEntry {
    /// The clip to edit.
    pub clip: String,
    /// Name of the new clip.
    pub output: String,
    /// The key frame, when the edit has one (else `[[edit.key]]` tables).
    pub frame: Option<usize>,
    /// Vertices that stay where they are.
    pub fixed: Option<Vec<Shape>>,
    /// Vertices that are dragged.
    pub handle: Option<Vec<Shape>>,
    /// Every handle vertex moves by this offset...
    pub offset: Option<[f32; 3]>,
    /// ...or to these targets, one per handle vertex in index order.
    pub targets: Option<Vec<[f32; 3]>>,
    /// T_k, frames each side the edit reaches.
    pub window: Option<usize>,
    /// Several key frames.
    #[serde(default)]
    pub key: Vec<KeyEntry>,
    #[serde(default)]
    pub method: Propagation,
    /// Learned deformation space (default) or plain Laplacian editing.
    pub learned: Option<bool>,
    pub variance: Option<f64>,
    pub fixed_weight: Option<f64>,
    pub handle_weight: Option<f64>,
}

/// One `[[edit.key]]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyEntry {
    pub frame: usize,
    pub fixed: Option<Vec<Shape>>,
    pub handle: Vec<Shape>,
    pub offset: Option<[f32; 3]>,
    pub targets: Option<Vec<[f32; 3]>>,
    pub window: Option<usize>,
}

/// A learned basis an edit used: reference clip (index in the character) and frame.
#[derive(Debug, Clone)]
pub struct UsedBasis {
    pub clip: usize,
    pub frame: usize,
    pub basis: Arc<LearnedBasis>,
}

impl EditEntry {
    /// A label for errors.
    pub fn label(&self) -> String {
        format!("[[edit]] '{}'", self.output)
    }

    /// The key frames, from the inline fields or the `[[edit.key]]` tables.
    pub fn keys(&self) -> Result<Vec<KeyEntry>> {
        let s = self;
        let inline = s.frame.is_some()
            || s.fixed.is_some()
            || s.handle.is_some()
            || s.offset.is_some()
            || s.targets.is_some()
            || s.window.is_some();
        match (inline, self.key.is_empty()) {
            (true, false) => {
                bail!("give the key frame inline (frame, handle, ...) or as [[edit.key]] tables, not both")
            }
            (false, true) => bail!("no key frame: give frame and handle, or [[edit.key]] tables"),
            (false, false) => Ok(self.key.clone()),
            (true, true) => Ok(vec![KeyEntry {
                frame: s.frame.context("'frame' is missing")?,
                fixed: s.fixed.clone(),
                handle: s.handle.clone().context("'handle' is missing")?,
                offset: s.offset,
                targets: s.targets.clone(),
                window: s.window,
            }]),
        }
    }

    /// Solver settings.
    pub fn settings(&self) -> Result<EditSettings> {
        let defaults = EditSettings::default();
        let weight = |w: Option<f64>, name: &str, default: f64| -> Result<f64> {
            let w = w.unwrap_or(default);
            if !(w.is_finite() && w > 0.0) {
                bail!("{name} = {w} must be a positive number");
            }
            Ok(w)
        };
        Ok(EditSettings {
            learned: self.learned.unwrap_or(true),
            propagation: self.method,
            fixed_weight: weight(self.fixed_weight, "fixed_weight", defaults.fixed_weight)?,
            handle_weight: weight(self.handle_weight, "handle_weight", defaults.handle_weight)?,
            ..defaults
        })
    }

    /// The variance fraction of the learned basis.
    pub fn variance(&self) -> Result<f64> {
        let v = self.variance.unwrap_or(DEFAULT_VARIANCE);
        if !(v > 0.0 && v <= 1.0) {
            bail!("variance = {v} must be in (0, 1]");
        }
        Ok(v)
    }
}

/// Checks what can be checked without the clips (names, settings, key layout).
pub fn check_entries(edits: &[EditEntry]) -> Result<()> {
    for (i, e) in edits.iter().enumerate() {
        let label = || format!("[[edit]] #{} ('{}')", i + 1, e.output);
        if e.output.trim().is_empty() {
            bail!("[[edit]] #{}: output is empty", i + 1);
        }
        if edits[..i].iter().any(|o| o.output == e.output) {
            bail!("{}: another edit already writes clip '{}'", label(), e.output);
        }
        let keys = e.keys().with_context(label)?;
        e.settings().with_context(label)?;
        e.variance().with_context(label)?;
        for k in &keys {
            if k.offset.is_some() == k.targets.is_some() {
                bail!(
                    "{}: key frame {} needs exactly one of 'offset' or 'targets'",
                    label(),
                    k.frame
                );
            }
        }
    }
    Ok(())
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
            .with_context(|| {
                format!(
                    "{label}: clip '{}' not found (edits apply to imported clips)",
                    edit.clip
                )
            })?;
        if character.sequence(&edit.output).is_some() {
            bail!("{label}: a clip named '{}' already exists", edit.output);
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
        bail!(
            "{}: key frame {} is past the end of clip '{}' ({} frames)",
            edit.label(),
            key.frame,
            source.name,
            source.frames.len()
        );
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
                bail!(
                    "{}: key frame {}: {} targets for {} handle vertices",
                    edit.label(),
                    key.frame,
                    t.len(),
                    handles.len()
                );
            }
            HandleMotion::Targets(t.iter().map(to_d).collect())
        }
        _ => bail!(
            "{}: key frame {} needs exactly one of 'offset' or 'targets'",
            edit.label(),
            key.frame
        ),
    };
    Ok(KeyEdit {
        frame: key.frame,
        window: key.window.unwrap_or(DEFAULT_WINDOW),
        fixed,
        handles,
        motion,
    })
}
