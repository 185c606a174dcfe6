//! Animation channels: reading them, and sampling them at any time (LINEAR, STEP, CUBICSPLINE).

use crate::error::{Error, Result};
use glam::Quat;
use gltf::animation::{Interpolation, Property};

/// An animation channel, its outputs flattened (`width` floats per value).
pub(super) struct Channel {
    pub(super) node: usize,
    pub(super) property: Property,
    pub(super) interpolation: Interpolation,
    pub(super) times: Vec<f32>,
    pub(super) values: Vec<f32>,
    pub(super) width: usize,
}

pub(super) struct Animation {
    pub(super) name: String,
    pub(super) channels: Vec<Channel>,
    pub(super) start: f32,
    pub(super) end: f32,
}

/// Sample times of a bake: every `1/fps` from `start`; a looping bake stops one step before
/// `end` (the loop returns to the start), a non-looping one includes `end`.
pub fn bake_times(start: f32, end: f32, fps: f32, looping: bool) -> Vec<f32> {
    let duration = (end - start).max(0.0);
    let count = bake_count(start, end, fps, looping) as usize;
    (0..count).map(|i| start + (i as f32 / fps).min(duration)).collect()
}

/// How many frames [`bake_times`] gives, without allocating them (saturating for absurd spans).
pub fn bake_count(start: f32, end: f32, fps: f32, looping: bool) -> u64 {
    let duration = (end - start).max(0.0) as f64;
    let steps = (duration * fps as f64).round().min(u64::MAX as f64 / 2.0) as u64;
    if looping {
        steps.max(1)
    } else {
        steps + 1
    }
}

/// The value of `ch` at time `t`, clamped to the first and last keys.
pub(super) fn sample(ch: &Channel, t: f32, out: &mut Vec<f32>) {
    let w = ch.width;
    let cubic = ch.interpolation == Interpolation::CubicSpline;
    // For CUBICSPLINE each key stores [in-tangent, value, out-tangent].
    let value = |k: usize| -> &[f32] {
        let stride = if cubic { 3 * w } else { w };
        let start = k * stride + if cubic { w } else { 0 };
        &ch.values[start..start + w]
    };
    out.clear();
    let last = ch.times.len() - 1;
    if t <= ch.times[0] || last == 0 {
        out.extend_from_slice(value(0));
        return;
    }
    if t >= ch.times[last] {
        out.extend_from_slice(value(last));
        return;
    }
    // The key interval [k, k + 1] holding t.
    let k = ch.times.partition_point(|&x| x <= t) - 1;
    let (t0, t1) = (ch.times[k], ch.times[k + 1]);
    let dt = t1 - t0;
    let s = if dt > 0.0 { (t - t0) / dt } else { 0.0 };
    match ch.interpolation {
        Interpolation::Step => out.extend_from_slice(value(k)),
        Interpolation::Linear => {
            if ch.property == Property::Rotation {
                let a = Quat::from_slice(value(k));
                let b = Quat::from_slice(value(k + 1));
                out.extend_from_slice(&a.slerp(b, s).to_array());
            } else {
                out.extend(value(k).iter().zip(value(k + 1)).map(|(a, b)| a + (b - a) * s));
            }
        }
        Interpolation::CubicSpline => {
            let b_k = &ch.values[k * 3 * w + 2 * w..k * 3 * w + 3 * w]; // out-tangent of k
            let a_k1 = &ch.values[(k + 1) * 3 * w..(k + 1) * 3 * w + w]; // in-tangent of k + 1
            let (v0, v1) = (value(k), value(k + 1));
            let (s2, s3) = (s * s, s * s * s);
            let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
            let h10 = s3 - 2.0 * s2 + s;
            let h01 = -2.0 * s3 + 3.0 * s2;
            let h11 = s3 - s2;
            out.extend((0..w).map(|i| h00 * v0[i] + h10 * dt * b_k[i] + h01 * v1[i] + h11 * dt * a_k1[i]));
            if ch.property == Property::Rotation {
                let q = Quat::from_slice(out).normalize();
                out.copy_from_slice(&q.to_array());
            }
        }
    }
}

pub(super) fn read_animation<'a, 's, F>(a: &gltf::Animation<'a>, get: &F, name: String) -> Result<Animation>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    use gltf::animation::util::ReadOutputs;
    let mut channels = Vec::new();
    for ch in a.channels() {
        let reader = ch.reader(get.clone());
        let times: Vec<f32> = reader
            .read_inputs()
            .ok_or_else(|| Error::malformed(format!("channel {}: no input times", ch.index())))?
            .collect();
        let (values, width): (Vec<f32>, usize) = match reader.read_outputs() {
            Some(ReadOutputs::Translations(it)) => (it.flatten().collect(), 3),
            Some(ReadOutputs::Scales(it)) => (it.flatten().collect(), 3),
            Some(ReadOutputs::Rotations(it)) => (it.into_f32().flatten().collect(), 4),
            Some(ReadOutputs::MorphTargetWeights(it)) => {
                let values: Vec<f32> = it.into_f32().collect();
                let per_key = if ch.sampler().interpolation() == Interpolation::CubicSpline {
                    3 * times.len()
                } else {
                    times.len()
                };
                if per_key == 0 || !values.len().is_multiple_of(per_key) {
                    return Err(Error::malformed(format!(
                        "channel {}: {} weights for {} keys",
                        ch.index(),
                        values.len(),
                        times.len()
                    )));
                }
                let width = values.len() / per_key;
                (values, width)
            }
            None => return Err(Error::malformed(format!("channel {}: no output values", ch.index()))),
        };
        if times.is_empty() {
            return Err(Error::malformed(format!("channel {}: no keys", ch.index())));
        }
        if times.windows(2).any(|w| w[1] < w[0]) || times.iter().any(|t| !t.is_finite()) {
            return Err(Error::malformed(format!(
                "channel {}: key times are not increasing",
                ch.index()
            )));
        }
        let interpolation = ch.sampler().interpolation();
        let per_key = if interpolation == Interpolation::CubicSpline {
            3
        } else {
            1
        };
        if values.len() != times.len() * per_key * width {
            return Err(Error::malformed(format!(
                "channel {}: {} output values for {} keys of width {width}",
                ch.index(),
                values.len(),
                times.len()
            )));
        }
        channels.push(Channel {
            node: ch.target().node().index(),
            property: ch.target().property(),
            interpolation,
            times,
            values,
            width,
        });
    }
    if channels.is_empty() {
        return Err(Error::malformed("no channels"));
    }
    let start = channels.iter().map(|c| c.times[0]).fold(f32::INFINITY, f32::min);
    let end = channels
        .iter()
        .map(|c| *c.times.last().unwrap())
        .fold(f32::NEG_INFINITY, f32::max);
    Ok(Animation {
        name,
        channels,
        start,
        end,
    })
}
