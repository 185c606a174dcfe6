//! `surfpack play PACK --script FILE --fps F --frames N --out DIR [--format obj|bin] [--json]`

use super::describe::NamedEvent;
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::PathBuf;
use surfpack_offline::error::IoContext;
use surfpack_offline::export::obj::{self, ObjFrame};
use surfpack_offline::motion::script::{parse_script, run_script};
use surfpack_runtime::{ControllerConfig, MappedPack};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file.
    pack: PathBuf,
    /// The control script, in the dialect the player reads too (docs/SCRIPTS.md): one
    /// `TIME EVENT` per line (`0.0 play locomotion`, `1.0 param speed 2.5`, `3.0 goto jump`,
    /// `4.0 rate 0.5`; camera events and `end` do not move the motion).
    #[arg(long, value_name = "FILE")]
    script: PathBuf,
    /// Output frames per second.
    #[arg(long, default_value_t = 30.0)]
    fps: f32,
    /// Number of frames to write.
    #[arg(long)]
    frames: usize,
    /// Folder for the frames (created if missing): DIR/00000.obj, ...
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// File format.
    #[arg(long, value_enum, default_value_t = Format::Obj)]
    format: Format,
    /// Print one JSON document (the run and every controller event, with motion names) instead
    /// of text.
    #[arg(long)]
    json: bool,
}

/// What `surfpack play --json` prints.
#[derive(Debug, Serialize)]
struct PlayDescription {
    pack: String,
    script: String,
    fps: f32,
    frames: usize,
    out: String,
    format: &'static str,
    events: Vec<NamedEvent>,
    /// The motion playing after the last frame, and its phase.
    final_motion: String,
    final_phase: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    /// Wavefront OBJ: world-space positions and triangles.
    Obj,
    /// Raw little-endian f32 x, y, z per vertex (12 bytes per vertex, no header).
    Bin,
}

pub fn run(args: Args) -> Result<()> {
    let text = std::fs::read_to_string(&args.script)
        .with_context(|| format!("cannot read script {}", args.script.display()))?;
    let script = parse_script(&text).with_context(|| format!("script {}", args.script.display()))?;
    let mapped = MappedPack::open(&args.pack)?;
    let pack = mapped.pack();
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let ext = match args.format {
        Format::Obj => "obj",
        Format::Bin => "bin",
    };
    let triangles: Vec<[u32; 3]> = pack.triangles().collect();
    let mut last = None;
    let events = run_script(
        &pack,
        &script,
        args.fps,
        args.frames,
        ControllerConfig::default(),
        |f, positions, controller| {
            last = Some(*controller.current());
            let path = args.out.join(format!("{f:05}.{ext}"));
            let bytes = match args.format {
                Format::Obj => obj::obj_text(&ObjFrame {
                    title: &format!("surfpack play: {} frame {f}", pack.name()),
                    positions,
                    uvs: None,
                    triangles: &triangles,
                })
                .into_bytes(),
                Format::Bin => positions.iter().flatten().flat_map(|v| v.to_le_bytes()).collect(),
            };
            std::fs::write(&path, bytes).at("cannot write", &path)
        },
    )
    .with_context(|| format!("script {}", args.script.display()))?;
    let events: Vec<NamedEvent> = events
        .iter()
        .map(|e| NamedEvent::of(&pack, e.frame, &e.event))
        .collect();
    if args.json {
        let last = last.context("no frames were played (--frames 0)")?;
        let d = PlayDescription {
            pack: args.pack.display().to_string(),
            script: args.script.display().to_string(),
            fps: args.fps,
            frames: args.frames,
            out: args.out.display().to_string(),
            format: ext,
            events,
            final_motion: pack.motion_name(last.motion).to_string(),
            final_phase: last.phase,
        };
        println!("{}", serde_json::to_string_pretty(&d)?);
        return Ok(());
    }
    for e in &events {
        println!("frame {:>6}  {e}", e.frame);
    }
    println!("wrote {} frames to {}", args.frames, args.out.display());
    Ok(())
}
