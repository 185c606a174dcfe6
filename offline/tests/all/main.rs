//! The builder's integration tests, as one test binary: each module was its own
//! `tests/<name>.rs` binary, and linking the builder (faer, gltf, ...) into each of them took
//! most of the suite's build time. Run one module with
//! `cargo test -p surfpack-offline --test all -- <module>::`, e.g. `-- codec::`.
//!
//! The tests share one process: a test that needs its own environment (variables, current
//! directory) sets it on the child `surfpack` processes it starts, never on this process.

mod common;

mod cli;
mod codec;
mod demo_cli;
mod editing;
mod export;
mod json_cli;
mod kill_build;
mod layering;
mod manifest_edit;
mod motion;
mod motion_fox;
mod motion_performer;
mod performer;
mod skeleton_driven;
mod skeleton_gltf;
mod skeleton_hybrid;
mod skeleton_manifest;
mod skinned_clips;
mod space_once;
mod uvs;
