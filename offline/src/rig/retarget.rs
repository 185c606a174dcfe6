//! Retargeting a BVH clip onto a rig's skeleton through the humanoid roles.
//!
//! Skeletons differ in proportions, rest poses and joint frames (Bandai Namco bones run along
//! local X with a zero pose lying on its side; CMU's stand upright), so rotations are not copied.
//! Instead each target bone with a role is turned to point where the corresponding source
//! segment points in the world (joint to the next role's joint), with the least twist from its
//! parent; hips and chest take their full orientation from two directions (up the spine, across
//! the hips or shoulders). Joints without a role keep their rest orientation relative to their
//! parent. The hips are placed so that the hip joints sit where the source's are, scaled by the
//! ratio of leg lengths (the root height scale); the clip is resampled to the target frame rate.
//! This works for any rest pose and rotation order.

use super::humanoid::{self, Convention, RoleMap};
use super::skeleton::{aim, frame_rotation, MotionSample, Pose, RigSkeleton};
use super::RigError;
use crate::import::bvh::Bvh;
use glam::{DQuat, DVec3};

/// World positions of every source joint and of the tip below each, at one frame.
type JointsAndTips = (Vec<DVec3>, Vec<DVec3>);

/// A BVH clip mapped onto a skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Retargeted {
    pub samples: Vec<MotionSample>,
    pub fps: f64,
    /// The convention the source's joint names were recognised by.
    pub convention: Option<Convention>,
    /// Target units per source unit (target leg length over source leg length).
    pub scale: f64,
}

/// Retargets `bvh` onto `target` (roles `target_roles`), resampled to `fps` (linear
/// interpolation of the source joint positions between its frames). `overrides` map source
/// joint names to role names ahead of the automatic conventions.
pub fn retarget(
    bvh: &Bvh,
    overrides: &[(String, String)],
    target: &RigSkeleton,
    target_roles: &RoleMap,
    fps: f64,
) -> Result<Retargeted, RigError> {
    use humanoid::*;
    if bvh.frame_count() == 0 {
        return Err(RigError::NoFrames);
    }
    if !(fps > 0.0 && fps.is_finite()) {
        return Err(RigError::FrameRate(fps));
    }
    let names: Vec<&str> = bvh.joints.iter().map(|j| j.name.as_str()).collect();
    let source_roles = RoleMap::new(&names, overrides)?;
    let map = source_roles.joints;
    // World positions of every source joint, plus the tip below each (first child, else end site).
    let tips: Vec<Option<usize>> = (0..bvh.joints.len())
        .map(|j| bvh.joints.iter().position(|c| c.parent == Some(j)))
        .collect();
    let positions_at = |frame: usize| -> JointsAndTips {
        let transforms = bvh.world_transforms(frame);
        let joints: Vec<DVec3> = transforms.iter().map(|t| t.translation).collect();
        let tip = (0..bvh.joints.len())
            .map(|j| match (bvh.end_site_position(&transforms, j), tips[j]) {
                (Some(end), _) => end,
                (None, Some(child)) => joints[child],
                (None, None) => joints[j],
            })
            .collect();
        (joints, tip)
    };
    let (first, _) = positions_at(0);
    let leg =
        |a: usize, b: usize, c: usize| first[map[a]].distance(first[map[b]]) + first[map[b]].distance(first[map[c]]);
    let source_leg = 0.5 * (leg(UPPER_LEG_L, LOWER_LEG_L, FOOT_L) + leg(UPPER_LEG_R, LOWER_LEG_R, FOOT_R));
    let t = |r: usize| target.joints[target_roles.joints[r]].rest;
    let target_leg = 0.5
        * (t(UPPER_LEG_L).distance(t(LOWER_LEG_L))
            + t(LOWER_LEG_L).distance(t(FOOT_L))
            + t(UPPER_LEG_R).distance(t(LOWER_LEG_R))
            + t(LOWER_LEG_R).distance(t(FOOT_R)));
    if source_leg <= 1e-9 || target_leg <= 1e-9 {
        return Err(RigError::Skeleton("legs of zero length: cannot scale the clip".into()));
    }
    let scale = target_leg / source_leg;

    let duration = (bvh.frame_count() - 1) as f64 * bvh.frame_time;
    // Frame times in files are rounded (0.0333333): allow for it when counting frames.
    let frames = (duration * fps + 1e-3).floor() as usize + 1;
    let mut samples = Vec::with_capacity(frames);
    let mut cached: Option<(usize, JointsAndTips, JointsAndTips)> = None;
    for k in 0..frames {
        let at = k as f64 / fps / bvh.frame_time;
        let f0 = (at.floor() as usize).min(bvh.frame_count() - 1);
        let f1 = (f0 + 1).min(bvh.frame_count() - 1);
        let u = at - f0 as f64;
        if cached.as_ref().is_none_or(|c| c.0 != f0) {
            cached = Some((f0, positions_at(f0), positions_at(f1)));
        }
        let (_, (j0, t0), (j1, t1)) = cached.as_ref().expect("cached");
        let joint = |r: usize| j0[map[r]].lerp(j1[map[r]], u) * scale;
        let tip = |r: usize| t0[map[r]].lerp(t1[map[r]], u) * scale;
        samples.push(pose_from_source(target, target_roles, &joint, &tip));
    }
    Ok(Retargeted {
        samples,
        fps,
        convention: source_roles.convention,
        scale,
    })
}

