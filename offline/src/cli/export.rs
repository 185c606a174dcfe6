//! `surfpack export PACK --clip NAME --out DIR [--frames A..B] [--format obj]`

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use surfpack_offline::export::obj::{self, ObjFrame};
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
        false => FileLayout::pack_order(&pack),
        true => FileLayout::source_order(&pack).with_context(|| {
            format!(
                "{}: the pack has no source vertex map (it was not welded)",
                args.pack.display()
            )
        })?,
    };
    let mut scratch = Vec::new();
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut positions = vec![[0.0f32; 3]; pack.vertex_count()];
    let written = range.len();
    for f in range {
        clip.decode_frame(f, &mut ScratchBuffer::new(positions.len()).get(), &mut positions)
            .unwrap();
        let path = args.out.join(format!("{}_{f:04}.obj", sanitize(clip.name())));
        let text = match args.format {
            Format::Obj => layout.obj_text(
                &positions,
                &format!("surfpack export: {} {} frame {f}", pack.name(), clip.name()),
                &mut scratch,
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

/// The mesh in the order the files list it: the pack's vertex order, or the source's (before
/// welding, where one pack vertex stands for several source vertices).
struct FileLayout {
    /// File vertex `i` is pack vertex `vertex[i]`.
    vertex: Vec<u32>,
    /// Triangles in file vertex indices (0-based).
    triangles: Vec<[u32; 3]>,
    uvs: Option<Vec<[f32; 2]>>,
}

impl FileLayout {
    fn pack_order(pack: &Pack) -> FileLayout {
        FileLayout::new(pack, (0..pack.vertex_count() as u32).collect(), |v| v)
    }

    /// `None` when the pack has no source vertex map (it was not welded).
    fn source_order(pack: &Pack) -> Option<FileLayout> {
        let map: Vec<u32> = pack
            .archive()
            .topology
            .source_vertices
            .as_ref()?
            .iter()
            .map(|v| v.to_native())
            .collect();
        // A pack vertex is written as the first source vertex that maps to it.
        let mut first = vec![u32::MAX; pack.vertex_count()];
        for (s, &v) in map.iter().enumerate().rev() {
            first[v as usize] = s as u32;
        }
        Some(FileLayout::new(pack, map, |v| first[v as usize]))
    }

    fn new(pack: &Pack, vertex: Vec<u32>, file_index: impl Fn(u32) -> u32) -> FileLayout {
        let uvs = pack.uv(0).map(|_| {
            vertex
                .iter()
                .map(|&v| pack.uv(v as usize).unwrap_or_default())
                .collect()
        });
        let triangles = pack.triangles().map(|t| t.map(&file_index)).collect();
        FileLayout { vertex, triangles, uvs }
    }

    fn obj_text(&self, positions: &[[f32; 3]], title: &str, scratch: &mut Vec<[f32; 3]>) -> String {
        scratch.clear();
        scratch.extend(self.vertex.iter().map(|&v| positions[v as usize]));
        obj::obj_text(&ObjFrame {
            title,
            positions: scratch,
            uvs: self.uvs.as_deref(),
            triangles: &self.triangles,
        })
    }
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
