//! The hybrid graph (paper sections V-B, V-C): the performer's captured locomotion as a
//! parametric space, plus a skeleton-driven clip of a motion it was never captured doing (a hop,
//! driven from MoCap through its rig with the learned space), joined by transitions both ways;
//! played by the runtime controller, with and without seamless editing.

use crate::common;

use std::path::PathBuf;

use common::max_step_over;
use surfpack_formats::write::aligned_copy;
use surfpack_offline::drive::spec::{ReferenceSpec, RigSection, SkeletonSpec};
use surfpack_offline::drive::stage::{drive_clips, DriveJob};
use surfpack_offline::drive::Deform;
use surfpack_offline::export::obj::{obj_text, ObjFrame};
use surfpack_offline::motion::seamless::SeamlessEdit;
use surfpack_offline::motion::spec::{SpaceEntry, TransitionsSection};
use surfpack_offline::motion::stage::{encode_motion_sections, MotionSummary};
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::progress::Silent;
use surfpack_offline::Character;
use surfpack_runtime::{Event, Pack};

const FPS: f32 = 30.0;

/// Walk and run (the locomotion space) captured, and the hop driven from MoCap with `learned`.
fn character(dir: &std::path::Path) -> Character {
    let p = Performer::new(2000).unwrap();
    let options = CaptureOptions::default();
    let mut character = p.character(
        "performer",
        vec![
            p.capture("walk", &Motion::Gait { speed: 1.4 }, &options),
            p.capture("run", &Motion::Gait { speed: 3.0 }, &options),
        ],
    );
    let rest: Vec<[f32; 3]> = p.mesh.positions.iter().map(|v| v.as_vec3().to_array()).collect();
    let text = obj_text(&ObjFrame {
        title: "rest",
        positions: &rest,
        uvs: None,
        triangles: p.triangles(),
    });
    std::fs::write(dir.join("rest.obj"), text).unwrap();
    std::fs::write(dir.join("rig.bvh"), p.rig_bvh()).unwrap();
    std::fs::write(dir.join("hop.bvh"), p.motion_bvh(&Motion::Jump { height: 0.25 }, 30.0)).unwrap();
    let rig = RigSection {
        reference: ReferenceSpec::Obj { obj: "rest.obj".into() },
        skeleton: SkeletonSpec::bvh("rig.bvh"),
        weights: Default::default(),
        map: Default::default(),
        variance: None,
        constraints: Default::default(),
        // No skeleton tracks: the transitions' figures are those of eq. 7 toward skinning.
        poses: Default::default(),
    };
    let job = DriveJob {
        label: "hop".into(),
        name: "hop".into(),
        source: Default::default(),
        path: dir.join("hop.bvh"),
        deform: Deform::Learned,
        fps: FPS,
        looping: false,
        frames: None,
    };
    let resolve = |w: &str| -> PathBuf { dir.join(w) };
    let (driven, _) = drive_clips(&rig, &character, &resolve, &[job], &Silent).unwrap();
    character.sequences.extend(driven);
    character
}

fn build(mut character: Character, seamless_below: f32, edit: SeamlessEdit) -> (Vec<u8>, MotionSummary) {
    let transitions = TransitionsSection {
        seamless_below,
        seamless_edit: edit,
        ..Default::default()
    };
    let space = SpaceEntry::new("locomotion", &["walk", "run"], "speed");
    let (bytes, _, summary) = encode_motion_sections(&mut character, &[space], Some(&transitions), &Silent).unwrap();
    (aligned_copy(&bytes).to_vec(), summary)
}

/// Played world frames.
type Frames = Vec<Vec<[f32; 3]>>;

/// World frames of `script`, and the frames where transitions start and finish.
fn play(pack: &Pack<'_>, script: &str, frames: usize) -> (Frames, Vec<(usize, usize)>) {
    let (out, events) = common::play_world(pack, script, FPS, frames);
    let started = events.iter().filter(|e| matches!(e.event, Event::Started { .. }));
    let finished = events.iter().filter(|e| matches!(e.event, Event::Finished { .. }));
    (out, started.zip(finished).map(|(s, f)| (s.frame, f.frame)).collect())
}

/// The character, built once for the three tests below (they differ in the build only); its
/// files are read while it is built, so their directory goes with the closure.
fn shared_character() -> Character {
    static CHARACTER: std::sync::OnceLock<Character> = std::sync::OnceLock::new();
    CHARACTER
        .get_or_init(|| character(tempfile::tempdir().unwrap().path()))
        .clone()
}

#[test]
fn locomotion_and_a_skeleton_driven_clip_link_both_ways_without_a_jump() {
    link_both_ways("plain", 0.0, SeamlessEdit::Learned);
}

#[test]
fn seamless_transitions_keyed_by_eq_7_link_locomotion_and_the_driven_clip() {
    link_both_ways("seamless, key by eq. 7", 1.0, SeamlessEdit::Learned);
}

#[test]
fn seamless_transitions_with_the_key_replaced_link_locomotion_and_the_driven_clip() {
    link_both_ways("seamless, key replaced", 1.0, SeamlessEdit::Replace);
}

/// Builds the graph with `seamless_below` and `edit`, then plays locomotion -> hop -> locomotion:
/// both transitions are found, and no per-vertex step across them is more than twice the
/// largest inside the clips.
fn link_both_ways(label: &str, below: f32, edit: SeamlessEdit) {
    let (bytes, summary) = build(shared_character(), below, edit);
    let bytes = aligned_copy(&bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let pairs: Vec<String> = summary
        .pairs
        .iter()
        .map(|p| format!("{} -> {} {:.3}", p.from_name, p.to_name, p.best_similarity))
        .collect();
    assert!(
        summary
            .pairs
            .iter()
            .any(|p| p.from_name == "locomotion" && p.to_name == "hop"),
        "{pairs:?}"
    );
    assert!(
        summary
            .pairs
            .iter()
            .any(|p| p.from_name == "hop" && p.to_name == "locomotion"),
        "{pairs:?}"
    );
    assert_eq!(summary.bridges.is_empty(), below == 0.0);
    // Inside the clips: walking at the speed used, and the hop alone.
    let (walking, _) = play(&pack, "0 play locomotion\n0 param speed 1.6\n", 90);
    let (hopping, _) = play(&pack, "0 play hop\n", 60);
    let inside = max_step_over(&walking[30..]).max(max_step_over(&hopping));
    let script = "0 play locomotion\n0 param speed 1.6\n1.0 goto hop\n3.2 goto locomotion\n";
    let (frames, transitions) = play(&pack, script, 200);
    assert_eq!(transitions.len(), 2, "locomotion -> hop -> locomotion: {transitions:?}");
    let bridge = 2 * 5 + 1;
    let across: Vec<f32> = transitions
        .iter()
        .map(|&(s, f)| max_step_over(&frames[s - 1..(f.max(s + bridge) + 2).min(frames.len())]))
        .collect();
    eprintln!(
        "{label}: largest per-vertex step into the hop {:.4} m, back to locomotion {:.4} m, inside the clips {inside:.4} m ({} bridges; {})",
        across[0],
        across[1],
        summary.bridges.len(),
        pairs.join(", ")
    );
    for a in &across {
        assert!(*a <= 2.0 * inside, "{label}: across {a} inside {inside}");
    }
}
