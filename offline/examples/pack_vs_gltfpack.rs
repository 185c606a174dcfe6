//! Pack bytes and largest error side by side with `gltfpack -cc` (issue 12).
//!
//! ```sh
//! npm install --prefix /tmp/gp gltfpack       # once, outside the repository
//! GLTFPACK=/tmp/gp/node_modules/.bin/gltfpack \
//!     cargo run --release -p surfpack-offline --example pack_vs_gltfpack [-- DATA_DIR]
//! ```
//!
//! DATA_DIR defaults to `../shared/data` (Horse, Parrot, Fox). Without `GLTFPACK` only the pack
//! columns are filled in. The error of a file is the largest distance between a vertex as it
//! plays and the same vertex of the source, over every frame, divided by the diagonal of the
//! bounding box of all frames. Every source is baked at 30 fps.
//!
//! gltfpack's error is measured by importing its `-cc` output with the same importer (which
//! decodes meshopt compression and dequantizes), baking it the same way, and matching each
//! source vertex to the output vertex that follows it most closely (gltfpack reorders and
//! dedupes vertices). The pack is built at gltfpack's error as its tolerance (the default tolerance when
//! gltfpack was not run), so the bytes compare at no larger error. The performer's captures (the
//! demo clips) are compared one clip at a time, in world space: the clip exported as `surfpack
//! export --format glb` writes it (one morph target per frame) for gltfpack, a pack of that clip
//! alone for surfpack.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;
use surfpack_formats::write::aligned_copy;
use surfpack_offline::character::Character;
use surfpack_offline::import::{self, gltf::GltfOptions};
use surfpack_runtime::Pack;

struct Row {
    name: String,
    vertices: usize,
    frames: usize,
    pack_bytes: usize,
    pack_error: f64,
    gltfpack: Option<(usize, f64)>,
}

fn main() -> Result<()> {
    let data = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("../shared/data"));
    let gltfpack = std::env::var_os("GLTFPACK").map(PathBuf::from);
    let scratch = tempfile::tempdir()?;
    let sources = [
        ("Horse", "threejs-horse-morph/Horse.glb"),
        ("Parrot", "threejs-parrot-morph/Parrot.glb"),
        ("Fox", "khronos-fox-skinned/Fox.glb"),
    ];
    let mut rows = Vec::new();
    for (name, file) in sources {
        let path = data.join(file);
        if !path.is_file() {
            eprintln!("skipping {name}: {} not found", path.display());
            continue;
        }
        let source = load(&path)?;
        let diagonal = diagonal(&source);
        let gp = match &gltfpack {
            Some(tool) => Some(measure_gltfpack(tool, &path, &source, diagonal, scratch.path())?),
            None => None,
        };
        // At gltfpack's error when it was measured, else the default tolerance.
        let tolerance = gp.map_or(surfpack_offline::codec::DEFAULT_TOLERANCE, |(_, e)| e as f32);
        let (pack_bytes, pack_error) = measure_pack(&source, diagonal, tolerance)?;
        rows.push(Row {
            name: name.into(),
            vertices: source.vertex_count,
            frames: source.sequences.iter().map(|s| s.frames.len()).sum(),
            pack_bytes,
            pack_error,
            gltfpack: gp,
        });
    }
    // The performer's captures, one clip at a time (a pack of that clip, gltfpack on the clip
    // exported as a glb of one morph target per frame), in world space so both hold the same
    // frames.
    let performer = surfpack_offline::build::demo::demo_character(surfpack_offline::build::demo::DEMO_VERTICES)?;
    let render = performer.render_or_identity();
    for seq in &performer.sequences {
        let export = surfpack_offline::export::ExportClip::of(&performer, seq, &render);
        let mut clip = performer.clone();
        let mut world = seq.clone();
        world.frames = (0..seq.frames.len()).map(|f| export.world_frame(f)).collect();
        world.root_motion = None;
        world.joints = None;
        clip.sequences = vec![world];
        let diagonal = diagonal(&clip);
        let gp = match &gltfpack {
            Some(tool) => {
                let path = scratch.path().join(format!("performer_{}.glb", seq.name));
                let render = clip.render_or_identity();
                let export = surfpack_offline::export::ExportClip::of(&clip, &clip.sequences[0], &render);
                surfpack_offline::export::glb::write_glb(&export, &path)?;
                Some(measure_gltfpack(tool, &path, &clip, diagonal, scratch.path())?)
            }
            None => None,
        };
        let tolerance = gp.map_or(surfpack_offline::codec::DEFAULT_TOLERANCE, |(_, e)| e as f32);
        let (pack_bytes, pack_error) = measure_pack(&clip, diagonal, tolerance)?;
        rows.push(Row {
            name: format!("performer {}", seq.name),
            vertices: clip.vertex_count,
            frames: seq.frames.len(),
            pack_bytes,
            pack_error,
            gltfpack: gp,
        });
    }

    println!("| source | vertices | frames | pack bytes | pack error | bits/vertex/frame | gltfpack -cc bytes | gltfpack error | pack / gltfpack |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let bits = r.pack_bytes as f64 * 8.0 / (r.vertices * r.frames) as f64;
        let (gb, ge, ratio) = match r.gltfpack {
            Some((b, e)) => (
                b.to_string(),
                format!("{e:.2e}"),
                format!("{:.2}x", r.pack_bytes as f64 / b as f64),
            ),
            None => ("-".into(), "-".into(), "-".into()),
        };
        println!(
            "| {} | {} | {} | {} | {:.2e} | {bits:.1} | {gb} | {ge} | {ratio} |",
            r.name, r.vertices, r.frames, r.pack_bytes, r.pack_error
        );
    }
    Ok(())
}

