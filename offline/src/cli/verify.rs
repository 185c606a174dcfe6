//! `surfpack verify PACK [--json]`

use super::describe::VerifyDescription;
use anyhow::Result;
use std::path::{Path, PathBuf};
use surfpack_runtime::MappedPack;
use surfpack_runtime::ScratchBuffer;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file to check.
    pack: PathBuf,
    /// Print one JSON document (`ok`, and the figures or the `error`); the exit status is the
    /// same as without it.
    #[arg(long)]
    json: bool,
}

/// Opening validates everything (header, exact length, checksum, archive, semantic checks);
/// then every frame of every clip is decoded once as a last check that playback works.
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
    let mut frame = vec![[0.0f32; 3]; pack.vertex_count()];
    let mut scratch = ScratchBuffer::for_pack(&pack);
    let mut frames = 0;
    for i in 0..pack.clip_count() {
        let clip = pack.clip(i).expect("index below clip_count");
        for f in 0..clip.frame_count() {
            clip.decode_frame(f, &mut scratch.get(), &mut frame)
                .map_err(|e| anyhow::anyhow!("{}: clip '{}' frame {f}: {e:?}", path.display(), clip.name()))?;
            if let Some(v) = frame.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
                anyhow::bail!(
                    "{}: clip '{}' frame {f} vertex {v} decodes to a non-finite position",
                    path.display(),
                    clip.name()
                );
            }
            frames += 1;
        }
    }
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
