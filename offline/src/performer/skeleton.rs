//! The performer's skeleton: a humanoid with conventional joint names, its rest pose, forward
//! kinematics. Its joints are the humanoid roles of [`crate::rig::humanoid`], in order.
//!
//! Units are metres. Y is up, the performer faces +Z, so its left is +X (the glTF convention).
//! The rest pose is an A-pose (arms 45 degrees down) so that arms and torso stay apart when the
//! body surface is meshed.

pub use crate::rig::humanoid::{
    CHEST, FOOT_L, FOOT_R, HAND_L, HAND_R, HEAD, HIPS, LOWER_ARM_L, LOWER_ARM_R, LOWER_LEG_L, LOWER_LEG_R, NECK,
    SHOULDER_L, SHOULDER_R, SPINE, TOES_L, TOES_R, UPPER_ARM_L, UPPER_ARM_R, UPPER_LEG_L, UPPER_LEG_R,
};
pub use crate::rig::skeleton::{aim, frame_rotation, Pose};
/// The performer's skeleton is a rig skeleton ([`crate::rig::skeleton`]) whose joints are the
/// humanoid roles, in order.
pub use crate::rig::skeleton::{RigJoint as Joint, RigSkeleton as Skeleton};
use glam::DVec3;

/// Mirror partner of each joint (left <-> right; centre joints map to themselves).
pub fn mirror(joint: usize) -> usize {
    match joint {
        SHOULDER_L..=HAND_L => joint + 4,
        SHOULDER_R..=HAND_R => joint - 4,
        UPPER_LEG_L..=TOES_L => joint + 4,
        UPPER_LEG_R..=TOES_R => joint - 4,
        _ => joint,
    }
}

impl Skeleton {
    /// The performer: about 1.75 m tall, hips at 0.95 m.
    pub fn humanoid() -> Skeleton {
        let v = DVec3::new;
        let arm = v(1.0, -1.0, 0.0).normalize(); // 45 degrees down and out
        let shoulder = v(0.18, 1.42, -0.03);
        let elbow = shoulder + arm * 0.29;
        let wrist = elbow + arm * 0.25;
        let hand_tip = wrist + arm * 0.17;
        let left: [(&'static str, usize, DVec3, DVec3); 8] = [
            ("shoulder_l", CHEST, v(0.03, 1.43, -0.03), shoulder),
            ("upper_arm_l", SHOULDER_L, shoulder, elbow),
            ("lower_arm_l", UPPER_ARM_L, elbow, wrist),
            ("hand_l", LOWER_ARM_L, wrist, hand_tip),
            ("upper_leg_l", HIPS, v(0.1, 0.91, 0.0), v(0.1, 0.5, 0.01)),
            ("lower_leg_l", UPPER_LEG_L, v(0.1, 0.5, 0.01), v(0.1, 0.08, -0.02)),
            ("foot_l", LOWER_LEG_L, v(0.1, 0.08, -0.02), v(0.1, 0.03, 0.12)),
            ("toes_l", FOOT_L, v(0.1, 0.03, 0.12), v(0.1, 0.025, 0.19)),
        ];
        let mut joints = vec![
            Joint {
                name: "hips".into(),
                parent: None,
                rest: v(0.0, 0.95, 0.0),
                tail: v(0.0, 1.07, -0.01),
            },
            Joint {
                name: "spine".into(),
                parent: Some(HIPS),
                rest: v(0.0, 1.07, -0.01),
                tail: v(0.0, 1.25, -0.01),
            },
            Joint {
                name: "chest".into(),
                parent: Some(SPINE),
                rest: v(0.0, 1.25, -0.01),
                tail: v(0.0, 1.47, -0.03),
            },
            Joint {
                name: "neck".into(),
                parent: Some(CHEST),
                rest: v(0.0, 1.47, -0.03),
                tail: v(0.0, 1.57, -0.01),
            },
            Joint {
                name: "head".into(),
                parent: Some(NECK),
                rest: v(0.0, 1.57, -0.01),
                tail: v(0.0, 1.75, 0.0),
            },
        ];
        let flip = |p: DVec3| v(-p.x, p.y, p.z);
        let push = |joints: &mut Vec<Joint>, range: std::ops::Range<usize>, right: bool| {
            for &(name, parent, rest, tail) in &left[range] {
                let (name, parent, rest, tail) = if right {
                    (
                        name.strip_suffix("_l").map(right_name).unwrap_or(name),
                        mirror(parent),
                        flip(rest),
                        flip(tail),
                    )
                } else {
                    (name, parent, rest, tail)
                };
                joints.push(Joint {
                    name: name.to_string(),
                    parent: Some(parent),
                    rest,
                    tail,
                });
            }
        };
        push(&mut joints, 0..4, false);
        push(&mut joints, 0..4, true);
        push(&mut joints, 4..8, false);
        push(&mut joints, 4..8, true);
        Skeleton { joints }
    }
}

fn right_name(stem: &str) -> &'static str {
    match stem {
        "shoulder" => "shoulder_r",
        "upper_arm" => "upper_arm_r",
        "lower_arm" => "lower_arm_r",
        "hand" => "hand_r",
        "upper_leg" => "upper_leg_r",
        "lower_leg" => "lower_leg_r",
        "foot" => "foot_r",
        "toes" => "toes_r",
        _ => unreachable!("no right-hand name for {stem}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;

    #[test]
    fn humanoid_is_consistent_and_symmetric() {
        let s = Skeleton::humanoid();
        assert_eq!(s.len(), crate::rig::humanoid::ROLES.len());
        for (i, j) in s.joints.iter().enumerate() {
            assert_eq!(s.index(&j.name), Some(i));
            assert_eq!(
                crate::rig::humanoid::ROLES[i],
                j.name,
                "the joints are the humanoid roles"
            );
            if let Some(p) = j.parent {
                assert!(p < i, "{} before its parent", j.name);
            }
            let m = &s.joints[mirror(i)];
            assert!(
                (m.rest - DVec3::new(-j.rest.x, j.rest.y, j.rest.z)).length() < 1e-12,
                "{}",
                j.name
            );
            assert_eq!(mirror(mirror(i)), i);
        }
        assert_eq!(s.joints[UPPER_ARM_R].name, "upper_arm_r");
        assert_eq!(s.joints[TOES_R].parent, Some(FOOT_R));
        // Forward kinematics with identity rotations is the rest pose.
        let pose = s.pose_from_local(s.joints[HIPS].rest, &vec![DQuat::IDENTITY; s.len()]);
        for (p, j) in pose.positions.iter().zip(&s.joints) {
            assert!((*p - j.rest).length() < 1e-12);
        }
    }
}
