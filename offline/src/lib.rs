//! surfpack-offline: the builder. Turns captured or generated surface motion into packs.
//!
//! The library comes first; the `surfpack` command line (src/main.rs, src/cli/) is a thin layer
//! over it.
//!
//! - [`import`]: OBJ sequences and glTF 2.0 into a [`Character`]; position welding.
//! - [`manifest`]: the TOML build manifest.
//! - [`build`]: manifest -> character -> pack file.
//! - [`pack`]: encoding a [`Character`] into pack bytes.

pub mod build;
pub mod character;
pub mod import;
pub mod manifest;
pub mod pack;

pub use character::{Character, Sequence};
