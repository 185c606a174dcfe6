//! Learned deformation bases and space-time editing (paper section III).
//!
//! [`laplacian_edit`] is plain Laplacian editing with rotation updates (eq. 4); [`basis`] learns
//! the deformation space from a clip (eq. 5-6); [`learned_edit`] edits in that space with the
//! Woodbury update (eq. 7); [`propagate`] carries a key-frame edit through time (eq. 8-13);
//! [`sequence_edit`] puts them together. [`spec`] is the `[[edit]]` manifest schema and [`stage`]
//! applies it to a character during a build.

pub mod basis;
pub mod laplacian_edit;
pub mod learned_edit;
pub mod propagate;
pub mod sequence_edit;
pub mod spec;
pub mod stage;
