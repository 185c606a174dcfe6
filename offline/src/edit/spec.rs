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

use crate::error::{Context, Error, OrFail, Result};
use serde::Deserialize;

use crate::edit::basis::DEFAULT_VARIANCE;
use crate::edit::propagate::Propagation;
use crate::edit::sequence_edit::EditSettings;
use crate::geometry::selection::Shape;

/// Longest T_k an edit may ask for.
pub const MAX_EDIT_WINDOW: usize = 10_000;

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
            (true, false) => Err(Error::invalid(
                "give the key frame inline (frame, handle, ...) or as [[edit.key]] tables, not both",
            )),
            (false, true) => Err(Error::invalid(
                "no key frame: give frame and handle, or [[edit.key]] tables",
            )),
            (false, false) => Ok(self.key.clone()),
            (true, true) => Ok(vec![KeyEntry {
                frame: s.frame.or_fail(Error::invalid, "'frame' is missing")?,
                fixed: s.fixed.clone(),
                handle: s.handle.clone().or_fail(Error::invalid, "'handle' is missing")?,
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
                return Err(Error::invalid(format!("{name} = {w} must be a positive number")));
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
            return Err(Error::invalid(format!("variance = {v} must be in (0, 1]")));
        }
        Ok(v)
    }
}

/// Checks what can be checked without the clips (names, settings, key layout).
pub fn check_entries(edits: &[EditEntry]) -> Result<()> {
    for (i, e) in edits.iter().enumerate() {
        let label = || format!("[[edit]] #{} ('{}')", i + 1, e.output);
        if e.output.trim().is_empty() {
            return Err(Error::invalid(format!("[[edit]] #{}: output is empty", i + 1)));
        }
        if edits[..i].iter().any(|o| o.output == e.output) {
            return Err(Error::invalid(format!(
                "{}: another edit already writes clip '{}'",
                label(),
                e.output
            )));
        }
        let keys = e.keys().with_context(label)?;
        e.settings().with_context(label)?;
        e.variance().with_context(label)?;
        for k in &keys {
            let finite = k
                .offset
                .iter()
                .flatten()
                .chain(k.targets.iter().flatten().flatten())
                .all(|v| v.is_finite());
            if !finite {
                return Err(Error::invalid(format!(
                    "{}: key frame {}: offset and targets must be finite numbers",
                    label(),
                    k.frame
                )));
            }
            if k.window.is_some_and(|w| w > MAX_EDIT_WINDOW) {
                return Err(Error::invalid(format!(
                    "{}: key frame {}: window = {} is more than {MAX_EDIT_WINDOW} frames",
                    label(),
                    k.frame,
                    k.window.unwrap_or(0)
                )));
            }
            if k.offset.is_some() == k.targets.is_some() {
                return Err(Error::invalid(format!(
                    "{}: key frame {} needs exactly one of 'offset' or 'targets'",
                    label(),
                    k.frame
                )));
            }
        }
    }
    Ok(())
}
