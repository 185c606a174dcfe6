//! surfpack-offline: the builder. Turns captured or generated surface motion into packs.
//!
//! The library comes first; the `surfpack` command line (src/main.rs) is a thin layer over it.

pub mod character;
pub mod import;
pub mod pack;
pub mod performer;

pub use character::{Character, Sequence};
