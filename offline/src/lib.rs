//! surfpack-offline: the builder. Turns captured or generated surface motion into packs.
//!
//! The library comes first; the `surfpack` command line (src/main.rs, src/cli/) is a thin layer
//! over it.
//!
//! - [`import`]: OBJ sequences and glTF 2.0 into a [`Character`]; position welding.
//! - [`manifest`]: the TOML build manifest.
//! - [`build`]: manifest -> character -> pack file.
//! - [`pack`]: encoding a [`Character`] into pack bytes.

pub mod alignment;
pub mod blend_table;
pub mod build;
pub mod character;
pub mod control_script;
pub mod import;
pub mod manifest;
pub mod manifest_motion;
pub mod motion_build;
pub mod pack;
pub mod parameter_map;
pub mod parametric_space;
pub mod pose_distance;
pub mod transitions;

pub use character::{Character, Sequence};
