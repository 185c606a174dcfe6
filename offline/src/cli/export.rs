//! `surfpack export PACK --clip NAME --out DIR [--frames A..B] [--format obj]`

use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::path::PathBuf;
use surfpack_runtime::{MappedPack, Pack};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file.
    pack: PathBuf,
    /// The clip to export.
    #[arg(long)]
    clip: String,
    /// Folder for the files (created if missing): DIR/CLIP_0000.obj, ...
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Frames to export: `A..B` (B excluded), `A..=B`, `A..`, `..B` or one frame `N`. Default: all.
    #[arg(long, value_name = "A..B")]
    frames: Option<String>,
    /// File format.
    #[arg(long, value_enum, default_value_t = Format::Obj)]
    format: Format,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Format {
    /// Wavefront OBJ: positions, texture coordinates when the pack has them, triangles.
    Obj,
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
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut positions = vec![[0.0f32; 3]; pack.vertex_count()];
    let written = range.len();
    for f in range {
        clip.decode_frame(f, &mut positions);
        let path = args.out.join(format!("{}_{f:04}.obj", sanitize(clip.name())));
        let text = match args.format {
            Format::Obj => obj_text(&pack, &positions, &format!("{} frame {f}", clip.name())),
        };
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    println!("wrote {written} frames of '{}' to {}", clip.name(), args.out.display());
    Ok(())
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

fn obj_text(pack: &Pack, positions: &[[f32; 3]], title: &str) -> String {
    let mut s = String::with_capacity(positions.len() * 40 + pack.triangle_count() * 30);
    let _ = writeln!(s, "# surfpack export: {} {title}", pack.name());
    for p in positions {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    let has_uv = pack.uv(0).is_some();
    if has_uv {
        for v in 0..positions.len() {
            let t = pack.uv(v).unwrap_or_default();
            let _ = writeln!(s, "vt {} {}", t[0], t[1]);
        }
    }
    for t in pack.triangles() {
        let [a, b, c] = t.map(|v| v + 1);
        if has_uv {
            let _ = writeln!(s, "f {a}/{a} {b}/{b} {c}/{c}");
        } else {
            let _ = writeln!(s, "f {a} {b} {c}");
        }
    }
    s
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
