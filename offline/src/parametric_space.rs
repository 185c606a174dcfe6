//! Assembling a parametric space (paper section IV) from a manifest `[[space]]` entry: time
//! alignment ([`crate::alignment`]), root paths, the parameter map
//! ([`crate::parameter_map`]) measured on what the runtime plays, and (through
//! [`crate::blend_table`]) the nonlinear corrections.

use crate::alignment::{self, Alignment};
use crate::character::{Character, RootKey};
use crate::manifest_motion::SpaceEntry;
use crate::parameter_map::Measure;
use anyhow::{bail, Result};
use surfpack_formats::{ParameterAxis, ParametricSpace};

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
/// is a placeholder (straight line) until [`crate::parameter_map::build_parameter_map`] runs.
pub fn prepare_space(character: &mut Character, entry: &SpaceEntry) -> Result<PreparedSpace> {
    let label = format!("[[space]] '{}'", entry.name);
    let mut sources = Vec::new();
    for name in &entry.clips {
        match character.sequences.iter().position(|s| &s.name == name) {
            Some(i) => sources.push(i),
            None => bail!("{label}: no clip named '{name}' in the character"),
        }
    }
    if let Some(i) = (1..sources.len()).find(|&i| sources[..i].contains(&sources[i])) {
        bail!("{label}: clip '{}' is listed twice", entry.clips[i]);
    }
    let refs: Vec<&crate::Sequence> = sources.iter().map(|&i| &character.sequences[i]).collect();
    let alignment = alignment::align(&refs, entry.phase_samples).map_err(|e| anyhow::anyhow!("{label}: {e}"))?;
    for (&s, a) in sources.iter().zip(&alignment.sources) {
        alignment::rotate_loop(&mut character.sequences[s], a.rotate_by);
    }
    let names = entry.parameter.to_vec();
    let declared: Option<Vec<Vec<f32>>> = entry.values.as_ref().map(|v| v.iter().map(|x| x.to_vec()).collect());
    let mut measures = Vec::new();
    for (axis, name) in names.iter().enumerate() {
        let values = declared
            .as_ref()
            .map(|d| d.iter().map(|v| v[axis]).collect::<Vec<f32>>());
        measures.push(match (name.as_str(), values) {
            ("speed", _) => Measure::Speed,
            ("height", None) => Measure::Height,
            (_, Some(values)) => Measure::Declared(values),
            (other, None) => bail!("{label}: parameter '{other}' needs declared values"),
        });
    }
    let p = alignment.phase_samples;
    let mut phase_to_frame = Vec::new();
    let mut root_path = Vec::new();
    let mut cycle_duration = Vec::new();
    for (k, (&s, a)) in sources.iter().zip(&alignment.sources).enumerate() {
        let seq = &character.sequences[s];
        phase_to_frame.extend_from_slice(&a.phase_to_frame);
        cycle_duration.push(a.cycle_duration);
        let path = if seq.root_motion.is_some() {
            alignment::root_path(seq, &a.phase_to_frame)
        } else if measures.contains(&Measure::Speed) {
            // A clip that plays in place: walk it forward (+Z, the glTF facing) at its declared
            // speed, so the space moves like the capture would have.
            let axis = measures.iter().position(|m| *m == Measure::Speed).unwrap_or(0);
            let Some(values) = &declared else {
                bail!(
                    "{label}: clip '{}' has no root motion to measure speed from; declare values = [...]",
                    seq.name
                );
            };
            let speed = values[k][axis];
            (0..=p)
                .map(|i| RootKey {
                    translation: [0.0, 0.0, speed * a.cycle_duration * i as f32 / p as f32],
                    yaw: 0.0,
                })
                .collect()
        } else {
            vec![RootKey::default(); p as usize + 1]
        };
        root_path.extend(path);
    }
    let grid = entry.grid();
    let dims = if grid[1] > 1 { 2 } else { 1 };
    let space = ParametricSpace {
        name: entry.name.clone(),
        sources: sources.iter().map(|&s| s as u32).collect(),
        grid,
        parameters: names
            .iter()
            .map(|n| ParameterAxis {
                name: n.clone(),
                min: 0.0,
                max: 1.0,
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
