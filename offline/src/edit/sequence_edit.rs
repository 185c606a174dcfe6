//! Space-time editing of one sequence of a character (paper section III-C): edit key frames with
//! learned (eq. 7) or plain (eq. 4) Laplacian editing, then propagate each edit over its window.

use glam::DVec3;

use crate::character::Character;
use crate::edit::basis::{BasisCache, BasisError};
use crate::edit::laplacian_edit::{
    Constraints, EditError, LaplacianEditor, SharedAnalysis, DEFAULT_ROTATION_ITERATIONS,
};
use crate::edit::learned_edit::LearnedEditor;
use crate::edit::propagate::{self, EditedKey, Propagation};
use crate::geometry::laplacian;

/// Where the handles go.
#[derive(Debug, Clone, PartialEq)]
pub enum HandleMotion {
    /// Every handle vertex moves by the same offset.
    Offset(DVec3),
    /// One target position per handle vertex (in the order of [`KeyEdit::handles`]).
    Targets(Vec<DVec3>),
}

/// One key-frame edit.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyEdit {
    pub frame: usize,
    /// T_k, frames each side the edit is propagated to.
    pub window: usize,
    /// Vertices that stay where they are.
    pub fixed: Vec<usize>,
    /// Vertices that are dragged.
    pub handles: Vec<usize>,
    pub motion: HandleMotion,
}

/// Solver settings of an edit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EditSettings {
    /// Edit in the learned deformation space (eq. 7) or with plain Laplacian editing (eq. 4).
    pub learned: bool,
    pub propagation: Propagation,
    /// Weights (diagonal of Wc) of the fixed and the handle vertices.
    pub fixed_weight: f64,
    pub handle_weight: f64,
    /// Rotation updates of plain Laplacian editing.
    pub rotation_iterations: usize,
}

impl Default for EditSettings {
    fn default() -> Self {
        Self {
            learned: true,
            propagation: Propagation::Nonlinear,
            fixed_weight: 10.0,
            handle_weight: 10.0,
            rotation_iterations: DEFAULT_ROTATION_ITERATIONS,
        }
    }
}

/// Errors of sequence editing.
#[derive(Debug, thiserror::Error)]
pub enum SequenceEditError {
    #[error("sequence index {0} is out of range")]
    Sequence(usize),
    #[error("key frame {frame} is out of range (the sequence has {frame_count} frames)")]
    Frame { frame: usize, frame_count: usize },
    #[error("key frame {0} is edited twice")]
    DuplicateKey(usize),
    #[error("key frame {frame}: {expected} handle targets expected, {found} given")]
    Targets {
        frame: usize,
        expected: usize,
        found: usize,
    },
    #[error("key frame {frame}: {source}")]
    Edit { frame: usize, source: EditError },
    #[error("key frame {frame}: {source}")]
    Basis { frame: usize, source: BasisError },
}

/// Solves frames of one sequence for constraint sets: learned editing (the frame as reference,
/// its basis from the cache) or plain Laplacian editing. Frames share one topology analysis, so
/// each new frame only refactors numbers.
pub struct FrameSolver<'a> {
    character: &'a Character,
    sequence: usize,
    settings: EditSettings,
    bases: &'a mut BasisCache,
    analysis: SharedAnalysis,
}

impl<'a> FrameSolver<'a> {
    /// A solver for `sequence` of `character`.
    pub fn new(character: &'a Character, sequence: usize, settings: &EditSettings, bases: &'a mut BasisCache) -> Self {
        let analysis = SharedAnalysis::new(&character.triangles, character.vertex_count);
        Self {
            character,
            sequence,
            settings: *settings,
            bases,
            analysis,
        }
    }

    /// Deforms frame `frame` so the constrained vertices move toward `targets`.
    pub fn solve(
        &mut self,
        frame: usize,
        constraints: &Constraints,
        targets: &[DVec3],
    ) -> Result<Vec<DVec3>, SequenceEditError> {
        let character = self.character;
        let reference = laplacian::to_dvec3(&character.sequences[self.sequence].frames[frame]);
        let edit = |source| SequenceEditError::Edit { frame, source };
        if self.settings.learned {
            let basis = self
                .bases
                .get(character, self.sequence, frame)
                .map_err(|source| SequenceEditError::Basis { frame, source })?;
            let editor =
                LearnedEditor::new_shared(&reference, &character.triangles, basis, constraints, &mut self.analysis)
                    .map_err(edit)?;
            editor.solve(targets).map_err(edit)
        } else {
            let mut editor =
                LaplacianEditor::new_shared(&reference, &character.triangles, constraints, &mut self.analysis)
                    .map_err(edit)?;
            editor.rotation_iterations = self.settings.rotation_iterations;
            editor.solve(targets).map_err(edit)
        }
    }
}

