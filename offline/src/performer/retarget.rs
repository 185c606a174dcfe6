//! Retargeting a BVH clip onto the performer through the joint map.
//!
//! Skeletons differ in proportions, rest poses and joint frames (Bandai Namco bones run along
//! local X with a zero pose lying on its side; CMU's stand upright), so rotations are not copied.
//! Instead each performer bone is turned to point where the corresponding source segment points
//! in the world (joint to mapped child joint), with the least twist from its parent; hips and chest
//! take their full orientation from two directions (up the spine, across the hips or shoulders).
//! The hips are placed so that the hip joints sit where the source's are, scaled by the ratio of
//! leg lengths. This works for any rest pose and rotation order.

use super::motion::MotionSample;
use super::skeleton::{self, BvhNaming, Skeleton};
use crate::error::{Error, Result};
use crate::import::bvh::Bvh;
use glam::{DQuat, DVec3};

/// A BVH clip mapped onto the performer.
#[derive(Debug, Clone, PartialEq)]
pub struct Retargeted {
    pub samples: Vec<MotionSample>,
    pub fps: f64,
    pub naming: BvhNaming,
    /// Metres per source unit (performer leg length over source leg length).
    pub scale: f64,
}

/// Source joint index for every performer joint.
fn joint_map(bvh: &Bvh) -> Result<(BvhNaming, Vec<usize>)> {
    let names = bvh.joints.iter().map(|j| j.name.as_str());
    let Some(naming) = BvhNaming::detect(names) else {
        // Name what is missing for the convention that matches best.
        let (naming, missing) = BvhNaming::ALL
            .into_iter()
            .map(|n| {
                let missing: Vec<&str> = (0..skeleton::TOES_R + 1)
                    .map(|j| n.joint_name(j))
                    .filter(|name| bvh.joint(name).is_none())
                    .collect();
                (n, missing)
            })
            .min_by_key(|(_, m)| m.len())
            .expect("three conventions");
        return Err(Error::invalid(format!(
            "BVH joint names match no known convention; closest is {naming:?}, missing {}",
            missing.join(", ")
        )));
    };
    let map = (0..=skeleton::TOES_R)
        .map(|j| bvh.joint(naming.joint_name(j)).expect("detected"))
        .collect();
    Ok((naming, map))
}

