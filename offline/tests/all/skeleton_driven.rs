//! Skeleton-driven animation with the learned space (paper section V-A) on the synthetic
//! performer: a MoCap clip the performer was never captured doing, driven through its rig by
//! linear blend skinning, plain Laplacian editing and learned Laplacian editing (eq. 7), each
//! measured against the performer's own ground truth of that clip.

use std::sync::OnceLock;
use surfpack_offline::drive::{root_relative, CapturedSpace, Deform, SkeletonDriver, DEFAULT_CONSTRAINT_WEIGHT};
use surfpack_offline::drive::{select_constraints, ConstraintRule};
use surfpack_offline::import::bvh::Bvh;
use surfpack_offline::performer::evaluate::driven_errors;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::rig::retarget::retarget;

fn performer() -> &'static Performer {
    static P: OnceLock<Performer> = OnceLock::new();
    P.get_or_init(|| Performer::new(2000).unwrap())
}

/// The captured library: walk, run, jump, idle, each with its skeleton poses.
fn captures(p: &Performer) -> Vec<(surfpack_offline::Sequence, Vec<surfpack_offline::rig::Pose>)> {
    let options = CaptureOptions::default();
    [
        ("walk", Motion::Gait { speed: 1.4 }),
        ("run", Motion::Gait { speed: 3.0 }),
        ("jump", Motion::Jump { height: 0.4 }),
        ("idle", Motion::Idle),
    ]
    .iter()
    .map(|(name, m)| (p.capture(name, m, &options), p.capture_poses(m, options.fps)))
    .collect()
}

/// Errors of one method on one clip: over the body (coat tail excluded) and over all vertices.
struct Row {
    body: surfpack_offline::performer::evaluate::DrivenErrors,
    all: surfpack_offline::performer::evaluate::DrivenErrors,
}