/// Every animation of `path` baked at 30 fps, not welded.
fn load(path: &Path) -> Result<Character> {
    let options = GltfOptions {
        looping: true,
        ..GltfOptions::default()
    };
    Ok(import::gltf::load(path, &options)?)
}

/// Diagonal of the bounding box of every frame of every sequence.
fn diagonal(c: &Character) -> f64 {
    let mut min = [f64::INFINITY; 3];
    let mut max = [f64::NEG_INFINITY; 3];
    for p in c.sequences.iter().flat_map(|s| s.frames.iter().flatten()) {
        for a in 0..3 {
            min[a] = min[a].min(p[a] as f64);
            max[a] = max[a].max(p[a] as f64);
        }
    }
    (0..3).map(|a| (max[a] - min[a]).powi(2)).sum::<f64>().sqrt()
}

fn distance(a: [f32; 3], b: [f32; 3]) -> f64 {
    (0..3).map(|i| (a[i] as f64 - b[i] as f64).powi(2)).sum::<f64>().sqrt()
}

/// Welds, compacts the render layout and encodes `source` as the builder does, plays every frame back with the runtime and
/// returns the pack's size and largest error (relative to `diagonal`) against the unwelded
/// source.
fn measure_pack(source: &Character, diagonal: f64, tolerance: f32) -> Result<(usize, f64)> {
    let mut welded = source.clone();
    let weld_tolerance = import::weld::default_tolerance(&welded);
    import::weld::weld(&mut welded, weld_tolerance);
    // The weld map (source vertex -> vertex) before the render layout is compacted, then
    // through the pack's numbering of the vertices.
    let weld_map = welded.render.as_ref().map(|r| r.position.clone());
    let mut compacted = welded.clone();
    let numbering = surfpack_offline::build::pipeline::compact_render_layout(&mut compacted, false, false, true);
    // As a build with the default `uv_step` does.
    surfpack_offline::build::pipeline::snap_texture_coordinates(
        &mut compacted,
        surfpack_offline::encode::texture_coordinates::DEFAULT_UV_STEP,
    );
    let weld_map = weld_map.map(|m| m.iter().map(|&v| numbering[v as usize]).collect::<Vec<_>>());
    // The texture as the builder stores it: a PNG as lossless WebP where that is smaller.
    if let Some(texture) = compacted.render.as_mut().and_then(|r| r.texture.as_mut()) {
        if let Ok(webp) = surfpack_offline::codec::texture::lossless_webp(texture) {
            *texture = webp;
        }
    }
    let (bytes, _) = surfpack_offline::encode::encode_character_with(&compacted, tolerance)?;
    let aligned = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&aligned).map_err(|e| anyhow::anyhow!("{e}"))?;
    let identity: Vec<u32> = (0..source.vertex_count as u32).collect();
    let map = weld_map.as_deref().unwrap_or(&identity[..]);
    let mut decoded = vec![[0.0f32; 3]; pack.vertex_count()];
    let mut scratch = surfpack_runtime::ScratchBuffer::for_pack(&pack);
    let mut worst = 0.0f64;
    for (i, seq) in source.sequences.iter().enumerate() {
        let clip = pack.clip(i).context("clip missing from pack")?;
        for (f, frame) in seq.frames.iter().enumerate() {
            clip.decode_frame(f, &mut scratch.get(), &mut decoded)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            for (v, p) in frame.iter().enumerate() {
                worst = worst.max(distance(*p, decoded[map[v] as usize]));
            }
        }
    }
    Ok((bytes.len(), worst / diagonal))
}

