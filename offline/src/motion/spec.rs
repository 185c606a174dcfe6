//! The manifest sections for parametric spaces and transitions:
//!
//! ```toml
//! [[space]]
//! name = "locomotion"
//! clips = ["walk", "run"]
//! parameter = "speed"          # "speed" (from root motion, or from the feet of clips that play
//!                              # in place), "height" (jump apex), or any name
//! values = [1.2, 3.5]          # optional: declared per clip, instead of measured
//! unit = "m/s"                 # optional: for display (players' HUDs); one per parameter
//! grid = [2, 1]                # optional: sources on a grid, row-major (default: a line)
//! tolerance = 0.002            # optional: hybrid blend error bound, fraction of the bbox diagonal
//! nonlinear = true             # optional: nonlinear corrections for the hybrid blend (default)
//!
//! [transitions]
//! window = 5                   # blend frames
//! candidates = 4               # transition points kept per pair
//! seamless_below = 0.8         # similarity under which the target is space-time edited
//! seamless_frames = 10         # optional: frames the edit fades out over (default 2 * window)
//! seamless_edit = "learned"    # optional: the key frame by eq. 7 in the target's learned space
//!                              # (default), or "replace"d by the source pose
//! ```
//!
//! For a 2-D space, `parameter = ["speed", "turn"]` and `values = [[1.2, 0.0], ...]`, one pair
//! per clip.

use crate::error::{Error, Result};
use serde::Deserialize;

use crate::motion::space::SpaceDefinition;

/// Longest transition blend and seamless edit, in frames (the search's work and memory grow with
/// it; 1000 frames is half a minute at 30 fps).
pub const MAX_WINDOW: u32 = 1000;

/// Most transition points kept per ordered pair of motions.
pub const MAX_CANDIDATES: u32 = 64;

/// Default hybrid blend tolerance: 0.2% of the character's bounding-box diagonal.
pub const DEFAULT_TOLERANCE: f32 = 0.002;

/// One `[[space]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpaceEntry {
    pub name: String,
    /// Source clips by name, row-major on the grid.
    pub clips: Vec<String>,
    /// One name (1-D) or two (2-D).
    pub parameter: OneOrTwo<String>,
    /// Declared parameter values, one per clip (a pair per clip for 2-D).
    pub values: Option<Vec<OneOrTwo<f32>>>,
    pub grid: Option<[u32; 2]>,
    /// Phase samples of the common cycle (default: twice the longest cycle in frames).
    pub phase_samples: Option<u32>,
    pub tolerance: Option<f32>,
    /// Units of the parameters for display, one per parameter.
    pub unit: Option<OneOrTwo<String>>,
    /// Precompute nonlinear corrections for the hybrid blend (default true); off: the space
    /// blends linearly.
    #[serde(default = "yes")]
    pub nonlinear: bool,
}

fn yes() -> bool {
    true
}

/// A value or a pair of values.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum OneOrTwo<T> {
    One(T),
    Two([T; 2]),
}

impl<T: Clone> OneOrTwo<T> {
    pub fn to_vec(&self) -> Vec<T> {
        match self {
            OneOrTwo::One(a) => vec![a.clone()],
            OneOrTwo::Two(a) => a.to_vec(),
        }
    }
}

/// The `[transitions]` section.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransitionsSection {
    #[serde(default = "default_window")]
    pub window: u32,
    #[serde(default = "default_candidates")]
    pub candidates: u32,
    #[serde(default = "default_seamless")]
    pub seamless_below: f32,
    /// Frames over which a seamless edit fades out. Default: twice the window.
    pub seamless_frames: Option<u32>,
    /// How a seamless transition's key frame is edited toward the source pose.
    #[serde(default)]
    pub seamless_edit: crate::motion::seamless::SeamlessEdit,
    /// Weight of the velocity term of the pose distance, in seconds squared.
    pub velocity_weight: Option<f32>,
    /// The motions (clip or space names) joined by transitions. Default: every space and every
    /// clip that is not a source of a space.
    pub motions: Option<Vec<String>>,
}

fn default_window() -> u32 {
    5
}
fn default_candidates() -> u32 {
    4
}
fn default_seamless() -> f32 {
    0.8
}

impl Default for TransitionsSection {
    fn default() -> Self {
        TransitionsSection {
            window: default_window(),
            candidates: default_candidates(),
            seamless_below: default_seamless(),
            seamless_frames: None,
            seamless_edit: Default::default(),
            velocity_weight: None,
            motions: None,
        }
    }
}

impl SpaceEntry {
    /// A 1-D space over `clips` with the manifest's defaults: the parameter measured (not
    /// declared), the sources on a line, nonlinear corrections at the default tolerance.
    pub fn new(name: &str, clips: &[&str], parameter: &str) -> SpaceEntry {
        SpaceEntry {
            name: name.into(),
            clips: clips.iter().map(|c| c.to_string()).collect(),
            parameter: OneOrTwo::One(parameter.into()),
            values: None,
            grid: None,
            phase_samples: None,
            tolerance: None,
            unit: None,
            nonlinear: true,
        }
    }

