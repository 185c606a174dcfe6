//! The humanoid roles retargeting works with, and the joint names of common skeleton conventions.
//!
//! A role is a joint every humanoid has (hips, spine, chest, neck, head, and per side shoulder,
//! upper arm, forearm, hand, upper leg, lower leg, foot, toes). A skeleton is mapped to roles by
//! its joint names: automatically for the conventions below, or by an explicit map (a manifest's
//! `map = { "LeftUpLeg" = "upper_leg_l", ... }`) that overrides them. Every role is required;
//! joints without a role (fingers, twist bones, CMU's hip and lower-back joints) follow their
//! parent.

use super::RigError;

/// The roles, in a fixed order (parents before children). Their names are surfpack's own joint
/// names (the synthetic performer's).
pub const ROLES: [&str; 21] = [
    "hips",
    "spine",
    "chest",
    "neck",
    "head",
    "shoulder_l",
    "upper_arm_l",
    "lower_arm_l",
    "hand_l",
    "shoulder_r",
    "upper_arm_r",
    "lower_arm_r",
    "hand_r",
    "upper_leg_l",
    "lower_leg_l",
    "foot_l",
    "toes_l",
    "upper_leg_r",
    "lower_leg_r",
    "foot_r",
    "toes_r",
];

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

/// Role index of a role name.
pub fn role(name: &str) -> Option<usize> {
    ROLES.iter().position(|r| *r == name)
}

/// Joint naming conventions recognised automatically.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Convention {
    /// surfpack's own names ([`ROLES`]): the synthetic performer, `surfpack performer`'s rig.bvh.
    Surfpack,
    /// Bandai Namco Research motion dataset (`Hips`, `UpperLeg_L`, ...).
    BandaiNamco,
    /// CMU, MotionBuilder-friendly conversion by cgspeed (`LeftUpLeg`, `LeftArm`, ...).
    CmuMotionBuilder,
    /// CMU, 3ds Max-friendly conversion by cgspeed (`LeftHip`, `LeftShoulder` = upper arm, ...).
    Cmu3dsMax,
    /// Mixamo (`mixamorig:LeftUpLeg`, `mixamorig:Spine2`, ...; any `prefix:` is ignored).
    Mixamo,
    /// Reallusion Character Creator (`CC_Base_L_Thigh`, `CC_Base_Spine02`, ...).
    Reallusion,
}

/// Per role: (Bandai Namco, CMU MotionBuilder, CMU 3ds Max, Mixamo, Reallusion CC).
const NAMES: [[&str; 5]; 21] = [
    ["Hips", "Hips", "Hips", "Hips", "CC_Base_Hip"],
    ["Spine", "Spine", "Chest", "Spine", "CC_Base_Spine01"],
    ["Chest", "Spine1", "Chest2", "Spine2", "CC_Base_Spine02"],
    // CMU's "Neck" (MotionBuilder) sits on Spine1 itself; Neck1 is the neck bone.
    ["Neck", "Neck1", "Neck", "Neck", "CC_Base_NeckTwist01"],
    ["Head", "Head", "Head", "Head", "CC_Base_Head"],
    [
        "Shoulder_L",
        "LeftShoulder",
        "LeftCollar",
        "LeftShoulder",
        "CC_Base_L_Clavicle",
    ],
    ["UpperArm_L", "LeftArm", "LeftShoulder", "LeftArm", "CC_Base_L_Upperarm"],
    [
        "LowerArm_L",
        "LeftForeArm",
        "LeftElbow",
        "LeftForeArm",
        "CC_Base_L_Forearm",
    ],
    ["Hand_L", "LeftHand", "LeftWrist", "LeftHand", "CC_Base_L_Hand"],
    [
        "Shoulder_R",
        "RightShoulder",
        "RightCollar",
        "RightShoulder",
        "CC_Base_R_Clavicle",
    ],
    [
        "UpperArm_R",
        "RightArm",
        "RightShoulder",
        "RightArm",
        "CC_Base_R_Upperarm",
    ],
    [
        "LowerArm_R",
        "RightForeArm",
        "RightElbow",
        "RightForeArm",
        "CC_Base_R_Forearm",
    ],
    ["Hand_R", "RightHand", "RightWrist", "RightHand", "CC_Base_R_Hand"],
    ["UpperLeg_L", "LeftUpLeg", "LeftHip", "LeftUpLeg", "CC_Base_L_Thigh"],
    ["LowerLeg_L", "LeftLeg", "LeftKnee", "LeftLeg", "CC_Base_L_Calf"],
    ["Foot_L", "LeftFoot", "LeftAnkle", "LeftFoot", "CC_Base_L_Foot"],
    ["Toes_L", "LeftToeBase", "LeftToe", "LeftToeBase", "CC_Base_L_ToeBase"],
    ["UpperLeg_R", "RightUpLeg", "RightHip", "RightUpLeg", "CC_Base_R_Thigh"],
    ["LowerLeg_R", "RightLeg", "RightKnee", "RightLeg", "CC_Base_R_Calf"],
    ["Foot_R", "RightFoot", "RightAnkle", "RightFoot", "CC_Base_R_Foot"],
    [
        "Toes_R",
        "RightToeBase",
        "RightToe",
        "RightToeBase",
        "CC_Base_R_ToeBase",
    ],
];

