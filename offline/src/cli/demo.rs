//! `surfpack demo [--out DIR] [--vertices N] [--obj] [--json]`

use super::bars::Bars;
use super::describe::PackDescription;
use anyhow::Result;
use serde::Serialize;
use std::path::PathBuf;
use surfpack_offline::build::demo;
use surfpack_runtime::MappedPack;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder to write the demo pack (demo.pack) into; created if missing.
    #[arg(long, default_value = "surfpack-demo")]
    out: PathBuf,
    /// Resolution of the synthetic performer, in vertices (about 2000 to 20000).
    #[arg(long, default_value_t = demo::DEMO_VERTICES)]
    vertices: usize,
    /// Also write every clip as OBJ frames into OUT/obj/.
    #[arg(long)]
    obj: bool,
    /// Print no progress bars.
    #[arg(short, long)]
    quiet: bool,
    /// Print one JSON document (the build's figures and the pack's description) instead of
    /// text; no progress bars.
    #[arg(long)]
    json: bool,
}

/// What `surfpack demo --json` prints.
#[derive(Debug, Serialize)]
struct DemoDescription {
    /// Wall-clock seconds to generate and write the pack.
    seconds: f64,
    /// Largest quantization error of the clips, scene units (metres).
    largest_quantization_error: f32,
    /// OBJ frames written with --obj.
    obj_files: Option<usize>,
    pack: PackDescription,
}

/// Generates the synthetic performer's walk, run, jump and idle captures and packs them.
pub fn run(args: Args) -> Result<()> {
    let bars = Bars::new(args.quiet || args.json);
    let (character, report) = demo::build_demo_reporting(&args.out, args.vertices, &bars)?;
    if !args.json {
        print!("{report}");
    }
    let mut obj_files = None;
    if args.obj {
        let dir = args.out.join("obj");
        let mut files = 0;
        for seq in &character.sequences {
            files += surfpack_offline::export::obj::write_obj_sequence(&character, seq, &dir)?.len();
        }
        if !args.json {
            println!("{files} OBJ frames in {}", dir.display());
        }
        obj_files = Some(files);
    }
    if args.json {
        let mapped = MappedPack::open(&report.path)?;
        let d = DemoDescription {
            seconds: report.seconds,
            largest_quantization_error: report.pack.max_quantization_error,
            obj_files,
            pack: PackDescription::of(&report.path, &mapped)?,
        };
        println!("{}", serde_json::to_string_pretty(&d)?);
        return Ok(());
    }
    println!("try: surfpack verify {}", report.path.display());
    Ok(())
}
