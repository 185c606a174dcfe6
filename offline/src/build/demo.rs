//! The built-in demo: the performer's walk, run, jump and idle captured and written as one pack,
//! so `surfpack demo` and the player work on a fresh clone with no data files. The pack also holds
//! a parametric locomotion space (walk and run blended by speed, measured from root motion) and
//! the transition graph between locomotion, jump and idle, so the player drives the motion
//! controller out of the box.

use crate::character::Character;
use crate::encode::PackReport;
use crate::error::{Context, IoContext, Result};
use crate::motion::spec::{OneOrTwo, SpaceEntry, TransitionsSection};
use crate::motion::stage::{encode_motion_sections, MotionSummary};
use crate::performer::{CaptureOptions, Motion, Performer};
use crate::progress::{Progress, Silent};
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
/// Name of the demo's parametric space (walk and run by speed).
pub const DEMO_SPACE: &str = "locomotion";
/// Hybrid blend tolerance of the demo space, as a fraction of the bounding-box diagonal: looser
/// than a production build's default so the demo builds in seconds.
pub const DEMO_TOLERANCE: f32 = 0.005;

/// What the demo built.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoReport {
    pub path: PathBuf,
    pub vertices: usize,
    pub triangles: usize,
    /// (name, frames, fps, looping) per clip.
    pub clips: Vec<(String, usize, f32, bool)>,
    /// The parametric spaces and transition graph built.
    pub motion: MotionSummary,
    pub pack: PackReport,
    /// Wall-clock seconds to generate and write.
    pub seconds: f64,
}

/// The demo clips of a performer with about `target_vertices` vertices.
pub fn demo_character(target_vertices: usize) -> Result<Character> {
    demo_character_with(target_vertices, &Silent)
}

/// [`demo_character`], reporting one step per captured clip.
pub fn demo_character_with(target_vertices: usize, progress: &dyn Progress) -> Result<Character> {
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
    progress.stage("capture", clips.len());
    let sequences = clips
        .iter()
        .map(|(name, motion)| {
            let sequence = performer.capture(name, motion, &options);
            progress.step(name);
            sequence
        })
        .collect();
    progress.finish();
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

/// The demo's motion sections: the locomotion space and transitions between every motion.
pub fn demo_motion_sections() -> (Vec<SpaceEntry>, TransitionsSection) {
    let space = SpaceEntry {
        tolerance: Some(DEMO_TOLERANCE),
        unit: Some(OneOrTwo::One("m/s".into())),
        ..SpaceEntry::new(DEMO_SPACE, &["walk", "run"], "speed")
    };
    (vec![space], TransitionsSection::default())
}

/// Encodes the demo character with its motion sections (its walk and run may be rotated to a
/// common cycle start).
pub fn encode_demo(character: &mut Character) -> Result<(Vec<u8>, PackReport, MotionSummary)> {
    encode_demo_with(character, &Silent)
}

/// [`encode_demo`], reporting the motion stages' progress.
pub fn encode_demo_with(
    character: &mut Character,
    progress: &dyn Progress,
) -> Result<(Vec<u8>, PackReport, MotionSummary)> {
    let (spaces, transitions) = demo_motion_sections();
    encode_motion_sections(character, &spaces, Some(&transitions), progress).context("demo motion sections")
}

/// [`build_demo_with`], also handing back the character that was packed.
pub fn build_demo_character(out_dir: &Path, target_vertices: usize) -> Result<(Character, DemoReport)> {
    build_demo_reporting(out_dir, target_vertices, &Silent)
}

/// [`build_demo_character`], reporting progress (capture, then the motion stages).
pub fn build_demo_reporting(
    out_dir: &Path,
    target_vertices: usize,
    progress: &dyn Progress,
) -> Result<(Character, DemoReport)> {
    let start = Instant::now();
    std::fs::create_dir_all(out_dir).at("cannot create", out_dir)?;
    let mut character = demo_character_with(target_vertices, progress)?;
    let path = out_dir.join(DEMO_PACK_FILE);
    let (bytes, pack, motion) = encode_demo_with(&mut character, progress)?;
    surfpack_formats::write::write_atomic(&path, &bytes).at("cannot write", &path)?;
    let report = DemoReport {
        path,
        vertices: character.vertex_count,
        triangles: character.triangles.len(),
        clips: character
            .sequences
            .iter()
            .map(|s| (s.name.clone(), s.frames.len(), s.fps, s.looping))
            .collect(),
        motion,
        pack,
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok((character, report))
}

/// Whether `bytes` are a demo pack as this version builds it: it validates and has the
/// locomotion space and a transition graph (an older cache with plain clips does not).
/// [`ensure_demo_pack`] keeps such a pack and rebuilds anything else.
pub fn is_current_demo(bytes: &[u8]) -> bool {
    let aligned = surfpack_formats::write::aligned_copy(bytes);
    surfpack_formats::validate(&aligned, surfpack_formats::Checksum::Verify)
        .is_ok_and(|root| root.spaces.iter().any(|s| s.name.as_str() == DEMO_SPACE) && !root.transitions.is_empty())
}

/// Makes sure a current demo pack exists at `path` (for the player's first run): keeps a pack
/// that validates and has the demo's space and transitions, otherwise builds one there. Returns
/// whether it built.
pub fn ensure_demo_pack(path: &Path) -> Result<bool> {
    ensure_demo_pack_with(path, DEMO_VERTICES)
}

/// [`ensure_demo_pack`] building at about `vertices` vertices (tests use fewer).
pub fn ensure_demo_pack_with(path: &Path, vertices: usize) -> Result<bool> {
    if std::fs::read(path).is_ok_and(|bytes| is_current_demo(&bytes)) {
        return Ok(false);
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).at("cannot create", dir)?;
    let mut character = demo_character(vertices)?;
    let (bytes, _, _) = encode_demo(&mut character)?;
    surfpack_formats::write::write_atomic(path, &bytes).at("cannot write", path)?;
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
        for space in &self.motion.spaces {
            let ranges: Vec<String> = space
                .map
                .ranges
                .iter()
                .map(|(lo, hi)| format!("{lo:.2}..{hi:.2}"))
                .collect();
            write!(
                f,
                "  space {}: {} sources, parameter {}",
                space.name,
                space.cycle_durations.len(),
                ranges.join(" x ")
            )?;
            match &space.corrections {
                Some(t) => writeln!(
                    f,
                    ", corrections {} per cell x {} keys ({} bytes of weights), error {:.3e} of the diagonal as coded ({:.3e} before coding; linear {:.1e})",
                    t.samples_per_cell,
                    t.phase_keys,
                    t.bytes,
                    t.max_error,
                    t.uncoded_error,
                    t.max_linear_error
                )?,
                None => writeln!(f, ", linear")?,
            }
        }
        writeln!(
            f,
            "  {} transitions between {} motion pairs, {} seamless",
            self.motion.transitions,
            self.motion.pairs.len(),
            self.motion.bridges.len()
        )?;
        for (name, k) in &self.motion.key_intervals {
            writeln!(f, "  clip {name}: {k}")?;
        }
        if let Some(d) = &self.motion.displacements {
            writeln!(
                f,
                "  displacement bases of {:?} modes: {} bytes of modes, {} bytes of weights",
                d.ranks, d.mode_bytes, d.weight_bytes
            )?;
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
