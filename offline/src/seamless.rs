//! Seamless transitions (paper section V-C, METHOD.md section 6): where even the best transition
//! point of a pair is not similar enough, the target is space-time edited offline so that it
//! starts in the source's pose. The key frame (the target's first frame of the transition) is
//! replaced by the source's pose, expressed in the target's root frame, and the change is
//! propagated nonlinearly ([`crate::propagate`], per-triangle rotations and scale/shear, Poisson
//! stitch) over the next frames, fading out to the unedited target.
//!
//! The target itself is shared by every transition into it, so the edit is not baked into it:
//! each bridged transition stores its edit as displacements from the target
//! ([`surfpack_formats::Bridge`]), which the runtime adds while they last.
//!
//! Everything is computed on the runtime's own output, as the transition search is.

use anyhow::{Context, Result};
use glam::DVec3;
use surfpack_formats::{Bridge, Motion, Transition};
use surfpack_runtime::{root, ClipPlayer, Pack};

use crate::laplacian::to_dvec3;
use crate::laplacian_edit::Constraints;
use crate::propagate::{propagate, EditedKey, Propagation};
use crate::transitions::PairReport;

/// Which transitions get a seamless variant, and how long the edit lasts.
#[derive(Debug, Clone, PartialEq)]
pub struct SeamlessSettings {
    /// Pairs whose best similarity is below this get a bridge on every transition point.
    pub below: f32,
    /// Frames over which the edit fades out (the propagation window T_k).
    pub frames: usize,
}

/// What bridging did to one transition.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeReport {
    /// Index of the transition in the build's list.
    pub transition: usize,
    /// Largest displacement of the key frame (source pose minus target pose), in scene units.
    pub largest_edit: f32,
    pub frames: usize,
}

/// Adds a bridge to every transition of the pairs in `pairs` whose best similarity is below
/// `settings.below`. `triangles` is the pack's topology (for the Poisson stitch).
pub fn add_bridges(
    pack: &Pack<'_>,
    triangles: &[[u32; 3]],
    transitions: &mut [Transition],
    pairs: &[PairReport],
    settings: &SeamlessSettings,
) -> Result<Vec<BridgeReport>> {
    let mut reports = Vec::new();
    for pair in pairs.iter().filter(|p| p.best_similarity < settings.below) {
        for index in pair.transitions() {
            let t = &mut transitions[index];
            let (bridge, largest_edit) = make_bridge(pack, triangles, t, settings.frames)
                .with_context(|| format!("seamless transition {} -> {}", pair.from_name, pair.to_name))?;
            t.bridge = Some(bridge);
            reports.push(BridgeReport {
                transition: index,
                largest_edit,
                frames: settings.frames + 1,
            });
        }
    }
    Ok(reports)
}

/// The root-relative pose of `motion` at `phase` (and blend coordinate `u` for a space).
fn pose(pack: &Pack<'_>, motion: Motion, phase: f64, u: [f32; 2], out: &mut [[f32; 3]]) -> Result<()> {
    match motion {
        Motion::Clip(i) => {
            let mut player = ClipPlayer::new(pack, i as usize).context("no such clip")?;
            player.set_time(phase * player.duration());
            player.sample(pack, out)?;
        }
        Motion::Space(i) => pack
            .space(i as usize)
            .context("no such space")?
            .sample(u, phase as f32, out),
    }
    Ok(())
}

/// Seconds per cycle of `motion` (at `u` for a space) and its frame rate.
fn timing(pack: &Pack<'_>, motion: Motion, u: [f32; 2]) -> Result<(f64, f32)> {
    Ok(match motion {
        Motion::Clip(i) => {
            let clip = pack.clip(i as usize).context("no such clip")?;
            (clip.duration() as f64, clip.fps())
        }
        Motion::Space(i) => {
            let space = pack.space(i as usize).context("no such space")?;
            let fps = pack.clip(space.source_clip(0)).context("no such clip")?.fps();
            (space.cycle_duration(&space.weights(u)) as f64, fps)
        }
    })
}

