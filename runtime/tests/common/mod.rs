//! A small character with a parametric locomotion space and transitions, built by hand, for
//! the controller tests.
#![allow(dead_code)]

use surfpack_formats::write::{aligned_copy, encode_pack, quantize_clip, AlignedBytes};
use surfpack_formats::{
    BlendCorrections, Motion, PackContents, ParameterAxis, ParametricSpace, RootKey, Topology, Transition,
};

pub const VERTICES: usize = 64;
pub const FPS: f32 = 30.0;
pub const CYCLE_FRAMES: usize = 30;
/// Speeds (m/s) of the two sources: walk and run, both with a 1 s cycle.
pub const WALK: f32 = 1.2;
pub const RUN: f32 = 3.5;

/// A "body": a column of vertices whose shape swings with the phase; `stride` scales the swing.
fn frames(stride: f32, count: usize, lift: f32) -> Vec<Vec<[f32; 3]>> {
    (0..count)
        .map(|f| {
            let phase = f as f32 / count as f32 * core::f32::consts::TAU;
            (0..VERTICES)
                .map(|v| {
                    let h = v as f32 / VERTICES as f32 * 1.8;
                    [
                        stride * 0.2 * (phase + h).sin(),
                        h + lift * (phase * 0.5).sin().abs(),
                        0.1 * (v % 2) as f32,
                    ]
                })
                .collect()
        })
        .collect()
}

fn root_track(speed: f32, count: usize) -> Vec<RootKey> {
    (0..count)
        .map(|f| RootKey {
            translation: [0.0, 0.0, speed * f as f32 / FPS],
            yaw: 0.0,
        })
        .collect()
}

pub fn clip_frames(name: &str) -> Vec<Vec<[f32; 3]>> {
    match name {
        "walk" => frames(1.0, CYCLE_FRAMES, 0.0),
        "run" => frames(2.0, CYCLE_FRAMES, 0.0),
        _ => frames(0.5, 20, 0.6),
    }
}

pub fn pack_bytes(with_corrections: bool) -> AlignedBytes {
    aligned_copy(&encode_pack(&pack_contents(with_corrections)))
}

pub const BRIDGE_FRAMES: usize = 4;

/// The two displacement modes of the test bridges at vertex `v`, and their largest components.
fn bridge_modes(v: usize) -> [[f32; 3]; 2] {
    [[0.05, -0.02 * (v % 3) as f32, 0.0], [0.0, 0.0, 0.03 * (v % 2) as f32]]
}
const MODE_SCALE: [f32; 2] = [0.05, 0.03];

/// The mode weights of bridge frame `k`: a linear and a quadratic fade.
fn bridge_weights(k: usize) -> [f32; 2] {
    let fade = 1.0 - k as f32 / BRIDGE_FRAMES as f32;
    [fade, fade * fade]
}

/// The displacement of bridge frame `k` at vertex `v` (see [`with_bridges`]).
pub fn bridge_displacement(k: usize, v: usize) -> [f32; 3] {
    let (m, w) = (bridge_modes(v), bridge_weights(k));
    core::array::from_fn(|i| w[0] * m[0][i] + w[1] * m[1][i])
}

/// The pack with a bridge on every transition: [`bridge_displacement`], as two quantized modes.
pub fn with_bridges(mut pack: PackContents) -> AlignedBytes {
    let modes: Vec<i16> = (0..2)
        .flat_map(|j| {
            (0..VERTICES).flat_map(move |v| bridge_modes(v)[j].map(|x| (x / MODE_SCALE[j] * 32767.0).round() as i16))
        })
        .collect();
    for t in &mut pack.transitions {
        t.bridge = Some(surfpack_formats::Bridge {
            fps: FPS,
            frame_count: BRIDGE_FRAMES as u32,
            mode_scale: MODE_SCALE.to_vec(),
            modes: modes.clone(),
            weights: (0..BRIDGE_FRAMES).flat_map(bridge_weights).collect(),
        });
    }
    aligned_copy(&encode_pack(&pack))
}

pub fn pack_contents(with_corrections: bool) -> PackContents {
    let mut clips = Vec::new();
    for (name, speed, looping) in [("walk", WALK, true), ("run", RUN, true), ("jump", 0.0, false)] {
        let f = clip_frames(name);
        let refs: Vec<&[[f32; 3]]> = f.iter().map(|x| x.as_slice()).collect();
        let roots = root_track(speed, f.len());
        clips.push(
            quantize_clip(name, FPS, looping, VERTICES, &refs, Some(&roots))
                .unwrap()
                .clip,
        );
    }
    let p = 10u32;
    let phase_to_frame: Vec<f32> = (0..2)
        .flat_map(|_| (0..=p).map(|k| k as f32 / p as f32 * CYCLE_FRAMES as f32))
        .collect();
    let root_path: Vec<RootKey> = [WALK, RUN]
        .iter()
        .flat_map(|&s| {
            (0..=p).map(move |k| RootKey {
                translation: [0.0, 0.0, s * k as f32 / p as f32],
                yaw: 0.0,
            })
        })
        .collect();
    // Equal 1 s cycles: speed is linear in u, so the inverse map is a straight line.
    let inverse_map = vec![[0.0, 0.0], [1.0, 0.0]];
    let corrections = with_corrections.then(|| {
        // 11 samples (step 0.1) x 2 phase keys; sample s adds s * 0.001 m to every x.
        let samples = 11;
        let mut scale = Vec::new();
        let mut data = Vec::new();
        for s in 0..samples {
            for _k in 0..2 {
                scale.push(s as f32 * 0.001);
                for _v in 0..VERTICES {
                    data.extend_from_slice(&[32767i16, 0, 0]);
                }
            }
        }
        BlendCorrections {
            samples_per_cell: 10,
            phase_keys: 2,
            scale,
            data,
        }
    });
    let space = ParametricSpace {
        name: "locomotion".into(),
        sources: vec![0, 1],
        grid: [2, 1],
        parameters: vec![ParameterAxis {
            name: "speed".into(),
            min: WALK,
            max: RUN,
            unit: "m/s".into(),
        }],
        phase_samples: p,
        phase_to_frame,
        cycle_duration: vec![1.0, 1.0],
        root_path,
        inverse_grid: [2, 1],
        inverse_map,
        corrections,
    };
    let transition = |from, to, source_phase: f32, target_phase: f32| Transition {
        from,
        to,
        source_phase,
        source_u_min: [0.0; 2],
        source_u_max: [1.0, 0.0],
        target_phase,
        target_u: [0.3, 0.0],
        window: 5,
        cost: 0.1,
        align_yaw: 0.0,
        bridge: None,
    };
    let transitions = vec![
        transition(Motion::Space(0), Motion::Clip(2), 0.25, 0.0),
        transition(Motion::Space(0), Motion::Clip(2), 0.75, 0.0),
        transition(Motion::Clip(2), Motion::Space(0), 1.0, 0.0),
    ];
    PackContents {
        name: "column".into(),
        topology: Topology {
            vertex_count: VERTICES as u32,
            triangles: (0..VERTICES as u32 - 2).map(|i| [i, i + 1, i + 2]).collect(),
            render: None,
        },
        clips,
        spaces: vec![space],
        transitions,
        ..Default::default()
    }
}
