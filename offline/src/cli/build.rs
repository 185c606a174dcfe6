//! `surfpack build MANIFEST -o OUT.pack`, or one-shot `surfpack build Fox.glb -o fox.pack`

use super::bars::Bars;
use super::describe::BuildDescription;
use anyhow::Result;
use std::path::PathBuf;
use std::time::Instant;
use surfpack_offline::build::build_manifest;
use surfpack_offline::build::manifest::Manifest;
use surfpack_runtime::MappedPack;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The TOML manifest describing the character and its clips; or, one-shot, a glTF file
    /// (`Fox.glb`: one clip per animation) or a folder of OBJ frames (one clip), built with the
    /// defaults a manifest naming only that source would get.
    #[arg(value_name = "MANIFEST.toml | FILE.glb | OBJ_DIR")]
    manifest: PathBuf,
    /// Where to write the pack. Written atomically: on any error an existing file stays as it was.
    #[arg(short, long, value_name = "OUT.pack")]
    out: PathBuf,
    /// Print no progress bars.
    #[arg(short, long)]
    quiet: bool,
    /// Print one JSON document (the build's figures and the pack's description) instead of
    /// text; no progress bars.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> Result<()> {
    let start = Instant::now();
    let is_manifest = args
        .manifest
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    let manifest = if is_manifest {
        Manifest::load(&args.manifest)?
    } else {
        Manifest::for_source(&args.manifest)?
    };
    let bars = Bars::new(args.quiet || args.json);
    let summary = build_manifest(&manifest, &args.out, &bars)?;
    if args.json {
        let mapped = MappedPack::open(&args.out)?;
        let d = BuildDescription::of(&args.out, &mapped, &summary, start.elapsed().as_secs_f64())?;
        println!("{}", serde_json::to_string_pretty(&d)?);
        return Ok(());
    }
    let r = &summary.report;
    println!("built {} in {:.2} s", args.out.display(), start.elapsed().as_secs_f64());
    println!();
    println!(
        "{:<24} {:>7} {:>7} {:>5} {:>12}  stored as",
        "clip", "frames", "fps", "loop", "max error"
    );
    for c in &summary.clips {
        println!(
            "{:<24} {:>7} {:>7.2} {:>5} {:>12.3e}  {}",
            c.name,
            c.frames,
            c.fps,
            if c.looping { "yes" } else { "no" },
            c.max_error,
            c.encoding
        );
    }
    println!();
    println!("{:<24} {:>12}", "clips", r.clips);
    println!("{:<24} {:>12}", "frames", r.frames);
    println!("{:<24} {:>12}", "vertices", r.vertices);
    println!("{:<24} {:>12}", "triangles", r.triangles);
    if let Some(w) = &summary.weld {
        println!(
            "{:<24} {:>12}",
            "welded from",
            format!("{} vertices", w.vertices_before)
        );
    }
    println!("{:<24} {:>12}", "bytes", r.bytes);
    if let Some(d) = &summary.driven {
        println!();
        let corrective = if d.corrective_frames > 0 {
            format!(
                ", pose corrective of {} captured frames with poses",
                d.corrective_frames
            )
        } else {
            String::new()
        };
        println!(
            "skeleton-driven: {} constraints, learned space of {} components{corrective}",
            d.constraints, d.components
        );
        for c in &d.clips {
            let convention = c.convention.map_or("explicit map".to_string(), |n| format!("{n:?}"));
            println!(
                "  {:<22} {:>5} frames  {:<13} joints as {convention}, {:.1} ms/frame",
                c.name,
                c.frames,
                c.deform.name(),
                1e3 * c.seconds_per_frame
            );
        }
    }
    if let Some(m) = &summary.motion {
        for s in &m.spaces {
            println!();
            println!("space '{}': {} phase samples", s.name, s.phase_samples);
            let durations: Vec<String> = s.cycle_durations.iter().map(|d| format!("{d:.3} s")).collect();
            println!("  cycle durations      {}", durations.join(", "));
            let ranges: Vec<String> = s.map.ranges.iter().map(|(a, b)| format!("[{a:.3}, {b:.3}]")).collect();
            println!(
                "  parameter range      {} (inverse map error {:.2e})",
                ranges.join(" x "),
                s.map.max_inversion_error
            );
            let dims = s.map.ranges.len();
            let sources: Vec<String> = s
                .source_values
                .iter()
                .map(|(name, v)| {
                    let v: Vec<String> = v[..dims].iter().map(|x| format!("{x:.3}")).collect();
                    format!("{name} {}", v.join(" x "))
                })
                .collect();
            println!("  at the sources       {}", sources.join(", "));
            if let Some(c) = &s.corrections {
                println!(
                    "  corrections          {} per cell x {} phase keys, {} bytes of weights; hybrid error {:.3e} as coded, {:.3e} before (weights {:.1e}, phase {:.1e}, random {:.1e}; linear {:.2e}) of the diagonal{}",
                    c.samples_per_cell,
                    c.phase_keys,
                    c.bytes,
                    c.max_error,
                    c.uncoded_error,
                    c.probe_errors[0],
                    c.probe_errors[1],
                    c.probe_errors[2],
                    c.max_linear_error,
                    if c.converged { "" } else { " (refinement limit reached)" }
                );
            }
        }
        if !m.pairs.is_empty() {
            println!();
            println!(
                "{:<24} {:<24} {:>6} {:>11} {:>9}",
                "from", "to", "points", "similarity", "seamless"
            );
            for p in &m.pairs {
                let bridged = m
                    .bridges
                    .iter()
                    .filter(|b| p.transitions().contains(&b.transition))
                    .count();
                println!(
                    "{:<24} {:<24} {:>6} {:>11.3} {:>9}",
                    p.from_name, p.to_name, p.kept, p.best_similarity, bridged
                );
            }
            if !m.bridges.is_empty() {
                let rank = m.bridges.iter().map(|b| b.rank).max().unwrap_or(0);
                let error = m.bridges.iter().map(|b| b.max_error).fold(0.0f32, f32::max);
                let edit = m.bridges.iter().map(|b| b.largest_edit).fold(0.0f32, f32::max);
                println!(
                    "seamless variants: {} over {} frames, up to {rank} displacement modes each, largest edit {edit:.3e}, largest coded error {error:.3e}",
                    m.bridges.len(),
                    m.bridges[0].frames
                );
            }
        }
        for (name, k) in &m.key_intervals {
            println!("clip '{name}': {k}");
        }
        if let Some(d) = &m.displacements {
            println!(
                "displacement bases: {:?} modes, {} bytes of modes, {} bytes of weights, largest coded error {:.3e}",
                d.ranks, d.mode_bytes, d.weight_bytes, d.max_error
            );
        }
        println!();
    }
    let worst = summary.clips.iter().map(|c| c.max_error).fold(0.0f32, f32::max);
    println!("{:<24} {:>12.3e}", "largest quant. error", worst);
    Ok(())
}
