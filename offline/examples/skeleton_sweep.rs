//! Why `learned` is where it is (docs/SKELETON.md): its settings varied one at a time on the four
//! MoCap clips of the measured table (needs ../shared/data), errors out of sample against the
//! performer's ground truth. `cargo run --release -p surfpack-offline --example skeleton_sweep`.

use surfpack_offline::drive::{
    root_relative, select_constraints, CapturedSpace, ConstraintRule, Deform, SkeletonDriver,
};
use surfpack_offline::import::bvh::Bvh;
use surfpack_offline::performer::evaluate::driven_errors;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::rig::retarget::retarget;

fn main() {
    let Some(data) = surfpack_offline::fixtures::shared_data_dir() else {
        eprintln!("shared/data not found");
        return;
    };
    let p = Performer::new(2000).unwrap();
    let rig = p.rig().unwrap();
    let options = CaptureOptions::default();
    let library = [
        p.capture("walk", &Motion::Gait { speed: 1.4 }, &options),
        p.capture("run", &Motion::Gait { speed: 3.0 }, &options),
        p.capture("jump", &Motion::Jump { height: 0.4 }, &options),
        p.capture("idle", &Motion::Idle, &options),
    ];
    let frames = || library.iter().flat_map(|s| s.frames.iter().map(|f| f.as_slice()));
    let all: Vec<usize> = (0..p.vertex_count()).collect();
    let body: Vec<usize> = (0..p.vertex_count())
        .filter(|&v| p.secondary.garment[v] < 0.5)
        .collect();
    let clips: Vec<_> = [
        "cmu-mocap-bvh/02_01.bvh",
        "bandai-namco-motion-1/dataset-1_walk-left_normal_001.bvh",
        "bandai-namco-motion-1/dataset-1_kick_normal_001.bvh",
        "cmu-mocap-bvh/131_03.bvh",
    ]
    .iter()
    .map(|file| {
        let bvh = Bvh::load(&data.join(file)).unwrap();
        let truth = p.capture_bvh("truth", &bvh, &options).unwrap();
        let samples = retarget(&bvh, &[], &rig.skeleton, &rig.roles, 30.0).unwrap().samples;
        (file.rsplit('/').next().unwrap().to_string(), truth, samples)
    })
    .collect();
    let d = ConstraintRule::default();
    let configs: Vec<(&str, Deform, f64, f64, ConstraintRule)> = vec![
        ("lbs", Deform::Lbs, 0.95, 10.0, d),
        ("learned (default)", Deform::Learned, 0.95, 10.0, d),
        ("weight 3", Deform::Learned, 0.95, 3.0, d),
        ("weight 30", Deform::Learned, 0.95, 30.0, d),
        ("variance 0.99", Deform::Learned, 0.99, 10.0, d),
        ("variance 0.8", Deform::Learned, 0.8, 10.0, d),
        (
            "fraction 0.3",
            Deform::Learned,
            0.95,
            10.0,
            ConstraintRule { fraction: 0.3, ..d },
        ),
        (
            "fraction 0.05",
            Deform::Learned,
            0.95,
            10.0,
            ConstraintRule { fraction: 0.05, ..d },
        ),
        (
            "min_weight 0.7",
            Deform::Learned,
            0.95,
            10.0,
            ConstraintRule { min_weight: 0.7, ..d },
        ),
        (
            "bone_margin 0.1",
            Deform::Learned,
            0.95,
            10.0,
            ConstraintRule { bone_margin: 0.1, ..d },
        ),
    ];
    let mut spaces: Vec<(f64, CapturedSpace)> = Vec::new();
    for (label, deform, variance, weight, rule) in configs {
        if !spaces.iter().any(|(v, _)| *v == variance) {
            spaces.push((variance, CapturedSpace::learn(&rig, frames(), variance).unwrap()));
        }
        let space = &spaces.iter().find(|(v, _)| *v == variance).unwrap().1;
        let constraints = select_constraints(&rig, &rule);
        let driver = SkeletonDriver::new(&rig, deform, Some(space), &constraints, weight).unwrap();
        let mut line = format!(
            "{label:18} ({} constraints, {} components):",
            constraints.len(),
            space.local.basis.len()
        );
        for (name, truth, samples) in &clips {
            let clip = driver.clip("driven", samples, 30.0).unwrap();
            let poses: Vec<_> = samples.iter().map(root_relative).collect();
            let e = driven_errors(&p, truth, &clip, &poses, &body);
            let v = driven_errors(&p, truth, &clip, &poses, &all);
            line += &format!(
                " {name} body RMS {:.3}% volume loss {:.1}% |",
                100.0 * e.rms,
                100.0 * v.volume_loss
            );
        }
        println!("{line}");
    }
}
