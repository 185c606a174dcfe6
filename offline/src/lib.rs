//! surfpack-offline: the builder. Turns captured or generated surface motion into packs.
//!
//! The library comes first; the `surfpack` command line (src/main.rs, `cli`) is a thin layer
//! over it (the binary's `cli` module, not part of the library). The folders are the stages of the data flow, and each only uses the ones listed
//! before it (ARCHITECTURE.md states the rule):
//!
//! - [`character`], [`error`], [`progress`]: the in-memory sequence type every stage exchanges;
//!   the error type (a kind to match, a message, the context); progress reporting for long steps.
//! - [`codec`]: the clip codec (positions quantized to a tolerance, predicted, rANS coded).
//! - [`import`]: OBJ sequences, glTF 2.0 and BVH into a [`Character`]; position welding.
//! - [`export`]: a [`Character`] or frames back out as files (OBJ).
//! - [`encode`]: a [`Character`] (plus optional sections) into pack bytes.
//! - [`geometry`]: the Laplacian (paper section III-A), sparse Cholesky, polar decomposition,
//!   vertex selections, error measures.
//! - [`rig`]: a character's rig (reference mesh, skeleton, bone-heat weights), the humanoid
//!   roles and joint-name conventions, retargeting of MoCap clips, skinning (paper section V-A).
//! - [`performer`]: the synthetic performer (ground-truth captures with non-rigid motion).
//! - [`edit`]: learned deformation bases and space-time editing (paper section III): plain
//!   Laplacian editing (eq. 4), the learned space (eq. 5-6), learned editing (eq. 7),
//!   propagation (eq. 8-13), and the `[[edit]]` stage.
//! - [`drive`]: skeleton-driven deformation of a rig (paper section V-A): constraints where
//!   skinning is trustworthy, eq. 7 in the learned space of the captured clips.
//! - [`motion`]: parametric control and transitions (paper sections IV, V-B, V-C): time
//!   alignment, nonlinear blending, blend tables, parameter maps, pose distance, transition
//!   points, seamless transitions, the `[[space]]`/`[transitions]` stage and control scripts.
//! - [`build`]: the manifest (which aggregates each stage's schema), the build pipeline, the
//!   learned bases in packs, and the built-in demo.
//! - `fixtures` (feature `fixtures`, for tests and benches only): small synthetic characters and
//!   the shared test-data lookup.

pub mod character;
pub mod error;
pub mod progress;

pub mod codec;

pub mod encode;
pub mod export;
pub mod import;

pub mod geometry;
pub mod rig;

pub mod performer;

pub mod edit;

pub mod drive;

pub mod motion;

pub mod build;

#[cfg(any(test, feature = "fixtures"))]
pub mod fixtures;

pub use character::{Character, Sequence};
pub use error::{Error, ErrorKind, Result};
