//! The performer as ground truth for skeleton-driven animation (paper section V-A): its rig (the
//! rest mesh, its skeleton as BVH, bone-heat weights) and measures of a driven clip against the
//! performer's own capture of the same MoCap clip.

use super::pose_shape::{joint_region, region_volume};
use super::skeleton;
use super::Performer;
use crate::character::Sequence;
use crate::import::bvh::Bvh;
use crate::rig::{Rig, RigError, RigSkeleton};
use glam::{DQuat, DVec3};

impl Performer {
    /// The performer's skeleton as a BVH file in the rest mesh's coordinates (metres), rest pose
    /// as frame 0: what `surfpack performer` writes as `rig.bvh`.
    pub fn rig_bvh(&self) -> String {
        self.skeleton.to_bvh()
    }

    /// The performer's rest mesh skinned to its skeleton with its own skinning weights (the
    /// coat tail's blend to the hips included), as a `.glb` with no animation: what `surfpack
    /// performer` writes as `rig.glb`, for `skeleton = { gltf = ... }` and `weights = "gltf"`.
    /// Each joint's frame is turned so that its bone points along its local +Y (as Blender
    /// exports bones), so the inverse bind matrices carry rotation as well as translation.
    pub fn rig_glb(&self) -> crate::error::Result<Vec<u8>> {
        use crate::export::glb::{skinned_rest_glb, SkinnedJoint, SkinnedRest};
        let joints: Vec<SkinnedJoint> = (0..self.skeleton.len())
            .map(|j| {
                let joint = &self.skeleton.joints[j];
                SkinnedJoint {
                    name: joint.name.clone(),
                    parent: joint.parent,
                    rotation: DQuat::from_rotation_arc(DVec3::Y, self.skeleton.rest_direction(j)),
                    translation: joint.rest,
                }
            })
            .collect();
        let positions: Vec<[f32; 3]> = self.mesh.positions.iter().map(|p| p.as_vec3().to_array()).collect();
        skinned_rest_glb(&SkinnedRest {
            name: "performer",
            positions: &positions,
            triangles: &self.mesh.triangles,
            joints: &joints,
            influences: &self.weights.influences,
        })
    }

    /// One capture of `motion` (see [`Performer::capture`]) as MoCap of the performer's
    /// skeleton: a BVH clip of the skeleton of [`rig_bvh`](Self::rig_bvh), at `fps`, world
    /// space. Retargeted onto the performer it gives back the motion's poses.
    pub fn motion_bvh(&self, motion: &super::Motion, fps: f64) -> String {
        let frames = motion.frame_count(&self.skeleton, fps);
        let poses: Vec<crate::rig::Pose> = (0..frames)
            .map(|f| motion.sample(&self.skeleton, fps, f as f64 / fps).pose)
            .collect();
        self.skeleton.to_bvh_motion(&poses, 1.0 / fps)
    }

    /// The skeleton poses of the frames [`Performer::capture`] gives for `motion` at `fps`, each
    /// relative to its frame's root as the captured frames are: what a capture studio's skeleton
    /// tracking would record alongside the surfaces.
    pub fn capture_poses(&self, motion: &super::Motion, fps: f64) -> Vec<crate::rig::Pose> {
        (0..motion.frame_count(&self.skeleton, fps))
            .map(|f| {
                let s = motion.sample(&self.skeleton, fps, f as f64 / fps);
                crate::rig::skeleton::relative_to_root(&s.pose, s.root_translation, s.root_yaw)
            })
            .collect()
    }

    /// A rig of the rest mesh from [`rig_bvh`](Self::rig_bvh), as a user would make it: read
    /// back from the BVH text, bone-heat weights on the rest mesh (knowing nothing of the coat
    /// tail, the pose-dependent shape or the dynamics).
    pub fn rig(&self) -> Result<Rig, RigError> {
        let bvh = Bvh::parse(&self.rig_bvh()).map_err(|e| RigError::Skeleton(format!("{e:#}")))?;
        let skeleton = RigSkeleton::from_bvh(&bvh, 1.0)?;
        Rig::new(self.mesh.positions.clone(), self.mesh.triangles.clone(), skeleton, &[])
    }
}

