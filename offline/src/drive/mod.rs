//! Skeleton-driven deformation of a rig (paper section V-A, steps 2 to 5): the constraint
//! vertices where skinning is trustworthy ([`constraints`]), the learned space in per-vertex
//! local frames ([`local_basis`]), and the per-clip driver ([`skeleton_driver`]: `learned`,
//! `learned-world`, `laplacian`, `lbs`); the manifest's `[rig]` and `source = { bvh = ... }`
//! ([`spec`]) and the build stage making those clips ([`stage`]).

pub mod constraints;
pub mod local_basis;
pub mod pose_corrective;
pub mod skeleton_driver;
pub mod skinned_frames;
pub mod spec;
pub mod stage;

pub use constraints::{select_constraints, ConstraintRule};
pub use pose_corrective::{fit_pose, PoseCorrective, DEFAULT_RIDGE};
pub use skeleton_driver::{
    root_relative, CapturedSpace, Deform, FrameState, SkeletonDriver, DEFAULT_CONSTRAINT_WEIGHT, DEFAULT_DATA_WEIGHT,
};
