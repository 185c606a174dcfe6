//! From a manifest to a pack: [`manifest`] (the TOML file; it aggregates each stage's own
//! schema), [`pipeline`] (import, stages, encode, check, write), [`bases`] (learned bases stored
//! in packs) and [`demo`] (the built-in demo pack from the synthetic performer).

pub mod bases;
pub mod demo;
pub mod manifest;
pub mod pipeline;

pub use pipeline::*;
