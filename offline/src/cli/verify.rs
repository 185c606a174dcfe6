//! `surfpack verify PACK`

use anyhow::Result;
use std::path::PathBuf;
use surfpack_runtime::MappedPack;
use surfpack_runtime::ScratchBuffer;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file to check.
    pack: PathBuf,
}

/// Opening validates everything (header, exact length, checksum, archive, semantic checks);
/// then every frame of every clip is decoded once as a last check that playback works.
pub fn run(args: Args) -> Result<()> {
    let mapped = MappedPack::open(&args.pack)?;
    let pack = mapped.pack();
    let mut frame = vec![[0.0f32; 3]; pack.vertex_count()];
    let mut frames = 0;
    for i in 0..pack.clip_count() {
        let clip = pack.clip(i).expect("index below clip_count");
        for f in 0..clip.frame_count() {
            clip.decode_frame(f, &mut ScratchBuffer::new(frame.len()).get(), &mut frame)
                .unwrap();
            if let Some(v) = frame.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
                anyhow::bail!(
                    "{}: clip '{}' frame {f} vertex {v} decodes to a non-finite position",
                    args.pack.display(),
                    clip.name()
                );
            }
            frames += 1;
        }
    }
    println!(
        "ok: {} ({} bytes, {} clips, {frames} frames, {} vertices)",
        args.pack.display(),
        pack.byte_len(),
        pack.clip_count(),
        pack.vertex_count()
    );
    Ok(())
}
