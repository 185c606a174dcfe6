//! Skeleton-driven deformation of the reference mesh (paper section V-A, steps 2 to 5).
//!
//! Per frame: linear blend skinning of the reference mesh into the (root-relative) pose, then,
//! for `learned`, eq. 7 toward the skinned positions of the constraint vertices in the space
//! learned from the character's captured clips (reference = the rig's reference mesh), in
//! per-vertex local frames ([`super::local_basis`]); for `learned-world`, eq. 7 with the space as
//! the paper learns it, in world orientation; for `laplacian`, plain Laplacian editing (eq. 4
//! with rotation updates) toward the same targets. With a pose corrective in the space (learned
//! from the captures and their skeleton poses, [`super::pose_corrective`], an addition to the
//! paper), `learned` skins with it instead: its targets, its one-ring rotations and a data term
//! on every other vertex come from the corrected skinning; `lbs-corrective` is that skinning
//! alone; `lbs` stays plain skinning, the baseline. The constraint set is fixed for a clip, so the
//! sparse system is factored once ([`SkeletonDriver::new`]; for `learned-world` the Woodbury
//! terms too); per frame `learned` recomputes only its rank-l Woodbury terms (3l solves with the
//! factor), then every method costs one solve.

use std::sync::Arc;

use glam::{DMat3, DQuat, DVec3};

use super::local_basis::LocalFrameBasis;
use super::pose_corrective::PoseCorrective;
use super::skinned_frames::SkinnedFrameSolver;
use crate::character::{RootKey, Sequence};
use crate::edit::basis::{BasisError, LearnedBasis};
use crate::edit::laplacian_edit::{ConstrainedSystem, Constraints, EditError, LaplacianEditor, SystemKind};
use crate::edit::learned_edit::{solve_in_space_with, LearnedEditor, SolveScratch, SpaceRows};
use crate::geometry::laplacian;
pub use crate::rig::skeleton::relative_to_root;
use crate::rig::skeleton::{MotionSample, Pose};
use crate::rig::Rig;

/// How a skeleton-driven clip deforms the reference mesh (the manifest's `deform`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Deform {
    /// Eq. 7 in the learned space of the captured clips, in per-vertex local frames; toward the
    /// corrected skinning when the space has a pose corrective.
    #[default]
    Learned,
    /// Eq. 7 in the learned space as the paper builds it (world orientation).
    LearnedWorld,
    /// As `Learned`, with skinning's own frames (the blend of the bones' rotations) instead of
    /// each one-ring's fitted rotation: the Woodbury solves are made once per clip
    /// ([`super::skinned_frames`]).
    LearnedSkinned,
    /// Plain Laplacian editing toward the constraints (eq. 4, with rotation updates).
    Laplacian,
    /// Linear blend skinning alone (the baseline: no learning).
    Lbs,
    /// Skinning with the captured clips' pose-space corrective ([`super::pose_corrective`]), no
    /// eq. 7: what the corrective alone does.
    LbsCorrective,
}

impl Deform {
    /// Whether the method uses the captured clips' learned space.
    pub fn learns(self) -> bool {
        matches!(
            self,
            Deform::Learned | Deform::LearnedWorld | Deform::LearnedSkinned | Deform::LbsCorrective
        )
    }

    /// The manifest's name of the method.
    pub fn name(self) -> &'static str {
        match self {
            Deform::Learned => "learned",
            Deform::LearnedWorld => "learned-world",
            Deform::LearnedSkinned => "learned-skinned",
            Deform::Laplacian => "laplacian",
            Deform::Lbs => "lbs",
            Deform::LbsCorrective => "lbs-corrective",
        }
    }
}

/// Default weight of the constraint vertices (the diagonal of Wc).
pub const DEFAULT_CONSTRAINT_WEIGHT: f64 = 10.0;

/// Default weight of the corrected-skinning data term of `learned` (every vertex that is not a
/// constraint), a tenth of the constraints': chosen by leaving one captured clip out
/// (`examples/skeleton_corrective.rs`), not on the MoCap clips judged.
pub const DEFAULT_DATA_WEIGHT: f64 = 1.0;

/// The learned spaces of a character's captured clips relative to the rig's reference mesh.
#[derive(Debug, Clone)]
pub struct CapturedSpace {
    /// As eq. 5-6 build it (world orientation).
    pub world: Arc<LearnedBasis>,
    /// In per-vertex local frames.
    pub local: LocalFrameBasis,
    /// The pose-dependent shape skinning lacks, learned from the same frames and their skeleton
    /// poses (an addition to the paper); `learned` and `lbs-corrective` skin with it when present.
    pub corrective: Option<PoseCorrective>,
    /// Weight of the corrected-skinning data term on the vertices that are not constraints
    /// (with a corrective; [`DEFAULT_DATA_WEIGHT`]).
    pub data_weight: f64,
}

