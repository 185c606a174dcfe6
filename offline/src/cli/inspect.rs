//! `surfpack inspect PACK [--json]`

use super::describe::PackDescription;
use anyhow::Result;
use std::path::PathBuf;
use surfpack_formats::MAGIC;
use surfpack_runtime::MappedPack;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file.
    pack: PathBuf,
    /// Print one JSON document instead of text (for scripts; fields in docs/CLI.md).
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let mapped = MappedPack::open(&args.pack)?;
    let d = PackDescription::of(&args.pack, &mapped)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&d)?);
        return Ok(());
    }
    print_text(&d);
    Ok(())
}

fn print_text(d: &PackDescription) {
    println!("{}", d.file);
    println!(
        "  header   magic {:?}, version {}, flags {:#x}",
        String::from_utf8_lossy(&MAGIC),
        d.format_version,
        d.flags
    );
    println!("           payload {} bytes, xxh3-64 {}", d.payload_bytes, d.checksum);
    println!("  name     {}", d.name);
    println!("  bytes    {}", d.bytes);
    println!("  vertices {}", d.vertex_count);
    println!(
        "  scratch  {} bytes to decode (Pack::scratch_len: {} u32 words)",
        d.scratch_bytes,
        d.scratch_bytes / 4
    );
    let m = &d.runtime_memory;
    println!(
        "  runtime  {} bytes besides the pack: controller state {} (a clip player {}), scratch {}, vertex buffers {}",
        m.total, m.controller_state, m.clip_player_state, m.scratch, m.vertex_buffers
    );
    println!(
        "           reads at most {} pack bytes per frame, and {} bytes of decoded displacement modes from scratch",
        m.touched_per_frame, m.displacement_bytes_per_frame
    );
    println!(
        "           from storage without a map: {} bytes (the above, the {}-byte index and a {}-byte page)",
        m.streamed_total,
        m.index_bytes,
        2 * surfpack_runtime::DEFAULT_PAGE_WORDS
    );
    println!("  triangles {}", d.triangle_count);
    match d.source_vertex_count {
        Some(n) => {
            let mut kept = Vec::new();
            if d.has_uvs {
                kept.push("uvs".to_string());
            }
            if d.has_colors {
                kept.push("colours".to_string());
            }
            if let Some(t) = &d.texture {
                kept.push(format!("texture {t}"));
            }
            println!("  source   {n} vertices as the source split them ({})", kept.join(", "));
        }
        None => println!("  source   no render layout"),
    }
    println!("  sections");
    for s in &d.sections {
        let label = match (&s.name, s.count) {
            (Some(name), _) => format!("{} '{name}'", s.kind),
            (None, Some(count)) => format!("{} ({count})", s.kind),
            (None, None) => s.kind.clone(),
        };
        println!("    {label:<28} {:>10} bytes", s.bytes);
    }
    println!("  clips");
    for c in &d.clips {
        let from = if c.vertex_parents { " from vertex parents" } else { "" };
        let encoding = match c.key_interval {
            Some(k) => format!("{}{from}, key every {k}", c.encoding),
            None => format!("{}{from}", c.encoding),
        };
        println!(
            "    {:<20} {:>5} frames  {:>6.2} fps  {:>6.3} s  loop {:<5}  bounds {} .. {}  {encoding}",
            c.name,
            c.frames,
            c.fps,
            c.duration,
            c.looping,
            fmt_vec(&c.bounds.min),
            fmt_vec(&c.bounds.max),
        );
    }
    if !d.spaces.is_empty() {
        println!("  spaces");
        for s in &d.spaces {
            let parameters: Vec<String> = s
                .parameters
                .iter()
                .map(|p| {
                    let unit = if p.unit.is_empty() {
                        String::new()
                    } else {
                        format!(" {}", p.unit)
                    };
                    format!("{} {:.3}..{:.3}{unit}", p.name, p.min, p.max)
                })
                .collect();
            println!(
                "    {:<20} blends {}  parameter {}{}",
                s.name,
                s.sources.join(", "),
                parameters.join(" x "),
                if s.has_corrections {
                    "  (nonlinear corrections)"
                } else {
                    ""
                }
            );
        }
    }
    if !d.transitions.is_empty() {
        println!("  transitions");
        println!(
            "    {:<20} {:<20} {:>6} {:>15} {:>9}",
            "from", "to", "points", "best similarity", "seamless"
        );
        for e in &d.transitions {
            println!(
                "    {:<20} {:<20} {:>6} {:>15.3} {:>9}",
                e.from, e.to, e.points, e.best_similarity, e.seamless
            );
        }
    }
}

fn fmt_vec(v: &[f32; 3]) -> String {
    format!("[{:.3}, {:.3}, {:.3}]", v[0], v[1], v[2])
}
