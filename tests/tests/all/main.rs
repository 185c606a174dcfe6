//! The end-to-end tests, as one test binary (each module was its own `tests/<name>.rs` binary,
//! each linking the whole builder). Run one module with
//! `cargo test -p surfpack-tests --test all -- <module>::`, e.g. `-- fuzz::`.

mod end_to_end;
mod errors;
mod fuzz;
mod gltf_bake;
mod gltf_compressed;
mod hostile_sources;
mod soak;
