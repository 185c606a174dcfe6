//! What a player left running needs: a script that loops, an attract mode that takes over again
//! after a visitor leaves ([`Director`]), and noticing a rebuilt pack ([`PackWatcher`]).

use crate::input::Input;
use crate::script::{Script, ScriptCursor};
use std::path::{Path, PathBuf};
use std::time::SystemTime;
use surfpack_runtime::{MappedPack, Pack};

/// How a script is played.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ScriptMode {
    /// Start the script again after its length (its `end` line, else its last event).
    pub looping: bool,
    /// Attract mode: live input takes over from the script; after this many seconds without
    /// input the script starts again from its beginning (and loops).
    pub attract_after: Option<f64>,
}

/// Hands out a script's events by time, looping it and standing aside for live input.
pub struct Director<'s> {
    script: &'s Script,
    cursor: ScriptCursor<'s>,
    mode: ScriptMode,
    /// Seconds into the current pass of the script.
    time: f64,
    /// Seconds since the last live input.
    idle: f64,
    /// A visitor has the controls (attract mode).
    suspended: bool,
    passes: u64,
}

impl<'s> Director<'s> {
    /// Fails when looping a script of length 0 (it would start again every frame).
    pub fn new(script: &'s Script, mode: ScriptMode) -> anyhow::Result<Director<'s>> {
        let looping = mode.looping || mode.attract_after.is_some();
        anyhow::ensure!(
            !looping || script.length() > 0.0,
            "a looping script must last longer than 0 s (give it an `end` line, e.g. `10 end`)"
        );
        if let Some(after) = mode.attract_after {
            anyhow::ensure!(
                after.is_finite() && after > 0.0,
                "--attract takes a positive number of seconds, got {after}"
            );
        }
        Ok(Director {
            script,
            cursor: script.cursor(),
            mode,
            time: 0.0,
            idle: 0.0,
            suspended: false,
            passes: 0,
        })
    }

    /// The script inputs due now, appended to `out`. `live_input` says whether the keyboard or
    /// mouse gave input this frame (attract mode then hands the controls to the visitor).
    pub fn due(&mut self, live_input: bool, out: &mut Vec<Input>) {
        if live_input {
            self.idle = 0.0;
            if self.mode.attract_after.is_some() {
                self.suspended = true;
            }
        }
        if self.suspended {
            match self.mode.attract_after {
                Some(after) if self.idle >= after => {
                    self.suspended = false;
                    self.restart(0.0);
                }
                _ => return,
            }
        }
        let looping = self.mode.looping || self.mode.attract_after.is_some();
        let length = self.script.length();
        if looping && self.cursor.finished() && self.time >= length {
            // Keep the overshoot so passes stay exactly `length` apart.
            self.restart(self.time - length);
        }
        out.extend(self.cursor.due(self.time).iter().map(|e| e.input.clone()));
    }

    fn restart(&mut self, time: f64) {
        self.cursor = self.script.cursor();
        self.time = time;
        self.passes += 1;
    }

    /// Moves the script's clock on by `dt` seconds (call after the frame).
    pub fn advance(&mut self, dt: f64) {
        self.time += dt;
        self.idle += dt;
    }

    /// Whether a visitor has the controls (attract mode, input in the last N seconds).
    pub fn suspended(&self) -> bool {
        self.suspended
    }

    /// How many times the script started again (loops and attract restarts).
    pub fn restarts(&self) -> u64 {
        self.passes
    }
}

/// What identifies one version of a file: a rebuild (written beside it and renamed over it)
/// changes the inode, and any rewrite the length or modification time.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Stamp {
    modified: Option<SystemTime>,
    len: u64,
    #[cfg(unix)]
    inode: u64,
}

fn stamp(path: &Path) -> std::io::Result<Stamp> {
    let meta = std::fs::metadata(path)?;
    Ok(Stamp {
        modified: meta.modified().ok(),
        len: meta.len(),
        #[cfg(unix)]
        inode: std::os::unix::fs::MetadataExt::ino(&meta),
    })
}

