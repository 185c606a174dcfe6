//! Ground speed of a motion that plays in place (no root motion): the speed at which the feet
//! move back under the body while they are on the ground, which is the speed the body would
//! move at over the ground if the feet did not slide.
//!
//! Over one cycle, sampled evenly in phase: a phase has ground contact when its lowest point is
//! within 2% of the body's height (Y up) of the lowest point of the whole cycle (a run's flight
//! phases have none); its contact vertices are those within 2% of the height of that phase's
//! lowest point, weighted by how close to it they are, each phase's weights summing
//! to one. The ground velocity is the weighted median (per horizontal component) of their
//! horizontal velocities, and the speed is the weighted median of those velocities along it: a
//! swing foot skimming the ground or a heel peeling off are outvoted by the planted sole.

use crate::error::{Error, Result};

/// Contact: within this fraction of the body's height of the lowest point (of the phase for
/// contact vertices, of the cycle for contact phases).
const CONTACT_BAND: f32 = 0.02;
/// Phases sampled over the cycle.
const SAMPLES: usize = 96;
/// A contact velocity agrees with the ground velocity when it points within 45 degrees of it and
/// is at least this share of the ground speed; below [`STILL`] body heights per second the pose
/// stands still, and agreeing contact is still too.
const MIN_SHARE_OF_SPEED: f32 = 0.25;
const STILL: f32 = 0.02;
/// The least share of the cycle with ground contact, and of the contact weight that agrees.
const MIN_CONTACT_SHARE: f32 = 0.1;
const MIN_AGREEING_SHARE: f32 = 0.5;

/// What [`ground_speed`] measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundSpeed {
    /// Scene units per second.
    pub speed: f32,
    /// Unit ground-plane direction the body moves in, `[x, z]` (opposite to the planted feet).
    pub forward: [f32; 2],
    /// Share of the sampled phases with ground contact.
    pub contact_share: f32,
    /// Share of the contact weight whose velocity agrees with the ground velocity.
    pub agreeing_share: f32,
}

/// Measures the ground speed of one cycle of `cycle_duration` seconds; `sample(phase, out)`
/// fills the mesh at `phase` in `[0, 1]`. Fails, saying why, when the cycle has no usable ground
/// contact: the lowest point is off the ground most of the cycle, or the lowest vertices do not
/// move together (nothing is planted).
pub fn ground_speed(
    sample: &mut dyn FnMut(f32, &mut [[f32; 3]]),
    cycle_duration: f32,
    vertex_count: usize,
) -> Result<GroundSpeed> {
    if vertex_count == 0 || !(cycle_duration.is_finite() && cycle_duration > 0.0) {
        return Err(Error::solve(format!(
            "no ground speed: empty mesh or cycle of {cycle_duration} s"
        )));
    }
    let frames: Vec<Vec<[f32; 3]>> = (0..=SAMPLES)
        .map(|k| {
            let mut out = vec![[0.0f32; 3]; vertex_count];
            sample(k as f32 / SAMPLES as f32, &mut out);
            out
        })
        .collect();
    let lowest: Vec<f32> = frames
        .iter()
        .map(|f| f.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min))
        .collect();
    let ground = lowest.iter().copied().fold(f32::INFINITY, f32::min);
    let top = frames[0].iter().map(|p| p[1]).fold(f32::NEG_INFINITY, f32::max);
    let height = top - lowest[0];
    if !(height.is_finite() && height > 0.0) {
        return Err(Error::solve("no ground speed: the mesh has no height"));
    }
    let band = CONTACT_BAND * height;
    let dt = cycle_duration / SAMPLES as f32;
    // (velocity x, velocity z, weight) of every contact vertex at every contact phase.
    let mut contacts: Vec<(f32, f32, f32)> = Vec::new();
    let mut contact_phases = 0usize;
    for k in 0..=SAMPLES {
        if lowest[k] > ground + band {
            continue;
        }
        contact_phases += 1;
        let (a, b) = (k.saturating_sub(1), (k + 1).min(SAMPLES));
        let span = (b - a) as f32 * dt;
        let first = contacts.len();
        let mut total = 0.0f32;
        for (v, p) in frames[k].iter().enumerate() {
            let w = 1.0 - (p[1] - lowest[k]) / band;
            if w <= 0.0 {
                continue;
            }
            let (pa, pb) = (frames[a][v], frames[b][v]);
            contacts.push(((pb[0] - pa[0]) / span, (pb[2] - pa[2]) / span, w));
            total += w;
        }
        for c in &mut contacts[first..] {
            c.2 /= total;
        }
    }
    let contact_share = contact_phases as f32 / (SAMPLES + 1) as f32;
    if contact_share < MIN_CONTACT_SHARE {
        return Err(Error::solve(format!(
            "no ground contact: the lowest point is on the ground for {:.0}% of the cycle, at least {:.0}% needed",
            100.0 * contact_share,
            100.0 * MIN_CONTACT_SHARE
        )));
    }
    let ground_velocity = [
        weighted_median(contacts.iter().map(|c| (c.0, c.2)).collect()),
        weighted_median(contacts.iter().map(|c| (c.1, c.2)).collect()),
    ];
    let length = (ground_velocity[0].powi(2) + ground_velocity[1].powi(2)).sqrt();
    let total: f32 = contacts.iter().map(|c| c.2).sum();
    let still = STILL * height;
    // The feet move backward; the body forward. A standing pose keeps +Z (the glTF facing).
    let (forward, speed, agreeing) = if length > still {
        let back = [ground_velocity[0] / length, ground_velocity[1] / length];
        let along: Vec<(f32, f32)> = contacts.iter().map(|c| (c.0 * back[0] + c.1 * back[1], c.2)).collect();
        let speed = weighted_median(along.clone()).max(0.0);
        // Agreeing: moving backward, within 45 degrees of the ground velocity.
        let agreeing: f32 = contacts
            .iter()
            .zip(&along)
            .filter(|(c, a)| {
                a.0 >= MIN_SHARE_OF_SPEED * speed && a.0 >= (c.0.hypot(c.1)) * core::f32::consts::FRAC_1_SQRT_2
            })
            .map(|(c, _)| c.2)
            .sum();
        ([-back[0], -back[1]], speed, agreeing)
    } else {
        let agreeing: f32 = contacts
            .iter()
            .filter(|c| c.0.hypot(c.1) <= 2.0 * still)
            .map(|c| c.2)
            .sum();
        ([0.0, 1.0], 0.0, agreeing)
    };
    // (`abs`: an empty float sum is -0.)
    let agreeing_share = (agreeing / total).abs();
    if agreeing_share < MIN_AGREEING_SHARE {
        return Err(Error::solve(format!(
            "no planted feet: only {:.0}% of the ground contact moves with the median ground velocity, at least {:.0}% needed",
            100.0 * agreeing_share,
            100.0 * MIN_AGREEING_SHARE
        )));
    }
    Ok(GroundSpeed {
        speed,
        forward,
        contact_share,
        agreeing_share,
    })
}

