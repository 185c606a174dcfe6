//! Assembling a parametric space (paper section IV) from its definition: time
//! alignment ([`crate::motion::alignment`]), root paths, the parameter map
//! ([`crate::motion::parameter_map`]) measured on what the runtime plays, and (through
//! [`crate::motion::blend_table`]) the nonlinear corrections.

use crate::character::{Character, RootKey};
use crate::error::{Error, Result};
use crate::motion::alignment::{self, Alignment};
use crate::motion::ground_speed;
use crate::motion::parameter_map::Measure;
use surfpack_formats::{ParameterAxis, ParametricSpace};

/// What a parametric space is made of (the manifest's `[[space]]` entry gives it, see
/// [`crate::motion::spec::SpaceEntry::definition`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceDefinition {
    pub name: String,
    /// Source clips by name, row-major on the grid.
    pub clips: Vec<String>,
    /// One parameter name per axis.
    pub parameters: Vec<String>,
    /// Declared parameter values, one vector (a component per axis) per clip.
    pub values: Option<Vec<Vec<f32>>>,
    /// The grid the sources lie on.
    pub grid: [u32; 2],
    /// Phase samples of the common cycle (default: twice the longest cycle in frames).
    pub phase_samples: Option<u32>,
    /// Display unit per axis (empty when none).
    pub units: Vec<String>,
}

/// A space whose tables are built but whose parameter map and corrections are still to come.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedSpace {
    pub space: ParametricSpace,
    /// How each parameter axis is measured.
    pub measures: Vec<Measure>,
    pub alignment: Alignment,
    /// Sequence index of each source in the character.
    pub sources: Vec<usize>,
}

/// Aligns the entry's sources, rotates looping sources to the common cycle start (in
/// `character`), and fills the space's phase tables, durations and root paths. The parameter map
/// is a placeholder (straight line) until [`crate::motion::parameter_map::build_parameter_map`] runs.
pub fn prepare_space(character: &mut Character, entry: &SpaceDefinition) -> Result<PreparedSpace> {
    let label = format!("[[space]] '{}'", entry.name);
    let mut sources = Vec::new();
    for name in &entry.clips {
        match character.sequences.iter().position(|s| &s.name == name) {
            Some(i) => sources.push(i),
            None => {
                return Err(Error::invalid(format!(
                    "{label}: no clip named '{name}' in the character"
                )))
            }
        }
    }
    if let Some(i) = (1..sources.len()).find(|&i| sources[..i].contains(&sources[i])) {
        return Err(Error::invalid(format!(
            "{label}: clip '{}' is listed twice",
            entry.clips[i]
        )));
    }
    let refs: Vec<&crate::Sequence> = sources.iter().map(|&i| &character.sequences[i]).collect();
    let alignment =
        alignment::align(&refs, entry.phase_samples).map_err(|e| Error::invalid(format!("{label}: {e}")))?;
    for (&s, a) in sources.iter().zip(&alignment.sources) {
        alignment::rotate_loop(&mut character.sequences[s], a.rotate_by);
    }
    let names = &entry.parameters;
    let declared = &entry.values;
    let mut measures = Vec::new();
    for (axis, name) in names.iter().enumerate() {
        let values = declared
            .as_ref()
            .map(|d| d.iter().map(|v| v[axis]).collect::<Vec<f32>>());
        measures.push(match (name.as_str(), values) {
            ("speed", _) => Measure::Speed,
            ("height", None) => Measure::Height,
            (_, Some(values)) => Measure::Declared(values),
            (other, None) => {
                return Err(Error::invalid(format!(
                    "{label}: parameter '{other}' needs declared values"
                )))
            }
        });
    }
    let speed_axis = measures.iter().position(|m| *m == Measure::Speed);
    let p = alignment.phase_samples;
    let mut phase_to_frame = Vec::new();
    let mut root_path = Vec::new();
    let mut cycle_duration = Vec::new();
    for (k, (&s, a)) in sources.iter().zip(&alignment.sources).enumerate() {
        let seq = &character.sequences[s];
        phase_to_frame.extend_from_slice(&a.phase_to_frame);
        cycle_duration.push(a.cycle_duration);
        // Walking in place at `speed` along `forward`: the root follows the clip's own time
        // (its phase table), so the feet stay where the space plays them.
        let table = &a.phase_to_frame;
        let walk = |speed: f32, forward: [f32; 2]| -> Vec<RootKey> {
            table
                .iter()
                .map(|&f| {
                    let d = speed * (f - table[0]) / seq.fps;
                    RootKey {
                        translation: [forward[0] * d, 0.0, forward[1] * d],
                        yaw: 0.0,
                    }
                })
                .collect()
        };
        let path = if seq.root_motion.is_some() {
            alignment::root_path(seq, &a.phase_to_frame)
        } else if let Some(axis) = speed_axis {
            // A clip that plays in place walks forward at its declared speed (+Z, the glTF
            // facing), or at its feet's ground speed in the direction they push, so the space
            // moves like the capture would have.
            match &declared {
                Some(values) => walk(values[k][axis], [0.0, 1.0]),
                None => {
                    // The clip's cycle in its own time (the phase table is warped to the
                    // first source's).
                    let (first, last) = (table[0], table[p as usize]);
                    let mut sample = |t: f32, out: &mut [[f32; 3]]| {
                        ground_speed::frame_at(&seq.frames, seq.looping, first + (last - first) * t, out);
                    };
                    let g = ground_speed::ground_speed(&mut sample, (last - first) / seq.fps, character.vertex_count)
                        .map_err(|e| {
                            Error::invalid(format!(
                                "{label}: clip '{}' has no root motion to measure speed from, and its feet give none: {e}; declare values = [...]",
                                seq.name
                            ))
                        })?;
                    walk(g.speed, g.forward)
                }
            }
        } else {
            vec![RootKey::default(); p as usize + 1]
        };
        root_path.extend(path);
    }
    let grid = entry.grid;
    let dims = if grid[1] > 1 { 2 } else { 1 };
    let space = ParametricSpace {
        name: entry.name.clone(),
        sources: sources.iter().map(|&s| s as u32).collect(),
        grid,
        parameters: names
            .iter()
            .enumerate()
            .map(|(axis, n)| ParameterAxis {
                name: n.clone(),
                min: 0.0,
                max: 1.0,
                unit: entry.units.get(axis).cloned().unwrap_or_default(),
            })
            .collect(),
        phase_samples: p,
        phase_to_frame,
        cycle_duration,
        root_path,
        inverse_grid: if dims == 1 { [2, 1] } else { [2, 2] },
        inverse_map: if dims == 1 {
            vec![[0.0, 0.0], [(grid[0] - 1) as f32, 0.0]]
        } else {
            let (a, b) = ((grid[0] - 1) as f32, (grid[1] - 1) as f32);
            vec![[0.0, 0.0], [a, 0.0], [0.0, b], [a, b]]
        },
        corrections: None,
    };
    Ok(PreparedSpace {
        space,
        measures,
        alignment,
        sources,
    })
}
