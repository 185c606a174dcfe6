//! Meshes the performer at a range of resolutions and prints the vertex count, the mesh checks
//! and the time each step takes (mesh, weights), so resolutions can be chosen with confidence.
//!
//! `cargo run --release -p surfpack-offline --example performer_sizes -- [TARGET ...]`

use std::time::Instant;
use surfpack_offline::performer::surface::MeshCheck;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};

fn main() -> anyhow::Result<()> {
    let targets: Vec<usize> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
    let targets = if targets.is_empty() {
        vec![2000, 2900, 5000, 5600, 8400, 12000, 20000]
    } else {
        targets
    };
    println!("target  vertices triangles  min angle  build s  walk+run+jump+idle s");
    for target in targets {
        let start = Instant::now();
        let performer = Performer::new(target)?;
        let built = start.elapsed().as_secs_f64();
        let check = MeshCheck::of(&performer.mesh.positions, performer.triangles());
        assert!(check.is_closed_manifold() && check.components == 1 && check.degenerate_triangles == 0);
        let start = Instant::now();
        let options = CaptureOptions::default();
        for motion in [
            Motion::Gait { speed: 1.4 },
            Motion::Gait { speed: 3.0 },
            Motion::Jump { height: 0.4 },
            Motion::Idle,
        ] {
            performer.capture("m", &motion, &options);
        }
        println!(
            "{target:>6}  {:>8} {:>9}  {:>8.1}°  {built:>7.2}  {:>7.2}",
            check.vertices,
            check.triangles,
            check.min_angle_degrees,
            start.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
