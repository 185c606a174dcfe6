//! A character's skeleton: named joints with rest positions in the reference mesh's coordinates,
//! world poses, forward kinematics, and reading one from a BVH hierarchy or a glTF skin.
//!
//! Rest orientations are world-aligned (identity), as in a BVH zero pose: a pose's rotation of a
//! joint is its world rotation relative to the rest pose.

use super::RigError;
use crate::character::JointPose;
use crate::import::bvh::Bvh;
use glam::{DQuat, DVec3};

/// One joint: where it sits in the rest pose and where its bone ends.
#[derive(Debug, Clone, PartialEq)]
pub struct RigJoint {
    pub name: String,
    pub parent: Option<usize>,
    /// World position of the joint in the rest pose.
    pub rest: DVec3,
    /// World position of the bone's far end in the rest pose (the main child, an end site, or
    /// the joint itself for a bone of no length).
    pub tail: DVec3,
}

/// A skeleton, parents before children.
#[derive(Debug, Clone, PartialEq)]
pub struct RigSkeleton {
    pub joints: Vec<RigJoint>,
}

/// Anything that knows where its joints sit in the rest pose (the rig's skeleton, the
/// performer's).
pub trait JointRest {
    /// Rest position of `joint`.
    fn joint_rest(&self, joint: usize) -> DVec3;
}

impl JointRest for RigSkeleton {
    fn joint_rest(&self, joint: usize) -> DVec3 {
        self.joints[joint].rest
    }
}

/// A posed skeleton: world rotation (relative to the rest pose) and world position of every
/// joint.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    pub rotations: Vec<DQuat>,
    pub positions: Vec<DVec3>,
}

impl Pose {
    /// Where a point attached rigidly to `joint` in the rest pose goes in this pose.
    pub fn transform_point(&self, skeleton: &impl JointRest, joint: usize, rest_point: DVec3) -> DVec3 {
        self.positions[joint] + self.rotations[joint] * (rest_point - skeleton.joint_rest(joint))
    }

    /// Each joint's [`Pose::transform_point`] as an affine map of rest positions, seen from a
    /// frame that puts world point `p` at `to_frame * (p - origin)` (identity and zero: world).
    pub fn joint_poses(&self, skeleton: &impl JointRest, to_frame: DQuat, origin: DVec3) -> Vec<JointPose> {
        (0..self.rotations.len().min(self.positions.len()))
            .map(|j| {
                let rotation = to_frame * self.rotations[j];
                let t = to_frame * (self.positions[j] - origin) - rotation * skeleton.joint_rest(j);
                let [x, y, z] = [DVec3::X, DVec3::Y, DVec3::Z].map(|e| rotation * e);
                [x.x, x.y, x.z, y.x, y.y, y.z, z.x, z.y, z.z, t.x, t.y, t.z].map(|v| v as f32)
            })
            .collect()
    }
}

/// A pose with the root's place on the ground: what a motion gives at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionSample {
    pub pose: Pose,
    /// Root on the ground (y = 0) under the hips' travel.
    pub root_translation: DVec3,
    /// Heading about +Y, radians.
    pub root_yaw: f64,
}

/// `pose` in the space of a root at `translation` with heading `yaw`.
pub fn relative_to_root(pose: &Pose, translation: DVec3, yaw: f64) -> Pose {
    let to_root = DQuat::from_rotation_y(-yaw);
    Pose {
        rotations: pose.rotations.iter().map(|&q| (to_root * q).normalize()).collect(),
        positions: pose.positions.iter().map(|&p| to_root * (p - translation)).collect(),
    }
}

impl RigSkeleton {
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

    /// Unit direction of the bone in the rest pose (+Y for a bone of no length).
    pub fn rest_direction(&self, joint: usize) -> DVec3 {
        let j = &self.joints[joint];
        (j.tail - j.rest).try_normalize().unwrap_or(DVec3::Y)
    }

    pub fn rest_pose(&self) -> Pose {
        Pose {
            rotations: vec![DQuat::IDENTITY; self.len()],
            positions: self.joints.iter().map(|j| j.rest).collect(),
        }
    }