impl CapturedSpace {
    /// Learns both spaces from `examples` (every frame of every captured clip), keeping
    /// `variance` of each.
    pub fn learn<'e, I>(rig: &Rig, examples: I, variance: f64) -> Result<Self, BasisError>
    where
        I: IntoIterator<Item = &'e [[f32; 3]]> + Clone,
    {
        Ok(CapturedSpace {
            world: Arc::new(LearnedBasis::learn(
                &rig.reference,
                &rig.triangles,
                examples.clone(),
                variance,
            )?),
            local: LocalFrameBasis::learn(&rig.reference, &rig.triangles, examples, variance)?,
            corrective: None,
            data_weight: DEFAULT_DATA_WEIGHT,
        })
    }

    /// The space with `corrective`.
    pub fn with_corrective(self, corrective: PoseCorrective) -> Self {
        CapturedSpace {
            corrective: Some(corrective),
            ..self
        }
    }
}

enum Solver {
    Learned {
        system: ConstrainedSystem,
        local: LocalFrameBasis,
    },
    LearnedWorld(LearnedEditor),
    LearnedSkinned(Box<SkinnedFrameSolver>),
    Laplacian(Box<LaplacianEditor>),
    Lbs,
}

/// How the driver skins: plainly, or with the learned pose corrective.
enum Skinning {
    Plain,
    Corrected(Box<PoseCorrective>),
}

/// A factored skeleton-driven deformer for one rig, method and constraint set.
pub struct SkeletonDriver<'a> {
    rig: &'a Rig,
    constraints: Vec<usize>,
    solver: Solver,
    skinning: Skinning,
}

/// What one thread keeps from frame to frame of a clip ([`SkeletonDriver::frame_after`]): the
/// previous frame's one-ring rotations (Newton's start) and the learned method's buffers.
#[derive(Debug, Default)]
pub struct FrameState {
    rotations: Vec<DMat3>,
    turned: Option<SpaceRows>,
    scratch: SolveScratch,
}

impl<'a> SkeletonDriver<'a> {
    /// Factors the system once. `space` (learned relative to `rig.reference`) is needed for the
    /// learned methods only.
    pub fn new(
        rig: &'a Rig,
        deform: Deform,
        space: Option<&CapturedSpace>,
        constraint_vertices: &[usize],
        weight: f64,
    ) -> Result<Self, EditError> {
        let no_space = || EditError::Singular("learned deformation needs the captured clips' space".into());
        // With the corrective, `learned` also pulls every other vertex toward the corrected
        // skinning (a data term of weight `data_weight`, an addition to the paper): eq. 7 toward
        // the constraints alone cannot know the shape around the joints, which the corrective
        // learned from the captures does.
        let data_weight = space
            .filter(|s| deform == Deform::Learned && s.corrective.is_some())
            .map_or(0.0, |s| s.data_weight);
        let others: Vec<usize> = if data_weight > 0.0 {
            let set: std::collections::HashSet<usize> = constraint_vertices.iter().copied().collect();
            (0..rig.reference.len()).filter(|v| !set.contains(v)).collect()
        } else {
            Vec::new()
        };
        let constraints = Constraints::new(constraint_vertices, weight, &others, data_weight);
        let corrected = || -> Result<Skinning, EditError> {
            let corrective = space.ok_or_else(no_space)?.corrective.clone();
            Ok(corrective.map_or(Skinning::Plain, |c| Skinning::Corrected(Box::new(c))))
        };
        let skinning = match deform {
            Deform::Learned | Deform::LbsCorrective => corrected()?,
            _ => Skinning::Plain,
        };
        let solver = match deform {
            Deform::Lbs | Deform::LbsCorrective => Solver::Lbs,
            Deform::Laplacian => Solver::Laplacian(Box::new(LaplacianEditor::new(
                &rig.reference,
                &rig.triangles,
                &constraints,
            )?)),
            Deform::LearnedWorld => Solver::LearnedWorld(LearnedEditor::new(
                &rig.reference,
                &rig.triangles,
                space.ok_or_else(no_space)?.world.clone(),
                &constraints,
            )?),
            Deform::LearnedSkinned => Solver::LearnedSkinned(Box::new(SkinnedFrameSolver::new(
                rig,
                &space.ok_or_else(no_space)?.local,
                &constraints,
            )?)),
            Deform::Learned => Solver::Learned {
                system: ConstrainedSystem::new(
                    laplacian::laplacian(&rig.reference, &rig.triangles),
                    &constraints,
                    SystemKind::Biharmonic,
                )?,
                local: space.ok_or_else(no_space)?.local.clone(),
            },
        };
        Ok(SkeletonDriver {
            rig,
            constraints: constraints.vertices,
            solver,
            skinning,
        })
    }

    /// The constrained vertices, in the solver's order.
    pub fn constraints(&self) -> &[usize] {
        &self.constraints
    }

    /// The mesh in `pose` (same coordinates as the pose).
    pub fn frame(&self, pose: &Pose) -> Result<Vec<DVec3>, EditError> {
        self.frame_after(pose, &mut FrameState::default())
    }

