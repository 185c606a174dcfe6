//! Progress bars for the long commands (`build`, `demo`): one indicatif bar per stage of the
//! library's [`Progress`], on stderr; indicatif draws nothing when stderr is not a terminal, and
//! `--quiet` or `--json` turn them off.

use indicatif::{ProgressBar, ProgressStyle};
use std::cell::RefCell;
use surfpack_offline::progress::Progress;

/// Draws one bar per build stage.
pub struct Bars {
    quiet: bool,
    current: RefCell<Option<ProgressBar>>,
}

impl Bars {
    /// Bars, or none at all with `quiet`.
    pub fn new(quiet: bool) -> Bars {
        Bars {
            quiet,
            current: RefCell::new(None),
        }
    }
}

impl Progress for Bars {
    fn stage(&self, label: &str, total: usize) {
        if self.quiet {
            return;
        }
        let bar = ProgressBar::new(total as u64);
        bar.set_style(
            ProgressStyle::with_template("{prefix:>8} [{bar:30}] {pos}/{len} {elapsed:>3} {wide_msg}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_prefix(label.to_string());
        // Ticks keep the elapsed time moving through a long step.
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        *self.current.borrow_mut() = Some(bar);
    }
    fn step(&self, message: &str) {
        if let Some(bar) = self.current.borrow().as_ref() {
            bar.set_message(message.to_string());
            bar.inc(1);
        }
    }
    fn detail(&self, message: &str) {
        if let Some(bar) = self.current.borrow().as_ref() {
            bar.set_message(message.to_string());
        }
    }
    fn finish(&self) {
        if let Some(bar) = self.current.borrow_mut().take() {
            bar.finish_and_clear();
        }
    }
}
