//! Parameter mapping (paper section IV): the high-level parameter is measured on the blends
//! the runtime will play, over a fine lattice of blend coordinates, and the table is inverted
//! onto the regular parameter grid the pack stores (`inverse_map`), so users set a speed in m/s,
//! not a weight.
//!
//! - `speed`: ground-plane root displacement per cycle over the cycle duration;
//! - `height`: apex of the jump, the largest rise of the lowest point of the body (root motion
//!   included) over the cycle;
//! - any other name: declared per source, interpolated with the blend weights.

use crate::error::{Error, Result};
use surfpack_runtime::{ScratchBuffer, SpaceView};

/// How one parameter axis gets its values.
#[derive(Debug, Clone, PartialEq)]
pub enum Measure {
    Speed,
    Height,
    /// Declared per source (row-major on the grid).
    Declared(Vec<f32>),
}

/// The parameter axes' ranges and the inverse map, ready for a `ParametricSpace`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterMap {
    /// `(min, max)` per axis.
    pub ranges: Vec<(f32, f32)>,
    pub inverse_grid: [u32; 2],
    pub inverse_map: Vec<[f32; 2]>,
    /// Largest distance, in parameter units, between a requested value on the inverse grid and
    /// the value measured at the blend coordinate the map gives (2-D: the fit error).
    pub max_inversion_error: f32,
}

/// Lattice steps per grid cell used to measure the parameter.
const STEPS_PER_CELL: usize = 32;
/// Inverse map entries per axis.
const INVERSE_ENTRIES: usize = 33;

/// The parameter value of the blend at blend coordinate `u`.
pub fn measure(space: &SpaceView<'_>, measures: &[Measure], u: [f32; 2], scratch: &mut [[f32; 3]]) -> [f32; 2] {
    let w = space.weights(u);
    let mut out = [0.0f32; 2];
    for (axis, m) in measures.iter().enumerate() {
        out[axis] = match m {
            Measure::Speed => {
                let end = space.root_at(&w, 1.0);
                let d = (end.translation[0].powi(2) + end.translation[2].powi(2)).sqrt();
                d / space.cycle_duration(&w)
            }
            Measure::Height => {
                let samples = 64;
                let mut low = f32::INFINITY;
                let mut high = f32::NEG_INFINITY;
                let mut decode = ScratchBuffer::new(scratch.len());
                for k in 0..samples {
                    let phase = k as f32 / samples as f32;
                    space
                        .sample(u, phase, &mut decode.get(), scratch)
                        .expect("buffers sized for the pack");
                    let lowest = scratch.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min);
                    let y = lowest + space.root_at(&w, phase).translation[1];
                    low = low.min(y);
                    high = high.max(y);
                }
                high - low
            }
            Measure::Declared(values) => w.iter().map(|(s, wt)| values[s] * wt).sum(),
        };
    }
    out
}

/// Measures the parameter over the space and inverts it. Refuses a 1-D parameter that is not
/// monotone in the blend coordinate (no single blend per value), naming the space.
pub fn build_parameter_map(space: &SpaceView<'_>, measures: &[Measure], vertex_count: usize) -> Result<ParameterMap> {
    let [g0, g1] = space.grid();
    let mut scratch = vec![[0.0f32; 3]; vertex_count];
    if measures.len() == 1 && g1 == 1 {
        let m = STEPS_PER_CELL * (g0 - 1);
        let us: Vec<f32> = (0..=m).map(|i| i as f32 / m as f32 * (g0 - 1) as f32).collect();
        let values: Vec<f32> = us
            .iter()
            .map(|&u| measure(space, measures, [u, 0.0], &mut scratch)[0])
            .collect();
        let increasing = values.windows(2).all(|w| w[1] > w[0]);
        let decreasing = values.windows(2).all(|w| w[1] < w[0]);
        if !(increasing || decreasing) {
            return Err(Error::solve(format!(
                "space '{}': the measured parameter is not monotone along the sources ({:.3} .. {:.3}); order the clips by it or declare values",
                space.name(),
                values[0],
                values[m]
            )));
        }
        let (lo, hi) = (values[0].min(values[m]), values[0].max(values[m]));
        let inverse_map: Vec<[f32; 2]> = (0..INVERSE_ENTRIES)
            .map(|k| {
                let p = lo + (hi - lo) * k as f32 / (INVERSE_ENTRIES - 1) as f32;
                [invert_piecewise(&us, &values, p), 0.0]
            })
            .collect();
        let mut worst = 0.0f32;
        for (k, u) in inverse_map.iter().enumerate() {
            let p = lo + (hi - lo) * k as f32 / (INVERSE_ENTRIES - 1) as f32;
            worst = worst.max((measure(space, measures, *u, &mut scratch)[0] - p).abs());
        }
        return Ok(ParameterMap {
            ranges: vec![(lo, hi)],
            inverse_grid: [INVERSE_ENTRIES as u32, 1],
            inverse_map,
            max_inversion_error: worst,
        });
    }
    if measures.len() != 2 || g1 < 2 {
        return Err(Error::solve(format!(
            "space '{}': {} parameter(s) for a {g0} x {g1} grid",
            space.name(),
            measures.len()
        )));
    }
    build_2d(space, measures, &mut scratch)
}

