//! Parametric spaces at run time: parameter to blend coordinate, blend weights, the hybrid
//! blend (linear blend of time-aligned sources plus precomputed nonlinear corrections), cycle
//! duration and root path.

use crate::{root, Pack, SampleError, Scratch};
use surfpack_formats::coding;
use surfpack_formats::{ArchivedParametricSpace, RootKey};

/// Up to four weighted sources (bilinear on the source grid).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Weights {
    /// Source index within the space (not the clip index).
    pub sources: [u16; 4],
    pub weights: [f32; 4],
    pub count: u8,
}

impl Weights {
    pub fn iter(&self) -> impl Iterator<Item = (usize, f32)> + '_ {
        (0..self.count as usize).map(|i| (self.sources[i] as usize, self.weights[i]))
    }
}

/// One parametric space of a validated pack.
#[derive(Clone, Copy)]
pub struct SpaceView<'a> {
    pub(crate) space: &'a ArchivedParametricSpace,
    pub(crate) pack: Pack<'a>,
    pub(crate) index: usize,
}

/// Splits `x` in `[0, cells]` (clamped; NaN counts as 0) into a cell index and the fraction
/// inside it.
fn cell(x: f32, cells: usize) -> (usize, f32) {
    if cells == 0 || x.is_nan() {
        return (0, 0.0);
    }
    let x = x.clamp(0.0, cells as f32);
    let i = (libm::floorf(x) as usize).min(cells - 1);
    (i, x - i as f32)
}

/// Bilinear interpolation at point `x` (in lattice units, clamped) of a `size[0]` x `size[1]`
/// lattice: the row-major index and weight of each of the (up to four) surrounding lattice
/// points with a positive weight.
fn bilinear(x: [f32; 2], size: [usize; 2]) -> impl Iterator<Item = (usize, f32)> {
    let (i, a) = cell(x[0], size[0] - 1);
    let (j, b) = cell(x[1], size[1] - 1);
    let corners = [
        (i, j, (1.0 - a) * (1.0 - b)),
        (i + 1, j, a * (1.0 - b)),
        (i, j + 1, (1.0 - a) * b),
        (i + 1, j + 1, a * b),
    ];
    corners
        .into_iter()
        .filter(move |&(ci, cj, w)| w > 0.0 && ci < size[0] && cj < size[1])
        .map(move |(ci, cj, w)| (cj * size[0] + ci, w))
}

/// The two correction keys around `phase` and the weight of the second, for `keys` phase keys
/// (at least 1). A looping space's keys sit at `k / keys` and wrap from the last to the first; a
/// space that plays once has them at `k / (keys - 1)`, first at its start and last at its end,
/// and does not wrap.
pub fn correction_keys(phase: f32, keys: usize, looping: bool) -> (usize, usize, f32) {
    // NaN counts as 0 and an infinite phase as the cycle's start, so no phase gives NaN weights.
    let phase = if phase.is_nan() { 0.0 } else { phase };
    if looping || keys < 2 {
        let cycle = phase - libm::floorf(phase);
        let kx = if cycle.is_finite() { cycle } else { 0.0 } * keys as f32;
        let k0 = (libm::floorf(kx) as usize).min(keys.saturating_sub(1));
        (k0, (k0 + 1) % keys.max(1), kx - k0 as f32)
    } else {
        let kx = phase.clamp(0.0, 1.0) * (keys - 1) as f32;
        let k0 = (libm::floorf(kx) as usize).min(keys - 2);
        (k0, k0 + 1, kx - k0 as f32)
    }
}

/// The phase of correction key `k` of `keys` (see [`correction_keys`]).
pub fn correction_key_phase(k: usize, keys: usize, looping: bool) -> f32 {
    if looping || keys < 2 {
        k as f32 / keys.max(1) as f32
    } else {
        k as f32 / (keys - 1) as f32
    }
}