/// Errors of a driven clip against the ground truth, in units of the ground truth's bounding-box
/// diagonal (of its first frame).
#[derive(Debug, Clone, PartialEq)]
pub struct DrivenErrors {
    /// Mean over frames of the per-frame RMS vertex error.
    pub rms: f64,
    /// Largest per-frame RMS.
    pub worst_rms: f64,
    /// Largest vertex error of any frame.
    pub max: f64,
    /// Mean volume lost around the knees and elbows, relative to the ground truth's (0 = none,
    /// positive = less volume), over the frames where the joint is bent by 45 degrees or more.
    pub volume_loss: f64,
    /// Bent-joint samples the volume loss averages.
    pub bent_samples: usize,
}

/// Compares a driven clip with the performer's ground truth of the same clip, frame by frame
/// (both root-relative, same frame count), over the vertices `vertices` (e.g. all, or the body
/// without the coat tail). `ground_truth_poses` gives the joint positions of each frame
/// (root-relative) and bend angles for the volume measure.
pub fn driven_errors(
    performer: &Performer,
    ground_truth: &Sequence,
    driven: &Sequence,
    ground_truth_poses: &[crate::rig::Pose],
    vertices: &[usize],
) -> DrivenErrors {
    let to_d = |p: [f32; 3]| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let (lo, hi) = ground_truth.frames[0]
        .iter()
        .fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &p| {
            (lo.min(to_d(p)), hi.max(to_d(p)))
        });
    let diagonal = (hi - lo).length();
    let frames = ground_truth.frames.len().min(driven.frames.len());
    let (mut rms_sum, mut worst_rms, mut max) = (0.0, 0.0f64, 0.0f64);
    for f in 0..frames {
        let mut sum = 0.0;
        for &v in vertices {
            let d = to_d(ground_truth.frames[f][v]).distance(to_d(driven.frames[f][v]));
            sum += d * d;
            max = max.max(d);
        }
        let rms = (sum / vertices.len().max(1) as f64).sqrt();
        rms_sum += rms;
        worst_rms = worst_rms.max(rms);
    }
    use skeleton::*;
    let triangles = performer.triangles();
    let rest = &performer.mesh.positions;
    let mut loss_sum = 0.0;
    let mut bent_samples = 0;
    for (joint, radius) in [
        (LOWER_LEG_L, 0.11),
        (LOWER_LEG_R, 0.11),
        (LOWER_ARM_L, 0.08),
        (LOWER_ARM_R, 0.08),
    ] {
        let region = joint_region(rest, triangles, performer.skeleton.joints[joint].rest, radius);
        let parent = performer.skeleton.joints[joint].parent.expect("limb joint");
        for (f, pose) in ground_truth_poses.iter().enumerate().take(frames) {
            let dir = |j: usize, q: DQuat| q * performer.skeleton.rest_direction(j);
            let bend = dir(parent, pose.rotations[parent]).angle_between(dir(joint, pose.rotations[joint]));
            if bend < 45f64.to_radians() {
                continue;
            }
            let centre = pose.positions[joint];
            let positions = |s: &Sequence| s.frames[f].iter().map(|&p| to_d(p)).collect::<Vec<_>>();
            let truth = region_volume(&positions(ground_truth), triangles, &region, centre);
            let ours = region_volume(&positions(driven), triangles, &region, centre);
            loss_sum += 1.0 - ours / truth;
            bent_samples += 1;
        }
    }
    DrivenErrors {
        rms: rms_sum / frames.max(1) as f64 / diagonal,
        worst_rms: worst_rms / diagonal,
        max: max / diagonal,
        volume_loss: if bent_samples > 0 {
            loss_sum / bent_samples as f64
        } else {
            0.0
        },
        bent_samples,
    }
}
