//! surfpack-offline: the builder. Turns captured or generated surface motion into packs.
//!
//! The library comes first; the `surfpack` command line (src/main.rs) is a thin layer over it.

pub mod basis;
pub mod character;
pub mod laplacian;
pub mod laplacian_edit;
pub mod learned_edit;
pub mod limb;
pub mod measures;
pub mod pack;
pub mod polar;
pub mod propagate;
pub mod selection;
pub mod sequence_edit;

pub use character::{Character, Sequence};