    /// Forward kinematics: world pose from the root's position and every joint's rotation
    /// relative to its parent.
    pub fn pose_from_local(&self, root_position: DVec3, local: &[DQuat]) -> Pose {
        let mut rotations: Vec<DQuat> = Vec::with_capacity(self.len());
        let mut positions: Vec<DVec3> = Vec::with_capacity(self.len());
        for (i, joint) in self.joints.iter().enumerate() {
            match joint.parent {
                None => {
                    rotations.push(local[i].normalize());
                    positions.push(root_position);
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

    /// Bone segments (rest, tail) per joint, for skinning weights.
    pub fn bones(&self) -> Vec<(DVec3, DVec3)> {
        self.joints.iter().map(|j| (j.rest, j.tail)).collect()
    }

    /// The skeleton of a BVH hierarchy in its zero pose (offsets only, no rotation), scaled by
    /// `scale` (metres per file unit). A joint's tail is its end site, or its only child, or of
    /// several children the one continuing the chain (most nearly along the joint's own offset;
    /// for the root, most nearly up).
    pub fn from_bvh(bvh: &Bvh, scale: f64) -> Result<RigSkeleton, RigError> {
        if bvh.joints.is_empty() {
            return Err(RigError::Skeleton("the BVH hierarchy has no joints".into()));
        }
        let mut rest: Vec<DVec3> = Vec::with_capacity(bvh.joints.len());
        for j in &bvh.joints {
            let offset = j.offset * scale;
            rest.push(j.parent.map_or(offset, |p| rest[p] + offset));
        }
        let joints = bvh
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let children: Vec<usize> = (0..bvh.joints.len())
                    .filter(|&c| bvh.joints[c].parent == Some(i))
                    .collect();
                let along = j.parent.and_then(|_| (j.offset).try_normalize()).unwrap_or(DVec3::Y);
                let tail = match (j.end_site, children.as_slice()) {
                    (Some(end), _) => rest[i] + end * scale,
                    (None, []) => rest[i],
                    (None, [only]) => rest[*only],
                    (None, many) => rest[chain_child(many, along, |c| bvh.joints[c].offset)],
                };
                RigJoint {
                    name: j.name.clone(),
                    parent: j.parent,
                    rest: rest[i],
                    tail,
                }
            })
            .collect();
        Ok(RigSkeleton { joints })
    }
}

/// Of a joint's several `children`, the one continuing its chain: the child whose offset from the
/// joint (`offset(c)`) points most nearly `along` (the joint's own offset from its parent, or up
/// for a root); ties to the first listed.
fn chain_child(children: &[usize], along: DVec3, offset: impl Fn(usize) -> DVec3) -> usize {
    let score = |c: usize| offset(c).try_normalize().map_or(-2.0, |d| d.dot(along));
    children
        .iter()
        .copied()
        .max_by(|&a, &b| score(a).total_cmp(&score(b)).then(b.cmp(&a)))
        .unwrap_or(children[0])
}

/// A leaf joint of a glTF skin (which has no end sites) gets a bone along its parent's, this
/// fraction of the parent's length: a bone of no length would have no direction, and retargeting
/// aims each role's bone (a hand, the head, the toes) where the source's points; half the
/// parent's length keeps the tail inside the mesh for hands and toes.
pub const GLTF_LEAF_FRACTION: f64 = 0.5;

impl RigSkeleton {
    /// The skeleton of a glTF skin ([`crate::import::gltf::load_skin`]) in its bind pose, scaled
    /// by `scale` (mesh units per file unit): each joint at its bind-pose translation, the tail
    /// at its only child, or of several children the one continuing the chain (the rule of
    /// [`RigSkeleton::from_bvh`]), and for a leaf along the parent's bone
    /// ([`GLTF_LEAF_FRACTION`]). The bind rotations do not enter: rest orientations are the
    /// identity in this model (module docs), a pose's rotation being relative to the rest pose.
    pub fn from_gltf_skin(skin: &crate::import::gltf::GltfSkin, scale: f64) -> Result<RigSkeleton, RigError> {
        if skin.joints.is_empty() {
            return Err(RigError::Skeleton(format!("skin {} has no joints", skin.index)));
        }
        let rest: Vec<DVec3> = skin.joints.iter().map(|j| j.bind.w_axis.truncate() * scale).collect();
        let joints = skin
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let children: Vec<usize> = (0..skin.joints.len())
                    .filter(|&c| skin.joints[c].parent == Some(i))
                    .collect();
                let offset = j.parent.map(|p| rest[i] - rest[p]);
                let along = offset.and_then(DVec3::try_normalize).unwrap_or(DVec3::Y);
                let tail = match children.as_slice() {
                    [] => rest[i] + offset.unwrap_or(DVec3::ZERO) * GLTF_LEAF_FRACTION,
                    [only] => rest[*only],
                    many => rest[chain_child(many, along, |c| rest[c] - rest[i])],
                };
                RigJoint {
                    name: j.name.clone(),
                    parent: j.parent,
                    rest: rest[i],
                    tail,
                }
            })
            .collect();
        Ok(RigSkeleton { joints })
    }
}

