//! The pose-space corrective (docs/SKELETON.md, "Pose-space corrective"): its ridge weight chosen
//! on the captured clips alone (each left out in turn and predicted from the others), then every
//! method measured out of sample on the four MoCap clips of the table (needs ../shared/data).
//! `cargo run -p surfpack-offline --example skeleton_corrective`.

use surfpack_offline::drive::{
    fit_pose, root_relative, select_constraints, CapturedSpace, ConstraintRule, Deform, PoseCorrective, SkeletonDriver,
};
use surfpack_offline::import::bvh::Bvh;
use surfpack_offline::performer::evaluate::driven_errors;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::rig::retarget::retarget;
use surfpack_offline::rig::Pose;

fn main() {
    let p = Performer::new(2000).unwrap();
    let rig = p.rig().unwrap();
    let options = CaptureOptions::default();
    let motions = [
        ("walk", Motion::Gait { speed: 1.4 }),
        ("run", Motion::Gait { speed: 3.0 }),
        ("jump", Motion::Jump { height: 0.4 }),
        ("idle", Motion::Idle),
    ];
    let library: Vec<_> = motions
        .iter()
        .map(|(name, m)| {
            let seq = p.capture(name, m, &options);
            let poses = p.capture_poses(m, options.fps);
            assert_eq!(seq.frames.len(), poses.len());
            (seq, poses)
        })
        .collect();
    let fitted: Vec<Vec<Pose>> = library
        .iter()
        .map(|(s, _)| s.frames.iter().map(|f| fit_pose(&rig, f)).collect())
        .collect();
    // How far the poses fitted to the surfaces are from the known ones (world rotations).
    let mut line = "fitted poses, mean rotation error per joint (degrees):".to_string();
    for (j, joint) in rig.skeleton.joints.iter().enumerate() {
        let (mut sum, mut count) = (0.0, 0);
        for ((_, poses), fitted) in library.iter().zip(&fitted) {
            for (a, b) in poses.iter().zip(fitted) {
                sum += a.rotations[j].angle_between(b.rotations[j]).to_degrees();
                count += 1;
            }
        }
        line += &format!(" {} {:.1}", joint.name, sum / count as f64);
    }
    println!("{line}");
    let body: Vec<usize> = (0..p.vertex_count())
        .filter(|&v| p.secondary.garment[v] < 0.5)
        .collect();
    let all: Vec<usize> = (0..p.vertex_count()).collect();
    let examples = |skip: Option<usize>, fit: bool| {
        library
            .iter()
            .zip(&fitted)
            .enumerate()
            .filter(move |(c, _)| Some(*c) != skip)
            .flat_map(move |(_, ((s, poses), fitted))| {
                let poses = if fit { fitted } else { poses };
                s.frames.iter().map(|f| f.as_slice()).zip(poses.iter().cloned())
            })
    };
    // Ridge by leaving one captured clip out (the MoCap clips are not looked at here).
    println!("leave one captured clip out: body RMS (% of the diagonal) of corrected skinning of the left-out clip, its true poses");
    for ridge in [f64::NAN, 1e-3, 1e-2, 1e-1, 1.0] {
        for fit in [false, true] {
            if ridge.is_nan() && fit {
                continue;
            }
            let mut line = if ridge.is_nan() {
                "plain lbs           :".to_string()
            } else {
                format!("ridge {ridge:<6} {}:", if fit { "fitted" } else { "known " })
            };
            for (c, (seq, poses)) in library.iter().enumerate() {
                let corrective =
                    (!ridge.is_nan()).then(|| PoseCorrective::learn(&rig, examples(Some(c), fit), ridge).unwrap());
                let frames: Vec<Vec<[f32; 3]>> = poses
                    .iter()
                    .map(|pose| {
                        let x = match &corrective {
                            Some(k) => k.skin(&rig, pose),
                            None => rig.skin(pose),
                        };
                        x.iter().map(|v| [v.x as f32, v.y as f32, v.z as f32]).collect()
                    })
                    .collect();
                let driven = surfpack_offline::Sequence { frames, ..seq.clone() };
                let e = driven_errors(&p, seq, &driven, poses, &body);
                let v = driven_errors(&p, seq, &driven, poses, &all);
                line += &format!(
                    " {} {:.3}% / {:.1}% |",
                    motions[c].0,
                    100.0 * e.rms,
                    100.0 * v.volume_loss
                );
            }
            println!("{line}");
        }
    }
    // The data weight of `learned` the same way: space and corrective learned from three
    // captured clips, the fourth driven by its known poses.
    let constraints = select_constraints(&rig, &ConstraintRule::default());
    let ridge: f64 = std::env::var("RIDGE")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(surfpack_offline::drive::DEFAULT_RIDGE);
    println!("leave one captured clip out, ridge {ridge}: body RMS / knee-elbow volume loss of the left-out clip");
    let held_out: Vec<CapturedSpace> = (0..library.len())
        .map(|c| {
            let frames = library
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != c)
                .flat_map(|(_, (s, _))| s.frames.iter().map(|f| f.as_slice()));
            CapturedSpace::learn(&rig, frames, 0.95)
                .unwrap()
                .with_corrective(PoseCorrective::learn(&rig, examples(Some(c), false), ridge).unwrap())
        })
        .collect();
    for (label, deform, data_weight) in [
        ("lbs", Deform::Lbs, 0.0),
        ("lbs-corrective", Deform::LbsCorrective, 0.0),
        ("learned, data 0", Deform::Learned, 0.0),
        ("learned, data 0.1", Deform::Learned, 0.1),
        ("learned, data 1", Deform::Learned, 1.0),
        ("learned, data 10", Deform::Learned, 10.0),
    ] {
        let mut line = format!("{label:18}:");
        for (c, (seq, poses)) in library.iter().enumerate() {
            let space = CapturedSpace {
                data_weight,
                ..held_out[c].clone()
            };
            let driver = SkeletonDriver::new(&rig, deform, Some(&space), &constraints, 10.0).unwrap();
            let frames = poses
                .iter()
                .map(|pose| {
                    let x = driver.frame(pose).unwrap();
                    x.iter().map(|v| [v.x as f32, v.y as f32, v.z as f32]).collect()
                })
                .collect();
            let driven = surfpack_offline::Sequence { frames, ..seq.clone() };
            let e = driven_errors(&p, seq, &driven, poses, &body);
            let v = driven_errors(&p, seq, &driven, poses, &all);
            line += &format!(
                " {} {:.3}% / {:.1}% |",
                motions[c].0,
                100.0 * e.rms,
                100.0 * v.volume_loss
            );
        }
        println!("{line}");
    }
    let Some(data) = surfpack_offline::fixtures::shared_data_dir() else {
        eprintln!("shared/data not found: no MoCap table");
        return;
    };
    let frames = || library.iter().flat_map(|(s, _)| s.frames.iter().map(|f| f.as_slice()));
    let old = CapturedSpace::learn(&rig, frames(), 0.95).unwrap();
    let known = old
        .clone()
        .with_corrective(PoseCorrective::learn(&rig, examples(None, false), ridge).unwrap());
    let fit = old
        .clone()
        .with_corrective(PoseCorrective::learn(&rig, examples(None, true), ridge).unwrap());
    let configs: [(&str, Deform, &CapturedSpace); 6] = [
        ("lbs", Deform::Lbs, &old),
        ("laplacian", Deform::Laplacian, &old),
        ("learned (old)", Deform::Learned, &old),
        ("lbs-corrective", Deform::LbsCorrective, &known),
        ("learned (new)", Deform::Learned, &known),
        ("lbs-corrective fitted", Deform::LbsCorrective, &fit),
    ];
    println!("MoCap clips never captured, ridge {ridge}: body RMS / body max / all RMS / all max (% of the diagonal) / knee-elbow volume loss");
    for file in [
        "cmu-mocap-bvh/02_01.bvh",
        "bandai-namco-motion-1/dataset-1_walk-left_normal_001.bvh",
        "bandai-namco-motion-1/dataset-1_kick_normal_001.bvh",
        "cmu-mocap-bvh/131_03.bvh",
    ] {
        let bvh = Bvh::load(&data.join(file)).unwrap();
        let truth = p.capture_bvh("truth", &bvh, &options).unwrap();
        let samples = retarget(&bvh, &[], &rig.skeleton, &rig.roles, 30.0).unwrap().samples;
        let poses: Vec<_> = samples.iter().map(root_relative).collect();
        for (label, deform, space) in configs {
            let driver = SkeletonDriver::new(&rig, deform, Some(space), &constraints, 10.0).unwrap();
            let clip = driver.clip("driven", &samples, 30.0).unwrap();
            let b = driven_errors(&p, &truth, &clip, &poses, &body);
            let a = driven_errors(&p, &truth, &clip, &poses, &all);
            println!(
                "{file} {label:22}: {:.3} / {:.2} / {:.3} / {:.2} / {:.1}%",
                100.0 * b.rms,
                100.0 * b.max,
                100.0 * a.rms,
                100.0 * a.max,
                100.0 * a.volume_loss
            );
        }
    }
}