/// The constraint set and targets of a key edit on its frame.
pub fn key_constraints(
    key: &KeyEdit,
    positions: &[DVec3],
    settings: &EditSettings,
) -> Result<(Constraints, Vec<DVec3>), SequenceEditError> {
    let handle_targets: Vec<DVec3> = match &key.motion {
        HandleMotion::Offset(o) => key
            .handles
            .iter()
            .map(|&v| positions.get(v).copied().unwrap_or_default() + *o)
            .collect(),
        HandleMotion::Targets(t) => {
            if t.len() != key.handles.len() {
                return Err(SequenceEditError::Targets {
                    frame: key.frame,
                    expected: key.handles.len(),
                    found: t.len(),
                });
            }
            t.clone()
        }
    };
    let constraints = Constraints::new(&key.fixed, settings.fixed_weight, &key.handles, settings.handle_weight);
    let handle_target = |v: usize| {
        key.handles
            .iter()
            .position(|&h| h == v)
            .map(|i| handle_targets[i])
            .unwrap_or_default()
    };
    let handle_set: std::collections::HashSet<usize> = key.handles.iter().copied().collect();
    let targets = constraints
        .vertices
        .iter()
        .map(|&v| {
            if handle_set.contains(&v) {
                handle_target(v)
            } else {
                positions.get(v).copied().unwrap_or_default()
            }
        })
        .collect();
    Ok((constraints, targets))
}

/// Edits the key frames of `sequence` and propagates the edits. Returns the new frames.
pub fn edit_sequence(
    character: &Character,
    sequence: usize,
    keys: &[KeyEdit],
    settings: &EditSettings,
    cache: &mut BasisCache,
) -> Result<Vec<Vec<[f32; 3]>>, SequenceEditError> {
    let seq = character
        .sequences
        .get(sequence)
        .ok_or(SequenceEditError::Sequence(sequence))?;
    let frame_count = seq.frames.len();
    let mut solver = FrameSolver::new(character, sequence, settings, cache);
    let mut edited = Vec::with_capacity(keys.len());
    for (i, key) in keys.iter().enumerate() {
        if key.frame >= frame_count {
            return Err(SequenceEditError::Frame {
                frame: key.frame,
                frame_count,
            });
        }
        if keys[..i].iter().any(|k| k.frame == key.frame) {
            return Err(SequenceEditError::DuplicateKey(key.frame));
        }
        let positions = laplacian::to_dvec3(&seq.frames[key.frame]);
        let (constraints, targets) = key_constraints(key, &positions, settings)?;
        let result = solver.solve(key.frame, &constraints, &targets)?;
        edited.push(EditedKey {
            frame: key.frame,
            window: key.window,
            edited: result,
            fixed: key.fixed.clone(),
            constraints,
        });
    }
    let mut failure = None;
    let mut solve = |frame: usize, constraints: &Constraints, targets: &[DVec3]| {
        solver.solve(frame, constraints, targets).map_err(|e| {
            let message = e.to_string();
            failure = Some(e);
            EditError::Singular(message)
        })
    };
    let result = propagate::propagate(
        &seq.frames,
        &character.triangles,
        seq.looping,
        &edited,
        settings.propagation,
        settings.fixed_weight,
        &mut solve,
    );
    match (result, failure) {
        (Ok(frames), _) => Ok(frames),
        (Err(_), Some(e)) => Err(e),
        (Err(source), None) => Err(SequenceEditError::Edit {
            frame: keys.first().map_or(0, |k| k.frame),
            source,
        }),
    }
}

impl From<SequenceEditError> for crate::error::Error {
    fn from(e: SequenceEditError) -> crate::error::Error {
        crate::error::Error::wrap(crate::error::ErrorKind::Solve, e)
    }
}
