//! `surfpack export PACK --clip NAME --out DIR [--frames A..B] [--format obj]`

use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::path::PathBuf;
use surfpack_runtime::ScratchBuffer;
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
    /// Write the source file's vertex layout (one vertex per vertex before welding, in the
    /// source's order) instead of the pack's welded vertices. Faces use, for each welded vertex,
    /// the first source vertex welded into it.
    #[arg(long)]
    source_layout: bool,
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
    let layout = match args.source_layout {
        false => None,
        true => Some(SourceLayout::of(&pack).with_context(|| {
            format!(
                "{}: the pack has no source vertex map (it was not welded)",
                args.pack.display()
            )
        })?),
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut positions = vec![[0.0f32; 3]; pack.vertex_count()];
    let written = range.len();
    for f in range {
        clip.decode_frame(f, &mut ScratchBuffer::new(positions.len()).get(), &mut positions)
            .unwrap();
        let path = args.out.join(format!("{}_{f:04}.obj", sanitize(clip.name())));
        let text = match args.format {
            Format::Obj => obj_text(
                &pack,
                &positions,
                layout.as_ref(),
                &format!("{} frame {f}", clip.name()),
            ),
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

/// The source's vertex order: `map[s]` is the pack vertex of source vertex `s`, and
/// `first[v]` the first source vertex that maps to pack vertex `v`.
struct SourceLayout {
    map: Vec<u32>,
    first: Vec<u32>,
}

impl SourceLayout {
    fn of(pack: &Pack) -> Option<SourceLayout> {
        let map: Vec<u32> = pack
            .archive()
            .topology
            .source_vertices
            .as_ref()?
            .iter()
            .map(|v| v.to_native())
            .collect();
        let mut first = vec![u32::MAX; pack.vertex_count()];
        for (s, &v) in map.iter().enumerate().rev() {
            first[v as usize] = s as u32;
        }
        Some(SourceLayout { map, first })
    }
}

fn obj_text(pack: &Pack, positions: &[[f32; 3]], layout: Option<&SourceLayout>, title: &str) -> String {
    // Vertex `i` of the file is pack vertex `vertex(i)`; a pack vertex `v` is file vertex `index(v)`.
    let count = layout.map_or(positions.len(), |l| l.map.len());
    let vertex = |i: usize| layout.map_or(i, |l| l.map[i] as usize);
    let index = |v: u32| layout.map_or(v, |l| l.first[v as usize]) + 1;
    let mut s = String::with_capacity(count * 40 + pack.triangle_count() * 30);
    let _ = writeln!(s, "# surfpack export: {} {title}", pack.name());
    for i in 0..count {
        let p = positions[vertex(i)];
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    let has_uv = pack.uv(0).is_some();
    if has_uv {
        for i in 0..count {
            let t = pack.uv(vertex(i)).unwrap_or_default();
            let _ = writeln!(s, "vt {} {}", t[0], t[1]);
        }
    }
    for t in pack.triangles() {
        let [a, b, c] = t.map(index);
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
