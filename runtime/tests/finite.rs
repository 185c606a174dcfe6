//! One rule for packs: what opens, plays finite. Every value the runtime computes with is
//! bounded at open (the findings of issue 14, items 3, 4 and 7, each refused here with the field
//! named), and no caller input (any dt, parameter, rate, configuration or request) gives a
//! non-finite or absurd coordinate.

mod common;

use common::*;
use surfpack_formats::write::{aligned_copy, encode_pack};
use surfpack_formats::{Checksum, PackContents, PositionEncoding, MAX_MAGNITUDE};
use surfpack_runtime::{ClipPlayer, Controller, ControllerConfig, Motion, Pack, ScratchBuffer};

/// The error opening `pack` gives; panics (naming `what`) when it opens.
fn refused(pack: &PackContents, what: &str) -> String {
    let bytes = aligned_copy(&encode_pack(pack));
    match Pack::from_bytes_with(&bytes, Checksum::Verify) {
        Ok(_) => panic!("{what}: the pack opened"),
        Err(e) => e.to_string(),
    }
}

fn assert_refused(pack: &PackContents, what: &str, expected: &str) {
    let message = refused(pack, what);
    assert!(message.contains(expected), "{what}: {message}");
}

fn with_bridges_contents() -> PackContents {
    let bytes = with_bridges(pack_contents(true));
    surfpack_formats::contents(&bytes, Checksum::Verify).unwrap()
}

#[test]
fn a_space_parameter_range_of_3e38_is_refused() {
    // Issue 14 item 4: `min = -3e38` played NaN in 165 of 240 frames.
    let mut pack = pack_contents(true);
    pack.spaces[0].parameters[0].min = -3e38;
    assert_refused(
        &pack,
        "space min",
        "parametric space 0 'locomotion': parameter 'speed' has range [-3e38, 3.5e0]",
    );
    let mut pack = pack_contents(true);
    pack.spaces[0].parameters[0].max = 1e30;
    assert_refused(&pack, "space max", "not an ordered range within +-1e6");
}

#[test]
fn an_align_yaw_of_3e38_is_refused() {
    // Item 4: `align_yaw = -3e38` played NaN in 47 of 240 frames.
    let mut pack = pack_contents(true);
    pack.transitions[1].align_yaw = -3e38;
    assert_refused(
        &pack,
        "align_yaw",
        "transition 1: align_yaw = -3e38 is not within +-1e4 radians",
    );
}

#[test]
fn root_paths_of_1e30_are_refused() {
    // Item 4: root paths of 1e30 passed and placed the character near 1e30.
    let mut pack = pack_contents(true);
    pack.spaces[0].root_path[3].translation[2] = 1e30;
    assert_refused(&pack, "space root path", "root_path[3].translation[2] = 1e30");
    let mut pack = pack_contents(true);
    pack.clips[0].root_motion.as_mut().unwrap()[2].translation[0] = -1e30;
    assert_refused(
        &pack,
        "clip root motion",
        "clip 'walk': root_motion[2].translation[0] = -1e30",
    );
    let mut pack = pack_contents(true);
    pack.clips[1].root_motion.as_mut().unwrap()[0].yaw = 1e30;
    assert_refused(&pack, "clip root heading", "root_motion[0].yaw = 1e30");
}

#[test]
fn displacement_steps_and_limits_that_reach_1e30_are_refused() {
    // Item 4 (format 6): bridges and corrections are weights over coded modes; any field that
    // would let a row displace a vertex beyond 1e6 is refused, naming it.
    let ok = with_bridges_contents();
    assert_eq!(ok.displacements.len(), 2, "a basis for the table, one for the bridges");
    let mut pack = ok.clone();
    pack.displacements[1].weight_step = 1e30;
    assert_refused(
        &pack,
        "weight step",
        "displacement modes: basis 1: weight_step = 1e30 is not in (0, 1e6]",
    );
    let mut pack = ok.clone();
    pack.displacements[1].mode_steps[0] = 1e30;
    assert_refused(&pack, "mode step", "basis 1: mode_steps[0] = 1e30 is not in (0, 1e6]");
    let mut pack = ok.clone();
    pack.displacements[0].mode_steps[0] = 1e5;
    pack.displacements[0].weight_limit = 1 << 30;
    assert_refused(
        &pack,
        "weight limit",
        "basis 0: a row can displace a coordinate by 1.0737e14",
    );
    let mut pack = ok.clone();
    pack.displacements[1].mode_limits[1] = 40000;
    assert_refused(
        &pack,
        "mode limit",
        "basis 1: mode_limits[1] = 40000 is more than 32767",
    );
    let mut pack = ok.clone();
    pack.displacements[0].mode_frequencies[0] += 1;
    assert_refused(
        &pack,
        "mode table",
        "basis 0: mode_frequencies is not 44 frequencies summing to 4096",
    );
    let mut pack = ok.clone();
    pack.transitions[1].bridge.as_mut().unwrap().basis = 7;
    assert_refused(
        &pack,
        "basis index",
        "a table, bridge or modal clip refers to basis 7, the pack has 2",
    );
    let mut pack = ok.clone();
    pack.displacements.push(pack.displacements[1].clone());
    assert_refused(
        &pack,
        "unused basis",
        "basis 2: no correction table, bridge or modal clip uses it",
    );
    let mut pack = ok;
    pack.transitions[2].bridge.as_mut().unwrap().fps = 1e30;
    assert_refused(
        &pack,
        "bridge fps",
        "bridge frame rate 1000000000000000000000000000000 is not in",
    );
}

