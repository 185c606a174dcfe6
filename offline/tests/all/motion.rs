//! Parametric spaces and transitions end to end, on a small synthetic character: a bending tube
//! (an inextensible rod with rings around it) that "walks" and "runs" with root motion, plus a
//! jump. Built with the offline motion stage, played with the runtime controller.

use crate::common;

use common::{centroid, largest_step, max_acceleration, max_step_over};
use surfpack_formats::write::aligned_copy;
use surfpack_offline::fixtures::tube::{Tube, FPS};
use surfpack_offline::motion::blend::PoissonBlend;
use surfpack_offline::motion::blend_table::nonlinear_at;
use surfpack_offline::motion::script::{parse_script, run_script, LoggedEvent};
use surfpack_offline::motion::spec::{OneOrTwo, SpaceEntry, TransitionsSection};
use surfpack_offline::motion::stage::{encode_motion_sections, MotionSummary};
use surfpack_offline::motion::transitions::average_wait;
use surfpack_offline::progress::Silent;
use surfpack_offline::{Character, Sequence};
use surfpack_runtime::ScratchBuffer;
use surfpack_runtime::{ControllerConfig, Event, Motion, Pack, RootKey};

/// The small tube (288 vertices).
const TUBE: Tube = Tube {
    rings: 24,
    segments: 12,
};

fn character() -> Character {
    TUBE.character("tube")
}

fn space_entry() -> SpaceEntry {
    SpaceEntry::new("locomotion", &["walk", "run"], "speed")
}

fn build(candidates: u32) -> (Vec<u8>, MotionSummary) {
    let transitions = TransitionsSection {
        candidates,
        ..Default::default()
    };
    build_from(character(), &transitions)
}

/// The locomotion space of `character` and transitions as `transitions` says.
fn build_from(mut character: Character, transitions: &TransitionsSection) -> (Vec<u8>, MotionSummary) {
    let (bytes, _, summary) =
        encode_motion_sections(&mut character, &[space_entry()], Some(transitions), &Silent).unwrap();
    (bytes, summary)
}

fn play(pack: &Pack<'_>, script: &str, frames: usize) -> (Vec<Vec<[f32; 3]>>, Vec<LoggedEvent>) {
    let script = parse_script(script).unwrap();
    let mut out = Vec::new();
    let events = run_script(pack, &script, FPS, frames, ControllerConfig::default(), |_, p, _| {
        out.push(p.to_vec());
        Ok(())
    })
    .unwrap();
    (out, events)
}

#[test]
fn the_hybrid_blend_reproduces_sources_and_follows_the_nonlinear_blend() {
    let (bytes, summary) = build(4);
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let space = pack.space(0).unwrap();
    let s = &summary.spaces[0];
    let table = s.corrections.as_ref().expect("nonlinear corrections");
    println!(
        "space: cycles {:?} s, speed range {:?}, table {} per cell x {} keys ({} bytes), probe error {:.2e} (linear {:.2e}) of the diagonal",
        s.cycle_durations, s.map.ranges, table.samples_per_cell, table.phase_keys, table.bytes, table.max_error, table.max_linear_error
    );
    assert!(table.converged, "{table:?}");
    assert!((s.cycle_durations[0] - 1.0).abs() < 1e-6 && (s.cycle_durations[1] - 20.0 / 30.0).abs() < 1e-6);
    let n = pack.vertex_count();
    let blender = PoissonBlend::new(n, &TUBE.triangles()).unwrap();
    let diag = 1.9f32;
    let (mut hybrid, mut source) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    // At a source's weights the blend is that source: the clip frame its phase table names.
    for (u, clip) in [(0.0f32, 0usize), (1.0, 1)] {
        let c = pack.clip(clip).unwrap();
        for k in 0..8 {
            let phase = k as f32 / 8.0;
            space
                .sample(
                    [u, 0.0],
                    phase,
                    &mut ScratchBuffer::new(hybrid.len()).get(),
                    &mut hybrid,
                )
                .unwrap();
            let table = &pack.archive().spaces[0].phase_to_frame;
            let p = pack.archive().spaces[0].phase_samples.to_native() as usize;
            let x = phase * p as f32;
            let (i, w) = (x.floor() as usize, x - x.floor());
            let entry = |e: usize| table[clip * (p + 1) + e].to_native();
            let f = entry(i) + (entry(i + 1) - entry(i)) * w;
            let (i0, t) = (f.floor() as usize, f - f.floor());
            let mut next = vec![[0.0f32; 3]; n];
            c.decode_frame(
                i0 % c.frame_count(),
                &mut ScratchBuffer::new(source.len()).get(),
                &mut source,
            )
            .unwrap();
            c.decode_frame(
                (i0 + 1) % c.frame_count(),
                &mut ScratchBuffer::new(next.len()).get(),
                &mut next,
            )
            .unwrap();
            for (s, q) in source.iter_mut().zip(&next) {
                for a in 0..3 {
                    s[a] += (q[a] - s[a]) * t;
                }
            }
            let err = largest_step(&hybrid, &source);
            assert!(err < 1e-3 * diag, "source {clip} phase {phase}: {err}");
        }
    }
    // At pseudo-random weights and phases the runtime's hybrid blend is within the tolerance of
    // the full nonlinear blend; the linear blend is not.
    let mut worst = (0.0f32, 0.0f32);
    let mut seed = 12345u32;
    let mut rand = || {
        seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
        (seed >> 8) as f32 / (1u32 << 24) as f32
    };
    for _ in 0..12 {
        let (u, phase) = (rand(), rand());
        space
            .sample(
                [u, 0.0],
                phase,
                &mut ScratchBuffer::new(hybrid.len()).get(),
                &mut hybrid,
            )
            .unwrap();
        let full = nonlinear_at(&space, &blender, [u, 0.0], phase, n).unwrap();
        worst.0 = worst.0.max(largest_step(&hybrid, &full) / diag);
        let mut linear = vec![[0.0f32; 3]; n];
        linear_blend(&pack, u, phase, &mut linear);
        worst.1 = worst.1.max(largest_step(&linear, &full) / diag);
    }
    println!(
        "random weights: hybrid vs nonlinear {:.2e}, linear vs nonlinear {:.2e} (of the diagonal)",
        worst.0, worst.1
    );
    assert!(worst.0 <= 1.5 * table.tolerance, "{worst:?}");
    assert!(worst.1 > 3.0 * worst.0, "{worst:?}");
}

