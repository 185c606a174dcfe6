//! A small character with a parametric locomotion space and transitions, built by hand, for
//! the controller tests.
#![allow(dead_code)]

use surfpack_formats::write::{
    aligned_copy, code_displacements, encode_pack, previous_vertex_parents, quantize_clip, AlignedBytes,
};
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

/// The two displacement modes of the test bridges at vertex `v`, in hundredths of a metre
/// (exact on the modes' grid of 0.01).
fn bridge_modes(v: usize) -> [[i32; 3]; 2] {
    [[5, -2 * (v % 3) as i32, 0], [0, 0, 3 * (v % 2) as i32]]
}
const MODE_STEP: f32 = 0.01;

/// The mode weights of bridge frame `k` in sixteenths: a linear and a quadratic fade (exact on
/// the weights' grid of 1/16 for 4 frames).
fn bridge_weights(k: usize) -> [i32; 2] {
    let fade = (BRIDGE_FRAMES - k) as i32 * 4;
    [fade, fade * fade / 16]
}
const WEIGHT_STEP: f32 = 1.0 / 16.0;

/// The displacement of bridge frame `k` at vertex `v` (see [`with_bridges`]).
pub fn bridge_displacement(k: usize, v: usize) -> [f32; 3] {
    let (m, w) = (bridge_modes(v), bridge_weights(k));
    core::array::from_fn(|i| {
        (w[0] as f32 * WEIGHT_STEP) * (m[0][i] as f32 * MODE_STEP)
            + (w[1] as f32 * WEIGHT_STEP) * (m[1][i] as f32 * MODE_STEP)
    })
}

/// The pack with a bridge on every transition: [`bridge_displacement`], as two coded modes of
/// a basis of their own.
pub fn with_bridges(mut pack: PackContents) -> AlignedBytes {
    let modes: Vec<i32> = (0..2)
        .flat_map(|j| (0..VERTICES).flat_map(move |v| bridge_modes(v)[j]))
        .collect();
    let blocks: Vec<Vec<i32>> = pack
        .transitions
        .iter()
        .map(|_| (0..BRIDGE_FRAMES).flat_map(bridge_weights).collect())
        .collect();
    let parents = previous_vertex_parents(VERTICES);
    let (basis, streams) = code_displacements(2, &[MODE_STEP; 2], WEIGHT_STEP, (&modes, &parents), &blocks);
    pack.vertex_parents = parents;
    let index = pack.displacements.len() as u32;
    for (t, weights) in pack.transitions.iter_mut().zip(streams) {
        t.bridge = Some(surfpack_formats::Bridge {
            fps: FPS,
            frame_count: BRIDGE_FRAMES as u32,
            basis: index,
            weights,
        });
    }
    pack.displacements.push(basis);
    aligned_copy(&encode_pack(&pack))
}

/// The pack with a bridge on every transition, each on a basis of its own of two modes: bridge
/// `t`'s are [`bridge_displacement`]'s scaled by `t + 1`, so they differ and stay on the grid.
pub fn with_bridge_bases(mut pack: PackContents) -> AlignedBytes {
    let parents = previous_vertex_parents(VERTICES);
    let weights: Vec<i32> = (0..BRIDGE_FRAMES).flat_map(bridge_weights).collect();
    for t in 0..pack.transitions.len() {
        let scale = t as i32 + 1;
        let modes: Vec<i32> = (0..2)
            .flat_map(|j| (0..VERTICES).flat_map(move |v| bridge_modes(v)[j].map(|m| m * scale)))
            .collect();
        let (basis, streams) = code_displacements(
            2,
            &[MODE_STEP; 2],
            WEIGHT_STEP,
            (&modes, &parents),
            std::slice::from_ref(&weights),
        );
        pack.transitions[t].bridge = Some(surfpack_formats::Bridge {
            fps: FPS,
            frame_count: BRIDGE_FRAMES as u32,
            basis: pack.displacements.len() as u32,
            weights: streams[0].clone(),
        });
        pack.displacements.push(basis);
    }
    pack.vertex_parents = parents;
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
    // 11 samples (step 0.1) x 2 phase keys; sample s adds s * 0.001 m to every x: one mode
    // (x = 0.001 everywhere), weight s.
    let mut displacements = Vec::new();
    let corrections = with_corrections.then(|| {
        let modes: Vec<i32> = (0..VERTICES).flat_map(|_| [1, 0, 0]).collect();
        let weights: Vec<i32> = (0..11).flat_map(|s| [s, s]).collect();
        let parents = previous_vertex_parents(VERTICES);
        let (basis, mut streams) = code_displacements(1, &[0.001], 1.0, (&modes, &parents), &[weights]);
        displacements.push(basis);
        BlendCorrections {
            samples_per_cell: 10,
            phase_keys: 2,
            basis: 0,
            weights: streams.remove(0),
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
        vertex_parents: if displacements.is_empty() {
            Vec::new()
        } else {
            previous_vertex_parents(VERTICES)
        },
        displacements,
        ..Default::default()
    }
}
