//! Long runs: the controller driven with random parameters and requests, advanced every frame at
//! 60 fps for simulated days or weeks (no sleeping), the mesh sampled at a sparse subset of
//! frames. Checks that everything stays finite and bounded, and measures the precision the mesh
//! keeps as the character walks far from the origin: at a sampled frame with no blend or bridge
//! running, the world-space frame (sampled relative to an origin rebased near the character,
//! [`Controller::sample_relative_to`]) is taken back into the root's frame in `f64` and compared
//! with the same pose sampled at the origin ([`surfpack_runtime::MotionView::sample`]). The
//! `f32` world-space [`Controller::sample`] is measured the same way for contrast.

use crate::fuzz::Rng;
use surfpack_runtime::{Controller, ControllerConfig, Motion, Pack, ScratchBuffer};

/// What a soak found.
#[derive(Debug, Clone, Default)]
pub struct SoakReport {
    pub frames: u64,
    pub simulated_seconds: f64,
    /// Frames whose mesh was sampled and checked.
    pub samples: u64,
    /// Largest distance of the root from the origin.
    pub farthest: f64,
    /// Largest mesh error (pack units) against the pose at the origin, over the first and the
    /// last tenth of the run, sampling relative to a rebased origin.
    pub error_start: f64,
    pub error_end: f64,
    /// The same at the end with `f32` world coordinates (`Controller::sample`).
    pub error_end_f32_world: f64,
    /// Transitions started.
    pub transitions: u64,
    /// Anything non-finite or out of bounds (0 when all is well).
    pub failures: u64,
    pub first_failure: Option<String>,
}

/// Drives a controller over `pack` for `seconds` of simulated time at 60 fps, sampling the mesh
/// every `sample_every` frames.
pub fn soak(pack: &Pack<'_>, seconds: f64, sample_every: u64, seed: u64) -> SoakReport {
    const DT: f32 = 1.0 / 60.0;
    let mut rng = Rng(seed);
    let n = pack.vertex_count();
    let motions: Vec<Motion> = pack.graph_motions().collect();
    let start = motions.first().copied().expect("a motion");
    let mut c = Controller::new(pack, start, ControllerConfig::default()).expect("controller");
    let (mut out, mut blend, mut pose) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    let mut scratch = ScratchBuffer::for_pack(pack);
    let mut r = SoakReport::default();
    let frames = (seconds * 60.0) as u64;
    let tenth = frames / 10;
    // Keep walking most of the time (the space, if any, is the first motion), so the root
    // travels as far as a kiosk's character would.
    let ranges: Vec<(f32, f32)> = pack
        .space(0)
        .map(|s| {
            (0..s.dimensions())
                .filter_map(|a| s.parameter(a).map(|(_, lo, hi)| (lo, hi)))
                .collect()
        })
        .unwrap_or_default();
    for frame in 0..frames {
        if frame % 600 == 0 {
            match rng.below(10) {
                0 => c.request(pack, motions[rng.below(motions.len())]),
                1..=3 => c.request(pack, start),
                _ => {}
            }
            let p: Vec<f32> = ranges
                .iter()
                .map(|&(lo, hi)| lo + (hi - lo) * (rng.below(1001) as f32 / 1000.0))
                .collect();
            c.set_parameter([p.first().copied().unwrap_or(0.0), p.get(1).copied().unwrap_or(0.0)]);
        }
        c.advance(pack, DT);
        while let Some(e) = c.poll_event() {
            if matches!(e, surfpack_runtime::Event::Started { .. }) {
                r.transitions += 1;
            }
        }
        let world = c.world();
        let far = world.translation.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        r.farthest = r.farthest.max(far);
        if !(far.is_finite() && world.yaw.abs() <= std::f64::consts::PI) {
            fail(&mut r, format!("frame {frame}: world root {world:?}"));
        }
        let at_end = frame >= frames - tenth.max(1);
        let sampled = frame % sample_every == 0 || frame + 1 == frames;
        if !sampled {
            continue;
        }
        r.samples += 1;
        // A camera's origin: the root rounded to a 64-unit lattice (rebased as it moves).
        let origin = world.translation.map(|t| (t / 64.0).round() * 64.0);
        if let Err(e) = c.sample_relative_to(origin, pack, &mut out, &mut blend, &mut scratch.get()) {
            fail(&mut r, format!("frame {frame}: {e}"));
            continue;
        }
        if out.iter().flatten().any(|v| !v.is_finite() || v.abs() > 1e7) {
            fail(
                &mut r,
                format!("frame {frame}: a coordinate is not finite or beyond 1e7"),
            );
        }
        let steady = c.blend_progress().is_none() && !c.bridging();
        if !(steady && (frame < tenth || at_end)) {
            continue;
        }
        let state = *c.current();
        let view = pack.motion(state.motion).expect("motion");
        if view
            .sample(state.u, state.phase, &mut scratch.get(), &mut pose)
            .is_err()
        {
            continue;
        }
        let e = error_in_root_frame(&out, origin, &world, &pose);
        if frame < tenth {
            r.error_start = r.error_start.max(e);
        } else {
            r.error_end = r.error_end.max(e);
            if c.sample(pack, &mut out, &mut blend, &mut scratch.get()).is_ok() {
                let e32 = error_in_root_frame(&out, [0.0; 3], &world, &pose);
                r.error_end_f32_world = r.error_end_f32_world.max(e32);
            }
        }
    }
    r.frames = frames;
    r.simulated_seconds = frames as f64 / 60.0;
    r
}

fn fail(r: &mut SoakReport, what: String) {
    r.failures += 1;
    if r.first_failure.is_none() {
        r.first_failure = Some(what);
    }
}

/// Largest distance between `world_points` (relative to `origin`) taken back into the root's
/// frame in f64 and the root-relative `pose`.
fn error_in_root_frame(
    world_points: &[[f32; 3]],
    origin: [f64; 3],
    world: &surfpack_runtime::root::World,
    pose: &[[f32; 3]],
) -> f64 {
    let (s, c) = world.yaw.sin_cos();
    world_points
        .iter()
        .zip(pose)
        .map(|(p, q)| {
            let d: [f64; 3] = std::array::from_fn(|a| p[a] as f64 + origin[a] - world.translation[a]);
            // Inverse of the heading rotation (root::rotate_y by -yaw).
            let local = [c * d[0] - s * d[2], d[1], s * d[0] + c * d[2]];
            (0..3).map(|a| (local[a] - q[a] as f64).powi(2)).sum::<f64>().sqrt()
        })
        .fold(0.0, f64::max)
}