/// The linear blend of the space's sources (what the runtime plays without corrections).
fn linear_blend(pack: &Pack<'_>, u: f32, phase: f32, out: &mut [[f32; 3]]) {
    let space = pack.space(0).unwrap();
    let n = pack.vertex_count();
    let (mut a, mut b) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    space
        .sample([0.0, 0.0], phase, &mut ScratchBuffer::new(a.len()).get(), &mut a)
        .unwrap();
    space
        .sample([1.0, 0.0], phase, &mut ScratchBuffer::new(b.len()).get(), &mut b)
        .unwrap();
    for ((o, p), q) in out.iter_mut().zip(&a).zip(&b) {
        for k in 0..3 {
            o[k] = p[k] * (1.0 - u) + q[k] * u;
        }
    }
}

#[test]
fn played_speed_matches_the_request() {
    let (bytes, _) = build(4);
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    for speed in [1.5f32, 2.5, 3.2] {
        let (frames, _) = play(&pack, &format!("0 play locomotion\n0 param speed {speed}\n"), 300);
        // Over the last 4 s, whole cycles or not, the centroid travels at the speed.
        let (a, b) = (centroid(&frames[180]), centroid(&frames[299]));
        let measured = ((b[0] - a[0]).powi(2) + (b[2] - a[2]).powi(2)).sqrt() / (119.0 / FPS);
        println!("requested {speed} m/s, played {measured:.3} m/s");
        assert!(
            (measured - speed).abs() < 0.05 * speed,
            "requested {speed}, played {measured}"
        );
    }
}

/// Plays `script` and also returns the world root of every frame.
fn play_with_roots(
    pack: &Pack<'_>,
    script: &str,
    frames: usize,
) -> (Vec<Vec<[f32; 3]>>, Vec<RootKey>, Vec<LoggedEvent>) {
    let script = parse_script(script).unwrap();
    let (mut out, mut roots) = (Vec::new(), Vec::new());
    let events = run_script(pack, &script, FPS, frames, ControllerConfig::default(), |_, p, c| {
        out.push(p.to_vec());
        roots.push(c.world_root());
        Ok(())
    })
    .unwrap();
    (out, roots, events)
}

