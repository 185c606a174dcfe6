//! Build time per skeleton-driven frame (paper section V-A) at about 5,000 and 8,000 vertices,
//! and where it goes: `cargo run --release -p surfpack-offline --example skeleton_speed [N...]`.
//!
//! The performer's captured walk, run, jump and idle are the learned space; the clip is a hop
//! it was never captured doing (MoCap of its own skeleton), driven with each method. For
//! `learned` the per-frame path is split into its steps: skinning, the one-ring rotations of the
//! skinned mesh, turning the space into them, the Woodbury terms (3l solves with the factor),
//! and the final solve.

use std::sync::Arc;
use std::time::Instant;

use surfpack_offline::drive::{
    root_relative, select_constraints, CapturedSpace, ConstraintRule, Deform, PoseCorrective, SkeletonDriver,
    DEFAULT_RIDGE,
};
use surfpack_offline::edit::laplacian_edit::{ConstrainedSystem, Constraints, SystemKind};
use surfpack_offline::edit::learned_edit::LearnedEditor;
use surfpack_offline::geometry::laplacian;
use surfpack_offline::import::bvh::Bvh;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::rig::retarget::retarget;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let sizes = if sizes.is_empty() { vec![5000, 8000] } else { sizes };
    for target in sizes {
        let started = Instant::now();
        let p = Performer::new(target).unwrap();
        let rig = p.rig().unwrap();
        let options = CaptureOptions::default();
        let library = [
            p.capture("walk", &Motion::Gait { speed: 1.4 }, &options),
            p.capture("run", &Motion::Gait { speed: 3.0 }, &options),
            p.capture("jump", &Motion::Jump { height: 0.4 }, &options),
            p.capture("idle", &Motion::Idle, &options),
        ];
        let t = Instant::now();
        let space = CapturedSpace::learn(
            &rig,
            library.iter().flat_map(|s| s.frames.iter().map(|f| f.as_slice())),
            0.95,
        )
        .unwrap();
        let learn = ms(t);
        // The pose corrective of the same captures with their skeleton poses.
        let t = Instant::now();
        let motions = [
            Motion::Gait { speed: 1.4 },
            Motion::Gait { speed: 3.0 },
            Motion::Jump { height: 0.4 },
            Motion::Idle,
        ];
        let poses: Vec<_> = motions.iter().flat_map(|m| p.capture_poses(m, options.fps)).collect();
        let corrective = PoseCorrective::learn(
            &rig,
            library
                .iter()
                .flat_map(|s| s.frames.iter().map(|f| f.as_slice()))
                .zip(poses),
            DEFAULT_RIDGE,
        )
        .unwrap();
        let learn_corrective = ms(t);
        let corrected = space.clone().with_corrective(corrective);
        let constraints = select_constraints(&rig, &ConstraintRule::default());
        let bvh = Bvh::parse(&p.motion_bvh(&Motion::Jump { height: 0.25 }, 30.0)).unwrap();
        let samples = retarget(&bvh, &[], &rig.skeleton, &rig.roles, 30.0).unwrap().samples;
        let samples = &samples[..samples.len().min(30)];
        println!(
            "{} vertices ({} requested), {} constraints, local space of {} components (learned from {} frames in {learn:.0} ms), pose corrective in {learn_corrective:.0} ms; set-up {:.1} s",
            rig.reference.len(),
            target,
            constraints.len(),
            space.local.basis.len(),
            library.iter().map(|s| s.frames.len()).sum::<usize>(),
            started.elapsed().as_secs_f64()
        );
        for (label, deform, space) in [
            ("lbs", Deform::Lbs, &space),
            ("laplacian", Deform::Laplacian, &space),
            ("learned-world", Deform::LearnedWorld, &space),
            ("learned, no poses", Deform::Learned, &space),
            ("learned-skinned", Deform::LearnedSkinned, &space),
            ("lbs-corrective", Deform::LbsCorrective, &corrected),
            ("learned, poses", Deform::Learned, &corrected),
        ] {
            let t = Instant::now();
            let driver = SkeletonDriver::new(&rig, deform, Some(space), &constraints, 10.0).unwrap();
            let factor = ms(t);
            let t = Instant::now();
            let clip = driver.clip("hop", samples, 30.0).unwrap();
            let per_frame = ms(t) / clip.frames.len() as f64;
            println!("  {label:17} factor once {factor:8.1} ms, then {per_frame:8.2} ms per frame");
        }
        // The learned method's per-frame steps, as SkeletonDriver::frame runs them.
        let cons = Constraints::new(&constraints, 10.0, &[], 10.0);
        let system = ConstrainedSystem::new(
            laplacian::laplacian(&rig.reference, &rig.triangles),
            &cons,
            SystemKind::Biharmonic,
        )
        .unwrap();
        let mut steps = [0.0f64; 6];
        for s in samples {
            let pose = root_relative(s);
            let t = Instant::now();
            let skinned = rig.skin(&pose);
            steps[0] += ms(t);
            let t = Instant::now();
            let rotations = space.local.vertex_rotations(&skinned);
            steps[1] += ms(t);
            let t = Instant::now();
            let turned = space.local.turned(&rotations);
            steps[2] += ms(t);
            let t = Instant::now();
            let copy = system.clone();
            steps[3] += ms(t);
            let t = Instant::now();
            let editor = LearnedEditor::with_system(copy, Arc::new(turned)).unwrap();
            steps[4] += ms(t);
            let targets: Vec<_> = cons.vertices.iter().map(|&v| skinned[v]).collect();
            let t = Instant::now();
            editor.solve(&targets).unwrap();
            steps[5] += ms(t);
        }
        let k = samples.len() as f64;
        println!(
            "  learned per frame: skinning {:.2} ms, ring rotations {:.2} ms, turning the space {:.2} ms, copying the factor {:.2} ms, Woodbury terms {:.2} ms, solve {:.2} ms",
            steps[0] / k,
            steps[1] / k,
            steps[2] / k,
            steps[3] / k,
            steps[4] / k,
            steps[5] / k
        );
    }
}
