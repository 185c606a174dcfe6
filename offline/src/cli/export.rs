//! `surfpack export PACK --clip NAME --out PATH [--frames A..B] [--format obj|glb|pc2]`

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use surfpack_offline::export::{glb, obj, pc2, DecodedClip};
use surfpack_runtime::MappedPack;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file.
    pack: PathBuf,
    /// The clip to export.
    #[arg(long)]
    clip: String,
    /// Where to write: a folder for OBJ (DIR/CLIP_0000.obj, ...); for glb and pc2 a file
    /// (`walk.glb`), or a folder to write CLIP.glb / CLIP.pc2 in.
    #[arg(long, value_name = "PATH")]
    out: PathBuf,
    /// Frames to export: `A..B` (B excluded), `A..=B`, `A..`, `..B` or one frame `N`. Default: all.
    #[arg(long, value_name = "A..B")]
    frames: Option<String>,
    /// File format.
    #[arg(long, value_enum, default_value_t = Format::Obj)]
    format: Format,
    /// OBJ and PC2: one vertex per render vertex of the source (split at its UV and colour
    /// seams; corners that repeated a vertex with the same attributes share one) instead of one
    /// per pack vertex. Implied for OBJ when the pack has vertex colours.
    #[arg(long)]
    source_layout: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    /// Wavefront OBJ per frame: positions, normals, texture coordinates per corner (v up), colours.
    Obj,
    /// glTF 2.0 binary: one morph target per frame and an animation that plays them (three.js,
    /// Blender, engines), with the source's UVs, colours and base-colour texture.
    Glb,
    /// PC2 point cache (Blender's Mesh Cache modifier), in the vertex order of the OBJ export.
    Pc2,
}

pub fn run(args: Args) -> Result<()> {
    let mapped = MappedPack::open(&args.pack)?;
    let pack = mapped.pack();
    let index = pack.find_clip(&args.clip).with_context(|| {
        let names: Vec<&str> = (0..pack.clip_count())
            .filter_map(|i| pack.clip(i))
            .map(|c| c.name())
            .collect();
        format!(
            "{}: no clip '{}' (clips: {})",
            args.pack.display(),
            args.clip,
            names.join(", ")
        )
    })?;
    let clip = pack.clip(index).expect("found above");
    let count = clip.frame_count();
    let range = match &args.frames {
        Some(text) => parse_range(text, count)?,
        None => 0..count,
    };
    let decoded = DecodedClip::decode(&pack, index, range.clone()).with_context(|| args.pack.display().to_string())?;
    if args.source_layout && !decoded.has_render_layout {
        bail!(
            "{}: the pack keeps no source vertex layout (it was not welded and has no UVs or colours)",
            args.pack.display()
        );
    }
    let export = decoded.as_export();
    let frames = &decoded.frames;
    let render = &decoded.render;
    let layout = obj::layout_for(&export, args.source_layout);
    let name = sanitize(clip.name());
    match args.format {
        Format::Obj => {
            let start = range.start;
            obj::write_clip(&export, layout, 0..frames.len(), &args.out, &|f| {
                format!("{name}_{:04}.obj", start + f)
            })?;
            println!(
                "wrote {} frames of '{}' to {}",
                frames.len(),
                clip.name(),
                args.out.display()
            );
        }
        Format::Glb => {
            let path = file_path(&args.out, &name, "glb")?;
            glb::write_glb(&export, &path)?;
            println!(
                "wrote {} frames of '{}' to {}",
                frames.len(),
                clip.name(),
                path.display()
            );
        }
        Format::Pc2 => {
            let path = file_path(&args.out, &name, "pc2")?;
            pc2::write_pc2(&export, layout, 0..frames.len(), &path)?;
            println!(
                "wrote {} frames of '{}' to {} ({} points, the vertex order of `export --format obj{}`)",
                frames.len(),
                clip.name(),
                path.display(),
                match layout {
                    surfpack_offline::export::VertexLayout::Welded => pack.vertex_count(),
                    surfpack_offline::export::VertexLayout::Render => render.position.len(),
                },
                if args.source_layout { " --source-layout" } else { "" }
            );
        }
    }
    Ok(())
}

/// `out` itself when it names a file with extension `ext`, else `out/NAME.ext` (creating `out`).
fn file_path(out: &Path, name: &str, ext: &str) -> Result<PathBuf> {
    if out.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext)) && !out.is_dir() {
        return Ok(out.to_path_buf());
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    Ok(out.join(format!("{name}.{ext}")))
}

/// `A..B`, `A..=B`, `A..`, `..B`, `N` against a clip of `count` frames.
fn parse_range(text: &str, count: usize) -> Result<std::ops::Range<usize>> {
    let num = |s: &str| -> Result<usize> {
        s.trim()
            .parse()
            .map_err(|_| anyhow::anyhow!("--frames {text}: '{s}' is not a frame number"))
    };
    let (start, end) = if let Some((a, b)) = text.split_once("..=") {
        (if a.is_empty() { 0 } else { num(a)? }, num(b)? + 1)
    } else if let Some((a, b)) = text.split_once("..") {
        let a = if a.is_empty() { 0 } else { num(a)? };
        (a, if b.is_empty() { count } else { num(b)? })
    } else {
        let n = num(text)?;
        (n, n + 1)
    };
    if start >= end || end > count {
        bail!("--frames {text}: the clip has frames 0..{count}");
    }
    Ok(start..end)
}

fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::parse_range;

    #[test]
    fn frame_ranges() {
        assert_eq!(parse_range("2..5", 10).unwrap(), 2..5);
        assert_eq!(parse_range("2..=5", 10).unwrap(), 2..6);
        assert_eq!(parse_range("7..", 10).unwrap(), 7..10);
        assert_eq!(parse_range("..3", 10).unwrap(), 0..3);
        assert_eq!(parse_range("4", 10).unwrap(), 4..5);
        assert!(parse_range("5..11", 10).unwrap_err().to_string().contains("0..10"));
        assert!(parse_range("x..3", 10).is_err());
        assert!(parse_range("5..5", 10).is_err());
    }
}