#[test]
fn learned_deformation_on_clips_never_captured() {
    let Some(data) = surfpack_offline::fixtures::shared_data_dir() else {
        eprintln!("note: shared/data not found, skipping skeleton-driven clips from real MoCap");
        return;
    };
    let p = performer();
    let rig = p.rig().unwrap();
    let library = captures(p);
    let space = CapturedSpace::learn(
        &rig,
        library.iter().flat_map(|(s, _)| s.frames.iter().map(|f| f.as_slice())),
        0.95,
    )
    .unwrap();
    // With the pose corrective of the captures (an addition to the paper).
    let corrected = space.clone().with_corrective(
        surfpack_offline::drive::PoseCorrective::learn(
            &rig,
            library
                .iter()
                .flat_map(|(s, poses)| s.frames.iter().map(|f| f.as_slice()).zip(poses.iter().cloned())),
            surfpack_offline::drive::DEFAULT_RIDGE,
        )
        .unwrap(),
    );
    let constraints = select_constraints(&rig, &ConstraintRule::default());
    eprintln!(
        "{} vertices, local basis of {} components, world basis of {}, {} constraints",
        rig.reference.len(),
        space.local.basis.len(),
        space.world.len(),
        constraints.len()
    );
    assert!(
        constraints.len() > rig.reference.len() / 10,
        "{} constraints",
        constraints.len()
    );
    let all: Vec<usize> = (0..p.vertex_count()).collect();
    let body: Vec<usize> = (0..p.vertex_count())
        .filter(|&v| p.secondary.garment[v] < 0.5)
        .collect();
    let methods = [
        ("lbs", Deform::Lbs, &space),
        ("laplacian", Deform::Laplacian, &space),
        ("learned-world", Deform::LearnedWorld, &space),
        ("learned (old)", Deform::Learned, &space),
        ("learned-skinned", Deform::LearnedSkinned, &space),
        ("lbs-corrective", Deform::LbsCorrective, &corrected),
        ("learned (new)", Deform::Learned, &corrected),
    ];
    // Two walks (near the captured gaits), a kick and a hop (far from them); two conventions.
    for (file, far_from_captures) in [
        ("cmu-mocap-bvh/02_01.bvh", false),
        ("bandai-namco-motion-1/dataset-1_walk-left_normal_001.bvh", false),
        ("bandai-namco-motion-1/dataset-1_kick_normal_001.bvh", true),
        ("cmu-mocap-bvh/131_03.bvh", true),
    ] {
        let bvh = Bvh::load(&data.join(file)).unwrap();
        let truth = p.capture_bvh("truth", &bvh, &CaptureOptions::default()).unwrap();
        let retargeted = retarget(&bvh, &[], &rig.skeleton, &rig.roles, 30.0).unwrap();
        let poses: Vec<_> = retargeted.samples.iter().map(root_relative).collect();
        let mut rows = Vec::new();
        for (label, deform, space) in methods {
            let started = std::time::Instant::now();
            let driver =
                SkeletonDriver::new(&rig, deform, Some(space), &constraints, DEFAULT_CONSTRAINT_WEIGHT).unwrap();
            let factored = started.elapsed();
            let clip = driver.clip("driven", &retargeted.samples, 30.0).unwrap();
            assert_eq!(clip.frames.len(), truth.frames.len(), "{file}");
            let per_frame = (started.elapsed() - factored) / clip.frames.len() as u32;
            let row = Row {
                body: driven_errors(p, &truth, &clip, &poses, &body),
                all: driven_errors(p, &truth, &clip, &poses, &all),
            };
            eprintln!(
                "{file} {label:15}: body RMS {:.3}% max {:.2}% | all RMS {:.3}% max {:.2}% of the diagonal | knee/elbow volume loss {:.1}% ({} bent) | factor {:?}, {:?}/frame",
                100.0 * row.body.rms,
                100.0 * row.body.max,
                100.0 * row.all.rms,
                100.0 * row.all.max,
                100.0 * row.all.volume_loss,
                row.all.bent_samples,
                factored,
                per_frame
            );
            rows.push(row);
        }
        let [lbs, laplacian, world, learned, new] = [&rows[0], &rows[1], &rows[2], &rows[3], &rows[6]];
        // With the pose corrective, learned is the lowest of all (measured at 2,036 vertices:
        // body RMS 0.32% to 0.56% against skinning's 0.56% to 1.44%), its largest error too,
        // and it loses less volume at the knees and elbows than skinning (0.8% to 13.2% against
        // 14.5% to 27.8%).
        for (other, row) in rows.iter().enumerate().filter(|(i, _)| *i != 6) {
            assert!(new.body.rms < row.body.rms, "{file}: against method {other}");
        }
        assert!(new.body.max < lbs.body.max, "{file}");
        assert!(new.all.volume_loss < 0.7 * lbs.all.volume_loss, "{file}");
        // Without it, learned editing in local frames beats plain Laplacian editing and the
        // world-oriented learned space everywhere (measured at 2,036 vertices: body RMS 0.73% to 1.27% against
        // 1.33% to 1.77% and 1.32% to 2.11%).
        assert!(learned.body.rms < 0.9 * laplacian.body.rms, "{file}");
        assert!(learned.body.rms < 0.9 * world.body.rms, "{file}");
        if far_from_captures {
            // Far from the captured motions it also beats skinning's worst error (11.4% vs 15.3%,
            // 10.1% vs 12.0%) and does not lose to its RMS.
            assert!(learned.body.max < 0.9 * lbs.body.max, "{file}");
            assert!(learned.body.rms < 1.02 * lbs.body.rms, "{file}");
        }
    }
}

