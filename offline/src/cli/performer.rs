//! `surfpack performer --out DIR [--vertices N] [--bvh FILE --name NAME]...`: test data for
//! skeleton-driven clips (docs/SKELETON.md): the synthetic performer's rest mesh, its skeleton
//! as BVH and as a skinned glTF (`rig.glb`, its own weights), its own captures, and its ground truth of MoCap clips (with a copy of each clip
//! beside it, for a manifest's `source = { bvh = ... }`).

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use surfpack_offline::build::demo;
use surfpack_offline::export::obj::{obj_text, write_obj_frames, ObjFrame};
use surfpack_offline::import::bvh::Bvh;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder to write into; created if missing.
    #[arg(long)]
    out: PathBuf,
    /// Resolution of the performer, in vertices (about 2000 to 20000).
    #[arg(long, default_value_t = demo::DEMO_VERTICES)]
    vertices: usize,
    /// A MoCap clip to capture the performer's ground truth of (repeatable; each needs a --name).
    #[arg(long)]
    bvh: Vec<PathBuf>,
    /// Folder name of the matching --bvh clip's frames.
    #[arg(long)]
    name: Vec<String>,
}

const OWN: [&str; 4] = ["walk", "run", "jump", "idle"];

/// Writes OUT/rest.obj (the reference mesh), OUT/rig.bvh (the skeleton in the mesh's
/// coordinates, rest pose as frame 0), OUT/rig.glb (the rest mesh skinned to the skeleton with
/// the performer's own weights), OUT/{walk,run,jump,idle}/NNNN.obj (world space, 30 fps),
/// OUT/{walk,run,jump,idle}.bvh (their skeleton poses, frame for frame) and per --bvh OUT/NAME/NNNN.obj and OUT/NAME.bvh (a copy of the clip).
pub fn run(args: Args) -> Result<()> {
    if args.bvh.len() != args.name.len() {
        bail!(
            "{} --bvh files but {} --name values: give one --name per --bvh",
            args.bvh.len(),
            args.name.len()
        );
    }
    for (i, name) in args.name.iter().enumerate() {
        let valid = !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid {
            bail!("--name '{name}': use letters, digits, '_' and '-' only");
        }
        if OWN.contains(&name.as_str()) || name == "rest" || name == "rig" || args.name[..i].contains(name) {
            bail!("--name '{name}' is used twice (walk, run, jump, idle, rest and rig are the performer's own)");
        }
    }
    // Read every clip before writing anything.
    let clips: Vec<Bvh> = args.bvh.iter().map(|p| Bvh::load(p)).collect::<Result<_, _>>()?;
    let performer = Performer::new(args.vertices)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let rest: Vec<[f32; 3]> = performer
        .mesh
        .positions
        .iter()
        .map(|p| [p.x as f32, p.y as f32, p.z as f32])
        .collect();
    let rest_path = args.out.join("rest.obj");
    let text = obj_text(&ObjFrame {
        title: "performer rest pose (the reference mesh)",
        positions: &rest,
        uvs: None,
        triangles: performer.triangles(),
    });
    std::fs::write(&rest_path, text).with_context(|| format!("cannot write {}", rest_path.display()))?;
    let rig_path = args.out.join("rig.bvh");
    std::fs::write(&rig_path, performer.rig_bvh()).with_context(|| format!("cannot write {}", rig_path.display()))?;
    let glb_path = args.out.join("rig.glb");
    std::fs::write(&glb_path, performer.rig_glb()?).with_context(|| format!("cannot write {}", glb_path.display()))?;
    println!(
        "performer: {} vertices, {} triangles; {}, {} and {}",
        performer.vertex_count(),
        performer.triangles().len(),
        rest_path.display(),
        rig_path.display(),
        glb_path.display()
    );
    let options = CaptureOptions::default();
    let motions = [
        Motion::Gait {
            speed: demo::DEMO_WALK_SPEED,
        },
        Motion::Gait {
            speed: demo::DEMO_RUN_SPEED,
        },
        Motion::Jump {
            height: demo::DEMO_JUMP_HEIGHT,
        },
        Motion::Idle,
    ];
    let mut sequences: Vec<surfpack_offline::Sequence> = OWN
        .iter()
        .zip(&motions)
        .map(|(name, motion)| performer.capture(name, motion, &options))
        .collect();
    // Each capture's skeleton track, frame for frame: `[rig] poses` of a manifest.
    for (name, motion) in OWN.iter().zip(&motions) {
        let path = args.out.join(format!("{name}.bvh"));
        std::fs::write(&path, performer.motion_bvh(motion, options.fps))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    for ((bvh, name), path) in clips.iter().zip(&args.name).zip(&args.bvh) {
        let seq = performer
            .capture_bvh(name, bvh, &options)
            .with_context(|| format!("retargeting {}", path.display()))?;
        sequences.push(seq);
        let copy = args.out.join(format!("{name}.bvh"));
        std::fs::copy(path, &copy).with_context(|| format!("cannot copy {} to {}", path.display(), copy.display()))?;
    }
    let character = performer.character("performer", sequences);
    for seq in &character.sequences {
        let dir = args.out.join(&seq.name);
        let files = write_obj_frames(&character, seq, &dir, &|f| format!("{f:04}.obj"))?;
        println!(
            "  {:8} {:4} frames at {} fps in {}",
            seq.name,
            files.len(),
            seq.fps,
            dir.display()
        );
    }
    Ok(())
}
