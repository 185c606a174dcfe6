//! surfpack-offline: the builder. Turns captured or generated surface motion into packs.
//!
//! The library comes first; the `surfpack` command line (src/main.rs, src/cli/) is a thin layer
//! over it.
//!
//! - [`import`]: OBJ sequences and glTF 2.0 into a [`Character`]; position welding.
//! - [`manifest`]: the TOML build manifest.
//! - [`build`]: manifest -> character -> pack file.
//! - [`pack`]: encoding a [`Character`] into pack bytes; [`codec`]: the clip codec it uses.
//! - Geometry and editing (paper section III): [`laplacian`] (G, A, L, differential coordinates),
//!   [`basis`] (learned deformation space; [`basis_store`] to and from packs), [`laplacian_edit`] (eq. 4), [`learned_edit`] (eq. 7),
//!   [`selection`], [`propagate`] (space-time propagation), [`sequence_edit`] (both together),
//!   [`cholesky`], [`polar`], [`measures`], and [`limb`] (a synthetic flexing limb for tests and
//!   benches; [`tube`] is its walking counterpart for the motion stage).
//! - Parametric control and transitions (paper sections IV, V-B): [`pose_distance`],
//!   [`alignment`] (cycles, DTW, phase tables), [`blend`] (nonlinear mesh blending),
//!   [`blend_table`] (corrections for the hybrid blend), [`parameter_map`] ([`ground_speed`] for clips
//!   that play in place), [`parametric_space`],
//!   [`transitions`], [`seamless`] (space-time edited transition targets), [`motion_build`] (the build stage), [`manifest_motion`] (`[[space]]`,
//!   `[transitions]`) and [`control_script`] (scripts for `surfpack play`).
//! - [`performer`]: the synthetic performer (ground-truth captures with non-rigid motion, the
//!   built-in demo).

pub mod alignment;
pub mod basis;
pub mod basis_store;
pub mod blend;
pub mod blend_table;
pub mod build;
pub mod character;
pub mod cholesky;
pub mod codec;
pub mod control_script;
pub mod ground_speed;
pub mod import;
pub mod laplacian;
pub mod laplacian_edit;
pub mod learned_edit;
pub mod limb;
pub mod manifest;
pub mod manifest_edit;
pub mod manifest_motion;
pub mod measures;
pub mod motion_build;
pub mod pack;
pub mod parameter_map;
pub mod parametric_space;
pub mod performer;
pub mod polar;
pub mod pose_distance;
pub mod propagate;
pub mod seamless;
pub mod selection;
pub mod sequence_edit;
pub mod transitions;
pub mod tube;

pub use character::{Character, Sequence};