/// The value at which half the weight lies on either side.
fn weighted_median(mut values: Vec<(f32, f32)>) -> f32 {
    values.sort_by(|a, b| a.0.total_cmp(&b.0));
    let half = 0.5 * values.iter().map(|v| v.1).sum::<f32>();
    let mut below = 0.0;
    for &(v, w) in &values {
        below += w;
        if below >= half {
            return v;
        }
    }
    values.last().map_or(0.0, |v| v.0)
}

/// The mesh of `frames` (a clip at `fps`, looping or not) at fractional frame `f`, linearly
/// interpolated: the sampler for a source clip before it is in a pack.
pub fn frame_at(frames: &[Vec<[f32; 3]>], looping: bool, f: f32, out: &mut [[f32; 3]]) {
    let n = frames.len();
    let f = f.max(0.0);
    let i = f.floor() as usize;
    let t = f - i as f32;
    let (a, b) = if looping {
        (i % n, (i + 1) % n)
    } else {
        (i.min(n - 1), (i + 1).min(n - 1))
    };
    for ((o, p), q) in out.iter_mut().zip(&frames[a]).zip(&frames[b]) {
        *o = core::array::from_fn(|k| p[k] + (q[k] - p[k]) * t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A block body over two point feet, each planted for `duty` of the cycle and moving back at
    /// `speed` while planted, swinging forward (and up) otherwise.
    fn biped(speed: f32, duty: f32, phase: f32, out: &mut [[f32; 3]]) {
        let duration = 1.0;
        let stride = speed * duty * duration;
        for (foot, offset) in [(0usize, 0.0f32), (1, 0.5)] {
            let p = (phase + offset).rem_euclid(1.0);
            let (z, y) = if p < duty {
                (stride * (0.5 - p / duty), 0.0)
            } else {
                let s = (p - duty) / (1.0 - duty);
                (stride * (s - 0.5), 0.2 * (core::f32::consts::PI * s).sin())
            };
            out[foot] = [foot as f32 * 0.3, y, z];
        }
        for (v, o) in out.iter_mut().enumerate().skip(2) {
            *o = [(v % 3) as f32 * 0.2, 0.5 + (v % 5) as f32 * 0.3, (v % 2) as f32 * 0.2];
        }
    }

    #[test]
    fn measures_the_planted_feet_and_refuses_a_body_off_the_ground() {
        for (speed, duty) in [(1.2f32, 0.6f32), (3.5, 0.35)] {
            let g = ground_speed(&mut |p, out| biped(speed, duty, p, out), 1.0, 12).unwrap();
            assert!((g.speed - speed).abs() < 0.02 * speed, "{speed}: {g:?}");
            assert!(g.forward[1] > 0.999, "{g:?}");
        }
        // Floating: the lowest point rises steadily over the cycle, so it is near the ground
        // only at the start.
        let err = ground_speed(
            &mut |p, out| {
                biped(1.0, 0.6, p, out);
                for o in out.iter_mut() {
                    o[1] += 2.0 * p;
                }
            },
            1.0,
            12,
        )
        .unwrap_err();
        assert!(err.to_string().contains("no ground contact"), "{err}");
        // Shuffling: every low vertex moves its own way.
        let err = ground_speed(
            &mut |p, out| {
                for (v, o) in out.iter_mut().enumerate() {
                    let a = v as f32 * 2.4 + 6.0 * p;
                    *o = [a.cos(), if v < 8 { 0.0 } else { 1.0 + v as f32 }, a.sin()];
                }
            },
            1.0,
            12,
        )
        .unwrap_err();
        assert!(err.to_string().contains("no planted feet"), "{err}");
    }
}