impl RigSkeleton {
    /// The skeleton as BVH text, in its own units: the hierarchy with rest offsets (the root's is
    /// its rest position, so the zero pose is the rest pose; an end site at every leaf's tail),
    /// six channels on the root and three rotations elsewhere, and one frame, the rest pose.
    /// [`RigSkeleton::from_bvh`] reads it back (tails of joints with several children are the
    /// chain-continuing child's, as there).
    pub fn to_bvh(&self) -> String {
        self.to_bvh_motion(&[self.rest_pose()], 1.0 / 30.0)
    }

    /// The skeleton as BVH text (as [`RigSkeleton::to_bvh`]) with `poses` as its frames, one
    /// every `frame_time` seconds: the root's position, every joint's rotation relative to its
    /// parent as Z, X, Y Euler angles in degrees. Reading it back and running forward
    /// kinematics gives the poses' joint positions.
    pub fn to_bvh_motion(&self, poses: &[Pose], frame_time: f64) -> String {
        use std::fmt::Write as _;
        fn joint(s: &RigSkeleton, j: usize, depth: usize, text: &mut String, order: &mut Vec<usize>) {
            order.push(j);
            let pad = "\t".repeat(depth);
            let kind = if depth == 0 { "ROOT" } else { "JOINT" };
            let offset = s.rest_offset(j); // the root's: its rest position
            let _ = writeln!(
                text,
                "{pad}{kind} {}\n{pad}{{\n{pad}\tOFFSET {:.9} {:.9} {:.9}",
                s.joints[j].name, offset.x, offset.y, offset.z
            );
            let channels = if depth == 0 {
                "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            } else {
                "3 Zrotation Xrotation Yrotation"
            };
            let _ = writeln!(text, "{pad}\tCHANNELS {channels}");
            let children: Vec<usize> = (0..s.len()).filter(|&c| s.joints[c].parent == Some(j)).collect();
            for &c in &children {
                joint(s, c, depth + 1, text, order);
            }
            if children.is_empty() {
                let t = s.joints[j].tail - s.joints[j].rest;
                let _ = writeln!(
                    text,
                    "{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {:.9} {:.9} {:.9}\n{pad}\t}}",
                    t.x, t.y, t.z
                );
            }
            let _ = writeln!(text, "{pad}}}");
        }
        let mut text = String::from("HIERARCHY\n");
        // Joints in file order (depth first), which a frame row follows.
        let mut order = Vec::with_capacity(self.len());
        if let Some(root) = (0..self.len()).find(|&j| self.joints[j].parent.is_none()) {
            joint(self, root, 0, &mut text, &mut order);
        }
        let _ = writeln!(text, "MOTION\nFrames: {}\nFrame Time: {frame_time:.9}", poses.len());
        for pose in poses {
            let mut row = Vec::with_capacity(6 + 3 * order.len());
            for (k, &j) in order.iter().enumerate() {
                if k == 0 {
                    row.extend(pose.positions[j].to_array());
                }
                let local = match self.joints[j].parent {
                    Some(p) => pose.rotations[p].inverse() * pose.rotations[j],
                    None => pose.rotations[j],
                };
                // `T * Rz * Rx * Ry`, as the channels are declared.
                let (z, x, y) = local.normalize().to_euler(glam::EulerRot::ZXY);
                row.extend([z.to_degrees(), x.to_degrees(), y.to_degrees()]);
            }
            let row: Vec<String> = row.iter().map(|v| format!("{v:.9}")).collect();
            let _ = writeln!(text, "{}", row.join(" "));
        }
        text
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bvh_zero_pose_gives_rest_positions_and_chain_tails() {
        let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 90 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n JOINT Leg\n {\n  OFFSET 10 -5 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -40 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 90 0 0 0 0 0 0 0 0 0 0\n";
        let bvh = Bvh::parse(text).unwrap();
        let s = RigSkeleton::from_bvh(&bvh, 0.01).unwrap();
        assert_eq!(s.len(), 3);
        assert!((s.joints[0].rest - DVec3::new(0.0, 0.9, 0.0)).length() < 1e-12);
        // The root's tail is the child most nearly up: the spine, not the leg.
        assert!((s.joints[0].tail - s.joints[1].rest).length() < 1e-12);
        assert!((s.joints[2].tail - DVec3::new(0.1, 0.45, 0.0)).length() < 1e-12);
        assert_eq!(s.index("Leg"), Some(2));
    }

    #[test]
    fn bvh_text_round_trips() {
        let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0.9 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 0.1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 0.05 0\n  }\n }\n JOINT Leg\n {\n  OFFSET 0.1 -0.05 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 -0.4 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 0.9 0 0 0 0 0 0 0 0 0 0\n";
        let original = RigSkeleton::from_bvh(&Bvh::parse(text).unwrap(), 1.0).unwrap();
        let bvh = Bvh::parse(&original.to_bvh()).unwrap();
        let back = RigSkeleton::from_bvh(&bvh, 1.0).unwrap();
        let frame0 = bvh.world_transforms(0);
        for (i, j) in original.joints.iter().enumerate() {
            assert_eq!(back.joints[i].name, j.name);
            assert!((frame0[i].translation - j.rest).length() < 1e-8);
            assert!((back.joints[i].rest - j.rest).length() < 1e-8);
            assert!((back.joints[i].tail - back.joints[i].rest - (j.tail - j.rest)).length() < 1e-8);
        }
    }

    #[test]
    fn bvh_motion_round_trips_joint_positions() {
        let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0.9 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Leg\n {\n  OFFSET 0.1 -0.05 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT Shin\n  {\n   OFFSET 0 -0.4 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 0 -0.4 0\n   }\n  }\n }\n JOINT Spine\n {\n  OFFSET 0 0.1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 0.05 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 0.9 0 0 0 0 0 0 0 0 0 0 0 0 0\n";
        let read = RigSkeleton::from_bvh(&Bvh::parse(text).unwrap(), 1.0).unwrap();
        // Hips, Leg, Spine, Shin: parents first but not depth first, unlike the file's order.
        let mut joints: Vec<RigJoint> = [0, 1, 3, 2].iter().map(|&i| read.joints[i].clone()).collect();
        joints[3].parent = Some(1);
        joints[2].parent = Some(0);
        let skeleton = RigSkeleton { joints };
        // World poses by forward kinematics from arbitrary local rotations.
        let pose = |t: f64| {
            let local = [
                DQuat::from_euler(glam::EulerRot::YXZ, t, 0.3 * t, -0.2),
                DQuat::from_rotation_x(-0.9 * t) * DQuat::from_rotation_z(0.4),
                DQuat::from_rotation_x(1.3 * t),
                DQuat::from_rotation_y(0.7) * DQuat::from_rotation_x(0.2 * t),
            ];
            let mut rotations: Vec<DQuat> = Vec::new();
            let mut positions: Vec<DVec3> = Vec::new();
            for (i, j) in skeleton.joints.iter().enumerate() {
                match j.parent {
                    None => {
                        rotations.push(local[i]);
                        positions.push(DVec3::new(t, 0.9, -t));
                    }
                    Some(p) => {
                        rotations.push(rotations[p] * local[i]);
                        positions.push(positions[p] + rotations[p] * skeleton.rest_offset(i));
                    }
                }
            }
            Pose { rotations, positions }
        };
        let poses: Vec<Pose> = (0..4).map(|f| pose(0.4 * f as f64)).collect();
        let bvh = Bvh::parse(&skeleton.to_bvh_motion(&poses, 0.04)).unwrap();
        assert_eq!(bvh.frame_count(), 4);
        assert!((bvh.frame_time - 0.04).abs() < 1e-9);
        for (f, expected) in poses.iter().enumerate() {
            let world = bvh.world_transforms(f);
            for (i, j) in skeleton.joints.iter().enumerate() {
                let b = bvh.joint(&j.name).unwrap();
                assert!(
                    (world[b].translation - expected.positions[i]).length() < 1e-6,
                    "frame {f} {}",
                    j.name
                );
                assert!(
                    world[b].rotation.dot(expected.rotations[i]).abs() > 1.0 - 1e-9,
                    "frame {f} {}",
                    j.name
                );
            }
        }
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
