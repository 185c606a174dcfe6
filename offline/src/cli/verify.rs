//! `surfpack verify PACK [--json]`

use super::describe::VerifyDescription;
use anyhow::Result;
use std::path::{Path, PathBuf};
use surfpack_runtime::MappedPack;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file to check.
    pack: PathBuf,
    /// Print one JSON document (`ok`, and the figures or the `error`); the exit status is the
    /// same as without it.
    #[arg(long)]
    json: bool,
}

/// Opening validates everything (header, exact length, checksum, archive, semantic checks and
/// the bounds that make every frame finite: docs/FORMAT.md, "What opens, plays finite"), so
/// `verify` opens the pack and reports; there is no check beyond what every reader makes.
pub fn run(args: Args) -> Result<()> {
    let checked = check(&args.pack);
    if args.json {
        let d = match &checked {
            Ok(d) => d.clone(),
            Err(e) => VerifyDescription {
                file: args.pack.display().to_string(),
                ok: false,
                error: Some(format!("{e:#}")),
                bytes: None,
                clips: None,
                frames: None,
                vertex_count: None,
            },
        };
        println!("{}", serde_json::to_string_pretty(&d)?);
    }
    let d = checked?;
    if !args.json {
        println!(
            "ok: {} ({} bytes, {} clips, {} frames, {} vertices)",
            d.file,
            d.bytes.unwrap_or(0),
            d.clips.unwrap_or(0),
            d.frames.unwrap_or(0),
            d.vertex_count.unwrap_or(0)
        );
    }
    Ok(())
}

fn check(path: &Path) -> Result<VerifyDescription> {
    let mapped = MappedPack::open(path)?;
    let pack = mapped.pack();
    let frames: usize = (0..pack.clip_count())
        .filter_map(|i| pack.clip(i))
        .map(|c| c.frame_count())
        .sum();
    Ok(VerifyDescription {
        file: path.display().to_string(),
        ok: true,
        error: None,
        bytes: Some(pack.byte_len()),
        clips: Some(pack.clip_count()),
        frames: Some(frames),
        vertex_count: Some(pack.vertex_count()),
    })
}
