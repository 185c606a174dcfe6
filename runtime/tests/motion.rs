//! The motion view: a clip's and a space's frame rate, looping, cycle length, frames per cycle,
//! root path and pose, each from the one place that computes them.

mod common;

use common::*;
use surfpack_formats::write::{aligned_copy, quantize_clip};
use surfpack_runtime::{Motion, MotionView, Pack, Scratch};

/// The controller test character, with a run whose cycle is shorter than the walk's (so the
/// space's cycle depends on the blend) and a clip of one still frame.
fn pack_bytes() -> surfpack_formats::write::AlignedBytes {
    let mut contents = pack_contents(false);
    contents.spaces[0].cycle_duration = vec![1.0, 0.6];
    let still = clip_frames("walk")[..1].to_vec();
    let refs: Vec<&[[f32; 3]]> = still.iter().map(|f| f.as_slice()).collect();
    contents
        .clips
        .push(quantize_clip("still", FPS, false, VERTICES, &refs, None).unwrap().clip);
    aligned_copy(&surfpack_formats::write::encode_pack(&contents))
}

fn motion<'a>(pack: &Pack<'a>, name: &str) -> MotionView<'a> {
    pack.motion(pack.find_motion(name).unwrap()).unwrap()
}

#[test]
fn a_clip_cycles_over_its_frames_looping_or_held() {
    let bytes = pack_bytes();
    let pack = Pack::from_bytes(&bytes).unwrap();
    let (walk, jump) = (motion(&pack, "walk"), motion(&pack, "jump"));
    let MotionView::Clip(walk_clip) = walk else {
        panic!("walk is a clip");
    };
    let MotionView::Clip(jump_clip) = jump else {
        panic!("jump is a clip");
    };
    // A looping clip's cycle includes the step from its last frame back to its first.
    assert!(walk.loops());
    assert_eq!(walk_clip.span(), CYCLE_FRAMES);
    assert_eq!(walk.frames_per_cycle([0.0; 2]), CYCLE_FRAMES as f32);
    assert_eq!(walk.cycle_duration([0.0; 2]), CYCLE_FRAMES as f32 / FPS);
    assert_eq!(walk_clip.frame_at(0.5), CYCLE_FRAMES as f64 * 0.5);
    // A held clip ends on its last frame: one step fewer.
    assert!(!jump.loops());
    assert_eq!(jump_clip.span(), 19);
    assert_eq!(jump.frames_per_cycle([0.0; 2]), 19.0);
    assert_eq!(jump.cycle_duration([0.0; 2]), 19.0 / FPS);
    assert_eq!(jump_clip.frame_at(1.0), 19.0);
    assert_eq!(jump.fps(), FPS);
    assert_eq!(jump.name(), "jump");
}

#[test]
fn a_still_clip_lasts_one_frame_period() {
    let bytes = pack_bytes();
    let pack = Pack::from_bytes(&bytes).unwrap();
    let still = motion(&pack, "still");
    assert_eq!(still.frames_per_cycle([0.0; 2]), 1.0);
    assert_eq!(still.cycle_duration([0.0; 2]), 1.0 / FPS);
}

#[test]
fn a_space_cycle_lasts_the_blend_of_its_sources_cycles() {
    let bytes = pack_bytes();
    let pack = Pack::from_bytes(&bytes).unwrap();
    let space = motion(&pack, "locomotion");
    assert!(matches!(space, MotionView::Space(_)));
    assert!(space.loops());
    assert_eq!(space.fps(), FPS);
    for (u, seconds) in [(0.0, 1.0), (0.5, 0.8), (1.0, 0.6)] {
        let d = space.cycle_duration([u, 0.0]);
        assert!((d - seconds).abs() < 1e-6, "u {u}: {d} s, expected {seconds}");
        let frames = space.frames_per_cycle([u, 0.0]);
        assert!((frames - seconds * FPS).abs() < 1e-4, "u {u}: {frames} frames");
    }
}

#[test]
fn the_root_path_and_pose_follow_the_phase() {
    let bytes = pack_bytes();
    let pack = Pack::from_bytes(&bytes).unwrap();
    let (walk, jump) = (motion(&pack, "walk"), motion(&pack, "jump"));
    // One whole cycle of the walk moves the root one cycle's distance forwards.
    let z = walk.root_at([0.0; 2], 1.0).translation[2];
    assert!((z - WALK * CYCLE_FRAMES as f32 / FPS).abs() < 1e-5, "walk cycle: {z} m");
    let MotionView::Clip(jump_clip) = jump else {
        panic!("jump is a clip");
    };
    // At the phase of a stored frame the pose is that frame.
    let (mut posed, mut stored) = (vec![[0.0f32; 3]; VERTICES], vec![[0.0f32; 3]; VERTICES]);
    jump.sample([0.0; 2], 7.0 / 19.0, &mut Scratch::empty(), &mut posed)
        .unwrap();
    jump_clip.decode_frame(7, &mut Scratch::empty(), &mut stored).unwrap();
    let error = posed
        .iter()
        .zip(&stored)
        .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
        .fold(0.0f32, f32::max);
    assert!(error < 1e-5, "pose at frame 7 differs by {error}");
    // A space's pose at a source's corner is that source's.
    let space = motion(&pack, "locomotion");
    let MotionView::Clip(run) = motion(&pack, "run") else {
        panic!("run is a clip");
    };
    space
        .sample([1.0, 0.0], 0.0, &mut Scratch::empty(), &mut posed)
        .unwrap();
    run.decode_frame(0, &mut Scratch::empty(), &mut stored).unwrap();
    assert_eq!(posed, stored);
}

#[test]
fn a_motion_the_pack_lacks_has_no_view() {
    let bytes = pack_bytes();
    let pack = Pack::from_bytes(&bytes).unwrap();
    assert!(pack.motion(Motion::Clip(pack.clip_count() as u32)).is_none());
    assert!(pack.motion(Motion::Space(1)).is_none());
    assert_eq!(pack.motion_name(Motion::Space(1)), "?");
}
