//! Frames back out as files for other tools.

pub mod obj;