/// Watches a pack file for rebuilds (`--watch`).
pub struct PackWatcher {
    path: PathBuf,
    /// The version seen last (`None`: the file could not be read then).
    seen: Option<Stamp>,
}

impl PackWatcher {
    /// Starts watching `path`; its current version counts as seen.
    pub fn new(path: &Path) -> PackWatcher {
        PackWatcher {
            path: path.to_path_buf(),
            seen: stamp(path).ok(),
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `None` while the file is unchanged. When it changed: the new pack, opened and validated
    /// (and accepted by `check`), or why it is refused. Each version is tried once.
    pub fn poll(&mut self, check: impl Fn(&Pack<'_>) -> Result<(), String>) -> Option<Result<MappedPack, String>> {
        let now = stamp(&self.path).ok();
        if now == self.seen {
            return None;
        }
        self.seen = now.clone();
        if now.is_none() {
            return Some(Err(format!("{} cannot be read", self.path.display())));
        }
        Some(match MappedPack::open(&self.path) {
            Ok(mapped) => match check(&mapped.pack()) {
                Ok(()) => Ok(mapped),
                Err(why) => Err(format!("{}: {why}", self.path.display())),
            },
            Err(e) => Err(e.to_string()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(director: &mut Director<'_>, frames: usize, live_at: &[usize]) -> Vec<(usize, Input)> {
        let mut log = Vec::new();
        for f in 0..frames {
            let mut out = Vec::new();
            director.due(live_at.contains(&f), &mut out);
            log.extend(out.into_iter().map(|i| (f, i)));
            director.advance(0.5);
        }
        log
    }

    #[test]
    fn a_looping_script_starts_again_at_its_end() {
        let s = Script::parse("0 play idle\n1 goto jump\n3 end\n").unwrap();
        let mut d = Director::new(
            &s,
            ScriptMode {
                looping: true,
                attract_after: None,
            },
        )
        .unwrap();
        let log = run(&mut d, 14, &[]);
        // Frames are 0.5 s apart: passes start at frames 0, 6 and 12.
        let frames: Vec<usize> = log.iter().map(|(f, _)| *f).collect();
        assert_eq!(frames, [0, 2, 6, 8, 12]);
        assert_eq!(log[2].1, Input::Play("idle".into()));
        assert_eq!(d.restarts(), 2);
    }

    #[test]
    fn without_loop_the_script_plays_once() {
        let s = Script::parse("0 play idle\n1 goto jump\n").unwrap();
        let mut d = Director::new(&s, ScriptMode::default()).unwrap();
        assert_eq!(run(&mut d, 20, &[]).len(), 2);
    }

    #[test]
    fn attract_mode_yields_to_input_and_restarts_after_idle_seconds() {
        let s = Script::parse("0 play idle\n1 goto jump\n10 end\n").unwrap();
        let mut d = Director::new(
            &s,
            ScriptMode {
                looping: false,
                attract_after: Some(2.0),
            },
        )
        .unwrap();
        // Input at frame 1 (0.5 s): the jump at 1 s is not played; 2 s after the last input
        // (frame 3, 1.5 s) the script starts again at frame 7 (3.5 s).
        let log = run(&mut d, 12, &[1, 3]);
        let frames: Vec<usize> = log.iter().map(|(f, _)| *f).collect();
        assert_eq!(frames, [0, 7, 9]);
        assert_eq!(log[1].1, Input::Play("idle".into()));
        assert_eq!(log[2].1, Input::Goto("jump".into()));
        assert!(!d.suspended());
    }

    #[test]
    fn an_empty_loop_is_refused() {
        let s = Script::parse("0 play idle\n").unwrap();
        let looping = ScriptMode {
            looping: true,
            attract_after: None,
        };
        assert!(Director::new(&s, looping).is_err());
    }
}
