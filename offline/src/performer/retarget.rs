//! Retargeting a BVH clip onto the performer: the rig's retargeting ([`crate::rig::retarget`])
//! with the performer's skeleton as target (its joints are the humanoid roles, in order).

use super::skeleton::Skeleton;
use crate::import::bvh::Bvh;
use crate::rig::retarget::{self as rig_retarget, Retargeted};
use crate::rig::{RigError, RoleMap};

/// Retargets `bvh` onto `skeleton`, resampled to `fps` (see [`crate::rig::retarget::retarget`]).
pub fn retarget(bvh: &Bvh, skeleton: &Skeleton, fps: f64) -> Result<Retargeted, RigError> {
    rig_retarget::retarget(bvh, &[], skeleton, &RoleMap::identity(), fps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::humanoid::Convention;
    use crate::rig::RoleMap;
    use glam::DVec3;
    use std::fmt::Write as _;

    /// A BVH of the performer's own skeleton under `naming`'s joint names (offsets in
    /// centimetres, Bandai-style six channels on the root, three elsewhere), whose frames bend the
    /// left knee and turn the whole body.
    fn own_skeleton_bvh(skeleton: &Skeleton, naming: Convention) -> String {
        let mut text = String::from("HIERARCHY\n");
        fn write_joint(s: &Skeleton, naming: Convention, j: usize, depth: usize, text: &mut String) {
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
    use crate::performer::skeleton::*;

    #[test]
    fn own_skeleton_round_trips_through_every_naming() {
        let skeleton = Skeleton::humanoid();
        for naming in [
            Convention::BandaiNamco,
            Convention::CmuMotionBuilder,
            Convention::Cmu3dsMax,
            Convention::Mixamo,
            Convention::Reallusion,
        ] {
            let bvh = Bvh::parse(&own_skeleton_bvh(&skeleton, naming)).unwrap();
            let r = retarget(&bvh, &skeleton, 60.0).unwrap();
            assert_eq!(r.convention, Some(naming));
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
        let renamed = own_skeleton_bvh(&skeleton, Convention::BandaiNamco).replace("UpperLeg_L", "Thigh_L");
        let e = retarget(&Bvh::parse(&renamed).unwrap(), &skeleton, 30.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("BandaiNamco") && e.contains("upper_leg_l (UpperLeg_L)"),
            "{e}"
        );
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
                Convention::BandaiNamco,
            ),
            ("cmu-mocap-bvh/02_01.bvh", Convention::CmuMotionBuilder),
            ("cmu-mocap-bvh/131_03.bvh", Convention::Cmu3dsMax),
        ];
        for (file, naming) in cases {
            let bvh = Bvh::load(&data.join(file)).unwrap();
            let r = retarget(&bvh, &skeleton, 30.0).unwrap();
            assert_eq!(r.convention, Some(naming), "{file}");
            let names: Vec<&str> = bvh.joints.iter().map(|j| j.name.as_str()).collect();
            let map = RoleMap::new(&names, &[]).unwrap().joints;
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
