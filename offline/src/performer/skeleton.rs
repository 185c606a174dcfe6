//! The performer's skeleton: a humanoid with conventional joint names, its rest pose, forward
//! kinematics, and the map from its joints to the joint names of BVH files (Bandai Namco, and the
//! two CMU conversions).
//!
//! Units are metres. Y is up, the performer faces +Z, so its left is +X (the glTF convention).
//! The rest pose is an A-pose (arms 45 degrees down) so that arms and torso stay apart when the
//! body surface is meshed.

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

/// A posed skeleton: world rotation and position of every joint. The rest pose has identity
/// rotations (rest orientations are world-aligned).
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    pub rotations: Vec<DQuat>,
    pub positions: Vec<DVec3>,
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

impl Pose {
    /// Where a point attached rigidly to `joint` in the rest pose goes in this pose.
    pub fn transform_point(&self, skeleton: &Skeleton, joint: usize, rest_point: DVec3) -> DVec3 {
        self.positions[joint] + self.rotations[joint] * (rest_point - skeleton.joints[joint].rest)
    }
}

/// World rotation of a bone whose rest direction is `rest_dir`, turned so that it points along
/// `target_dir`, with the least twist relative to its parent's world rotation.
pub fn aim(parent_rotation: DQuat, rest_dir: DVec3, target_dir: DVec3) -> DQuat {
    let from = parent_rotation * rest_dir;
    match target_dir.try_normalize() {
        Some(to) => (DQuat::from_rotation_arc(from.normalize(), to) * parent_rotation).normalize(),
        None => parent_rotation,
    }
}

/// World rotation that maps the rest frame (`rest_up`, `rest_side`) onto (`up`, `side`): `up` is
/// matched exactly, `side` as closely as possible. `None` when a pair is degenerate (zero or
/// parallel vectors).
pub fn frame_rotation(rest_up: DVec3, rest_side: DVec3, up: DVec3, side: DVec3) -> Option<DQuat> {
    let basis = |u: DVec3, s: DVec3| {
        let u = u.try_normalize()?;
        let f = s.cross(u).try_normalize()?; // forward = side x up
        let s = u.cross(f);
        Some(glam::DMat3::from_cols(s, u, f))
    };
    let rest = basis(rest_up, rest_side)?;
    let posed = basis(up, side)?;
    Some(DQuat::from_mat3(&(posed * rest.transpose())).normalize())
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

/// Joint naming conventions of BVH files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BvhNaming {
    /// Bandai Namco Research motion dataset (`Hips`, `UpperLeg_L`, ...).
    BandaiNamco,
    /// CMU, MotionBuilder-friendly conversion (`LeftUpLeg`, `LeftArm`, ...).
    CmuMotionBuilder,
    /// CMU, 3ds Max-friendly conversion (`LeftHip`, `LeftShoulder` = upper arm, ...).
    Cmu3dsMax,
}

/// For each performer joint (by index), its name in each convention:
/// (Bandai Namco, CMU MotionBuilder, CMU 3ds Max).
const JOINT_MAP: [(&str, &str, &str); 21] = [
    ("Hips", "Hips", "Hips"),
    ("Spine", "Spine", "Chest"),
    ("Chest", "Spine1", "Chest2"),
    ("Neck", "Neck1", "Neck"), // CMU's "Neck" (MotionBuilder) sits on Spine1 itself
    ("Head", "Head", "Head"),
    ("Shoulder_L", "LeftShoulder", "LeftCollar"),
    ("UpperArm_L", "LeftArm", "LeftShoulder"),
    ("LowerArm_L", "LeftForeArm", "LeftElbow"),
    ("Hand_L", "LeftHand", "LeftWrist"),
    ("Shoulder_R", "RightShoulder", "RightCollar"),
    ("UpperArm_R", "RightArm", "RightShoulder"),
    ("LowerArm_R", "RightForeArm", "RightElbow"),
    ("Hand_R", "RightHand", "RightWrist"),
    ("UpperLeg_L", "LeftUpLeg", "LeftHip"),
    ("LowerLeg_L", "LeftLeg", "LeftKnee"),
    ("Foot_L", "LeftFoot", "LeftAnkle"),
    ("Toes_L", "LeftToeBase", "LeftToe"),
    ("UpperLeg_R", "RightUpLeg", "RightHip"),
    ("LowerLeg_R", "RightLeg", "RightKnee"),
    ("Foot_R", "RightFoot", "RightAnkle"),
    ("Toes_R", "RightToeBase", "RightToe"),
];

impl BvhNaming {
    pub const ALL: [BvhNaming; 3] = [
        BvhNaming::BandaiNamco,
        BvhNaming::CmuMotionBuilder,
        BvhNaming::Cmu3dsMax,
    ];

    /// Name of performer joint `joint` in this convention.
    pub fn joint_name(self, joint: usize) -> &'static str {
        let (bandai, cmu_mb, cmu_max) = JOINT_MAP[joint];
        match self {
            BvhNaming::BandaiNamco => bandai,
            BvhNaming::CmuMotionBuilder => cmu_mb,
            BvhNaming::Cmu3dsMax => cmu_max,
        }
    }

    /// The convention whose names all occur in `names`, if any.
    pub fn detect<'a>(names: impl Iterator<Item = &'a str> + Clone) -> Option<BvhNaming> {
        BvhNaming::ALL
            .into_iter()
            .find(|n| (0..JOINT_MAP.len()).all(|j| names.clone().any(|name| name == n.joint_name(j))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn humanoid_is_consistent_and_symmetric() {
        let s = Skeleton::humanoid();
        assert_eq!(s.len(), JOINT_MAP.len());
        for (i, j) in s.joints.iter().enumerate() {
            assert_eq!(s.index(j.name), Some(i));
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

    #[test]
    fn naming_is_detected() {
        for naming in BvhNaming::ALL {
            let names: Vec<&str> = (0..21).map(|j| naming.joint_name(j)).chain(["Extra"]).collect();
            assert_eq!(BvhNaming::detect(names.iter().copied()), Some(naming));
        }
        assert_eq!(BvhNaming::detect(["Hips", "Spine"].into_iter()), None);
    }

    #[test]
    fn aim_and_frame_rotation() {
        let q = aim(DQuat::IDENTITY, DVec3::Y, DVec3::new(0.0, 0.0, 2.0));
        assert!((q * DVec3::Y - DVec3::Z).length() < 1e-12);
        let q = frame_rotation(DVec3::Y, DVec3::X, DVec3::Y, DVec3::new(0.0, 0.1, -1.0)).unwrap();
        assert!((q * DVec3::Y - DVec3::Y).length() < 1e-12);
        assert!((q * DVec3::X - DVec3::NEG_Z).length() < 1e-12);
        assert_eq!(frame_rotation(DVec3::Y, DVec3::X, DVec3::ZERO, DVec3::X), None);
    }
}