    /// What the space is made of, for [`crate::motion::space::prepare_space`].
    pub fn definition(&self) -> SpaceDefinition {
        SpaceDefinition {
            name: self.name.clone(),
            clips: self.clips.clone(),
            parameters: self.parameter.to_vec(),
            values: self.values.as_ref().map(|v| v.iter().map(|x| x.to_vec()).collect()),
            grid: self.grid(),
            phase_samples: self.phase_samples,
            units: self.unit.as_ref().map_or(Vec::new(), |u| u.to_vec()),
        }
    }

    /// The grid the sources lie on.
    pub fn grid(&self) -> [u32; 2] {
        self.grid.unwrap_or([self.clips.len() as u32, 1])
    }

    /// Checks the entry against the clip names the manifest declares (`None`: names unknown
    /// until import, e.g. a glTF file with every animation).
    pub fn check(&self, clip_names: Option<&[String]>) -> Result<()> {
        let label = format!("[[space]] '{}'", self.name);
        if self.name.trim().is_empty() {
            return Err(Error::invalid("[[space]]: name is empty"));
        }
        if self.clips.len() < 2 {
            return Err(Error::invalid(format!(
                "{label}: needs at least 2 clips, has {}",
                self.clips.len()
            )));
        }
        let [g0, g1] = self.grid();
        if g0 < 2 || g1 == 0 || (g0 * g1) as usize != self.clips.len() {
            return Err(Error::invalid(format!(
                "{label}: grid = [{g0}, {g1}] does not hold its {} clips",
                self.clips.len()
            )));
        }
        let dims = if g1 > 1 { 2 } else { 1 };
        let params = self.parameter.to_vec();
        if params.len() != dims {
            return Err(Error::invalid(format!(
                "{label}: a {dims}-D space needs {dims} parameter name(s), has {}",
                params.len()
            )));
        }
        if let Some(units) = &self.unit {
            if units.to_vec().len() != dims {
                return Err(Error::invalid(format!(
                    "{label}: unit {units:?} does not have {dims} entry(s), one per parameter"
                )));
            }
        }
        if let Some(values) = &self.values {
            if values.len() != self.clips.len() {
                return Err(Error::invalid(format!(
                    "{label}: {} values for {} clips",
                    values.len(),
                    self.clips.len()
                )));
            }
            if let Some(v) = values.iter().find(|v| v.to_vec().len() != dims) {
                return Err(Error::invalid(format!(
                    "{label}: value {v:?} does not have {dims} component(s)"
                )));
            }
            if values.iter().flat_map(|v| v.to_vec()).any(|v| !v.is_finite()) {
                return Err(Error::invalid(format!("{label}: values must be finite numbers")));
            }
        } else if let Some(p) = params.iter().find(|p| !matches!(p.as_str(), "speed" | "height")) {
            return Err(Error::invalid(format!(
                "{label}: parameter '{p}' cannot be measured (only 'speed' and 'height' can); declare values = [...]"
            )));
        }
        if let Some(t) = self.tolerance {
            if !(t.is_finite() && t > 0.0) {
                return Err(Error::invalid(format!(
                    "{label}: tolerance = {t} must be a positive number"
                )));
            }
        }
        if self.phase_samples == Some(0) {
            return Err(Error::invalid(format!("{label}: phase_samples must be at least 1")));
        }
        if let Some(names) = clip_names {
            if let Some(c) = self.clips.iter().find(|c| !names.contains(c)) {
                return Err(Error::invalid(format!("{label}: no [[clip]] named '{c}'")));
            }
        }
        Ok(())
    }
}

impl TransitionsSection {
    pub fn check(&self) -> Result<()> {
        if self.window == 0 {
            return Err(Error::invalid("[transitions] window must be at least 1 frame"));
        }
        if self.window > MAX_WINDOW {
            return Err(Error::invalid(format!(
                "[transitions] window = {} is more than {MAX_WINDOW} frames",
                self.window
            )));
        }
        if self.candidates > MAX_CANDIDATES {
            return Err(Error::invalid(format!(
                "[transitions] candidates = {} is more than {MAX_CANDIDATES}",
                self.candidates
            )));
        }
        if self.seamless_frames.is_some_and(|f| f > MAX_WINDOW) {
            return Err(Error::invalid(format!(
                "[transitions] seamless_frames = {} is more than {MAX_WINDOW} frames",
                self.seamless_frames.unwrap_or(0)
            )));
        }
        if self.candidates == 0 {
            return Err(Error::invalid("[transitions] candidates must be at least 1"));
        }
        if !(0.0..=1.0).contains(&self.seamless_below) {
            return Err(Error::invalid(format!(
                "[transitions] seamless_below = {} must be in [0, 1]",
                self.seamless_below
            )));
        }
        if self.seamless_frames == Some(0) {
            return Err(Error::invalid("[transitions] seamless_frames must be at least 1 frame"));
        }
        if let Some(w) = self.velocity_weight {
            if !(w.is_finite() && w >= 0.0) {
                return Err(Error::invalid(format!(
                    "[transitions] velocity_weight = {w} must be a finite number >= 0"
                )));
            }
        }
        Ok(())
    }
}
