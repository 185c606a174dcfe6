//! Measures on played frames shared by the motion tests.
#![allow(dead_code)]

pub mod glb_rules;
pub mod pixels;

use surfpack_runtime::{Pack, ScratchBuffer};

/// Every stored frame of clip `index` of the pack `bytes`, as the runtime decodes it.
pub fn decoded_frames(bytes: &[u8], index: usize) -> Vec<Vec<[f32; 3]>> {
    let bytes = surfpack_formats::write::aligned_copy(bytes);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let clip = pack.clip(index).unwrap();
    let mut scratch = ScratchBuffer::for_pack(&pack);
    (0..clip.frame_count())
        .map(|f| {
            let mut out = vec![[0.0f32; 3]; pack.vertex_count()];
            clip.decode_frame(f, &mut scratch.get(), &mut out).unwrap();
            out
        })
        .collect()
}

/// Largest per-vertex distance between two frames.
pub fn largest_step(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
        .fold(0.0, f32::max)
}

/// Largest per-vertex step between consecutive frames.
pub fn max_step_over(frames: &[Vec<[f32; 3]>]) -> f32 {
    frames
        .windows(2)
        .map(|w| largest_step(&w[0], &w[1]))
        .fold(0.0, f32::max)
}

/// Largest per-vertex second difference `|x(t+1) - 2 x(t) + x(t-1)|` over consecutive frames:
/// what shows as a pop even when the motion itself is fast.
pub fn max_acceleration(frames: &[Vec<[f32; 3]>]) -> f32 {
    frames
        .windows(3)
        .flat_map(|w| {
            (0..w[0].len()).map(move |v| {
                let d: [f32; 3] = core::array::from_fn(|k| w[2][v][k] - 2.0 * w[1][v][k] + w[0][v][k]);
                (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
            })
        })
        .fold(0.0, f32::max)
}

pub fn centroid(p: &[[f32; 3]]) -> [f32; 3] {
    let n = p.len() as f32;
    let s = p
        .iter()
        .fold([0.0f32; 3], |a, q| [a[0] + q[0], a[1] + q[1], a[2] + q[2]]);
    [s[0] / n, s[1] / n, s[2] / n]
}

/// Bounding-box diagonal of one frame.
pub fn diagonal(frame: &[[f32; 3]]) -> f32 {
    let lo = frame
        .iter()
        .fold([f32::MAX; 3], |m, p| core::array::from_fn(|k| m[k].min(p[k])));
    let hi = frame
        .iter()
        .fold([f32::MIN; 3], |m, p| core::array::from_fn(|k| m[k].max(p[k])));
    largest_step(&[lo], &[hi])
}

/// The world-space frames `script` plays on `pack` at `fps` (`run_script` samples in world
/// space: nothing to place), and the controller's events.
pub fn play_world(
    pack: &surfpack_runtime::Pack<'_>,
    script: &str,
    fps: f32,
    frames: usize,
) -> (Vec<Vec<[f32; 3]>>, Vec<surfpack_offline::motion::script::LoggedEvent>) {
    use surfpack_offline::motion::script::{parse_script, run_script};
    let script = parse_script(script).unwrap();
    let mut out = Vec::new();
    let events = run_script(
        pack,
        &script,
        fps,
        frames,
        surfpack_runtime::ControllerConfig::default(),
        |_, p, _| {
            out.push(p.to_vec());
            Ok(())
        },
    )
    .unwrap();
    (out, events)
}
