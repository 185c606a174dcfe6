//! The rig from a glTF skin against the rig from a BVH (docs/SKELETON.md, "A glTF skin as the
//! rig"): the performer's `rig.glb` (its skeleton, its own weights) and `rig.bvh` with bone-heat
//! weights, each driving the four MoCap clips of the measured table with `lbs`,
//! `lbs-corrective` and `learned` (space and pose corrective of the four captures with their
//! poses, learned per rig). Needs ../shared/data.
//! `cargo run -p surfpack-offline --example skeleton_gltf_rig`.

use surfpack_offline::drive::{
    root_relative, select_constraints, CapturedSpace, ConstraintRule, Deform, PoseCorrective, SkeletonDriver,
    DEFAULT_CONSTRAINT_WEIGHT, DEFAULT_RIDGE,
};
use surfpack_offline::import::bvh::Bvh;
use surfpack_offline::import::gltf::load_skin;
use surfpack_offline::performer::evaluate::driven_errors;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::rig::gltf_weights::weights_by_position;
use surfpack_offline::rig::retarget::retarget;
use surfpack_offline::rig::{Rig, RigSkeleton};

fn main() {
    let Some(data) = surfpack_offline::fixtures::shared_data_dir() else {
        eprintln!("needs ../shared/data");
        return;
    };
    let p = Performer::new(2000).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("rig.glb");
    std::fs::write(&glb, p.rig_glb().unwrap()).unwrap();
    let skin = load_skin(&glb, None).unwrap();
    let weights = weights_by_position(&p.mesh.positions, &skin.positions, &skin.influences).unwrap();
    let gltf_rig = Rig::with_weights(
        p.mesh.positions.clone(),
        p.mesh.triangles.clone(),
        RigSkeleton::from_gltf_skin(&skin, 1.0).unwrap(),
        &[],
        weights,
    )
    .unwrap();
    let rigs = [
        ("rig.glb, skin weights", gltf_rig),
        ("rig.bvh, bone-heat", p.rig().unwrap()),
    ];
    let options = CaptureOptions::default();
    let motions = [
        ("walk", Motion::Gait { speed: 1.4 }),
        ("run", Motion::Gait { speed: 3.0 }),
        ("jump", Motion::Jump { height: 0.4 }),
        ("idle", Motion::Idle),
    ];
    let library: Vec<_> = motions
        .iter()
        .map(|(name, m)| (p.capture(name, m, &options), p.capture_poses(m, options.fps)))
        .collect();
    let body: Vec<usize> = (0..p.vertex_count())
        .filter(|&v| p.secondary.garment[v] < 0.5)
        .collect();
    let all: Vec<usize> = (0..p.vertex_count()).collect();
    println!("| clip | rig | method | body RMS | body max | all RMS | knee/elbow volume loss |");
    println!("|---|---|---|---:|---:|---:|---:|");
    for file in [
        "cmu-mocap-bvh/02_01.bvh",
        "bandai-namco-motion-1/dataset-1_walk-left_normal_001.bvh",
        "bandai-namco-motion-1/dataset-1_kick_normal_001.bvh",
        "cmu-mocap-bvh/131_03.bvh",
    ] {
        let bvh = Bvh::load(&data.join(file)).unwrap();
        let truth = p.capture_bvh("truth", &bvh, &options).unwrap();
        for (rig_label, rig) in &rigs {
            let space = CapturedSpace::learn(
                rig,
                library.iter().flat_map(|(s, _)| s.frames.iter().map(|f| f.as_slice())),
                0.95,
            )
            .unwrap()
            .with_corrective(
                PoseCorrective::learn(
                    rig,
                    library
                        .iter()
                        .flat_map(|(s, poses)| s.frames.iter().map(|f| f.as_slice()).zip(poses.iter().cloned())),
                    DEFAULT_RIDGE,
                )
                .unwrap(),
            );
            let constraints = select_constraints(rig, &ConstraintRule::default());
            let retargeted = retarget(&bvh, &[], &rig.skeleton, &rig.roles, 30.0).unwrap();
            let poses: Vec<_> = retargeted.samples.iter().map(root_relative).collect();
            for (label, deform) in [
                ("lbs", Deform::Lbs),
                ("lbs-corrective", Deform::LbsCorrective),
                ("learned", Deform::Learned),
            ] {
                let driver =
                    SkeletonDriver::new(rig, deform, Some(&space), &constraints, DEFAULT_CONSTRAINT_WEIGHT).unwrap();
                let clip = driver.clip("driven", &retargeted.samples, 30.0).unwrap();
                let b = driven_errors(&p, &truth, &clip, &poses, &body);
                let a = driven_errors(&p, &truth, &clip, &poses, &all);
                println!(
                    "| {file} | {rig_label} | {label} | {:.3} | {:.2} | {:.3} | {:.1}% |",
                    100.0 * b.rms,
                    100.0 * b.max,
                    100.0 * a.rms,
                    100.0 * a.volume_loss
                );
            }
        }
    }
}
