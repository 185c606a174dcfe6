//! `surfpack play PACK --script FILE --fps F --frames N --out DIR [--format obj|bin]`

use anyhow::{Context, Result};
use std::path::PathBuf;
use surfpack_offline::error::IoContext;
use surfpack_offline::export::obj::{self, ObjFrame};
use surfpack_offline::motion::script::{parse_script, run_script};
use surfpack_runtime::{ControllerConfig, MappedPack};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file.
    pack: PathBuf,
    /// The control script: one `TIME COMMAND` per line (`0.0 play locomotion`,
    /// `1.0 param speed 2.5`, `3.0 goto jump`, `4.0 rate 0.5`).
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
    let events = run_script(
        &pack,
        &script,
        args.fps,
        args.frames,
        ControllerConfig::default(),
        |f, positions, _| {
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
    for e in &events {
        println!("frame {:>6}  {:?}", e.frame, e.event);
    }
    println!("wrote {} frames to {}", args.frames, args.out.display());
    Ok(())
}
