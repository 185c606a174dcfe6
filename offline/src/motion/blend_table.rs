//! Blend tables for the runtime's hybrid blend (paper section IV): the full nonlinear blend
//! precomputed on a lattice of blend coordinates (`samples_per_cell` per grid cell and axis,
//! 10 = weight step 0.1) at `phase_keys` evenly spaced phases, stored as its difference from the
//! runtime's linear blend at the same point (small numbers, i16 with one scale per sample and
//! key); the pack codes them against its shared displacement modes
//! ([`crate::codec::displacements`]). The runtime adds the interpolated differences to its
//! linear blend.
//!
//! The lattice is refined (step halved in the blend coordinate, or phase keys doubled, whichever
//! the error points at) until the hybrid blend is within a tolerance of the full nonlinear blend
//! at probe points between the samples: cell midpoints, mid-key phases and random points.

use crate::error::{Error, Result};
use surfpack_runtime::{correction_key_phase, correction_keys, MotionView, Pack, ScratchBuffer, SpaceView, Weights};

/// A full (offline) nonlinear blend of time-aligned source meshes.
pub trait NonlinearBlend {
    /// Prepares blending of `sources` (one mesh per source of the space, all at one phase):
    /// whatever can be shared by every weight at that phase (e.g. a factorisation).
    fn prepare(&self, sources: &[Vec<[f32; 3]>]) -> Result<Box<dyn PreparedBlend + '_>>;
}

/// Blends of one set of source meshes.
pub trait PreparedBlend {
    /// The blend at `weights` (pairs of source index and weight, summing to 1).
    fn blend(&self, weights: &[(usize, f32)]) -> Result<Vec<[f32; 3]>>;
}

/// How a table came out.
#[derive(Debug, Clone, PartialEq)]
pub struct TableReport {
    pub samples_per_cell: u32,
    pub phase_keys: u32,
    /// The tolerance, in units of the bounding-box diagonal.
    pub tolerance: f32,
    /// Largest vertex distance between the hybrid and the full nonlinear blend at the probe
    /// points, in units of the bounding-box diagonal, with the table as the pack codes it.
    pub max_error: f32,
    /// The same with the table before coding.
    pub uncoded_error: f32,
    /// Largest vertex error of the coded table's rows against the computed ones, in units of
    /// the bounding-box diagonal.
    pub coding_error: f32,
    /// The error at blend-coordinate midpoints, at mid-key phases and at random points.
    pub probe_errors: [f32; 3],
    /// Same for the plain linear blend (what the corrections buy).
    pub max_linear_error: f32,
    /// Largest correction, in units of the bounding-box diagonal.
    pub max_correction: f32,
    /// Bytes of the table's coded weights (the pack's shared modes not counted).
    pub bytes: usize,
    /// Whether the tolerance was met before the refinement limits.
    pub converged: bool,
}

/// Limits of the refinement: the lattice stays small enough to ship.
const MAX_SAMPLES_PER_CELL: u32 = 40;
const MAX_PHASE_KEYS: u32 = 128;