/// Where a transition's target plays `k` frames after the transition starts: its phase, held
/// at the end of a clip that does not loop.
fn target_phase(pack: &Pack<'_>, t: &Transition, k: usize, duration: f64, fps: f32) -> f64 {
    let phase = t.target_phase as f64 + k as f64 / fps as f64 / duration.max(1e-9);
    let loops = match t.to {
        Motion::Clip(i) => pack.clip(i as usize).is_some_and(|c| c.looping()),
        Motion::Space(_) => true,
    };
    if loops {
        phase - phase.floor()
    } else {
        phase.min(1.0)
    }
}

/// The blend coordinate a source space plays at when this transition is taken: the centre of
/// the range it holds for.
fn source_u(t: &Transition) -> [f32; 2] {
    core::array::from_fn(|a| 0.5 * (t.source_u_min[a] + t.source_u_max[a]))
}

/// The bridge of one transition and the largest displacement of its key frame.
fn make_bridge(pack: &Pack<'_>, triangles: &[[u32; 3]], t: &Transition, frames: usize) -> Result<(Bridge, f32)> {
    let n = pack.vertex_count();
    let (duration, fps) = timing(pack, t.to, t.target_u)?;
    // The target's frames over the edit window, as the runtime plays them.
    let mut target = Vec::with_capacity(frames + 1);
    for k in 0..=frames {
        let mut out = vec![[0.0f32; 3]; n];
        pose(
            pack,
            t.to,
            target_phase(pack, t, k, duration, fps),
            t.target_u,
            &mut out,
        )?;
        target.push(out);
    }
    // The key frame: the source's pose where the blend starts, in the target's root frame (the
    // runtime places the target at the source's root turned by `align_yaw`).
    let mut source = vec![[0.0f32; 3]; n];
    pose(pack, t.from, t.source_phase as f64, source_u(t), &mut source)?;
    let edited: Vec<DVec3> = source
        .iter()
        .map(|&p| DVec3::from(root::rotate_y(-t.align_yaw, p).map(f64::from)))
        .collect();
    let largest_edit = edited
        .iter()
        .zip(to_dvec3(&target[0]))
        .map(|(e, o)| (*e - o).length())
        .fold(0.0, f64::max) as f32;
    let key = EditedKey {
        frame: 0,
        window: frames,
        edited,
        fixed: Vec::new(),
        constraints: Constraints {
            vertices: Vec::new(),
            weights: Vec::new(),
        },
    };
    let mut no_solver = |_: usize, _: &Constraints, _: &[DVec3]| unreachable!("nonlinear propagation solves no frame");
    let edited_frames = propagate(
        &target,
        triangles,
        false,
        &[key],
        Propagation::Nonlinear,
        10.0,
        &mut no_solver,
    )
    .context("propagating the key-frame edit")?;
    Ok((quantize(&edited_frames, &target, fps), largest_edit))
}

/// Stores `edited - original` per frame as i16 scaled by the frame's largest component.
fn quantize(edited: &[Vec<[f32; 3]>], original: &[Vec<[f32; 3]>], fps: f32) -> Bridge {
    let mut scale = Vec::with_capacity(edited.len());
    let mut data = Vec::with_capacity(edited.len() * original[0].len() * 3);
    for (e, o) in edited.iter().zip(original) {
        let d: Vec<f32> = e
            .iter()
            .zip(o)
            .flat_map(|(e, o)| [e[0] - o[0], e[1] - o[1], e[2] - o[2]])
            .collect();
        let s = d.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        scale.push(s);
        let inv = if s > 0.0 { 32767.0 / s } else { 0.0 };
        data.extend(d.iter().map(|v| (v * inv).round().clamp(-32767.0, 32767.0) as i16));
    }
    Bridge {
        fps,
        frame_count: edited.len() as u32,
        scale,
        data,
    }
}