#[test]
fn transitions_are_smooth_where_a_naive_cut_jumps() {
    let (bytes, summary) = build(4);
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    for p in &summary.pairs {
        println!(
            "{:?} -> {:?}: {} points, best similarity {:.3}",
            p.from, p.to, p.kept, p.best_similarity
        );
    }
    let jump_clip = 2usize;
    // Inside the source clips: the space at the speed used, and the jump, both in the world.
    let (walking, _, _) = play_with_roots(&pack, "0 play locomotion\n0 param speed 2.0\n", 90);
    let (jumping, _, _) = play_with_roots(&pack, "0 play jump\n", 24);
    let inside = max_step_over(&walking[30..]).max(max_step_over(&jumping));
    for (request, target) in [(2.0f32, "jump"), (2.4, "jump")] {
        let script = format!("0 play locomotion\n0 param speed 2.0\n{request} goto {target}\n3.6 goto locomotion\n");
        let (frames, roots, events) = play_with_roots(&pack, &script, 160);
        let started: Vec<usize> = events
            .iter()
            .filter(|e| matches!(e.event, Event::Started { .. }))
            .map(|e| e.frame)
            .collect();
        let finished: Vec<usize> = events
            .iter()
            .filter(|e| matches!(e.event, Event::Finished { .. }))
            .map(|e| e.frame)
            .collect();
        assert_eq!(started.len(), 2, "{events:?}");
        assert_eq!(finished.len(), 2, "{events:?}");
        let mut across = 0.0f32;
        for (s, f) in started.iter().zip(&finished) {
            across = across.max(max_step_over(&frames[s - 1..(f + 2).min(frames.len())]));
        }
        // A naive cut at the request: the jump's first frame, placed at the character's root.
        let r = (request * FPS).round() as usize;
        let mut first = vec![[0.0f32; 3]; pack.vertex_count()];
        pack.clip(jump_clip)
            .unwrap()
            .decode_frame(0, &mut ScratchBuffer::new(first.len()).get(), &mut first)
            .unwrap();
        let cut: Vec<[f32; 3]> = first
            .iter()
            .map(|p| surfpack_runtime::root::transform_point(roots[r], *p))
            .collect();
        let naive = largest_step(&frames[r - 1], &cut);
        println!(
            "request at {request} s: largest per-vertex step across the transitions {across:.4} m, inside the clips {inside:.4} m, naive cut {naive:.4} m"
        );
        assert!(across <= 2.0 * inside, "across {across} inside {inside}");
        assert!(
            naive > 2.0 * across && naive > 2.0 * inside,
            "naive {naive} across {across} inside {inside}"
        );
    }
}

#[test]
fn identical_scripts_give_identical_frames() {
    let (bytes, _) = build(4);
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let script = "0 play locomotion\n0.5 param speed 3.0\n1.2 goto jump\n2.5 goto locomotion\n3 param speed 1.4\n";
    let (a, ea) = play(&pack, script, 120);
    let (b, eb) = play(&pack, script, 120);
    assert_eq!(ea, eb);
    assert!(a.iter().zip(&b).all(|(x, y)| x
        .iter()
        .flatten()
        .map(|v| v.to_bits())
        .eq(y.iter().flatten().map(|v| v.to_bits()))));
    // And the build itself is deterministic.
    assert_eq!(build(4).0, build(4).0);
}

#[test]
fn several_candidates_per_pair_shorten_the_wait() {
    let waits: Vec<f32> = [1u32, 4]
        .iter()
        .map(|&k| {
            let (bytes, _) = build(k);
            let bytes = aligned_copy(&bytes);
            let pack = Pack::from_bytes(&bytes).unwrap();
            average_wait(&pack, Motion::Space(0), [2.0, 0.0], Motion::Clip(2), 40)
        })
        .collect();
    println!(
        "average wait from request to transition start: 1 candidate {:.3} s, 4 candidates {:.3} s",
        waits[0], waits[1]
    );
    assert!(waits[1] < 0.75 * waits[0], "{waits:?}");
}

#[test]
fn surfpack_play_writes_world_frames_and_names_bad_lines() {
    let dir = tempfile::tempdir().unwrap();
    let (bytes, _) = build(2);
    let pack_path = dir.path().join("tube.pack");
    std::fs::write(&pack_path, &bytes).unwrap();
    let script = dir.path().join("run.txt");
    std::fs::write(&script, "0.0 play locomotion\n0.2 param speed 3.0\n0.5 goto jump\n").unwrap();
    let out = dir.path().join("frames");
    let run = |format: &str, out: &std::path::Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_surfpack"))
            .args([
                "play",
                pack_path.to_str().unwrap(),
                "--script",
                script.to_str().unwrap(),
            ])
            .args([
                "--fps",
                "30",
                "--frames",
                "40",
                "--out",
                out.to_str().unwrap(),
                "--format",
                format,
            ])
            .output()
            .unwrap()
    };
    let result = run("obj", &out);
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    let stdout = String::from_utf8_lossy(&result.stdout);
    assert!(stdout.contains("Started"), "{stdout}");
    let first = std::fs::read_to_string(out.join("00000.obj")).unwrap();
    assert_eq!(
        first.lines().filter(|l| l.starts_with("v ")).count(),
        TUBE.vertex_count()
    );
    assert!(out.join("00039.obj").is_file() && !out.join("00040.obj").exists());
    // Binary frames: 12 bytes per vertex, world space (the character has moved forward).
    let bin = dir.path().join("bin");
    assert!(run("bin", &bin).status.success());
    let last = std::fs::read(bin.join("00039.bin")).unwrap();
    assert_eq!(last.len(), TUBE.vertex_count() * 12);
    let z = f32::from_le_bytes(last[8..12].try_into().unwrap());
    assert!(z > 1.0, "the character should have walked forward, z = {z}");
    // A bad line is named.
    std::fs::write(&script, "0 play locomotion\n1 goto nowhere\n").unwrap();
    let result = run("obj", &out);
    assert!(!result.status.success());
    let err = String::from_utf8_lossy(&result.stderr);
    assert!(err.contains("line 2") && err.contains("nowhere"), "{err}");
}

