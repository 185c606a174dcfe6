//! Build time per skeleton-driven frame (paper section V-A) at about 5,000 and 8,000 vertices,
//! and where it goes: `cargo run --release -p surfpack-offline --example skeleton_speed [N...]`.
//!
//! The performer's captured walk, run, jump and idle are the learned space; the clip is a hop
//! it was never captured doing (MoCap of its own skeleton), driven with each method. For
//! `learned` the per-frame path is split into its steps: skinning, the one-ring rotations of the
//! skinned mesh, turning the space into them, and eq. 7 (forward half solves of 3l + 3 columns,
//! the capacitance, a backward half solve of 3). Each method runs on one thread and on every
//! core (frames are independent once factored), each the fastest of three runs.

use std::time::Instant;

use surfpack_offline::drive::{
    root_relative, select_constraints, CapturedSpace, ConstraintRule, Deform, PoseCorrective, SkeletonDriver,
    DEFAULT_RIDGE,
};
use surfpack_offline::edit::laplacian_edit::{ConstrainedSystem, Constraints, SystemKind};
use surfpack_offline::edit::learned_edit::{solve_in_space_with, SolveScratch};
use surfpack_offline::geometry::{laplacian, row_solve};
use surfpack_offline::import::bvh::Bvh;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::rig::retarget::retarget;

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let sizes = if sizes.is_empty() { vec![5000, 8000] } else { sizes };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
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
            // The machine's speed drifts (up to 2x within minutes): one thread and all cores
            // alternate three times, and the fastest of each is kept.
            let (mut one, mut all) = (f64::INFINITY, f64::INFINITY);
            for _ in 0..3 {
                let t = Instant::now();
                let clip = driver.clip_on("hop", samples, 30.0, 1).unwrap();
                one = one.min(ms(t) / clip.frames.len() as f64);
                let t = Instant::now();
                let clip = driver.clip_on("hop", samples, 30.0, threads).unwrap();
                all = all.min(ms(t) / clip.frames.len() as f64);
            }
            println!(
                "  {label:17} factor once {factor:8.1} ms, then {one:8.2} ms per frame on one thread, {all:8.2} ms on {threads}"
            );
        }
        // The learned method's per-frame steps, as SkeletonDriver::frame runs them.
        let cons = Constraints::new(&constraints, 10.0, &[], 10.0);
        let system = ConstrainedSystem::new(
            laplacian::laplacian(&rig.reference, &rig.triangles),
            &cons,
            SystemKind::Biharmonic,
        )
        .unwrap();
        let mut steps = [0.0f64; 4];
        // The forward half solve of 3l + 3 columns two ways, same right-hand sides, same run:
        // faer's column by column, and the row solve eq. 7 uses (geometry/row_solve.rs).
        {
            let n = rig.reference.len();
            let w = 3 * space.local.basis.len() + 3;
            let stride = w.div_ceil(row_solve::LANES) * row_solve::LANES;
            let columns: Vec<f64> = (0..n * w).map(|i| ((i * 7919) % 1000) as f64 * 1e-3).collect();
            let mut rows = vec![0.0; n * stride];
            for c in 0..w {
                for i in 0..n {
                    rows[i * stride + c] = columns[c * n + i];
                }
            }
            let (mut by_columns, mut by_rows) = (columns.clone(), rows.clone());
            let repeats = 10;
            let t = Instant::now();
            for _ in 0..repeats {
                by_columns.copy_from_slice(&columns);
                system.forward_ordered_in_place(&mut by_columns, w);
            }
            let faer = ms(t) / repeats as f64;
            let t = Instant::now();
            for _ in 0..repeats {
                by_rows.copy_from_slice(&rows);
                system.forward_ordered_rows_in_place(&mut by_rows, stride);
            }
            let row_solve = ms(t) / repeats as f64;
            let gap = (0..n * w)
                .map(|k| (by_rows[(k % n) * stride + k / n] - by_columns[k]).abs())
                .fold(0.0, f64::max);
            println!(
                "  forward half solve of {w} columns: faer {faer:.2} ms, row solve {row_solve:.2} ms ({:.2}x; largest difference {gap:.1e})",
                faer / row_solve
            );
        }
        let mut rotations = Vec::new();
        let (mut turned_buffer, mut scratch) = (None, SolveScratch::default());
        for s in samples {
            let pose = root_relative(s);
            let t = Instant::now();
            let skinned = rig.skin(&pose);
            steps[0] += ms(t);
            let t = Instant::now();
            rotations = space.local.vertex_rotations_near(&skinned, &rotations);
            steps[1] += ms(t);
            let t = Instant::now();
            let turned = turned_buffer.get_or_insert_with(|| space.local.turned_rows(&rotations));
            space.local.turn_into(&rotations, turned);
            steps[2] += ms(t);
            let targets: Vec<_> = cons.vertices.iter().map(|&v| skinned[v]).collect();
            let t = Instant::now();
            solve_in_space_with(&system, turned, &targets, &mut scratch).unwrap();
            steps[3] += ms(t);
        }
        let k = samples.len() as f64;
        println!(
            "  learned per frame, one thread: skinning {:.2} ms, ring rotations {:.2} ms, turning the space {:.2} ms, eq. 7 (3l + 3 forward half solves, the capacitance, 3 backward) {:.2} ms",
            steps[0] / k,
            steps[1] / k,
            steps[2] / k,
            steps[3] / k,
        );
    }
}