/// Runs `gltfpack -cc` on `path`, decodes its output and returns its size and largest error.
fn measure_gltfpack(tool: &Path, path: &Path, source: &Character, diagonal: f64, dir: &Path) -> Result<(usize, f64)> {
    let stem = path.file_stem().unwrap().to_string_lossy();
    let packed = dir.join(format!("{stem}.cc.glb"));
    run(Command::new(tool).arg("-i").arg(path).arg("-o").arg(&packed).arg("-cc"))?;
    let bytes = std::fs::metadata(&packed)?.len() as usize;
    let played = load(&packed)?;
    if played.sequences.len() != source.sequences.len() {
        bail!(
            "{stem}: gltfpack output has {} animations, the source {}",
            played.sequences.len(),
            source.sequences.len()
        );
    }
    let matched = match_vertices(source, &played);
    let mut worst = 0.0f64;
    for (s, p) in source.sequences.iter().zip(&played.sequences) {
        let frames = s.frames.len().min(p.frames.len());
        if s.frames.len().abs_diff(p.frames.len()) > 1 {
            bail!(
                "{stem} '{}': {} frames, gltfpack's {}",
                s.name,
                s.frames.len(),
                p.frames.len()
            );
        }
        for f in 0..frames {
            for (v, &m) in matched.iter().enumerate() {
                worst = worst.max(distance(s.frames[f][v], p.frames[f][m]));
            }
        }
    }
    Ok((bytes, worst / diagonal))
}

/// For each source vertex, the vertex of `played` closest to it summed over a few frames of the
/// first animation (enough to tell apart vertices that coincide in one pose only).
fn match_vertices(source: &Character, played: &Character) -> Vec<usize> {
    let (s, p) = (&source.sequences[0].frames, &played.sequences[0].frames);
    let frames = s.len().min(p.len());
    let probes: Vec<usize> = (0..8).map(|k| k * (frames - 1) / 7).collect();
    (0..source.vertex_count)
        .map(|v| {
            (0..played.vertex_count)
                .min_by(|&a, &b| {
                    let cost = |m: usize| probes.iter().map(|&f| distance(s[f][v], p[f][m])).sum::<f64>();
                    cost(a).total_cmp(&cost(b))
                })
                .unwrap_or(0)
        })
        .collect()
}

fn run(command: &mut Command) -> Result<()> {
    let out = command.output().with_context(|| format!("running {command:?}"))?;
    if !out.status.success() {
        bail!("{command:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    Ok(())
}