impl<'a> SpaceView<'a> {
    pub fn name(&self) -> &'a str {
        self.space.name.as_str()
    }
    /// 1 or 2.
    pub fn dimensions(&self) -> usize {
        self.space.parameters.len()
    }
    /// Name and range of parameter `axis`.
    pub fn parameter(&self, axis: usize) -> Option<(&'a str, f32, f32)> {
        let p = self.space.parameters.get(axis)?;
        Some((p.name.as_str(), p.min.to_native(), p.max.to_native()))
    }
    /// The unit of parameter `axis` for display (`m/s`); empty when the build did not say.
    pub fn parameter_unit(&self, axis: usize) -> Option<&'a str> {
        self.space.parameters.get(axis).map(|p| p.unit.as_str())
    }
    pub fn grid(&self) -> [usize; 2] {
        self.space.grid.map(|g| g.to_native() as usize)
    }
    pub fn source_count(&self) -> usize {
        self.space.sources.len()
    }
    /// Clip index of source `i`.
    pub fn source_clip(&self, i: usize) -> usize {
        self.space.sources[i].to_native() as usize
    }

    /// Whether the space comes round again after its cycle: when its sources loop. A space of
    /// clips that play once (jumps of several heights) plays once, from its first phase to its
    /// last.
    pub fn looping(&self) -> bool {
        (0..self.source_count()).all(|s| self.pack.clip(self.source_clip(s)).is_some_and(|c| c.looping()))
    }

    /// The blend coordinate that gives parameter value `p` (clamped to the ranges), read from
    /// the inverse map by (bi)linear interpolation.
    pub fn u_for(&self, p: [f32; 2]) -> [f32; 2] {
        let [n0, n1] = self.space.inverse_grid.map(|g| g.to_native() as usize);
        let frac = |axis: usize, cells: usize| -> (usize, f32) {
            match self.parameter(axis) {
                Some((_, min, max)) if max > min => cell((p[axis] - min) / (max - min) * cells as f32, cells),
                _ => (0, 0.0),
            }
        };
        let (i, a) = frac(0, n0 - 1);
        let (j, b) = if n1 > 1 { frac(1, n1 - 1) } else { (0, 0.0) };
        let at = |i: usize, j: usize| self.space.inverse_map[j.min(n1 - 1) * n0 + i.min(n0 - 1)].map(|v| v.to_native());
        let (u00, u10, u01, u11) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
        core::array::from_fn(|k| {
            let lo = u00[k] + (u10[k] - u00[k]) * a;
            let hi = u01[k] + (u11[k] - u01[k]) * a;
            lo + (hi - lo) * b
        })
    }

    /// Bilinear source weights at blend coordinate `u`.
    pub fn weights(&self, u: [f32; 2]) -> Weights {
        let [g0, g1] = self.grid();
        let mut w = Weights::default();
        for (source, weight) in bilinear(u, [g0, g1]) {
            let n = w.count as usize;
            w.sources[n] = source as u16;
            w.weights[n] = weight;
            w.count += 1;
        }
        if w.count == 0 {
            // u on a corner exactly with zero weights cannot happen, but stay total.
            w.count = 1;
            w.weights[0] = 1.0;
        }
        w
    }

    /// Seconds per cycle of the blend.
    pub fn cycle_duration(&self, w: &Weights) -> f32 {
        w.iter()
            .map(|(s, wt)| self.space.cycle_duration[s].to_native() * wt)
            .sum()
    }

    fn phase_samples(&self) -> usize {
        self.space.phase_samples.to_native() as usize
    }

    /// Blended root placement at `phase` in `[0, 1]`, relative to the cycle start.
    pub fn root_at(&self, w: &Weights, phase: f32) -> RootKey {
        let p = self.phase_samples();
        let (k, t) = cell(phase * p as f32, p);
        let mut out = RootKey::default();
        for (s, wt) in w.iter() {
            let path = &self.space.root_path[s * (p + 1)..(s + 1) * (p + 1)];
            let key = |e: usize| RootKey {
                translation: path[e].translation.map(|v| v.to_native()),
                yaw: path[e].yaw.to_native(),
            };
            let r = root::lerp(key(k), key(k + 1), t);
            for a in 0..3 {
                out.translation[a] += r.translation[a] * wt;
            }
            out.yaw += r.yaw * wt;
        }
        out
    }

    /// Where source `s` is at `phase`: two stored frames and the weight of the second.
    fn source_frames(&self, s: usize, phase: f32) -> (usize, usize, f32) {
        let p = self.phase_samples();
        let table = &self.space.phase_to_frame[s * (p + 1)..(s + 1) * (p + 1)];
        let (k, t) = cell(phase * p as f32, p);
        let f = table[k].to_native() + (table[k + 1].to_native() - table[k].to_native()) * t;
        let clip = self.pack.clip(self.source_clip(s)).expect("validated source clip");
        crate::playback::frame_pair(clip.frame_count(), clip.looping(), f as f64)
    }

    /// Frames per second of the space's first source, the rate its timeline is stepped at.
    pub fn fps(&self) -> f32 {
        self.pack
            .clip(self.source_clip(0))
            .expect("validated source clip")
            .fps()
    }

    /// The hybrid blend at blend coordinate `u` and `phase`, root-relative, into `out` (paper
    /// section IV, after its refs. 9 and 10): the linear blend of the time-aligned sources plus
    /// the stored nonlinear-minus-linear correction there. Coded sources decode through
    /// `scratch` (source `s` of the space in slot `s`).
    pub fn sample(
        &self,
        u: [f32; 2],
        phase: f32,
        scratch: &mut Scratch<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<(), SampleError> {
        let w = self.weights(u);
        for (i, (s, wt)) in w.iter().enumerate() {
            let frames = self.source_frames(s, phase);
            let clip = self.pack.clip(self.source_clip(s)).expect("validated source clip");
            if i == 0 {
                clip.blend::<false>(frames, wt, scratch, s, out)?;
            } else {
                clip.blend::<true>(frames, wt, scratch, s, out)?;
            }
        }
        if scratch.is_prefetching() {
            return Ok(());
        }
        self.add_correction(u, phase, scratch, out)
    }

    /// Adds the correction at blend coordinate `u` and `phase` to `out`: bilinear over the
    /// correction lattice, linear between the two nearest phase keys (wrapping round the cycle
    /// of a looping space only, [`correction_keys`]).
    fn add_correction(
        &self,
        u: [f32; 2],
        phase: f32,
        scratch: &mut Scratch<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<(), SampleError> {
        let Some(c) = self.space.corrections.as_ref() else {
            return Ok(());
        };
        let Some((basis, first)) = crate::codec::block_weights(&self.pack, crate::codec::Block::Table(self.index))
        else {
            return Ok(());
        };
        let d = scratch.displacements(&self.pack, basis)?;
        let [g0, g1] = self.grid();
        let spc = c.samples_per_cell.to_native() as usize;
        let keys = c.phase_keys.to_native() as usize;
        let lattice = [(g0 - 1) * spc + 1, (g1 - 1) * spc + 1];
        let (k0, k1, g) = correction_keys(phase, keys, self.looping());
        // The eight rows' weights mix into one weight per mode; then one pass per mode.
        let mut coefficients = [0.0f32; coding::MAX_MODES as usize];
        let coefficients = &mut coefficients[..d.rank()];
        for (sample, ws) in bilinear([u[0] * spc as f32, u[1] * spc as f32], lattice) {
            for (k, wk) in [(k0, 1.0 - g), (k1, g)] {
                let factor = ws * wk;
                if factor != 0.0 {
                    d.accumulate(first, sample * keys + k, factor, coefficients);
                }
            }
        }
        d.add(coefficients, out);
        Ok(())
    }
}
