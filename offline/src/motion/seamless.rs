//! Seamless transitions (paper section V-C): where even the best transition
//! point of a pair is not similar enough, the target is space-time edited offline so that it
//! starts in the source's pose. The key frame (the target's first frame of the transition) is
//! edited with learned Laplacian editing (eq. 7) in the target motion's own learned space,
//! constrained to the source's vertex positions (expressed in the target's root frame) at a set
//! of vertices spread over the surface ([`SeamlessEdit::Learned`], as the paper does; or simply
//! replaced by the source's pose, [`SeamlessEdit::Replace`]), and the change is propagated
//! nonlinearly ([`crate::edit::propagate`], per-triangle rotations and scale/shear, Poisson
//! stitch) over the next frames, fading out to the unedited target.
//!
//! The target itself is shared by every transition into it, so the edit is not baked into it:
//! each bridged transition stores its edit as displacements from the target
//! ([`surfpack_formats::Bridge`]), which the runtime adds while they last. The displacement
//! frames are nearly a fade of one shape: the pack codes them as weights over its shared
//! displacement modes ([`crate::codec::displacements`]) within [`SeamlessSettings::tolerance`].
//!
//! Everything is computed on the runtime's own output, as the transition search is.

use crate::error::{Context, Error, Result};
use glam::DVec3;
use surfpack_formats::{Bridge, Transition};
use surfpack_runtime::{root, MotionView, Pack, ScratchBuffer};

use crate::edit::basis::{LearnedBasis, DEFAULT_VARIANCE};
use crate::edit::laplacian_edit::Constraints;
use crate::edit::learned_edit::LearnedEditor;
use crate::edit::propagate::{propagate, EditedKey, Propagation};
use crate::geometry::laplacian::to_dvec3;
use crate::geometry::selection::farthest_points;
use crate::motion::transitions::{motion_view, PairReport};

/// Which transitions get a seamless variant, and how long the edit lasts.
#[derive(Debug, Clone, PartialEq)]
pub struct SeamlessSettings {
    /// Pairs whose best similarity is below this get a bridge on every transition point.
    pub below: f32,
    /// Frames over which the edit fades out (the propagation window T_k).
    pub frames: usize,
    /// Largest error of the stored displacements, as a fraction of the target's bounding-box
    /// diagonal.
    pub tolerance: f32,
    /// How the key frame is edited toward the source pose.
    pub edit: SeamlessEdit,
}

/// How a seamless transition's key frame is made (the manifest's `seamless_edit`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SeamlessEdit {
    /// Eq. 7 in the target's learned space toward the source's positions at
    /// [`KEY_CONSTRAINT_FRACTION`] of the vertices (section V-C).
    #[default]
    Learned,
    /// The source's pose itself.
    Replace,
}

/// Fraction of the vertices that constrain a learned key-frame edit (farthest-point sampled).
pub const KEY_CONSTRAINT_FRACTION: f64 = 0.05;

/// Frames of the target motion its learned space is learned from (evenly over its cycle).
const KEY_EXAMPLES: usize = 48;

/// Weight of the key-frame constraints (the diagonal of Wc in eq. 7).
const KEY_CONSTRAINT_WEIGHT: f64 = 10.0;

/// Default [`SeamlessSettings::tolerance`]: a quarter of the hybrid blend's default tolerance.
pub const DEFAULT_BRIDGE_TOLERANCE: f32 = 5e-4;

/// What bridging did to one transition.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeReport {
    /// Index of the transition in the build's list.
    pub transition: usize,
    /// Largest displacement of the key frame (source pose minus target pose), in scene units.
    pub largest_edit: f32,
    pub frames: usize,
    /// Displacement modes of the pack's basis, and the largest error of the coded frames
    /// (scene units); set when the pack's displacements are coded.
    pub rank: usize,
    pub max_error: f32,
}

/// A bridge's displacement frames before coding (one block of the pack's displacements).
pub type BridgeFrames = crate::codec::displacements::RawBlock;

/// Adds a bridge to every transition of the pairs in `pairs` whose best similarity is below
/// `settings.below`. `triangles` is the pack's topology (for the Poisson stitch).
pub fn add_bridges(
    pack: &Pack<'_>,
    triangles: &[[u32; 3]],
    transitions: &mut [Transition],
    pairs: &[PairReport],
    settings: &SeamlessSettings,
) -> Result<(Vec<BridgeReport>, Vec<BridgeFrames>)> {
    let mut reports = Vec::new();
    let mut frames = Vec::new();
    for pair in pairs.iter().filter(|p| p.best_similarity < settings.below) {
        for index in pair.transitions() {
            let t = &mut transitions[index];
            let (bridge, block, largest_edit) = make_bridge(pack, triangles, t, settings)
                .with_context(|| format!("seamless transition {} -> {}", pair.from_name, pair.to_name))?;
            reports.push(BridgeReport {
                transition: index,
                largest_edit,
                frames: bridge.frame_count as usize,
                rank: 0,
                max_error: 0.0,
            });
            t.bridge = Some(bridge);
            frames.push(block);
        }
    }
    Ok((reports, frames))
}