#[test]
fn corrupt_weight_and_mode_streams_play_bounded() {
    // Streams are not parsed at open: garbage decodes, clamped to the stored limits, so the
    // largest displacement stays within what open checked.
    let mut pack = with_bridges_contents();
    for w in pack.spaces[0].corrections.as_mut().unwrap().weights.iter_mut() {
        *w = w.wrapping_mul(31).wrapping_add(7);
    }
    for w in pack.displacements[1].modes.iter_mut() {
        *w ^= 0x5a5a;
    }
    let bytes = aligned_copy(&encode_pack(&pack));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut scratch = ScratchBuffer::for_pack(&pack);
    let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
    let space = pack.space(0).unwrap();
    for u in [0.0, 0.35, 1.0] {
        space.sample([u, 0.0], 0.3, &mut scratch.get(), &mut out).unwrap();
        // The table's basis: one mode of limit 1, step 0.001, weights at most 10: 0.01 m.
        let clean = pack_bytes(true);
        let clean = Pack::from_bytes(&clean).unwrap();
        let mut expected = vec![[0.0f32; 3]; clean.vertex_count()];
        clean
            .space(0)
            .unwrap()
            .sample([u, 0.0], 0.3, &mut ScratchBuffer::for_pack(&clean).get(), &mut expected)
            .unwrap();
        for (o, e) in out.iter().zip(&expected) {
            assert!((0..3).all(|a| (o[a] - e[a]).abs() <= 0.0201), "{o:?} vs {e:?}");
        }
    }
    let mut controller = Controller::new(&pack, Motion::Space(0), ControllerConfig::default()).unwrap();
    let mut blend = vec![[0.0f32; 3]; pack.vertex_count()];
    controller.request(&pack, Motion::Clip(2));
    for _ in 0..120 {
        controller.advance(&pack, 1.0 / 30.0);
        controller
            .sample(&pack, &mut out, &mut blend, &mut scratch.get())
            .unwrap();
        assert!(out.iter().flatten().all(|v| v.is_finite() && v.abs() < 100.0));
    }
}

#[test]
fn a_clip_grid_that_overflows_is_refused_at_open() {
    // Item 3: a step of 1e38 (min + 65535 * step overflows) was refused by `verify` only; every
    // other tool opened it and wrote inf/NaN. Now opening refuses it.
    for (step, expected) in [
        (1e38, "clip 'jump': axis 1: grid min 0e0 step 1e38 reaches 6.5535e42"),
        // Finite but absurd: 1e3 * 65535 reaches 6.5e7.
        (1e3, "reaches 6.5535e7, outside +-1e6"),
    ] {
        let mut pack = pack_contents(true);
        let PositionEncoding::QuantizedU16(q) = &mut pack.clips[2].positions else {
            panic!("u16 clip")
        };
        q.step[1] = step;
        assert_refused(&pack, "step", expected);
    }
}

#[test]
fn an_empty_render_layout_is_refused() {
    // Item 7: an empty source-vertex map passed and `export --source-layout` wrote an OBJ of
    // faces `f 0/0 0/0 0/0` and no vertices. Format 5 keeps the source's layout as a render
    // layout; one with no render vertices but triangles that use them is refused.
    let mut pack = pack_contents(true);
    pack.topology.render = Some(surfpack_formats::pack::RenderLayout {
        position: vec![],
        triangles: pack.topology.triangles.clone(),
        ..Default::default()
    });
    assert_refused(
        &pack,
        "empty render layout",
        "inconsistent topology: render layout: triangle 0 uses render vertex",
    );
}

#[test]
fn a_space_may_not_share_its_name_with_another_space() {
    let mut pack = pack_contents(true);
    let copy = pack.spaces[0].clone();
    pack.spaces.push(copy);
    assert_refused(
        &pack,
        "duplicate space",
        "parametric space 1 'locomotion': two spaces have this name",
    );
}