#[test]
fn a_rig_that_does_not_fit_and_bad_clips_are_refused_by_name() {
    use surfpack_offline::rig::{Rig, RigSkeleton};
    let p = performer();
    let bvh = Bvh::parse(&p.rig_bvh()).unwrap();
    let skeleton = RigSkeleton::from_bvh(&bvh, 1.0).unwrap();
    let rig = |s: RigSkeleton, map: &[(String, String)]| {
        Rig::new(p.mesh.positions.clone(), p.mesh.triangles.clone(), s, map).map(|_| ())
    };
    rig(skeleton.clone(), &[]).unwrap();
    // Centimetres for metres.
    let e = rig(RigSkeleton::from_bvh(&bvh, 100.0).unwrap(), &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("97.43 times the mesh's height"), "{e}");
    // Placed beside the mesh.
    let mut beside = skeleton.clone();
    for j in &mut beside.joints {
        j.rest.x += 1.0;
        j.tail.x += 1.0;
    }
    let e = rig(beside, &[]).unwrap_err().to_string();
    assert!(
        e.contains("21 of the skeleton's 21 joints lie outside") && e.contains("hips"),
        "{e}"
    );
    // A map naming a joint the skeleton lacks, and one naming an unknown role.
    let e = rig(skeleton.clone(), &[("LeftUpLeg".into(), "upper_leg_l".into())])
        .unwrap_err()
        .to_string();
    assert!(e.contains("'LeftUpLeg'") && e.contains("upper_leg_l"), "{e}");
    let e = rig(skeleton.clone(), &[("hips".into(), "pelvis".into())])
        .unwrap_err()
        .to_string();
    assert!(e.contains("role 'pelvis'"), "{e}");
    // A clip whose joints match no convention, and one without frames.
    let built = Rig::new(p.mesh.positions.clone(), p.mesh.triangles.clone(), skeleton, &[]).unwrap();
    let renamed = Bvh::parse(&p.rig_bvh().replace("upper_leg_l", "thigh_left")).unwrap();
    let e = retarget(&renamed, &[], &built.skeleton, &built.roles, 30.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("upper_leg_l") && e.contains("Surfpack"), "{e}");
    let map = [("thigh_left".to_string(), "upper_leg_l".to_string())];
    assert!(retarget(&renamed, &map, &built.skeleton, &built.roles, 30.0).is_ok());
    let empty = Bvh::parse(
        &p.rig_bvh()
            .replace("Frames: 1", "Frames: 0")
            .lines()
            .take_while(|l| !l.starts_with("Frame Time"))
            .chain(["Frame Time: 0.0333333"])
            .collect::<Vec<_>>()
            .join("\n"),
    )
    .unwrap();
    let e = retarget(&empty, &[], &built.skeleton, &built.roles, 30.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no frames"), "{e}");
    // A truncated file names itself.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.bvh");
    let text = p.rig_bvh();
    let cut = text[..text.len() / 2].rfind('\n').unwrap() + 1;
    std::fs::write(&path, &text[..cut]).unwrap();
    let e = format!("{:#}", Bvh::load(&path).unwrap_err());
    assert!(e.contains("cut.bvh") && e.contains("unexpected end of file"), "{e}");
}

/// The pose-space corrective (an addition to the paper, `drive/pose_corrective.rs`) learned from
/// the performer's walk, jump and idle with their skeleton poses, judged on its run, which it was
/// never learned from (faster, with deeper knee and elbow bends), driven from the run as a BVH
/// clip: `learned` (eq. 7 toward the corrected skinning) beats plain skinning, the old `learned`
/// and keeps the knees and elbows fuller than skinning. Needs no ../shared data.
#[test]
fn corrected_learned_beats_skinning_on_a_held_out_clip() {
    use surfpack_offline::drive::{PoseCorrective, DEFAULT_RIDGE};
    let p = performer();
    let rig = p.rig().unwrap();
    let options = CaptureOptions::default();
    let learned_from = [
        ("walk", Motion::Gait { speed: 1.4 }),
        ("jump", Motion::Jump { height: 0.4 }),
        ("idle", Motion::Idle),
    ];
    let library: Vec<_> = learned_from
        .iter()
        .map(|(name, m)| (p.capture(name, m, &options), p.capture_poses(m, options.fps)))
        .collect();
    let old = CapturedSpace::learn(
        &rig,
        library.iter().flat_map(|(s, _)| s.frames.iter().map(|f| f.as_slice())),
        0.95,
    )
    .unwrap();
    let corrective = PoseCorrective::learn(
        &rig,
        library
            .iter()
            .flat_map(|(s, poses)| s.frames.iter().map(|f| f.as_slice()).zip(poses.iter().cloned())),
        DEFAULT_RIDGE,
    )
    .unwrap();
    assert_eq!(
        corrective.example_count,
        library.iter().map(|(s, _)| s.frames.len()).sum::<usize>()
    );
    let new = old.clone().with_corrective(corrective);
    let run = Bvh::parse(&p.motion_bvh(&Motion::Gait { speed: 3.0 }, 30.0)).unwrap();
    let truth = p.capture_bvh("truth", &run, &options).unwrap();
    let samples = retarget(&run, &[], &rig.skeleton, &rig.roles, 30.0).unwrap().samples;
    let poses: Vec<_> = samples.iter().map(root_relative).collect();
    let constraints = select_constraints(&rig, &ConstraintRule::default());
    let all: Vec<usize> = (0..p.vertex_count()).collect();
    let body: Vec<usize> = (0..p.vertex_count())
        .filter(|&v| p.secondary.garment[v] < 0.5)
        .collect();
    let measure = |label: &str, deform: Deform, space: &CapturedSpace| {
        let driver = SkeletonDriver::new(&rig, deform, Some(space), &constraints, DEFAULT_CONSTRAINT_WEIGHT).unwrap();
        let clip = driver.clip("driven", &samples, 30.0).unwrap();
        let row = Row {
            body: driven_errors(p, &truth, &clip, &poses, &body),
            all: driven_errors(p, &truth, &clip, &poses, &all),
        };
        eprintln!(
            "held-out run {label:14}: body RMS {:.3}% max {:.2}% | all RMS {:.3}% | knee/elbow volume loss {:.1}% ({} bent)",
            100.0 * row.body.rms,
            100.0 * row.body.max,
            100.0 * row.all.rms,
            100.0 * row.all.volume_loss,
            row.all.bent_samples
        );
        row
    };
    let lbs = measure("lbs", Deform::Lbs, &old);
    let learned_old = measure("learned (old)", Deform::Learned, &old);
    let corrected = measure("lbs-corrective", Deform::LbsCorrective, &new);
    let learned = measure("learned (new)", Deform::Learned, &new);
    assert!(lbs.all.bent_samples > 10, "the run bends knees and elbows");
    assert!(learned.body.rms < 0.7 * lbs.body.rms, "body RMS");
    assert!(
        learned.body.rms < learned_old.body.rms,
        "body RMS against the old learned"
    );
    assert!(learned.body.max < lbs.body.max, "body max");
    assert!(learned.all.volume_loss < 0.7 * lbs.all.volume_loss, "knee/elbow volume");
    assert!(corrected.body.rms < lbs.body.rms, "the corrective alone");

    // Frames made on several threads (each run of frames starting its rotation fits afresh) are
    // the frames made on one, frame after frame: the solve is exact, not iterated from the last.
    let driver = SkeletonDriver::new(
        &rig,
        Deform::Learned,
        Some(&new),
        &constraints,
        DEFAULT_CONSTRAINT_WEIGHT,
    )
    .unwrap();
    let part = &samples[..samples.len().min(12)];
    let one = driver.clip_on("driven", part, 30.0, 1).unwrap();
    let three = driver.clip_on("driven", part, 30.0, 3).unwrap();
    let single = driver.frame(&root_relative(&part[7])).unwrap();
    let mut gap = 0.0f32;
    for (a, b) in one.frames.iter().flatten().zip(three.frames.iter().flatten()) {
        gap = gap.max((0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f32::max));
    }
    for (a, b) in one.frames[7].iter().zip(&single) {
        gap = gap.max((0..3).map(|c| (a[c] as f64 - b[c]).abs() as f32).fold(0.0, f32::max));
    }
    assert_eq!(one.frames.len(), three.frames.len());
    assert!(gap < 1e-5, "frames differ by {gap} m between one and three threads");
}

/// The corrective on made-up captures whose only shape beyond skinning is known: frames that
/// are plain skinning teach it nothing, and a bulge at the left knee that grows with the knee's
/// bend (linear in `R - I`, as the corrective models it) is learned from the walk and the run and
/// given back on the jump's poses, never learned from. Bad input is an error, not a panic.
#[test]
fn the_corrective_learns_what_skinning_lacks_and_nothing_else() {
    use surfpack_offline::drive::{PoseCorrective, DEFAULT_RIDGE};
    let p = performer();
    let rig = p.rig().unwrap();
    let poses = |m: Motion| p.capture_poses(&m, 30.0);
    let learned_from: Vec<_> = [poses(Motion::Gait { speed: 1.4 }), poses(Motion::Gait { speed: 3.0 })].concat();
    let judged = poses(Motion::Jump { height: 0.4 });
    let f32s = |x: Vec<glam::DVec3>| -> Vec<[f32; 3]> { x.iter().map(|v| v.as_vec3().to_array()).collect() };
    let learn = |frames: &[Vec<[f32; 3]>]| {
        PoseCorrective::learn(
            &rig,
            frames.iter().map(|f| f.as_slice()).zip(learned_from.iter().cloned()),
            DEFAULT_RIDGE,
        )
    };
    // Plain skinning: no correction anywhere.
    let skinned: Vec<_> = learned_from.iter().map(|q| f32s(rig.skin(q))).collect();
    let nothing = learn(&skinned).unwrap();
    for pose in &judged {
        let largest = nothing
            .offsets(&rig, pose)
            .iter()
            .map(|d| d.length())
            .fold(0.0, f64::max);
        assert!(largest < 1e-5, "{largest}");
    }
    // A bulge of 5 cm per unit of -trace(R_knee - I) (1 at 60 degrees of bend) around the knee.
    let knee = rig.skeleton.index("lower_leg_l").unwrap();
    let thigh = rig.skeleton.index("upper_leg_l").unwrap();
    let centre = rig.skeleton.joints[knee].rest;
    let near: Vec<usize> = (0..rig.reference.len())
        .filter(|&v| rig.weights.weight(v, knee) > 0.2 && rig.weights.weight(v, thigh) > 0.2)
        .collect();
    assert!(near.len() > 20, "{} vertices around the knee", near.len());
    let bulged = |pose: &surfpack_offline::rig::Pose| {
        let local = rig.skeleton.local_rotations(pose)[knee];
        let bend = 3.0
            - glam::DMat3::from_quat(local)
                .to_cols_array()
                .iter()
                .step_by(4)
                .sum::<f64>();
        let mut rest = rig.reference.clone();
        for &v in &near {
            rest[v] += (rig.reference[v] - centre).normalize() * 0.05 * bend;
        }
        rig.weights.skin(&rig.skeleton, &rest, pose)
    };
    let frames: Vec<_> = learned_from.iter().map(|q| f32s(bulged(q))).collect();
    let corrective = learn(&frames).unwrap();
    let (mut worst, mut largest) = (0.0f64, 0.0f64);
    for pose in &judged {
        let truth = bulged(pose);
        let plain = rig.skin(pose);
        let ours = corrective.skin(&rig, pose);
        for &v in &near {
            worst = worst.max(ours[v].distance(truth[v]));
            largest = largest.max(plain[v].distance(truth[v]));
        }
    }
    eprintln!("knee bulge on the jump: skinning misses by up to {largest:.4} m, the corrective by {worst:.4} m");
    assert!(largest > 0.02, "the jump bends the knee: {largest}");
    assert!(worst < 0.1 * largest, "{worst} against {largest}");
    // Bad input.
    let short = vec![[0.0f32; 3]; 10];
    let e = PoseCorrective::learn(&rig, [(short.as_slice(), judged[0].clone())], DEFAULT_RIDGE).unwrap_err();
    assert!(e.to_string().contains("has 10 vertices"), "{e}");
    let none: [(&[[f32; 3]], surfpack_offline::rig::Pose); 0] = [];
    assert!(PoseCorrective::learn(&rig, none, DEFAULT_RIDGE).is_err());
    assert!(
        learn(&frames).is_ok()
            && PoseCorrective::learn(&rig, [(frames[0].as_slice(), learned_from[0].clone())], 0.0).is_err()
    );
}