/// Retargets `bvh` onto `skeleton`, resampled to `fps` (linear interpolation of the source joint
/// positions between its frames).
pub fn retarget(bvh: &Bvh, skeleton: &Skeleton, fps: f64) -> Result<Retargeted> {
    use skeleton::*;
    if bvh.frame_count() == 0 {
        return Err(Error::invalid("BVH clip has no frames"));
    }
    let (naming, map) = joint_map(bvh)?;
    // World positions of every source joint, plus the tip below each (first child, else end site).
    let tips: Vec<Option<usize>> = (0..bvh.joints.len())
        .map(|j| bvh.joints.iter().position(|c| c.parent == Some(j)))
        .collect();
    let positions_at = |frame: usize| -> (Vec<DVec3>, Vec<DVec3>) {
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
    let j = &skeleton.joints;
    let our_leg = j[UPPER_LEG_L].rest.distance(j[LOWER_LEG_L].rest) + j[LOWER_LEG_L].rest.distance(j[FOOT_L].rest);
    if source_leg <= 1e-9 {
        return Err(Error::invalid("BVH legs have zero length"));
    }
    let scale = our_leg / source_leg;

    let duration = (bvh.frame_count() - 1) as f64 * bvh.frame_time;
    // Frame times in files are rounded (0.0333333): allow for it when counting frames.
    let frames = (duration * fps + 1e-3).floor() as usize + 1;
    let mut samples = Vec::with_capacity(frames);
    for k in 0..frames {
        let at = k as f64 / fps / bvh.frame_time;
        let f0 = (at.floor() as usize).min(bvh.frame_count() - 1);
        let f1 = (f0 + 1).min(bvh.frame_count() - 1);
        let u = at - f0 as f64;
        let (j0, t0) = positions_at(f0);
        let (j1, t1) = positions_at(f1);
        let joint = |i: usize| j0[map[i]].lerp(j1[map[i]], u) * scale;
        let tip = |i: usize| t0[map[i]].lerp(t1[map[i]], u) * scale;
        samples.push(pose_from_source(skeleton, &joint, &tip));
    }
    Ok(Retargeted {
        samples,
        fps,
        naming,
        scale,
    })
}

/// The performer's pose from the (scaled) world positions of the mapped source joints.
fn pose_from_source(skeleton: &Skeleton, joint: &dyn Fn(usize) -> DVec3, tip: &dyn Fn(usize) -> DVec3) -> MotionSample {
    use skeleton::*;
    let rest = |i: usize| skeleton.joints[i].rest;
    let n = skeleton.len();
    let mut rot = vec![DQuat::IDENTITY; n];
    let hip_mid = (joint(UPPER_LEG_L) + joint(UPPER_LEG_R)) * 0.5;
    let rest_hip_mid = (rest(UPPER_LEG_L) + rest(UPPER_LEG_R)) * 0.5;
    rot[HIPS] = frame_rotation(
        rest(SPINE) - rest_hip_mid,
        rest(UPPER_LEG_L) - rest(UPPER_LEG_R),
        joint(SPINE) - hip_mid,
        joint(UPPER_LEG_L) - joint(UPPER_LEG_R),
    )
    .unwrap_or(DQuat::IDENTITY);
    let aim_to = |rot: &[DQuat], i: usize, target: DVec3| {
        let parent = skeleton.joints[i].parent.expect("not the hips");
        aim(rot[parent], skeleton.rest_direction(i), target - joint(i))
    };
    rot[SPINE] = aim_to(&rot, SPINE, joint(CHEST));
    rot[CHEST] = frame_rotation(
        rest(NECK) - rest(CHEST),
        rest(UPPER_ARM_L) - rest(UPPER_ARM_R),
        joint(NECK) - joint(CHEST),
        joint(UPPER_ARM_L) - joint(UPPER_ARM_R),
    )
    .unwrap_or(rot[SPINE]);
    rot[NECK] = aim_to(&rot, NECK, joint(HEAD));
    rot[HEAD] = aim_to(&rot, HEAD, tip(HEAD));
    for (chain, last) in [
        ([SHOULDER_L, UPPER_ARM_L, LOWER_ARM_L, HAND_L], HAND_L),
        ([SHOULDER_R, UPPER_ARM_R, LOWER_ARM_R, HAND_R], HAND_R),
        ([UPPER_LEG_L, LOWER_LEG_L, FOOT_L, TOES_L], TOES_L),
        ([UPPER_LEG_R, LOWER_LEG_R, FOOT_R, TOES_R], TOES_R),
    ] {
        for w in chain.windows(2) {
            rot[w[0]] = aim_to(&rot, w[0], joint(w[1]));
        }
        rot[last] = aim_to(&rot, last, tip(last));
    }
    // Place the hips so the hip joints land where the source's are; then forward kinematics.
    let hips = hip_mid - rot[HIPS] * (rest_hip_mid - rest(HIPS));
    let mut positions = vec![DVec3::ZERO; n];
    positions[HIPS] = hips;
    for i in 1..n {
        let p = skeleton.joints[i].parent.expect("not the hips");
        positions[i] = positions[p] + rot[p] * skeleton.rest_offset(i);
    }
    let heading = rot[HIPS] * DVec3::Z;
    MotionSample {
        pose: Pose {
            rotations: rot,
            positions,
        },
        root_translation: DVec3::new(hips.x, 0.0, hips.z),
        root_yaw: heading.x.atan2(heading.z),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fmt::Write as _;

    /// A BVH of the performer's own skeleton under `naming`'s joint names (offsets in
    /// centimetres, Bandai-style six channels on the root, three elsewhere), whose frames bend the
    /// left knee and turn the whole body.
    fn own_skeleton_bvh(skeleton: &Skeleton, naming: BvhNaming) -> String {
        let mut text = String::from("HIERARCHY\n");
        fn write_joint(s: &Skeleton, naming: BvhNaming, j: usize, depth: usize, text: &mut String) {
            let pad = "\t".repeat(depth);
            let kind = if j == 0 { "ROOT" } else { "JOINT" };
            let off = s.rest_offset(j) * 100.0;
            let _ = writeln!(
                text,
                "{pad}{kind} {}\n{pad}{{\n{pad}\tOFFSET {:e} {:e} {:e}",
                naming.joint_name(j),
                off.x,
                off.y,
                off.z
            );
            let channels = if j == 0 {
                "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            } else {
                "3 Zrotation Xrotation Yrotation"
            };
            let _ = writeln!(text, "{pad}\tCHANNELS {channels}");
            let children: Vec<usize> = (0..s.len()).filter(|&c| s.joints[c].parent == Some(j)).collect();
            for c in &children {
                write_joint(s, naming, *c, depth + 1, text);
            }
            if children.is_empty() {
                let t = (s.joints[j].tail - s.joints[j].rest) * 100.0;
                let _ = writeln!(
                    text,
                    "{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {} {} {}\n{pad}\t}}",
                    t.x, t.y, t.z
                );
            }
            let _ = writeln!(text, "{pad}}}");
        }
        write_joint(skeleton, naming, 0, 0, &mut text);
        let frames = 3;
        let _ = writeln!(text, "MOTION\nFrames:\t{frames}\nFrame Time:\t0.0333333");
        for f in 0..frames {
            let mut row = vec![0.0f64; 6 + 3 * (skeleton.len() - 1)];
            row[0] = 10.0 * f as f64;
            row[1] = 95.0;
            row[5] = 10.0 * f as f64; // root Y rotation (last of Z X Y)
                                      // Left knee: X rotation (second channel), bending back.
            row[6 + 3 * (LOWER_LEG_L - 1) + 1] = 15.0 * f as f64;
            let _ = writeln!(
                text,
                "{}",
                row.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" ")
            );
        }
        text
    }
    use skeleton::*;

    #[test]
    fn own_skeleton_round_trips_through_every_naming() {
        let skeleton = Skeleton::humanoid();
        for naming in BvhNaming::ALL {
            let bvh = Bvh::parse(&own_skeleton_bvh(&skeleton, naming)).unwrap();
            let r = retarget(&bvh, &skeleton, 60.0).unwrap();
            assert_eq!(r.naming, naming);
            assert!((r.scale - 0.01).abs() < 1e-9, "scale {}", r.scale);
            assert_eq!(r.samples.len(), 5, "2 source frames at 30 fps resampled to 60");
            // Every performer joint lands where the source joint is (same proportions).
            for (k, sample) in r.samples.iter().enumerate() {
                let at = k as f64 / 2.0;
                let (f0, u) = (at.floor() as usize, at.fract());
                let f1 = (f0 + 1).min(2);
                let t0 = bvh.world_transforms(f0);
                let t1 = bvh.world_transforms(f1);
                for j in 0..skeleton.len() {
                    let s = bvh.joint(naming.joint_name(j)).unwrap();
                    let source = t0[s].translation.lerp(t1[s].translation, u) * 0.01;
                    // Exact on source frames; between them positions are interpolated, not rotated.
                    let tolerance = if u == 0.0 { 1e-6 } else { 0.005 };
                    assert!(
                        sample.pose.positions[j].distance(source) < tolerance,
                        "{naming:?} frame {k} joint {}: {} vs {source}",
                        skeleton.joints[j].name,
                        sample.pose.positions[j]
                    );
                }
            }
            let last = &r.samples[4];
            assert!(
                (last.root_yaw - 20f64.to_radians()).abs() < 1e-9,
                "yaw {}",
                last.root_yaw
            );
            assert!((last.root_translation - DVec3::new(0.2, 0.0, 0.0)).length() < 1e-9);
        }
        let renamed = own_skeleton_bvh(&skeleton, BvhNaming::BandaiNamco).replace("UpperLeg_L", "Thigh_L");
        let e = retarget(&Bvh::parse(&renamed).unwrap(), &skeleton, 30.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("BandaiNamco") && e.contains("missing UpperLeg_L"), "{e}");
    }

    #[test]
    fn real_clips_retarget_when_present() {
        let Some(data) = crate::fixtures::shared_data_dir() else {
            eprintln!("note: shared/data not found, skipping real BVH retargeting");
            return;
        };
        let skeleton = Skeleton::humanoid();
        let cases = [
            (
                "bandai-namco-motion-1/dataset-1_walk_normal_001.bvh",
                BvhNaming::BandaiNamco,
            ),
            ("cmu-mocap-bvh/02_01.bvh", BvhNaming::CmuMotionBuilder),
            ("cmu-mocap-bvh/131_03.bvh", BvhNaming::Cmu3dsMax),
        ];
        for (file, naming) in cases {
            let bvh = Bvh::load(&data.join(file)).unwrap();
            let r = retarget(&bvh, &skeleton, 30.0).unwrap();
            assert_eq!(r.naming, naming, "{file}");
            let (map_naming, map) = joint_map(&bvh).unwrap();
            assert_eq!(map_naming, naming);
            // Bones point where the source segments point (limbs: within a degree).
            let mut lowest_ankle = f64::MAX;
            for (k, s) in r.samples.iter().enumerate().step_by(7) {
                let t = bvh.world_transforms(
                    ((k as f64 / 30.0) / bvh.frame_time)
                        .round()
                        .min((bvh.frame_count() - 1) as f64) as usize,
                );
                for (a, b) in [
                    (UPPER_LEG_L, LOWER_LEG_L),
                    (LOWER_LEG_R, FOOT_R),
                    (UPPER_ARM_L, LOWER_ARM_L),
                    (SPINE, CHEST),
                ] {
                    let ours = (s.pose.positions[b] - s.pose.positions[a]).normalize();
                    let theirs = (t[map[b]].translation - t[map[a]].translation).normalize();
                    let angle = ours.angle_between(theirs).to_degrees();
                    assert!(
                        angle < 1.5,
                        "{file} frame {k}: bone {} off by {angle} degrees",
                        skeleton.joints[a].name
                    );
                }
                lowest_ankle = lowest_ankle.min(s.pose.positions[FOOT_L].y.min(s.pose.positions[FOOT_R].y));
            }
            // Scaled to the performer, the feet come down to about the ground.
            assert!(
                lowest_ankle > -0.05 && lowest_ankle < 0.2,
                "{file}: lowest ankle at {lowest_ankle} m"
            );
        }
    }
}
