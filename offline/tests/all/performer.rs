//! The synthetic performer's guarantees: one sound closed surface, the same topology in every
//! frame, bit-for-bit determinism, real non-rigid motion (and none when it is switched off), gait
//! speed measured from the root, loops that close. Low resolution (about 2,000 vertices) keeps
//! these fast.

use glam::DVec3;
use std::sync::OnceLock;
use surfpack_offline::encode::encode_character;
use surfpack_offline::performer::surface::MeshCheck;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::Sequence;

fn performer() -> &'static Performer {
    static P: OnceLock<Performer> = OnceLock::new();
    P.get_or_init(|| Performer::new(2000).unwrap())
}

fn rigid() -> CaptureOptions {
    CaptureOptions {
        dynamics: false,
        ..CaptureOptions::default()
    }
}

/// Linear blend skinning only: no dynamics, no pose-dependent shape.
fn skinning_only() -> CaptureOptions {
    CaptureOptions {
        pose_shape: false,
        ..rigid()
    }
}

fn to_d(p: [f32; 3]) -> DVec3 {
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// World position of vertex `v` at frame `f` (root translation plus yaw).
fn world(seq: &Sequence, f: usize, v: usize) -> DVec3 {
    let root = seq.root_motion.as_ref().unwrap()[f];
    let p = to_d(seq.frames[f][v]);
    glam::DQuat::from_rotation_y(root.yaw as f64) * p + to_d(root.translation)
}

#[test]
fn mesh_is_one_closed_manifold_surface_without_degenerate_triangles() {
    let p = performer();
    let check = MeshCheck::of(&p.mesh.positions, p.triangles());
    assert!(check.is_closed_manifold(), "{check:?}");
    assert_eq!(check.components, 1, "{check:?}");
    assert_eq!(check.degenerate_triangles, 0, "{check:?}");
    assert!(check.min_angle_degrees > 5.0, "{check:?}");
    // Genus 0 (Euler characteristic 2), triangles facing out.
    let edges = check.triangles * 3 / 2;
    assert_eq!(check.vertices as i64 - edges as i64 + check.triangles as i64, 2);
    assert!(check.volume > 0.05 && check.volume < 0.2, "volume {} m^3", check.volume);
    let h = p.mesh.cell_size * 1e-3;
    for t in p.triangles() {
        let [a, b, c] = t.map(|i| p.mesh.positions[i as usize]);
        let centre = (a + b + c) / 3.0;
        let grad = DVec3::new(
            p.shape.field(centre + DVec3::X * h) - p.shape.field(centre - DVec3::X * h),
            p.shape.field(centre + DVec3::Y * h) - p.shape.field(centre - DVec3::Y * h),
            p.shape.field(centre + DVec3::Z * h) - p.shape.field(centre - DVec3::Z * h),
        );
        assert!((b - a).cross(c - a).dot(grad) > 0.0, "triangle {t:?} faces inwards");
    }
    // About the requested resolution, and about 1.75 m tall standing on the ground.
    assert!((1800..=2300).contains(&check.vertices), "{} vertices", check.vertices);
    let lo = p.mesh.positions.iter().fold(DVec3::MAX, |m, v| m.min(*v));
    let hi = p.mesh.positions.iter().fold(DVec3::MIN, |m, v| m.max(*v));
    assert!(lo.y.abs() < 0.02 && (hi.y - 1.76).abs() < 0.03, "{lo} {hi}");
}

#[test]
fn the_smallest_resolutions_mesh_or_are_refused_with_the_range() {
    // 1,750 meshes at none of the twelve grid shifts of its cell size, only with cells 3-6%
    // smaller (docs/PERFORMER.md): a few percent more vertices, one sound surface.
    let p = Performer::new(1750).unwrap();
    let check = MeshCheck::of(&p.mesh.positions, p.triangles());
    assert!(check.is_closed_manifold() && check.components == 1, "{check:?}");
    assert!(check.min_angle_degrees > 5.0, "{check:?}");
    assert!((1750..=1950).contains(&check.vertices), "{} vertices", check.vertices);
    // Below the range, no shift and no size meshes: refused at once, the range named.
    let Err(refused) = Performer::new(1000) else {
        panic!("1,000 vertices meshed");
    };
    let refused = refused.to_string();
    assert!(
        refused.contains("1000 vertices") && refused.contains("1700..=200000"),
        "{refused}"
    );
}

#[test]
fn every_frame_has_the_topology_and_stays_in_one_piece() {
    let p = performer();
    let rest_edges: Vec<(usize, usize, f64)> = p
        .triangles()
        .iter()
        .map(|t| {
            (
                t[0] as usize,
                t[1] as usize,
                p.mesh.positions[t[0] as usize].distance(p.mesh.positions[t[1] as usize]),
            )
        })
        .collect();
    for motion in [
        Motion::Gait { speed: 1.4 },
        Motion::Gait { speed: 3.5 },
        Motion::Jump { height: 0.5 },
        Motion::Idle,
    ] {
        let seq = p.capture("m", &motion, &CaptureOptions::default());
        assert_eq!(seq.root_motion.as_ref().unwrap().len(), seq.frames.len());
        let (mut shortest, mut longest) = (f64::MAX, 0.0f64);
        for (f, frame) in seq.frames.iter().enumerate() {
            assert_eq!(frame.len(), p.vertex_count(), "{motion:?} frame {f}");
            assert!(frame.iter().flatten().all(|c| c.is_finite()));
            // Nothing tears or collapses to a point: every edge stays between 2% and 4 times its
            // rest length. Skin folds where a joint bends deeply: skinning alone squeezed edges to
            // 9% (tucked legs of the jump); on the posed body the shoulder top of the jump's
            // raised arms folds to 4%. See docs/PERFORMER.md for the ranges per motion.
            for &(a, b, rest) in &rest_edges {
                let len = to_d(frame[a]).distance(to_d(frame[b]));
                shortest = shortest.min(len / rest);
                longest = longest.max(len / rest);
                assert!(
                    len < 4.0 * rest && len > 0.02 * rest,
                    "{motion:?} frame {f}: edge {a}-{b} at {} {rest} -> {len}",
                    p.mesh.positions[a]
                );
            }
        }
        eprintln!("{motion:?}: edges between {shortest:.3} and {longest:.3} of their rest length");
    }
    let character = p.character(
        "performer",
        vec![p.capture("walk", &Motion::Gait { speed: 1.4 }, &rigid())],
    );
    let (_, report) = encode_character(&character).unwrap();
    assert_eq!(report.vertices, p.vertex_count());
}

#[test]
fn generation_is_bit_for_bit_deterministic() {
    let build = || {
        let p = Performer::new(2000).unwrap();
        let seqs = vec![
            p.capture("run", &Motion::Gait { speed: 3.2 }, &CaptureOptions::default()),
            p.capture("jump", &Motion::Jump { height: 0.3 }, &CaptureOptions::default()),
        ];
        encode_character(&p.character("performer", seqs)).unwrap().0
    };
    let a = build();
    let b = build();
    assert!(a == b, "two generations differ");
    // And the parameter matters.
    let p = performer();
    let x = p.capture("g", &Motion::Gait { speed: 1.5 }, &rigid());
    let y = p.capture("g", &Motion::Gait { speed: 1.6 }, &rigid());
    assert_ne!(x.frames[3], y.frames[3]);
}

#[test]
fn garment_dynamics_are_real_and_off_means_skinning_only() {
    let p = performer();
    let garment = p.garment_vertices();
    assert!(
        garment.len() > p.vertex_count() / 20,
        "{} garment vertices",
        garment.len()
    );
    let lo = garment.iter().fold(DVec3::MAX, |m, &v| m.min(p.mesh.positions[v]));
    let hi = garment.iter().fold(DVec3::MIN, |m, &v| m.max(p.mesh.positions[v]));
    let size = (hi - lo).length();
    for (motion, min_fraction) in [
        (Motion::Gait { speed: 1.4 }, 0.03),
        (Motion::Gait { speed: 3.0 }, 0.03),
        (Motion::Jump { height: 0.4 }, 0.03),
    ] {
        let dynamic = p.capture("m", &motion, &CaptureOptions::default());
        let skinned = p.capture("m", &motion, &rigid());
        let mut sum = 0.0;
        for (a, b) in dynamic.frames.iter().zip(&skinned.frames) {
            for &v in &garment {
                sum += to_d(a[v]).distance_squared(to_d(b[v]));
            }
        }
        let rms = (sum / (garment.len() * dynamic.frames.len()) as f64).sqrt();
        eprintln!(
            "{motion:?}: garment RMS {:.1} mm = {:.1}% of the garment's size {:.2} m",
            rms * 1e3,
            100.0 * rms / size,
            size
        );
        assert!(
            rms > min_fraction * size,
            "{motion:?}: garment RMS {rms} m vs size {size} m"
        );
        // Rigid vertices are untouched by the dynamics.
        for (a, b) in dynamic.frames.iter().zip(&skinned.frames) {
            for v in (0..p.vertex_count()).filter(|&v| p.secondary.amount[v] == 0.0) {
                assert_eq!(a[v], b[v]);
            }
        }
    }
    // Without dynamics and pose shape the output is exactly linear blend skinning of the motion.
    let motion = Motion::Jump { height: 0.4 };
    let skinned = p.capture("m", &motion, &skinning_only());
    let f = 40;
    let direct = p.skin(&motion.sample(&p.skeleton, 30.0, f as f64 / 30.0).pose);
    for (v, q) in direct.iter().enumerate() {
        assert_eq!(skinned.frames[f][v], [q.x as f32, q.y as f32, q.z as f32]);
    }
}

#[test]
fn jump_garment_swings_then_settles() {
    let p = performer();
    let motion = Motion::Jump { height: 0.5 };
    let dynamic = p.capture("m", &motion, &CaptureOptions::default());
    let skinned = p.capture("m", &motion, &rigid());
    let garment = p.garment_vertices();
    let deviation: Vec<f64> = dynamic
        .frames
        .iter()
        .zip(&skinned.frames)
        .map(|(a, b)| {
            garment
                .iter()
                .map(|&v| to_d(a[v]).distance(to_d(b[v])))
                .fold(0.0, f64::max)
        })
        .collect();
    let peak = deviation.iter().cloned().fold(0.0, f64::max);
    let last = *deviation.last().unwrap();
    eprintln!(
        "jump: garment deviation peak {:.1} mm, at the end {:.2} mm",
        peak * 1e3,
        last * 1e3
    );
    assert!(deviation[0] == 0.0, "starts at rest");
    assert!(peak > 0.05, "the skirt should swing by centimetres, got {peak}");
    assert!(last < 0.1 * peak, "the skirt should settle: {last} of {peak}");
}

#[test]
fn gait_speed_from_root_and_body_within_five_percent() {
    let p = performer();
    for fps in [30.0, 60.0] {
        for speed in [1.0, 1.4, 1.8, 2.5, 3.0, 4.0] {
            let seq = p.capture("g", &Motion::Gait { speed }, &CaptureOptions { fps, ..rigid() });
            let roots = seq.root_motion.as_ref().unwrap();
            let n = seq.frames.len();
            let span = (n - 1) as f64 / fps;
            let from_root = to_d(roots[n - 1].translation).distance(to_d(roots[0].translation)) / span;
            // The body's own travel: centroid in world space over the cycle.
            let centroid =
                |f: usize| (0..p.vertex_count()).map(|v| world(&seq, f, v)).sum::<DVec3>() / p.vertex_count() as f64;
            let from_body = (centroid(n - 1) - centroid(0)).z / span;
            assert!(
                (from_root - speed).abs() < 0.05 * speed,
                "fps {fps} speed {speed}: root {from_root}"
            );
            assert!(
                (from_body - speed).abs() < 0.05 * speed,
                "fps {fps} speed {speed}: body {from_body}"
            );
        }
    }
}

#[test]
fn looping_captures_close_the_loop() {
    let p = performer();
    for motion in [Motion::Gait { speed: 1.4 }, Motion::Gait { speed: 3.0 }, Motion::Idle] {
        let seq = p.capture("m", &motion, &CaptureOptions::default());
        let n = seq.frames.len();
        let step = |a: usize, b: usize| {
            (0..p.vertex_count())
                .map(|v| world(&seq, a, v).distance(world(&seq, b, v)))
                .fold(0.0, f64::max)
        };
        let inside = (0..n - 1).map(|f| step(f, f + 1)).fold(0.0, f64::max);
        // The wrap from the last frame to the first, in root space (root motion continues).
        let wrap = (0..p.vertex_count())
            .map(|v| to_d(seq.frames[n - 1][v]).distance(to_d(seq.frames[0][v])))
            .fold(0.0, f64::max);
        let inside_local = (0..n - 1)
            .map(|f| {
                (0..p.vertex_count())
                    .map(|v| to_d(seq.frames[f][v]).distance(to_d(seq.frames[f + 1][v])))
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        assert!(
            wrap <= 1.5 * inside_local,
            "{motion:?}: wrap {wrap} vs largest step {inside_local} (world {inside})"
        );
    }
}

#[test]
fn demo_pack_builds_and_validates() {
    use surfpack_offline::build::demo;
    let dir = tempfile::tempdir().unwrap();
    let report = demo::build_demo_with(dir.path(), 2000).unwrap();
    let names: Vec<&str> = report.clips.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(names, ["walk", "run", "jump", "idle"]);
    let mapped = surfpack_runtime::MappedPack::open(&report.path).unwrap();
    let pack = mapped.pack();
    assert_eq!(pack.vertex_count(), report.vertices);
    assert_eq!(pack.clip_count(), 4);
    let clip = |name: &str| pack.clip(pack.find_clip(name).unwrap()).unwrap();
    assert!(clip("walk").looping() && !clip("jump").looping());
    // The locomotion space blends walk and run by their measured speeds; transitions join it
    // with the jump and the idle both ways.
    let space = pack.space(0).expect("a parametric space");
    assert_eq!(space.name(), demo::DEMO_SPACE);
    let (name, lo, hi) = space.parameter(0).unwrap();
    assert_eq!(name, "speed");
    assert!(
        (lo - demo::DEMO_WALK_SPEED as f32).abs() < 0.05 && (hi - demo::DEMO_RUN_SPEED as f32).abs() < 0.05,
        "speed range {lo}..{hi}"
    );
    let locomotion = pack.find_motion(demo::DEMO_SPACE).unwrap();
    let mut pairs: Vec<(String, String)> = (0..pack.transition_count())
        .map(|i| {
            let t = pack.transition(i).unwrap();
            let name = |m| pack.motion_name(surfpack_runtime::motion_of(m)).to_string();
            (name(&t.from), name(&t.to))
        })
        .collect();
    pairs.dedup();
    for other in ["jump", "idle"] {
        let other_motion = pack.find_motion(other).unwrap();
        assert_ne!(other_motion, locomotion);
        for pair in [(demo::DEMO_SPACE, other), (other, demo::DEMO_SPACE)] {
            assert!(
                pairs.iter().any(|(a, b)| (a.as_str(), b.as_str()) == pair),
                "no transition {pair:?} in {pairs:?}"
            );
        }
    }
    let shown = format!("{report}");
    assert!(shown.contains(&report.path.display().to_string()));
    assert!(
        shown.contains("space locomotion") && shown.contains(&format!("{} transitions", pack.transition_count())),
        "{shown}"
    );
    // ensure_demo_pack keeps a current pack and rebuilds a broken one; an old cache that holds
    // the clips only (what earlier versions built) is not current either, so it is rebuilt the
    // same way (not rebuilt here: a third demo build would add about 20 s to the suite).
    // (At 2,000 vertices, as above: the player's first run builds the full resolution.)
    assert!(demo::is_current_demo(&std::fs::read(&report.path).unwrap()));
    assert!(!demo::ensure_demo_pack(&report.path).unwrap());
    let broken = dir.path().join("broken.pack");
    std::fs::write(&broken, b"not a pack").unwrap();
    assert!(!demo::is_current_demo(b"not a pack"));
    assert!(demo::ensure_demo_pack_with(&broken, 2000).unwrap());
    let bytes = std::fs::read(&broken).unwrap();
    let aligned = surfpack_formats::write::aligned_copy(&bytes);
    let rebuilt = surfpack_runtime::Pack::from_bytes(&aligned).unwrap();
    assert!(rebuilt.space_count() == 1 && rebuilt.transition_count() > 0);
    assert!(!demo::ensure_demo_pack(&broken).unwrap(), "the rebuilt pack is kept");
    let old = dir.path().join("old.pack");
    let character = demo::demo_character(2000).unwrap();
    surfpack_offline::encode::write_character(&character, &old).unwrap();
    let old_bytes = std::fs::read(&old).unwrap();
    assert!(
        surfpack_formats::validate(
            &surfpack_formats::write::aligned_copy(&old_bytes),
            surfpack_formats::Checksum::Verify
        )
        .is_ok(),
        "the clips-only cache is a valid pack"
    );
    assert!(!demo::is_current_demo(&old_bytes), "a clips-only cache is not current");
}

#[test]
fn bvh_clips_become_captures_when_present() {
    let Some(data) = surfpack_offline::fixtures::shared_data_dir() else {
        eprintln!("note: shared/data not found, skipping BVH captures");
        return;
    };
    let p = performer();
    let bvh = surfpack_offline::import::bvh::Bvh::load(&data.join("cmu-mocap-bvh/02_01.bvh")).unwrap();
    let seq = p.capture_bvh("cmu_walk", &bvh, &CaptureOptions::default()).unwrap();
    let rigid_seq = p.capture_bvh("cmu_walk", &bvh, &rigid()).unwrap();
    // 343 frames at 120 fps = 2.85 s, resampled to 30 fps.
    assert_eq!(seq.frames.len(), 86);
    assert!(!seq.looping);
    // The subject walks about 3.6 m (CMU units scaled to the performer's legs: roughly 3 to 4 m).
    let roots = seq.root_motion.as_ref().unwrap();
    let travel = to_d(roots[roots.len() - 1].translation).distance(to_d(roots[0].translation));
    assert!(travel > 2.5 && travel < 4.5, "travelled {travel} m");
    // The coat tail moves non-rigidly here too, and not at all without dynamics.
    let garment = p.garment_vertices();
    let moved = seq
        .frames
        .iter()
        .zip(&rigid_seq.frames)
        .map(|(a, b)| {
            garment
                .iter()
                .map(|&v| to_d(a[v]).distance(to_d(b[v])))
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    assert!(moved > 0.02, "garment moved {moved} m");
    let character = p.character("performer", vec![seq]);
    encode_character(&character).unwrap();
}

/// The skeleton's rest pose with one knee and one elbow bent by `degrees`.
fn bent(p: &Performer, degrees: f64) -> surfpack_offline::performer::Pose {
    use surfpack_offline::performer::skeleton::*;
    let mut local = vec![glam::DQuat::IDENTITY; p.skeleton.len()];
    let angle = degrees.to_radians();
    // The knee folds the shin backwards (the performer faces +Z), the elbow the forearm forwards.
    local[LOWER_LEG_L] = glam::DQuat::from_rotation_x(angle);
    let forearm = p.skeleton.rest_direction(LOWER_ARM_L);
    local[LOWER_ARM_L] = glam::DQuat::from_axis_angle(forearm.cross(DVec3::Z).normalize(), angle);
    p.skeleton.pose_from_local(p.skeleton.joints[HIPS].rest, &local)
}

#[test]
fn posed_body_keeps_the_joint_volume_that_skinning_loses() {
    use surfpack_offline::performer::pose_shape::{joint_region, region_volume};
    use surfpack_offline::performer::skeleton::*;
    let p = performer();
    // The rest pose gives the rest mesh back.
    let rest = p.body(&p.skeleton.rest_pose());
    let moved = rest
        .iter()
        .zip(&p.mesh.positions)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f64::max);
    assert!(moved < 1e-9, "rest pose moves a vertex by {moved} m");
    for (joint, radius) in [(LOWER_LEG_L, 0.11), (LOWER_ARM_L, 0.08)] {
        let centre = p.skeleton.joints[joint].rest;
        let region = joint_region(&p.mesh.positions, p.triangles(), centre, radius);
        assert!(region.len() > 30, "{} triangles around joint {joint}", region.len());
        let rest_volume = region_volume(&p.mesh.positions, p.triangles(), &region, centre);
        for degrees in [30.0, 60.0, 90.0, 120.0] {
            let pose = bent(p, degrees);
            let at = pose.positions[joint];
            let body = region_volume(&p.body(&pose), p.triangles(), &region, at) / rest_volume;
            let skinned = region_volume(&p.skin(&pose), p.triangles(), &region, at) / rest_volume;
            eprintln!(
                "{} bent {degrees}: volume around it, posed body {:.1}%, skinning {:.1}% of rest",
                p.skeleton.joints[joint].name,
                100.0 * body,
                100.0 * skinned
            );
            // Measured at 2,036 vertices: up to 90 degrees the posed body keeps 85% to 101%,
            // skinning 57% to 95%; at 120 degrees the fold pinches (body 55% to 75%, skinning 36%
            // to 44%).
            let least = if degrees <= 90.0 { 0.8 } else { 0.5 };
            assert!(body > least && body < 1.1, "posed body at {degrees} degrees: {body}");
            if degrees >= 60.0 {
                assert!(
                    skinned < body - 0.12,
                    "skinning at {degrees} degrees: {skinned} vs {body}"
                );
            }
        }
    }
}