/// Largest coordinate magnitude, or infinity when any coordinate is not finite.
fn largest(points: &[[f32; 3]]) -> f32 {
    points
        .iter()
        .flatten()
        .map(|c| if c.is_finite() { c.abs() } else { f32::INFINITY })
        .fold(0.0, f32::max)
}

/// splitmix64, so failures reproduce.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// A hostile float: NaN, infinities, huge, tiny, negative, or an ordinary value.
    fn hostile(&mut self) -> f32 {
        const SPECIAL: [f32; 10] = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            -f32::MAX,
            3e38,
            -1e30,
            1e-40,
            0.0,
            -0.0,
        ];
        match self.next() % 4 {
            0 => SPECIAL[(self.next() % SPECIAL.len() as u64) as usize],
            1 => f32::from_bits(self.next() as u32),
            _ => (self.next() % 2000) as f32 / 100.0 - 5.0,
        }
    }
}

#[test]
fn no_caller_input_makes_the_controller_leave_the_bounds() {
    let bytes = with_bridges(pack_contents(true));
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut rng = Rng(14);
    let (mut out, mut scratch) = (vec![[0.0f32; 3]; VERTICES], vec![[0.0f32; 3]; VERTICES]);
    let mut decode = ScratchBuffer::for_pack(&pack);
    let motions = [
        Motion::Space(0),
        Motion::Clip(0),
        Motion::Clip(2),
        Motion::Space(9),
        Motion::Clip(77),
    ];
    for run in 0..20 {
        let config = ControllerConfig {
            parameter_smoothing: rng.hostile(),
            parameter_rate: rng.hostile(),
            cost_weight: rng.hostile(),
        };
        let mut c = Controller::new(&pack, Motion::Space(0), config).unwrap();
        for frame in 0..400 {
            match rng.next() % 8 {
                0 => c.set_parameter([rng.hostile(), rng.hostile()]),
                1 => c.request(&pack, motions[(rng.next() % motions.len() as u64) as usize]),
                2 => c.set_rate(rng.hostile()),
                _ => {}
            }
            let dt = if rng.next().is_multiple_of(3) {
                rng.hostile()
            } else {
                1.0 / 60.0
            };
            c.advance(&pack, dt);
            c.sample(&pack, &mut out, &mut scratch, &mut decode.get()).unwrap();
            let root = c.world();
            assert!(
                root.translation.iter().all(|t| t.is_finite()) && root.yaw.abs() <= std::f64::consts::PI,
                "run {run} frame {frame}: root {root:?}"
            );
            // The walk covers at most a few metres per second of play; each hostile dt is at most
            // an hour, so after 400 steps the character is within 1e7 m.
            let far = root.translation.iter().fold(0.0f64, |m, t| m.max(t.abs())) as f32;
            assert!(far < 1e7, "run {run} frame {frame}: root at {far}");
            let extent = largest(&out);
            assert!(extent <= far + 2.0 * MAX_MAGNITUDE, "run {run} frame {frame}: {extent}");
            assert!(c.parameter().iter().all(|p| p.is_finite()), "run {run} frame {frame}");
        }
    }
}

#[test]
fn no_caller_input_makes_a_clip_player_leave_the_bounds() {
    let bytes = pack_bytes(true);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut rng = Rng(7);
    let mut out = vec![[0.0f32; 3]; VERTICES];
    for clip in 0..pack.clip_count() {
        let mut p = ClipPlayer::new(&pack, clip).unwrap();
        for _ in 0..2000 {
            match rng.next() % 6 {
                0 => p.set_rate(rng.hostile()),
                1 => p.set_time(rng.hostile() as f64),
                _ => {}
            }
            p.advance(rng.hostile());
            p.sample(&pack, &mut ScratchBuffer::for_pack(&pack).get(), &mut out)
                .unwrap();
            assert!(largest(&out) <= 10.0, "clip {clip}: {}", largest(&out));
            assert!(p.time().is_finite());
        }
    }
}

#[test]
fn views_take_any_phase_and_blend_coordinate() {
    let bytes = pack_bytes(true);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let mut rng = Rng(3);
    let mut out = vec![[0.0f32; 3]; VERTICES];
    for motion in pack.motions() {
        let view = pack.motion(motion).unwrap();
        for _ in 0..500 {
            let (u, phase) = ([rng.hostile(), rng.hostile()], rng.hostile() as f64);
            view.sample(u, phase, &mut ScratchBuffer::for_pack(&pack).get(), &mut out)
                .unwrap();
            assert!(largest(&out) <= 10.0, "{motion:?} u {u:?} phase {phase}");
            let r = view.root_at(u, phase);
            assert!(
                r.translation.iter().chain([&r.yaw]).all(|v| v.is_finite()),
                "{motion:?} {u:?} {phase}"
            );
            assert!(view.cycle_duration(u).is_finite() && view.cycle_duration(u) > 0.0);
        }
    }
}