/// The target's pose from the (scaled) world positions of the source joints of each role.
fn pose_from_source(
    skeleton: &RigSkeleton,
    roles: &RoleMap,
    joint: &dyn Fn(usize) -> DVec3,
    tip: &dyn Fn(usize) -> DVec3,
) -> MotionSample {
    use humanoid::*;
    let index = roles.joints;
    let rest = |r: usize| skeleton.joints[index[r]].rest;
    let n = skeleton.len();
    let mut rot: Vec<Option<DQuat>> = vec![None; n];
    let hip_mid = (joint(UPPER_LEG_L) + joint(UPPER_LEG_R)) * 0.5;
    let rest_hip_mid = (rest(UPPER_LEG_L) + rest(UPPER_LEG_R)) * 0.5;
    let hips = frame_rotation(
        rest(SPINE) - rest_hip_mid,
        rest(UPPER_LEG_L) - rest(UPPER_LEG_R),
        joint(SPINE) - hip_mid,
        joint(UPPER_LEG_L) - joint(UPPER_LEG_R),
    )
    .unwrap_or(DQuat::IDENTITY);
    rot[index[HIPS]] = Some(hips);
    // World rotation of a joint's parent: set, or inherited up the chain (joints without a role
    // follow their parent rigidly).
    fn parent_rotation(skeleton: &RigSkeleton, rot: &[Option<DQuat>], joint: usize) -> DQuat {
        let mut j = skeleton.joints[joint].parent;
        while let Some(p) = j {
            if let Some(q) = rot[p] {
                return q;
            }
            j = skeleton.joints[p].parent;
        }
        DQuat::IDENTITY
    }
    let aim_to = |rot: &mut Vec<Option<DQuat>>, r: usize, target: DVec3| {
        let i = index[r];
        let parent = parent_rotation(skeleton, rot, i);
        // The bone's rest direction toward the joint it aims at.
        rot[i] = Some(aim(parent, skeleton.rest_direction(i), target - joint(r)));
    };
    aim_to(&mut rot, SPINE, joint(CHEST));
    let chest = frame_rotation(
        rest(NECK) - rest(CHEST),
        rest(UPPER_ARM_L) - rest(UPPER_ARM_R),
        joint(NECK) - joint(CHEST),
        joint(UPPER_ARM_L) - joint(UPPER_ARM_R),
    );
    match chest {
        Some(q) => rot[index[CHEST]] = Some(q),
        None => rot[index[CHEST]] = rot[index[SPINE]],
    }
    aim_to(&mut rot, NECK, joint(HEAD));
    aim_to(&mut rot, HEAD, tip(HEAD));
    for (chain, last) in [
        ([SHOULDER_L, UPPER_ARM_L, LOWER_ARM_L, HAND_L], HAND_L),
        ([SHOULDER_R, UPPER_ARM_R, LOWER_ARM_R, HAND_R], HAND_R),
        ([UPPER_LEG_L, LOWER_LEG_L, FOOT_L, TOES_L], TOES_L),
        ([UPPER_LEG_R, LOWER_LEG_R, FOOT_R, TOES_R], TOES_R),
    ] {
        for w in chain.windows(2) {
            aim_to(&mut rot, w[0], joint(w[1]));
        }
        aim_to(&mut rot, last, tip(last));
    }
    // Joints without a role follow their parent.
    let mut rotations = vec![DQuat::IDENTITY; n];
    for i in 0..n {
        rotations[i] = match (rot[i], skeleton.joints[i].parent) {
            (Some(q), _) => q,
            (None, Some(p)) => rotations[p],
            (None, None) => hips,
        };
    }
    // Place the hips so the hip joints land where the source's are; then forward kinematics from
    // the skeleton's root.
    let hips_position = hip_mid - hips * (rest_hip_mid - rest(HIPS));
    let mut positions = vec![DVec3::ZERO; n];
    for i in 0..n {
        positions[i] = match skeleton.joints[i].parent {
            Some(p) => positions[p] + rotations[p] * skeleton.rest_offset(i),
            None => DVec3::ZERO,
        };
    }
    // Shift so that the hips joint lands at `hips_position` (the root may sit above the hips).
    let shift = hips_position - positions[index[HIPS]];
    positions.iter_mut().for_each(|p| *p += shift);
    let heading = hips * DVec3::Z;
    MotionSample {
        pose: Pose { rotations, positions },
        root_translation: DVec3::new(hips_position.x, 0.0, hips_position.z),
        root_yaw: heading.x.atan2(heading.z),
    }
}
