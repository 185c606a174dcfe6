//! The performer's skeleton: a humanoid with conventional joint names, its rest pose, forward
//! kinematics. Its joints are the humanoid roles of [`crate::rig::humanoid`], in order.
//!
//! Units are metres. Y is up, the performer faces +Z, so its left is +X (the glTF convention).
//! The rest pose is an A-pose (arms 45 degrees down) so that arms and torso stay apart when the
//! body surface is meshed.

pub use crate::rig::skeleton::{aim, frame_rotation, Pose};
use crate::rig::skeleton::{JointRest, RigJoint, RigSkeleton};
use glam::{DQuat, DVec3};

/// One joint: where it sits in the rest pose and where its bone ends.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: &'static str,
    pub parent: Option<usize>,
    /// World position of the joint in the rest pose.
    pub rest: DVec3,
    /// World position of the bone's far end in the rest pose (the main child, or the tip).
    pub tail: DVec3,
}

/// A skeleton, parents before children.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    pub joints: Vec<Joint>,
}

pub const HIPS: usize = 0;
pub const SPINE: usize = 1;
pub const CHEST: usize = 2;
pub const NECK: usize = 3;
pub const HEAD: usize = 4;
pub const SHOULDER_L: usize = 5;
pub const UPPER_ARM_L: usize = 6;
pub const LOWER_ARM_L: usize = 7;
pub const HAND_L: usize = 8;
pub const SHOULDER_R: usize = 9;
pub const UPPER_ARM_R: usize = 10;
pub const LOWER_ARM_R: usize = 11;
pub const HAND_R: usize = 12;
pub const UPPER_LEG_L: usize = 13;
pub const LOWER_LEG_L: usize = 14;
pub const FOOT_L: usize = 15;
pub const TOES_L: usize = 16;
pub const UPPER_LEG_R: usize = 17;
pub const LOWER_LEG_R: usize = 18;
pub const FOOT_R: usize = 19;
pub const TOES_R: usize = 20;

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
                name: "hips",
                parent: None,
                rest: v(0.0, 0.95, 0.0),
                tail: v(0.0, 1.07, -0.01),
            },
            Joint {
                name: "spine",
                parent: Some(HIPS),
                rest: v(0.0, 1.07, -0.01),
                tail: v(0.0, 1.25, -0.01),
            },
            Joint {
                name: "chest",
                parent: Some(SPINE),
                rest: v(0.0, 1.25, -0.01),
                tail: v(0.0, 1.47, -0.03),
            },
            Joint {
                name: "neck",
                parent: Some(CHEST),
                rest: v(0.0, 1.47, -0.03),
                tail: v(0.0, 1.57, -0.01),
            },
            Joint {
                name: "head",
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
                    name,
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

    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// The skeleton as a rig's: the same joints, in the same order (so the humanoid roles map
    /// to themselves).
    pub fn to_rig(&self) -> RigSkeleton {
        RigSkeleton {
            joints: self
                .joints
                .iter()
                .map(|j| RigJoint {
                    name: j.name.to_string(),
                    parent: j.parent,
                    rest: j.rest,
                    tail: j.tail,
                })
                .collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Index of the joint called `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Rest offset of `joint` from its parent.
    pub fn rest_offset(&self, joint: usize) -> DVec3 {
        let j = &self.joints[joint];
        j.rest - j.parent.map_or(DVec3::ZERO, |p| self.joints[p].rest)
    }

    /// Unit direction of the bone in the rest pose.
    pub fn rest_direction(&self, joint: usize) -> DVec3 {
        let j = &self.joints[joint];
        (j.tail - j.rest).normalize()
    }

    pub fn rest_pose(&self) -> Pose {
        Pose {
            rotations: vec![DQuat::IDENTITY; self.len()],
            positions: self.joints.iter().map(|j| j.rest).collect(),
        }
    }

    /// Forward kinematics: world pose from the hips position and every joint's rotation relative
    /// to its parent.
    pub fn pose_from_local(&self, hips_position: DVec3, local: &[DQuat]) -> Pose {
        let mut rotations = Vec::with_capacity(self.len());
        let mut positions = Vec::with_capacity(self.len());
        for (i, joint) in self.joints.iter().enumerate() {
            match joint.parent {
                None => {
                    rotations.push(local[i].normalize());
                    positions.push(hips_position);
                }
                Some(p) => {
                    rotations.push((rotations[p] * local[i]).normalize());
                    positions.push(positions[p] + rotations[p] * self.rest_offset(i));
                }
            }
        }
        Pose { rotations, positions }
    }

    /// Local rotations (relative to the parent) of a world pose.
    pub fn local_rotations(&self, pose: &Pose) -> Vec<DQuat> {
        self.joints
            .iter()
            .enumerate()
            .map(|(i, j)| match j.parent {
                None => pose.rotations[i],
                Some(p) => (pose.rotations[p].inverse() * pose.rotations[i]).normalize(),
            })
            .collect()
    }
}

impl JointRest for Skeleton {
    fn joint_rest(&self, joint: usize) -> DVec3 {
        self.joints[joint].rest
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

    #[test]
    fn humanoid_is_consistent_and_symmetric() {
        let s = Skeleton::humanoid();
        assert_eq!(s.len(), crate::rig::humanoid::ROLES.len());
        for (i, j) in s.joints.iter().enumerate() {
            assert_eq!(s.index(j.name), Some(i));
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