    /// [`frame`](Self::frame) for the frame after the one `state` was last used for (a new
    /// state for none); leaves this frame's there. The same mesh, made faster along a clip
    /// (`learned` fits a rotation per vertex and starts from the previous one, and reuses its
    /// buffers).
    pub fn frame_after(&self, pose: &Pose, state: &mut FrameState) -> Result<Vec<DVec3>, EditError> {
        let skinned = match &self.skinning {
            Skinning::Plain => self.rig.skin(pose),
            Skinning::Corrected(c) => c.skin(self.rig, pose),
        };
        let targets: Vec<DVec3> = self.constraints.iter().map(|&v| skinned[v]).collect();
        match &self.solver {
            Solver::Lbs => Ok(skinned),
            Solver::Laplacian(editor) => editor.solve(&targets),
            Solver::LearnedWorld(editor) => editor.solve(&targets),
            Solver::LearnedSkinned(solver) => solver.solve(pose, &targets),
            Solver::Learned { system, local } => {
                // The space turned into the skinned mesh's local rotations, found by Newton from
                // the previous frame's, or for a clip's first frame (or a thread's) from each
                // vertex's heaviest bone's rotation, which is the answer where one bone skins
                // the ring alone.
                if state.rotations.len() != skinned.len() {
                    state.rotations = self.heaviest_bone_rotations(pose);
                }
                state.rotations = local.vertex_rotations_near(&skinned, &state.rotations);
                let turned = match &mut state.turned {
                    Some(turned) => {
                        local.turn_into(&state.rotations, turned);
                        turned
                    }
                    empty => empty.insert(local.turned_rows(&state.rotations)),
                };
                solve_in_space_with(system, turned, &targets, &mut state.scratch)
            }
        }
    }

    /// Per vertex, the rotation of the bone with the largest skinning weight in `pose`.
    fn heaviest_bone_rotations(&self, pose: &Pose) -> Vec<DMat3> {
        let bones: Vec<DMat3> = pose.rotations.iter().map(|&q| DMat3::from_quat(q)).collect();
        self.rig
            .weights
            .influences
            .iter()
            .map(|inf| {
                inf.iter()
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .and_then(|&(j, _)| bones.get(j as usize).copied())
                    .unwrap_or(DMat3::IDENTITY)
            })
            .collect()
    }

    /// A clip of `samples` at `fps`: each frame deformed in its root's space (the pose moved by
    /// the inverse of its root translation and heading), with the roots as root motion.
    ///
    /// Frames are independent once the system is factored, so they are made on every core
    /// (contiguous runs of frames per thread; the result does not depend on the thread count).
    pub fn clip(&self, name: &str, samples: &[MotionSample], fps: f64) -> Result<Sequence, EditError> {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        self.clip_on(name, samples, fps, threads)
    }

    /// [`clip`](Self::clip) on at most `threads` threads.
    pub fn clip_on(
        &self,
        name: &str,
        samples: &[MotionSample],
        fps: f64,
        threads: usize,
    ) -> Result<Sequence, EditError> {
        let run = |part: &[MotionSample]| -> Result<Vec<Vec<[f32; 3]>>, EditError> {
            let mut state = FrameState::default();
            part.iter()
                .map(|s| {
                    let positions = self.frame_after(&root_relative(s), &mut state)?;
                    Ok(positions.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]).collect())
                })
                .collect()
        };
        let threads = threads.clamp(1, samples.len().max(1));
        let frames: Vec<Vec<[f32; 3]>> = if threads == 1 {
            run(samples)?
        } else {
            let chunk = samples.len().div_ceil(threads);
            let parts: Vec<Result<Vec<Vec<[f32; 3]>>, EditError>> = std::thread::scope(|scope| {
                let handles: Vec<_> = samples
                    .chunks(chunk)
                    .map(|part| scope.spawn(move || run(part)))
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
                    .collect()
            });
            let mut frames = Vec::with_capacity(samples.len());
            for part in parts {
                frames.extend(part?);
            }
            frames
        };
        // Plain skinning is what the rig's joints give exactly: the clip keeps them, so a pack
        // can store it as its joints ([`crate::codec::skin`]).
        let joints = matches!((&self.solver, &self.skinning), (Solver::Lbs, Skinning::Plain)).then(|| {
            let poses = samples.iter().map(root_relative);
            poses
                .map(|p| p.joint_poses(&self.rig.skeleton, DQuat::IDENTITY, DVec3::ZERO))
                .collect()
        });
        let root_motion = samples
            .iter()
            .map(|s| RootKey {
                translation: [
                    s.root_translation.x as f32,
                    s.root_translation.y as f32,
                    s.root_translation.z as f32,
                ],
                yaw: s.root_yaw as f32,
            })
            .collect();
        Ok(Sequence {
            joints,
            name: name.to_string(),
            fps: fps as f32,
            looping: false,
            frames,
            root_motion: Some(root_motion),
        })
    }
}

/// The sample's pose in its root's space (what a clip stores).
pub fn root_relative(sample: &MotionSample) -> Pose {
    relative_to_root(&sample.pose, sample.root_translation, sample.root_yaw)
}
