//! `surfpack verify PACK`

use anyhow::Result;
use std::path::PathBuf;
use surfpack_runtime::MappedPack;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file to check.
    pack: PathBuf,
}

/// Opening validates everything (header, exact length, checksum, archive, semantic checks and
/// the bounds that make every frame finite: docs/FORMAT.md, "What opens, plays finite"), so
/// `verify` opens the pack and reports; there is no check beyond what every reader makes.
pub fn run(args: Args) -> Result<()> {
    let mapped = MappedPack::open(&args.pack)?;
    let pack = mapped.pack();
    let frames: usize = (0..pack.clip_count())
        .filter_map(|i| pack.clip(i))
        .map(|c| c.frame_count())
        .sum();
    println!(
        "ok: {} ({} bytes, {} clips, {frames} frames, {} vertices)",
        args.pack.display(),
        pack.byte_len(),
        pack.clip_count(),
        pack.vertex_count()
    );
    Ok(())
}
