//! Importers: turn source files into the builder's in-memory form.

pub mod bvh;
