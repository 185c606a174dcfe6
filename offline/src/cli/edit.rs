//! `surfpack edit PACK EDITS.toml --out DIR`: try space-time edits on a pack's clips without a
//! manifest build. `EDITS.toml` holds `[[edit]]` tables exactly as in a manifest; the edited
//! windows are written as OBJ files `DIR/OUTPUT_0000.obj`, ... (frame numbers of the clip).
//! Learned bases stored in the pack are reused instead of being learned again.

use anyhow::{Context, Result};
use serde::Deserialize;
use std::path::PathBuf;
use std::time::Instant;
use surfpack_offline::export::obj::{self, ObjFrame};
use surfpack_runtime::MappedPack;
use surfpack_runtime::ScratchBuffer;

use surfpack_offline::character::{Character, Sequence};
use surfpack_offline::edit::propagate::frame_distance;
use surfpack_offline::edit::spec::EditEntry;
use surfpack_offline::edit::stage::{apply_edits_with, UsedBasis};
use surfpack_offline::progress::Silent;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file whose clips are edited.
    pack: PathBuf,
    /// A TOML file of `[[edit]]` tables (manifest syntax).
    edits: PathBuf,
    /// Folder for the OBJ files of the edited windows (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EditFile {
    #[serde(rename = "edit", default)]
    edits: Vec<EditEntry>,
}

pub fn run(args: Args) -> Result<()> {
    let text = std::fs::read_to_string(&args.edits).with_context(|| format!("cannot read {}", args.edits.display()))?;
    let file: EditFile = toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", args.edits.display()))?;
    if file.edits.is_empty() {
        anyhow::bail!("{}: no [[edit]] tables", args.edits.display());
    }
    let mapped = MappedPack::open(&args.pack)?;
    let (mut character, stored) = character_from_pack(&mapped)?;
    let imported = character.sequences.len();
    let start = Instant::now();
    apply_edits_with(&mut character, &file.edits, &Silent, &stored)
        .with_context(|| format!("{}", args.edits.display()))?;
    println!(
        "{} edit(s) in {:.1} ms ({} stored basis(es) available)",
        file.edits.len(),
        start.elapsed().as_secs_f64() * 1e3,
        stored.len()
    );
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    for (edit, sequence) in file.edits.iter().zip(&character.sequences[imported..]) {
        let keys = edit.keys()?;
        let mut written = 0;
        for (f, frame) in sequence.frames.iter().enumerate() {
            let reach = |k: &surfpack_offline::edit::spec::KeyEntry| {
                let window = k.window.unwrap_or(surfpack_offline::edit::spec::DEFAULT_WINDOW);
                frame_distance(f, k.frame, sequence.frames.len(), sequence.looping) <= window
            };
            if keys.iter().any(reach) {
                let path = args.out.join(format!("{}_{f:04}.obj", sequence.name));
                std::fs::write(
                    &path,
                    obj::obj_text(&ObjFrame {
                        title: &format!("surfpack edit: {} frame {f}", sequence.name),
                        positions: frame,
                        uvs: None,
                        triangles: &character.triangles,
                    }),
                )
                .with_context(|| format!("writing {}", path.display()))?;
                written += 1;
            }
        }
        println!(
            "{}: {written} frame(s) written to {}",
            sequence.name,
            args.out.display()
        );
    }
    Ok(())
}

/// The pack's clips decoded into a character, and its stored learned bases.
fn character_from_pack(mapped: &MappedPack) -> Result<(Character, Vec<UsedBasis>)> {
    let pack = mapped.pack();
    let n = pack.vertex_count();
    let mut sequences = Vec::with_capacity(pack.clip_count());
    for i in 0..pack.clip_count() {
        let clip = pack.clip(i).context("clip index in range")?;
        let frames = (0..clip.frame_count())
            .map(|f| {
                let mut out = vec![[0.0f32; 3]; n];
                clip.decode_frame(f, &mut ScratchBuffer::new(out.len()).get(), &mut out)
                    .unwrap();
                out
            })
            .collect();
        let root_motion = (0..clip.frame_count())
            .map(|f| clip.root_key(f))
            .collect::<Option<Vec<_>>>();
        sequences.push(Sequence {
            joints: None,
            name: clip.name().to_string(),
            fps: clip.fps(),
            looping: clip.looping(),
            frames,
            root_motion,
        });
    }
    let character = Character {
        skinning: None,
        name: pack.name().to_string(),
        vertex_count: n,
        triangles: pack.triangles().collect(),
        render: None,
        sequences,
    };
    let stored = pack
        .archive()
        .bases
        .iter()
        .map(|b| UsedBasis {
            clip: b.clip.to_native() as usize,
            frame: b.frame.to_native() as usize,
            basis: std::sync::Arc::new(surfpack_offline::build::bases::from_pack(b, n)),
        })
        .collect();
    Ok((character, stored))
}
