//! `surfpack demo [--out DIR] [--vertices N] [--obj]`

use anyhow::Result;
use std::path::PathBuf;
use surfpack_offline::build::demo;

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
}

/// Generates the synthetic performer's walk, run, jump and idle captures and packs them.
pub fn run(args: Args) -> Result<()> {
    let (character, report) = demo::build_demo_character(&args.out, args.vertices)?;
    print!("{report}");
    if args.obj {
        let dir = args.out.join("obj");
        let mut files = 0;
        for seq in &character.sequences {
            files += surfpack_offline::export::obj::write_obj_sequence(&character, seq, &dir)?.len();
        }
        println!("{files} OBJ frames in {}", dir.display());
    }
    println!("try: surfpack verify {}", report.path.display());
    Ok(())
}