/// Where a transition's target plays `k` frames after the transition starts: its phase, held
/// at the end of a clip that does not loop.
fn target_phase(target: &MotionView<'_>, t: &Transition, k: usize) -> f64 {
    let duration = target.cycle_duration(t.target_u) as f64;
    let phase = t.target_phase as f64 + k as f64 / target.fps() as f64 / duration;
    if target.loops() {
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

/// The bridge of one transition (its weights still to code), its displacement frames and the
/// largest displacement of its key frame.
fn make_bridge(
    pack: &Pack<'_>,
    triangles: &[[u32; 3]],
    t: &Transition,
    settings: &SeamlessSettings,
) -> Result<(Bridge, BridgeFrames, f32)> {
    let frames = settings.frames;
    let n = pack.vertex_count();
    let (to, from) = (motion_view(pack, t.to)?, motion_view(pack, t.from)?);
    let fps = to.fps();
    // The target's frames over the edit window, as the runtime plays them.
    let mut target = Vec::with_capacity(frames + 1);
    let mut scratch = ScratchBuffer::for_pack(pack);
    for k in 0..=frames {
        let mut out = vec![[0.0f32; 3]; n];
        to.sample(t.target_u, target_phase(&to, t, k), &mut scratch.get(), &mut out)?;
        target.push(out);
    }
    // The key frame: the source's pose where the blend starts, in the target's root frame (the
    // runtime places the target at the source's root turned by `align_yaw`).
    let mut source = vec![[0.0f32; 3]; n];
    from.sample(
        source_u(t),
        t.source_phase as f64,
        &mut ScratchBuffer::for_pack(pack).get(),
        &mut source,
    )?;
    let source: Vec<DVec3> = source
        .iter()
        .map(|&p| DVec3::from(root::rotate_y(-t.align_yaw, p).map(f64::from)))
        .collect();
    let edited = match settings.edit {
        SeamlessEdit::Replace => source,
        SeamlessEdit::Learned => learned_key(pack, &to, t, triangles, &target[0], &source)?,
    };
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
    let tolerance = settings.tolerance * diagonal(&target);
    let rows: Vec<Vec<f32>> = edited_frames
        .iter()
        .zip(&target)
        .map(|(e, o)| {
            e.iter()
                .zip(o)
                .flat_map(|(e, o)| [e[0] - o[0], e[1] - o[1], e[2] - o[2]])
                .collect()
        })
        .collect();
    let bridge = Bridge {
        fps,
        frame_count: rows.len() as u32,
        basis: 0,
        weights: Vec::new(),
    };
    Ok((
        bridge,
        BridgeFrames {
            rows,
            tolerance,
            truncation_share: crate::codec::displacements::BRIDGE_TRUNCATION_SHARE,
        },
        largest_edit,
    ))
}

/// The key frame by eq. 7: `reference` (the target's frame) deformed in the space learned from
/// the target motion's frames (relative to it) so that a spread set of vertices moves to the
/// source's positions; the rest follows as the target motion's own deformations allow.
fn learned_key(
    pack: &Pack<'_>,
    to: &MotionView<'_>,
    t: &Transition,
    triangles: &[[u32; 3]],
    reference: &[[f32; 3]],
    source: &[DVec3],
) -> Result<Vec<DVec3>> {
    let n = reference.len();
    let mut scratch = ScratchBuffer::for_pack(pack);
    let count = if to.loops() { KEY_EXAMPLES } else { KEY_EXAMPLES + 1 };
    let mut examples = Vec::with_capacity(count);
    for k in 0..count {
        let mut out = vec![[0.0f32; 3]; n];
        to.sample(t.target_u, k as f64 / KEY_EXAMPLES as f64, &mut scratch.get(), &mut out)?;
        examples.push(out);
    }
    let reference = to_dvec3(reference);
    let basis = LearnedBasis::learn(
        &reference,
        triangles,
        examples.iter().map(|f| f.as_slice()),
        DEFAULT_VARIANCE,
    )
    .map_err(|e| Error::solve(format!("learning the target's space: {e}")))?;
    let all: Vec<usize> = (0..n).collect();
    let count = ((KEY_CONSTRAINT_FRACTION * n as f64).round() as usize).max(1);
    let vertices = farthest_points(&reference, &all, count, reference[0]);
    let constraints = Constraints::new(&vertices, KEY_CONSTRAINT_WEIGHT, &[], KEY_CONSTRAINT_WEIGHT);
    let editor = LearnedEditor::new(&reference, triangles, std::sync::Arc::new(basis), &constraints)?;
    let targets: Vec<DVec3> = constraints.vertices.iter().map(|&v| source[v]).collect();
    Ok(editor.solve(&targets)?)
}

/// Bounding-box diagonal over all `frames`.
fn diagonal(frames: &[Vec<[f32; 3]>]) -> f32 {
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in frames.iter().flatten() {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f32>().sqrt()
}
