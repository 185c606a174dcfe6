//! Progress of long steps, reported by the library and drawn by the command line.

/// Reports the progress of long steps (the command line draws bars; tests stay silent).
pub trait Progress {
    /// A new stage of `total` steps begins.
    fn stage(&self, label: &str, total: usize);
    /// One step of the current stage is done.
    fn step(&self, message: &str);
    /// The current stage is over.
    fn finish(&self);
    /// Progress inside the current step (e.g. "frame 37/400"); ignored by default.
    fn detail(&self, _message: &str) {}
}

/// A [`Progress`] that shows nothing.
pub struct Silent;

impl Progress for Silent {
    fn stage(&self, _: &str, _: usize) {}
    fn step(&self, _: &str) {}
    fn finish(&self) {}
}
