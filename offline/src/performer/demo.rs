//! The built-in demo: the performer's walk, run, jump and idle captured and written as one pack,
//! so `surfpack demo` and the player work on a fresh clone with no data files.

use super::{CaptureOptions, Motion, Performer};
use crate::character::Character;
use crate::pack::{write_character, PackReport};
use anyhow::{Context, Result};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// File name of the demo pack inside its folder.
pub const DEMO_PACK_FILE: &str = "demo.pack";
/// Default resolution of the demo performer (moderate, so the demo builds in seconds).
pub const DEMO_VERTICES: usize = 5000;
/// Walking and running speeds (m/s) and jump height (m) of the demo clips.
pub const DEMO_WALK_SPEED: f64 = 1.4;
pub const DEMO_RUN_SPEED: f64 = 3.0;
pub const DEMO_JUMP_HEIGHT: f64 = 0.4;

/// What the demo built.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoReport {
    pub path: PathBuf,
    pub vertices: usize,
    pub triangles: usize,
    /// (name, frames, fps, looping) per clip.
    pub clips: Vec<(String, usize, f32, bool)>,
    pub pack: PackReport,
    /// Wall-clock seconds to generate and write.
    pub seconds: f64,
}

/// The demo clips of a performer with about `target_vertices` vertices.
pub fn demo_character(target_vertices: usize) -> Result<Character> {
    let performer = Performer::new(target_vertices)?;
    let options = CaptureOptions::default();
    let clips = [
        ("walk", Motion::Gait { speed: DEMO_WALK_SPEED }),
        ("run", Motion::Gait { speed: DEMO_RUN_SPEED }),
        (
            "jump",
            Motion::Jump {
                height: DEMO_JUMP_HEIGHT,
            },
        ),
        ("idle", Motion::Idle),
    ];
    let sequences = clips
        .iter()
        .map(|(name, motion)| performer.capture(name, motion, &options))
        .collect();
    Ok(performer.character("performer", sequences))
}

/// Generates the demo clips and writes `out_dir/demo.pack` (atomically; the folder is created).
pub fn build_demo(out_dir: &Path) -> Result<DemoReport> {
    build_demo_with(out_dir, DEMO_VERTICES)
}

/// [`build_demo`] at a chosen resolution.
pub fn build_demo_with(out_dir: &Path, target_vertices: usize) -> Result<DemoReport> {
    Ok(build_demo_character(out_dir, target_vertices)?.1)
}

/// [`build_demo_with`], also handing back the character that was packed.
pub fn build_demo_character(out_dir: &Path, target_vertices: usize) -> Result<(Character, DemoReport)> {
    let start = Instant::now();
    std::fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let character = demo_character(target_vertices)?;
    let path = out_dir.join(DEMO_PACK_FILE);
    let pack = write_character(&character, &path)?;
    let report = DemoReport {
        path,
        vertices: character.vertex_count,
        triangles: character.triangles.len(),
        clips: character
            .sequences
            .iter()
            .map(|s| (s.name.clone(), s.frames.len(), s.fps, s.looping))
            .collect(),
        pack,
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok((character, report))
}

/// Makes sure a valid demo pack exists at `path` (for the player's first run): keeps a pack that
/// opens and validates, otherwise builds one there. Returns whether it built.
pub fn ensure_demo_pack(path: &Path) -> Result<bool> {
    if let Ok(bytes) = std::fs::read(path) {
        let aligned = surfpack_formats::write::aligned_copy(&bytes);
        if surfpack_formats::validate(&aligned, surfpack_formats::Checksum::Verify).is_ok() {
            return Ok(false);
        }
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let character = demo_character(DEMO_VERTICES)?;
    write_character(&character, path)?;
    Ok(true)
}

impl fmt::Display for DemoReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "demo pack: {}", self.path.display())?;
        writeln!(f, "performer: {} vertices, {} triangles", self.vertices, self.triangles)?;
        for (name, frames, fps, looping) in &self.clips {
            let kind = if *looping { "loop" } else { "once" };
            writeln!(f, "  {name:<6} {frames:>4} frames at {fps} fps ({kind})")?;
        }
        writeln!(
            f,
            "{} bytes, largest quantization error {:.2} mm, built in {:.2} s",
            self.pack.bytes,
            self.pack.max_quantization_error * 1000.0,
            self.seconds
        )
    }
}