#[test]
fn a_two_parameter_space_builds_maps_and_blends() {
    // Speed along the first axis, a declared "bend" along the second (sources bend 0.5 / 1.0
    // more at the same speed).
    let mut c = character();
    c.sequences.push(TUBE.gait("walk_bent", 30, 1.0, 1.2, 0.0));
    c.sequences.push(TUBE.gait("run_bent", 20, 1.7, 3.5, 0.25));
    let entry = SpaceEntry {
        name: "grid".into(),
        clips: vec!["walk".into(), "run".into(), "walk_bent".into(), "run_bent".into()],
        parameter: OneOrTwo::Two(["speed".into(), "bend".into()]),
        values: Some(vec![
            OneOrTwo::Two([1.2, 0.0]),
            OneOrTwo::Two([3.5, 0.0]),
            OneOrTwo::Two([1.2, 1.0]),
            OneOrTwo::Two([3.5, 1.0]),
        ]),
        grid: Some([2, 2]),
        phase_samples: None,
        tolerance: Some(0.005),
        unit: None,
        nonlinear: true,
    };
    let (bytes, _, summary) = encode_motion_sections(&mut c, &[entry], None, &Silent).unwrap();
    let s = &summary.spaces[0];
    println!(
        "2-D space: ranges {:?}, inversion error {:.2e}, table {:?}",
        s.map.ranges, s.map.max_inversion_error, s.corrections
    );
    assert_eq!(s.map.ranges.len(), 2);
    assert!(s.map.max_inversion_error < 0.02, "{}", s.map.max_inversion_error);
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let space = pack.space(0).unwrap();
    // The corners of the parameter rectangle map to the corners of the grid.
    let u = space.u_for([1.2, 0.0]);
    assert!(u[0].abs() < 0.02 && u[1].abs() < 0.02, "{u:?}");
    let u = space.u_for([3.5, 1.0]);
    assert!((u[0] - 1.0).abs() < 0.02 && (u[1] - 1.0).abs() < 0.02, "{u:?}");
    // Hybrid within the tolerance of the nonlinear blend at an interior point.
    let n = pack.vertex_count();
    let blender = PoissonBlend::new(n, &TUBE.triangles()).unwrap();
    let mut hybrid = vec![[0.0f32; 3]; n];
    let (uu, phase) = ([0.37, 0.61], 0.29);
    space
        .sample(uu, phase, &mut ScratchBuffer::new(hybrid.len()).get(), &mut hybrid)
        .unwrap();
    let full = nonlinear_at(&space, &blender, uu, phase, n).unwrap();
    let err = largest_step(&hybrid, &full) / 1.9;
    println!("2-D hybrid vs nonlinear at {uu:?}: {err:.2e} of the diagonal");
    assert!(err < 1.5 * 0.005, "{err}");
}

/// The tube character plus a "bow": the tube bent hard the other way, swaying a little, a pose
/// no frame of the locomotion comes near.
fn character_with_bow() -> Character {
    let mut c = character();
    let frames = 30;
    c.sequences.push(Sequence {
        joints: None,
        name: "bow".into(),
        fps: FPS,
        looping: false,
        frames: (0..frames)
            .map(|f| {
                let t = f as f32 / (frames - 1) as f32;
                TUBE.frame(
                    -1.3 - 0.2 * (t * std::f32::consts::PI).sin(),
                    std::f32::consts::FRAC_PI_2,
                    0.0,
                )
            })
            .collect(),
        root_motion: None,
    });
    c
}

fn build_bow(seamless_below: f32) -> (Vec<u8>, MotionSummary) {
    let transitions = TransitionsSection {
        seamless_below,
        ..Default::default()
    };
    build_from(character_with_bow(), &transitions)
}