fn distance(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn bbox_diagonal(points: &[[f32; 3]]) -> f32 {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    distance(&lo, &hi).max(f32::MIN_POSITIVE)
}

/// The source meshes of a space at `phase`, through the runtime (a source's corner of the grid
/// gives exactly that source, time-aligned).
pub fn source_meshes(space: &SpaceView<'_>, phase: f32, vertex_count: usize) -> Vec<Vec<[f32; 3]>> {
    let [g0, _] = space.grid();
    let mut scratch = ScratchBuffer::new(vertex_count);
    (0..space.source_count())
        .map(|s| {
            let mut out = vec![[0.0f32; 3]; vertex_count];
            space
                .sample([(s % g0) as f32, (s / g0) as f32], phase, &mut scratch.get(), &mut out)
                .expect("buffers sized for the pack");
            out
        })
        .collect()
}

fn weight_pairs(w: &Weights) -> Vec<(usize, f32)> {
    w.iter().collect()
}

/// The full nonlinear blend of a space at `(u, phase)`.
pub fn nonlinear_at(
    space: &SpaceView<'_>,
    blender: &dyn NonlinearBlend,
    u: [f32; 2],
    phase: f32,
    vertex_count: usize,
) -> Result<Vec<[f32; 3]>> {
    let sources = source_meshes(space, phase, vertex_count);
    blender.prepare(&sources)?.blend(&weight_pairs(&space.weights(u)))
}

/// A correction lattice in f32 while it is being refined.
struct Table {
    spc: usize,
    keys: usize,
    /// Whether the keys wrap round the cycle (the space loops).
    looping: bool,
    columns: usize,
    rows: usize,
    /// `[sample * keys + key]` -> `3n` values.
    diffs: Vec<Vec<f32>>,
}

impl Table {
    /// Hybrid = linear + corrections interpolated exactly as the runtime does.
    fn add_to(&self, u: [f32; 2], phase: f32, out: &mut [[f32; 3]]) {
        let cell = |x: f32, cells: usize| -> (usize, f32) {
            if cells == 0 {
                return (0, 0.0);
            }
            let x = x.clamp(0.0, cells as f32);
            let i = (x.floor() as usize).min(cells - 1);
            (i, x - i as f32)
        };
        let (si, a) = cell(u[0] * self.spc as f32, self.columns - 1);
        let (sj, b) = cell(u[1] * self.spc as f32, self.rows - 1);
        let (k0, k1, g) = correction_keys(phase, self.keys, self.looping);
        for (ci, cj, ws) in [
            (si, sj, (1.0 - a) * (1.0 - b)),
            (si + 1, sj, a * (1.0 - b)),
            (si, sj + 1, (1.0 - a) * b),
            (si + 1, sj + 1, a * b),
        ] {
            if ws <= 0.0 || ci >= self.columns || cj >= self.rows {
                continue;
            }
            for (k, wk) in [(k0, 1.0 - g), (k1, g)] {
                let d = &self.diffs[(cj * self.columns + ci) * self.keys + k];
                let f = ws * wk;
                if f == 0.0 {
                    continue;
                }
                for (o, c) in out.iter_mut().zip(d.chunks_exact(3)) {
                    for i in 0..3 {
                        o[i] += f * c[i];
                    }
                }
            }
        }
    }
}

/// A correction lattice before coding: row `sample * phase_keys + key`, `3n` values each.
#[derive(Debug, Clone, PartialEq)]
pub struct RawCorrections {
    pub samples_per_cell: u32,
    pub phase_keys: u32,
    pub looping: bool,
    pub columns: usize,
    pub rows: usize,
    pub diffs: Vec<Vec<f32>>,
}

impl RawCorrections {
    fn table(&self, diffs: Vec<Vec<f32>>) -> Table {
        Table {
            spc: self.samples_per_cell as usize,
            keys: self.phase_keys as usize,
            looping: self.looping,
            columns: self.columns,
            rows: self.rows,
            diffs,
        }
    }
}

/// The hybrid-vs-nonlinear errors of space `index` of `linear_pack` (whose space has no
/// corrections: the runtime's blend there is the linear one) with correction rows `diffs` laid
/// out as `raw`'s (e.g. as decoded from the pack): weights, phase and random probes, in units of
/// the bounding-box diagonal.
pub fn measure(
    linear_pack: &Pack<'_>,
    index: usize,
    blender: &dyn NonlinearBlend,
    raw: &RawCorrections,
    diffs: Vec<Vec<f32>>,
) -> Result<[f32; 3]> {
    let Some(space) = linear_pack.space(index) else {
        return Err(Error::solve(format!("no space {index}")));
    };
    let n = linear_pack.vertex_count();
    let diag = bbox_diagonal(&source_meshes(&space, 0.0, n)[0]);
    let errors = probe(&space, blender, &raw.table(diffs), n)?;
    Ok([errors.u / diag, errors.phase / diag, errors.random / diag])
}

/// Builds the corrections of space `index` of `pack` (which must not have corrections yet: the
/// runtime's blend there is the linear one) with `blender`, refined until the hybrid blend is
/// within `tolerance` (fraction of the bounding-box diagonal) of the nonlinear one.
pub fn build_corrections(
    pack: &Pack<'_>,
    index: usize,
    blender: &dyn NonlinearBlend,
    tolerance: f32,
) -> Result<(RawCorrections, TableReport)> {
    let Some(space) = pack.space(index) else {
        return Err(Error::solve(format!("no space {index}")));
    };
    if pack.archive().spaces[index].corrections.is_some() {
        return Err(Error::solve(format!(
            "internal error: space '{}' already has corrections",
            space.name()
        )));
    }
    let n = pack.vertex_count();
    let [g0, g1] = space.grid();
    let diag = bbox_diagonal(&source_meshes(&space, 0.0, n)[0]);
    let mut spc = 10usize;
    // A space that plays once has keys at both ends of its phase range, which do not wrap.
    let looping = space.looping();
    let phase_frames = (MotionView::Space(space).frames_per_cycle([0.0, 0.0]).round() as usize).max(4);
    // Start with a key every other frame of the first source's cycle.
    let mut keys = phase_frames.div_ceil(2).max(4);
    let mut linear = vec![[0.0f32; 3]; n];
    let mut scratch = ScratchBuffer::for_pack(pack);
    loop {
        let columns = (g0 - 1) * spc + 1;
        let rows = (g1 - 1) * spc + 1;
        let mut diffs = vec![Vec::new(); columns * rows * keys];
        for k in 0..keys {
            let phase = correction_key_phase(k, keys, looping);
            let prepared = blender.prepare(&source_meshes(&space, phase, n))?;
            for j in 0..rows {
                for i in 0..columns {
                    let u = [i as f32 / spc as f32, j as f32 / spc as f32];
                    let full = prepared.blend(&weight_pairs(&space.weights(u)))?;
                    space.sample(u, phase, &mut scratch.get(), &mut linear)?;
                    diffs[(j * columns + i) * keys + k] = full
                        .iter()
                        .zip(&linear)
                        .flat_map(|(f, l)| [f[0] - l[0], f[1] - l[1], f[2] - l[2]])
                        .collect();
                }
            }
        }
        let table = Table {
            spc,
            keys,
            looping,
            columns,
            rows,
            diffs,
        };
        let errors = probe(&space, blender, &table, n)?;
        let (u_err, phase_err, random_err, linear_err) = (
            errors.u / diag,
            errors.phase / diag,
            errors.random / diag,
            errors.linear / diag,
        );
        let worst = u_err.max(phase_err).max(random_err);
        let can_refine_u = 2 * spc as u32 <= MAX_SAMPLES_PER_CELL;
        let can_refine_phase = 2 * keys as u32 <= MAX_PHASE_KEYS;
        let converged = worst <= tolerance;
        if !converged
            && ((u_err > tolerance && can_refine_u) || (phase_err.max(random_err) > tolerance && can_refine_phase))
        {
            if u_err > tolerance && can_refine_u && (u_err >= phase_err || !can_refine_phase) {
                spc *= 2;
            } else {
                keys *= 2;
            }
            continue;
        }
        let probes = [u_err, phase_err, random_err];
        return Ok(quantize(table, diag, tolerance, probes, linear_err, converged));
    }
}

struct ProbeErrors {
    /// At cell midpoints of the blend coordinate, at key phases.
    u: f32,
    /// At lattice samples, between key phases.
    phase: f32,
    /// At pseudo-random points.
    random: f32,
    /// Of the linear blend, over all probes.
    linear: f32,
}

fn max_distance(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    a.iter().zip(b).map(|(p, q)| distance(p, q)).fold(0.0, f32::max)
}

/// Hybrid-vs-nonlinear errors at probe points between the table's samples.
fn probe(space: &SpaceView<'_>, blender: &dyn NonlinearBlend, table: &Table, n: usize) -> Result<ProbeErrors> {
    let [g0, g1] = space.grid();
    let mut errors = ProbeErrors {
        u: 0.0,
        phase: 0.0,
        random: 0.0,
        linear: 0.0,
    };
    let mut hybrid = vec![[0.0f32; 3]; n];
    let mut scratch = ScratchBuffer::new(n);
    let mut check =
        |u: [f32; 2], phase: f32, prepared: &dyn PreparedBlend, slot: &mut f32, linear: &mut f32| -> Result<()> {
            let full = prepared.blend(&weight_pairs(&space.weights(u)))?;
            space.sample(u, phase, &mut scratch.get(), &mut hybrid)?;
            *linear = linear.max(max_distance(&full, &hybrid));
            table.add_to(u, phase, &mut hybrid);
            *slot = slot.max(max_distance(&full, &hybrid));
            Ok(())
        };
    let probe_keys = table.keys.min(6);
    let step = 1.0 / table.spc as f32;
    // Blend-coordinate midpoints at a few key phases.
    for q in 0..probe_keys {
        let k = q * table.keys / probe_keys;
        let phase = correction_key_phase(k, table.keys, table.looping);
        let prepared = blender.prepare(&source_meshes(space, phase, n))?;
        for j in 0..table.rows.max(2) - 1 {
            for i in 0..table.columns - 1 {
                let v = if g1 > 1 { (j as f32 + 0.5) * step } else { 0.0 };
                check(
                    [(i as f32 + 0.5) * step, v],
                    phase,
                    prepared.as_ref(),
                    &mut errors.u,
                    &mut errors.linear,
                )?;
            }
        }
    }
    // Mid-key phases at a few lattice samples (including the middle of the grid).
    for q in 0..probe_keys {
        let k = q * table.keys / probe_keys;
        let phase = if table.looping {
            (k as f32 + 0.5) / table.keys as f32
        } else {
            // Between key k and the next, the last key being the space's end.
            let k = k.min(table.keys - 2);
            (k as f32 + 0.5) / (table.keys - 1) as f32
        };
        let prepared = blender.prepare(&source_meshes(space, phase, n))?;
        for (i, j) in [(table.columns / 2, table.rows / 2), (table.columns / 4, table.rows / 4)] {
            let u = [i as f32 * step, j as f32 * step];
            check(u, phase, prepared.as_ref(), &mut errors.phase, &mut errors.linear)?;
        }
    }
    // Pseudo-random points (a fixed sequence: builds are deterministic).
    let mut seed = 0x9e37_79b9_u32;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        (seed >> 8) as f32 / (1u32 << 24) as f32
    };
    for _ in 0..6 {
        let u = [next() * (g0 - 1) as f32, next() * (g1 - 1) as f32];
        let phase = next();
        let prepared = blender.prepare(&source_meshes(space, phase, n))?;
        check(u, phase, prepared.as_ref(), &mut errors.random, &mut errors.linear)?;
    }
    Ok(errors)
}

fn quantize(
    table: Table,
    diag: f32,
    tolerance: f32,
    probes: [f32; 3],
    linear: f32,
    converged: bool,
) -> (RawCorrections, TableReport) {
    let largest = table
        .diffs
        .iter()
        .flat_map(|d| d.chunks_exact(3))
        .map(|c| (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
        .fold(0.0f32, f32::max);
    let report = TableReport {
        samples_per_cell: table.spc as u32,
        phase_keys: table.keys as u32,
        tolerance,
        max_error: probes[0].max(probes[1]).max(probes[2]),
        probe_errors: probes,
        uncoded_error: probes[0].max(probes[1]).max(probes[2]),
        max_linear_error: linear,
        max_correction: largest / diag,
        // Filled in once the pack's displacements are coded.
        bytes: 0,
        coding_error: 0.0,
        converged,
    };
    (
        RawCorrections {
            samples_per_cell: table.spc as u32,
            phase_keys: table.keys as u32,
            looping: table.looping,
            columns: table.columns,
            rows: table.rows,
            diffs: table.diffs,
        },
        report,
    )
}