impl Convention {
    pub const ALL: [Convention; 6] = [
        Convention::Surfpack,
        Convention::BandaiNamco,
        Convention::CmuMotionBuilder,
        Convention::Cmu3dsMax,
        Convention::Mixamo,
        Convention::Reallusion,
    ];

    /// Name of role `role` in this convention.
    pub fn joint_name(self, role: usize) -> &'static str {
        let column = match self {
            Convention::Surfpack => return ROLES[role],
            Convention::BandaiNamco => 0,
            Convention::CmuMotionBuilder => 1,
            Convention::Cmu3dsMax => 2,
            Convention::Mixamo => 3,
            Convention::Reallusion => 4,
        };
        NAMES[role][column]
    }
}

/// A joint name without its namespace (`mixamorig:Hips` -> `Hips`).
fn bare(name: &str) -> &str {
    name.rsplit(':').next().unwrap_or(name)
}

/// Which joint of a skeleton plays each role.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RoleMap {
    /// Joint index per role, in [`ROLES`] order.
    pub joints: [usize; 21],
    /// The convention the names were recognised by (`None` when the explicit map alone gave
    /// every role).
    pub convention: Option<Convention>,
}

impl RoleMap {
    /// Maps the joints called `names` to roles: first the explicit `overrides` (joint name ->
    /// role name), then the convention that recognises the most of the remaining roles. Errors
    /// name an override's unknown joint or role, or the roles no joint plays.
    pub fn new(names: &[&str], overrides: &[(String, String)]) -> Result<RoleMap, RigError> {
        let mut joints: [Option<usize>; 21] = [None; 21];
        for (joint, role_name) in overrides {
            let index = names
                .iter()
                .position(|n| n == joint)
                .ok_or_else(|| RigError::MapJoint {
                    joint: joint.clone(),
                    known: names.iter().take(40).map(|s| s.to_string()).collect(),
                })?;
            let r = role(role_name).ok_or_else(|| RigError::MapRole {
                role: role_name.clone(),
            })?;
            joints[r] = Some(index);
        }
        let find = |convention: Convention, r: usize| {
            let wanted = convention.joint_name(r);
            names
                .iter()
                .position(|n| *n == wanted)
                .or_else(|| names.iter().position(|n| bare(n) == wanted))
        };
        let unset: Vec<usize> = (0..21).filter(|&r| joints[r].is_none()).collect();
        let convention = if unset.is_empty() {
            None
        } else {
            let best = Convention::ALL
                .into_iter()
                .max_by_key(|&c| {
                    // Most roles found; ties go to the earlier convention.
                    let found = unset.iter().filter(|&&r| find(c, r).is_some()).count();
                    (found, std::cmp::Reverse(Convention::ALL.iter().position(|&x| x == c)))
                })
                .expect("conventions");
            for &r in &unset {
                joints[r] = find(best, r);
            }
            Some(best)
        };
        let missing: Vec<String> = (0..21)
            .filter(|&r| joints[r].is_none())
            .map(|r| match convention {
                Some(c) => format!("{} ({})", ROLES[r], c.joint_name(r)),
                None => ROLES[r].to_string(),
            })
            .collect();
        if !missing.is_empty() {
            return Err(RigError::Unmapped {
                convention: convention.map_or("none".into(), |c| format!("{c:?}")),
                missing,
            });
        }
        Ok(RoleMap {
            joints: joints.map(|j| j.expect("all mapped")),
            convention,
        })
    }

    /// The identity map of a skeleton whose joints are the roles in order (the performer's).
    pub fn identity() -> RoleMap {
        RoleMap {
            joints: std::array::from_fn(|r| r),
            convention: Some(Convention::Surfpack),
        }
    }

    /// The role of joint `joint`, if it has one.
    pub fn role_of(&self, joint: usize) -> Option<usize> {
        self.joints.iter().position(|&j| j == joint)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_convention_is_recognised() {
        for c in Convention::ALL {
            let mut names: Vec<String> = (0..21).map(|r| c.joint_name(r).to_string()).collect();
            if c == Convention::Mixamo {
                names.iter_mut().for_each(|n| *n = format!("mixamorig:{n}"));
            }
            names.push("Extra".into());
            let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
            let map = RoleMap::new(&refs, &[]).unwrap();
            assert_eq!(map.convention, Some(c), "{refs:?}");
            assert_eq!(map.joints, std::array::from_fn(|r| r));
        }
    }

    #[test]
    fn overrides_fill_in_and_errors_name_what_is_wrong() {
        let mut names: Vec<&str> = (0..21).map(|r| Convention::BandaiNamco.joint_name(r)).collect();
        names[UPPER_LEG_L] = "Thigh_L";
        let e = RoleMap::new(&names, &[]).unwrap_err().to_string();
        assert!(
            e.contains("BandaiNamco") && e.contains("upper_leg_l (UpperLeg_L)"),
            "{e}"
        );
        let map = RoleMap::new(&names, &[("Thigh_L".into(), "upper_leg_l".into())]).unwrap();
        assert_eq!(map.joints[UPPER_LEG_L], UPPER_LEG_L);
        let e = RoleMap::new(&names, &[("Thigh".into(), "upper_leg_l".into())])
            .unwrap_err()
            .to_string();
        assert!(e.contains("'Thigh'") && e.contains("Thigh_L"), "{e}");
        let e = RoleMap::new(&names, &[("Thigh_L".into(), "thigh".into())])
            .unwrap_err()
            .to_string();
        assert!(e.contains("'thigh'") && e.contains("upper_leg_l"), "{e}");
    }
}