#[test]
fn seamless_variants_remove_the_jump_into_a_dissimilar_target() {
    let (plain_bytes, plain_summary) = build_bow(0.0);
    let (bridged_bytes, summary) = build_bow(0.9);
    assert!(plain_summary.bridges.is_empty());
    let into_bow = summary
        .pairs
        .iter()
        .find(|p| p.to_name == "bow" && p.from_name == "locomotion")
        .unwrap();
    println!("locomotion -> bow: best similarity {:.3}", into_bow.best_similarity);
    assert!(into_bow.best_similarity < 0.9);
    // Every point of a pair below the threshold is bridged, and no other.
    let bridged: Vec<usize> = summary.bridges.iter().map(|b| b.transition).collect();
    for p in &summary.pairs {
        let all = p.transitions().all(|t| bridged.contains(&t));
        let none = p.transitions().all(|t| !bridged.contains(&t));
        assert!(if p.best_similarity < 0.9 { all } else { none }, "{p:?}");
    }

    let plain_bytes = aligned_copy(&plain_bytes);
    let bridged_bytes = aligned_copy(&bridged_bytes);
    let plain = Pack::from_bytes(&plain_bytes).unwrap();
    let pack = Pack::from_bytes(&bridged_bytes).unwrap();
    let script = "0 play locomotion\n0 param speed 2.0\n1.0 goto bow\n";
    let (a, roots_a, events_a) = play_with_roots(&plain, script, 90);
    let (b, roots_b, events_b) = play_with_roots(&pack, script, 90);
    assert_eq!(events_a, events_b, "bridges must not change which transition is taken");
    let start = events_b
        .iter()
        .find(|e| matches!(e.event, Event::Started { .. }))
        .expect("the transition starts")
        .frame;
    let (walking, _, _) = play_with_roots(&pack, "0 play locomotion\n0 param speed 2.0\n", 60);
    let (bowing, _, _) = play_with_roots(&pack, "0 play bow\n", 30);
    let inside = max_step_over(&walking[30..]).max(max_step_over(&bowing));
    let bridge_frames = 2 * 5 + 1;
    let across_plain = max_step_over(&a[start - 1..start + bridge_frames + 1]);
    let across = max_step_over(&b[start - 1..start + bridge_frames + 1]);
    println!(
        "largest per-vertex step: across the plain transition {across_plain:.4} m, across the seamless one {across:.4} m, inside the clips {inside:.4} m"
    );
    let accel_inside = max_acceleration(&walking[30..]).max(max_acceleration(&bowing));
    let accel_plain = max_acceleration(&a[start - 2..start + bridge_frames + 1]);
    let accel = max_acceleration(&b[start - 2..start + bridge_frames + 1]);
    println!(
        "largest per-vertex acceleration (second difference): plain {accel_plain:.4} m, seamless {accel:.4} m, inside the clips {accel_inside:.4} m"
    );
    // Steps stay within the clips' own; the pop (second difference) of the plain blend is gone.
    assert!(
        across <= inside && across < across_plain,
        "across {across} plain {across_plain} inside {inside}"
    );
    assert!(accel <= 1.25 * accel_inside, "seamless {accel} inside {accel_inside}");
    assert!(accel_plain > 1.5 * accel, "plain {accel_plain} seamless {accel}");
    // Once the edit has faded out the target plays unchanged: the same bits as without bridges.
    assert_eq!(roots_a, roots_b);
    for f in start + bridge_frames..a.len() {
        assert_eq!(a[f], b[f], "frame {f}");
    }
    assert_ne!(a[start + 1], b[start + 1]);
}

#[test]
fn in_place_clips_without_feet_on_the_ground_are_refused_by_name() {
    // Without root motion, and its base sliding round in a circle: nothing is planted on the
    // ground to measure a speed from.
    let mut character = character();
    for seq in &mut character.sequences {
        seq.root_motion = None;
        let n = seq.frames.len() as f32;
        for (f, frame) in seq.frames.iter_mut().enumerate() {
            let a = std::f32::consts::TAU * f as f32 / n;
            for p in frame.iter_mut() {
                p[0] += 0.3 * a.cos();
                p[2] += 0.3 * a.sin();
            }
        }
    }
    let err = encode_motion_sections(&mut character, &[space_entry()], None, &Silent).unwrap_err();
    let message = format!("{err:#}");
    println!("{message}");
    assert!(
        message.contains("[[space]] 'locomotion': clip 'walk' has no root motion")
            && message.contains("declare values"),
        "{message}"
    );
}
