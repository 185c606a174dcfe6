//! `surfpack inspect PACK [--json]`

use anyhow::Result;
use serde_json::json;
use std::path::PathBuf;
use surfpack_formats::{ArchivedPositionEncoding, Header, MAGIC};
use surfpack_runtime::MappedPack;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The pack file.
    pack: PathBuf,
    /// Print one JSON document instead of text (for scripts).
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let mapped = MappedPack::open(&args.pack)?;
    let pack = mapped.pack();
    let header = Header::parse(mapped.bytes())?;
    let topology = &pack.archive().topology;
    let render = topology.render.as_ref();
    let uv_count = render.and_then(|r| r.uvs.as_ref()).map_or(0, |u| u.len());
    let color_count = render.and_then(|r| r.colors.as_ref()).map_or(0, |c| c.len());
    let texture_bytes = render.and_then(|r| r.texture.as_ref()).map_or(0, |t| t.data.len());
    let source_count = render.map(|r| r.position.len());
    // Sizes of the arrays each section holds (the archive adds a little framing around them).
    let mut sections = vec![
        ("header".to_string(), surfpack_formats::HEADER_LEN),
        ("triangles".to_string(), pack.triangle_count() * 12),
        ("uvs".to_string(), uv_count * 8),
        ("colors".to_string(), color_count * 16),
        ("texture".to_string(), texture_bytes),
        (
            "render_vertices".to_string(),
            source_count.unwrap_or(0) * 4 + render.map_or(0, |r| r.triangles.len() * 12),
        ),
    ];
    // Optional sections other stages add (learned bases, parametric spaces, transitions).
    let archive = pack.archive();
    let bases_bytes: usize = archive
        .bases
        .iter()
        .map(|b| b.mean.len() * 4 + b.scale.len() * 4 + b.components.len() * 2)
        .sum();
    let spaces_bytes: usize = archive
        .spaces
        .iter()
        .map(|s| {
            let corrections = s
                .corrections
                .as_ref()
                .map_or(0, |c| c.scale.len() * 4 + c.data.len() * 2);
            s.phase_to_frame.len() * 4 + s.root_path.len() * 16 + s.inverse_map.len() * 8 + corrections
        })
        .sum();
    sections.push((format!("bases ({})", archive.bases.len()), bases_bytes));
    sections.push((format!("spaces ({})", archive.spaces.len()), spaces_bytes));
    let bridges: Vec<usize> = archive
        .transitions
        .iter()
        .filter_map(|t| {
            t.bridge
                .as_ref()
                .map(|b| b.mode_scale.len() * 4 + b.modes.len() * 2 + b.weights.len() * 4)
        })
        .collect();
    sections.push((
        format!(
            "transitions ({}, {} seamless)",
            archive.transitions.len(),
            bridges.len()
        ),
        archive.transitions.len() * std::mem::size_of::<surfpack_formats::ArchivedTransition>()
            + bridges.iter().sum::<usize>(),
    ));
    let mut clips = Vec::new();
    for i in 0..pack.clip_count() {
        let clip = pack.clip(i).expect("index below clip_count");
        let (encoding, positions) = match clip.encoding() {
            ArchivedPositionEncoding::QuantizedU16(q) => ("u16 grid".to_string(), q.data.len() * 2),
            ArchivedPositionEncoding::Predictive(p) => (
                format!("predictive, key every {}", p.key_interval),
                p.data.len() * 2
                    + p.frame_offsets.len() * 4
                    + (p.key_frequencies.len() + p.inter_frequencies.len()) * 2,
            ),
        };
        let root = if clip.has_root_motion() {
            clip.frame_count() * 16
        } else {
            0
        };
        sections.push((format!("clip '{}'", clip.name()), positions + root));
        let (min, max) = clip.bounds();
        let max_step = clip.max_step();
        clips.push(json!({
            "name": clip.name(),
            "frames": clip.frame_count(),
            "fps": clip.fps(),
            "looping": clip.looping(),
            "duration": clip.duration(),
            "root_motion": clip.has_root_motion(),
            "bounds": { "min": min, "max": max },
            "max_quantization_step": max_step,
            "encoding": encoding,
            "bytes": positions + root,
        }));
    }
    if args.json {
        let doc = json!({
            "file": args.pack.display().to_string(),
            "format_version": header.version,
            "flags": header.flags,
            "payload_bytes": header.payload_len,
            "checksum": format!("{:016x}", header.checksum),
            "name": pack.name(),
            "bytes": pack.byte_len(),
            "vertex_count": pack.vertex_count(),
            "scratch_bytes": pack.scratch_len() * 4,
            "triangle_count": pack.triangle_count(),
            "has_uvs": uv_count > 0,
            "has_colors": color_count > 0,
            "has_texture": texture_bytes > 0,
            "source_vertex_count": source_count,
            "bases": archive.bases.len(),
            "spaces": archive.spaces.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(),
            "transitions": archive.transitions.len(),
            "seamless_transitions": bridges.len(),
            "sections": sections.iter().map(|(n, b)| json!({ "name": n, "bytes": b })).collect::<Vec<_>>(),
            "clips": clips,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!("{}", args.pack.display());
    println!(
        "  header   magic {:?}, version {}, flags {:#x}",
        String::from_utf8_lossy(&MAGIC),
        header.version,
        header.flags
    );
    println!(
        "           payload {} bytes, xxh3-64 {:016x}",
        header.payload_len, header.checksum
    );
    println!("  name     {}", pack.name());
    println!("  bytes    {}", pack.byte_len());
    println!("  vertices {}", pack.vertex_count());
    println!(
        "  scratch  {} bytes to decode (Pack::scratch_len: {} u32 words)",
        pack.scratch_len() * 4,
        pack.scratch_len()
    );
    println!("  triangles {}", pack.triangle_count());
    match source_count {
        Some(n) => println!("  welded   from {n} source vertices"),
        None => println!("  welded   no"),
    }
    println!("  sections");
    for (name, bytes) in &sections {
        println!("    {name:<28} {bytes:>10} bytes");
    }
    println!("  clips");
    for c in &clips {
        println!(
            "    {:<20} {:>5} frames  {:>6.2} fps  {:>6.3} s  loop {:<5}  bounds {} .. {}  {}",
            c["name"].as_str().unwrap_or_default(),
            c["frames"],
            c["fps"].as_f64().unwrap_or_default(),
            c["duration"].as_f64().unwrap_or_default(),
            c["looping"],
            fmt_vec(&c["bounds"]["min"]),
            fmt_vec(&c["bounds"]["max"]),
            c["encoding"].as_str().unwrap_or_default(),
        );
    }
    Ok(())
}

fn fmt_vec(v: &serde_json::Value) -> String {
    let parts: Vec<String> = v
        .as_array()
        .map(|a| {
            a.iter()
                .map(|x| format!("{:.3}", x.as_f64().unwrap_or(f64::NAN)))
                .collect()
        })
        .unwrap_or_default();
    format!("[{}]", parts.join(", "))
}