/// `u` where the piecewise-linear table `(us, values)` (monotone) reaches `p`.
fn invert_piecewise(us: &[f32], values: &[f32], p: f32) -> f32 {
    for i in 0..us.len() - 1 {
        let (a, b) = (values[i], values[i + 1]);
        if (a <= p && p <= b) || (b <= p && p <= a) {
            let t = if b != a { (p - a) / (b - a) } else { 0.0 };
            return us[i] + (us[i + 1] - us[i]) * t;
        }
    }
    // Outside the table (rounding at the ends): the nearer end.
    if (p - values[0]).abs() < (p - values[values.len() - 1]).abs() {
        us[0]
    } else {
        us[us.len() - 1]
    }
}

/// 2-D: the lattice of measured values, and per inverse-grid point the blend coordinate whose
/// measured value is nearest (closest lattice point, then Gauss-Newton on the bilinear
/// interpolation of the lattice).
fn build_2d(space: &SpaceView<'_>, measures: &[Measure], scratch: &mut [[f32; 3]]) -> Result<ParameterMap> {
    let [g0, g1] = space.grid();
    let steps = 8;
    let (m0, m1) = (steps * (g0 - 1), steps * (g1 - 1));
    let u_of = |i: usize, j: usize| [i as f32 / steps as f32, j as f32 / steps as f32];
    let mut table = vec![[0.0f32; 2]; (m0 + 1) * (m1 + 1)];
    for j in 0..=m1 {
        for i in 0..=m0 {
            table[j * (m0 + 1) + i] = measure(space, measures, u_of(i, j), scratch);
        }
    }
    // Range per axis: what every row (column) of the lattice reaches, so the whole rectangle
    // of parameter values has a blend.
    let mut ranges = Vec::new();
    for axis in 0..2 {
        let (mut lo, mut hi) = (f32::NEG_INFINITY, f32::INFINITY);
        let lines: Vec<Vec<f32>> = if axis == 0 {
            (0..=m1)
                .map(|j| (0..=m0).map(|i| table[j * (m0 + 1) + i][0]).collect())
                .collect()
        } else {
            (0..=m0)
                .map(|i| (0..=m1).map(|j| table[j * (m0 + 1) + i][1]).collect())
                .collect()
        };
        for line in lines {
            let (a, b) = line
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            lo = lo.max(a);
            hi = hi.min(b);
        }
        if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
            return Err(Error::solve(format!(
                "space '{}': parameter axis {axis} has no common range over the grid",
                space.name()
            )));
        }
        ranges.push((lo, hi));
    }
    let entries = 17usize;
    let interp = |u: [f32; 2]| -> [f32; 2] {
        let x = (u[0] * steps as f32).clamp(0.0, m0 as f32);
        let y = (u[1] * steps as f32).clamp(0.0, m1 as f32);
        let (i, j) = ((x as usize).min(m0 - 1), (y as usize).min(m1 - 1));
        let (a, b) = (x - i as f32, y - j as f32);
        let at = |i: usize, j: usize| table[j * (m0 + 1) + i];
        core::array::from_fn(|k| {
            let lo = at(i, j)[k] + (at(i + 1, j)[k] - at(i, j)[k]) * a;
            let hi = at(i, j + 1)[k] + (at(i + 1, j + 1)[k] - at(i, j + 1)[k]) * a;
            lo + (hi - lo) * b
        })
    };
    let u_max = [(g0 - 1) as f32, (g1 - 1) as f32];
    let mut inverse_map = Vec::with_capacity(entries * entries);
    let mut worst = 0.0f32;
    for jj in 0..entries {
        for ii in 0..entries {
            let p = [
                ranges[0].0 + (ranges[0].1 - ranges[0].0) * ii as f32 / (entries - 1) as f32,
                ranges[1].0 + (ranges[1].1 - ranges[1].0) * jj as f32 / (entries - 1) as f32,
            ];
            let err = |v: [f32; 2]| (v[0] - p[0]).powi(2) + (v[1] - p[1]).powi(2);
            let start = (0..table.len())
                .min_by(|&a, &b| err(table[a]).total_cmp(&err(table[b])))
                .unwrap_or(0);
            let mut u = u_of(start % (m0 + 1), start / (m0 + 1));
            for _ in 0..20 {
                let f = interp(u);
                // Forward differences, backward at the upper edge of the grid.
                let h = |a: usize| if u[a] + 1e-3 > u_max[a] { -1e-3 } else { 1e-3 };
                let (hx, hy) = (h(0), h(1));
                let fx = interp([u[0] + hx, u[1]]);
                let fy = interp([u[0], u[1] + hy]);
                let j = [
                    [(fx[0] - f[0]) / hx, (fy[0] - f[0]) / hy],
                    [(fx[1] - f[1]) / hx, (fy[1] - f[1]) / hy],
                ];
                let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
                if det.abs() < 1e-12 {
                    break;
                }
                let r = [p[0] - f[0], p[1] - f[1]];
                let du = [
                    (j[1][1] * r[0] - j[0][1] * r[1]) / det,
                    (-j[1][0] * r[0] + j[0][0] * r[1]) / det,
                ];
                u = [(u[0] + du[0]).clamp(0.0, u_max[0]), (u[1] + du[1]).clamp(0.0, u_max[1])];
            }
            worst = worst.max(err(interp(u)).sqrt());
            inverse_map.push(u);
        }
    }
    Ok(ParameterMap {
        ranges,
        inverse_grid: [entries as u32, entries as u32],
        inverse_map,
        max_inversion_error: worst,
    })
}
