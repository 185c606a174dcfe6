//! The motion stage of a build: parametric spaces (alignment, corrections, parameter map) and
//! the transition graph, each computed on the pack as the runtime will play it. Called by
//! [`crate::build::pipeline`] when the manifest has `[[space]]` or `[transitions]`.

use crate::character::Character;
use crate::encode::{encode_pack_contents, quantize_character, PackReport, QuantizedClips};
use crate::error::{Context, Error, OrFail, Result};
use crate::motion::blend::PoissonBlend;
use crate::motion::blend_table::build_corrections;
use crate::motion::parameter_map::{build_parameter_map, ParameterMap};
use crate::motion::pose_distance::DEFAULT_VELOCITY_WEIGHT;
use crate::motion::seamless::{add_bridges, BridgeReport, SeamlessSettings};
use crate::motion::space::{prepare_space, PreparedSpace};
use crate::motion::spec::{SpaceEntry, TransitionsSection};
use crate::motion::transitions::{find_transitions, PairReport, TransitionSettings};
use surfpack_formats::{write, Motion, ParametricSpace, Transition};
use surfpack_runtime::Pack;

/// What the motion stage built.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionSummary {
    pub spaces: Vec<SpaceSummary>,
    pub pairs: Vec<PairReport>,
    pub transitions: usize,
    /// The transitions given a seamless variant (pairs below `seamless_below`).
    pub bridges: Vec<BridgeReport>,
}

/// One parametric space of a build.
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceSummary {
    pub name: String,
    pub phase_samples: u32,
    pub cycle_durations: Vec<f32>,
    /// Mean DTW cost per step of each source against the first.
    pub warp_costs: Vec<f32>,
    pub map: ParameterMap,
    /// The parameter at each source (its clip name and value per axis), as measured or declared.
    pub source_values: Vec<(String, [f32; 2])>,
    /// Correction lattice (samples per cell, phase keys) and the largest hybrid-vs-nonlinear
    /// error measured, when the space has corrections.
    pub corrections: Option<crate::motion::blend_table::TableReport>,
}

fn open(bytes: &[u8]) -> Result<write::AlignedBytes> {
    Ok(write::aligned_copy(bytes))
}

fn encode(
    character: &Character,
    clips: &QuantizedClips,
    spaces: &[ParametricSpace],
    transitions: &[Transition],
) -> Result<(Vec<u8>, PackReport)> {
    encode_pack_contents(character, clips.clone(), spaces.to_vec(), transitions.to_vec())
}

/// Builds the spaces and transitions the `[[space]]` entries and `[transitions]` section ask
/// for and encodes the whole pack, clips at the default tolerance. `character`'s looping space
/// sources may be rotated to the common cycle start.
pub fn encode_motion_sections(
    character: &mut Character,
    space_entries: &[SpaceEntry],
    transition_section: Option<&TransitionsSection>,
    progress: &dyn crate::progress::Progress,
) -> Result<(Vec<u8>, PackReport, MotionSummary)> {
    let tolerance = crate::codec::DEFAULT_TOLERANCE;
    encode_motion_sections_at(character, space_entries, transition_section, tolerance, progress)
}

/// [`encode_motion_sections`] with the clips coded at `tolerance` (see
/// [`crate::encode::encode_character_with`]).
pub fn encode_motion_sections_at(
    character: &mut Character,
    space_entries: &[SpaceEntry],
    transition_section: Option<&TransitionsSection>,
    tolerance: f32,
    progress: &dyn crate::progress::Progress,
) -> Result<(Vec<u8>, PackReport, MotionSummary)> {
    for entry in space_entries {
        entry.check(None)?;
    }
    if let Some(t) = transition_section {
        t.check()?;
    }
    progress.stage("spaces", space_entries.len());
    let mut prepared: Vec<PreparedSpace> = Vec::new();
    for entry in space_entries {
        prepared.push(prepare_space(character, &entry.definition())?);
    }
    let clips = quantize_character(character, tolerance)?;
    let mut spaces: Vec<ParametricSpace> = prepared.iter().map(|p| p.space.clone()).collect();
    let mut summaries = Vec::new();
    for (i, (entry, prep)) in space_entries.iter().zip(&prepared).enumerate() {
        let label = format!("[[space]] '{}'", entry.name);
        let corrections = if entry.nonlinear {
            let (bytes, _) = encode(character, &clips, &spaces, &[])?;
            let aligned = open(&bytes)?;
            let pack = Pack::from_bytes(&aligned).map_err(|e| Error::invalid(format!("internal error: {e}")))?;
            let tolerance = entry.tolerance.unwrap_or(crate::motion::spec::DEFAULT_TOLERANCE);
            let blender = PoissonBlend::new(character.vertex_count, &character.triangles)?;
            let (table, report) = build_corrections(&pack, i, &blender, tolerance).with_context(|| label.clone())?;
            spaces[i].corrections = Some(table);
            Some(report)
        } else {
            None
        };
        let (bytes, _) = encode(character, &clips, &spaces, &[])?;
        let aligned = open(&bytes)?;
        let pack = Pack::from_bytes(&aligned).map_err(|e| Error::invalid(format!("internal error: {e}")))?;
        let space = pack
            .space(i)
            .or_fail(Error::inconsistent, "internal error: space missing")?;
        let map = build_parameter_map(&space, &prep.measures, character.vertex_count).with_context(|| label.clone())?;
        for (axis, &(lo, hi)) in spaces[i].parameters.iter_mut().zip(&map.ranges) {
            axis.min = lo;
            axis.max = hi;
        }
        spaces[i].inverse_grid = map.inverse_grid;
        spaces[i].inverse_map = map.inverse_map.clone();
        let [g0, _] = space.grid();
        let mut scratch = vec![[0.0f32; 3]; character.vertex_count];
        let source_values = (0..space.source_count())
            .map(|k| {
                let u = [(k % g0) as f32, (k / g0) as f32];
                let value = crate::motion::parameter_map::measure(&space, &prep.measures, u, &mut scratch);
                (character.sequences[space.source_clip(k)].name.clone(), value)
            })
            .collect();
        summaries.push(SpaceSummary {
            name: entry.name.clone(),
            phase_samples: prep.alignment.phase_samples,
            cycle_durations: prep.alignment.sources.iter().map(|s| s.cycle_duration).collect(),
            warp_costs: prep.alignment.sources.iter().map(|s| s.warp_cost).collect(),
            map,
            source_values,
            corrections,
        });
        progress.step(&entry.name);
    }
    progress.finish();
    let mut transitions = Vec::new();
    let mut pairs = Vec::new();
    let mut bridges = Vec::new();
    if let Some(section) = transition_section {
        progress.stage("transitions", 2);
        let (bytes, _) = encode(character, &clips, &spaces, &[])?;
        let aligned = open(&bytes)?;
        let pack = Pack::from_bytes(&aligned).map_err(|e| Error::invalid(format!("internal error: {e}")))?;
        let motions = match &section.motions {
            Some(names) => names
                .iter()
                .map(|n| {
                    pack.find_motion(n).or_fail(
                        Error::invalid,
                        format!("[transitions] motions: no clip or space named '{n}'"),
                    )
                })
                .collect::<Result<Vec<Motion>>>()?,
            None => default_motions(&pack),
        };
        if motions.len() < 2 {
            return Err(Error::invalid(format!(
                "[transitions]: needs at least two motions to connect, found {}",
                motions.len()
            )));
        }
        let settings = TransitionSettings {
            window: section.window,
            candidates: section.candidates,
            velocity_weight: section.velocity_weight.unwrap_or(DEFAULT_VELOCITY_WEIGHT),
            ..Default::default()
        };
        let (t, p) = find_transitions(&pack, &motions, &settings)?;
        transitions = t;
        pairs = p;
        progress.step("transition points");
        let seamless = SeamlessSettings {
            below: section.seamless_below,
            frames: section.seamless_frames.unwrap_or(2 * section.window) as usize,
            tolerance: crate::motion::seamless::DEFAULT_BRIDGE_TOLERANCE,
            edit: section.seamless_edit,
        };
        bridges = add_bridges(&pack, &character.triangles, &mut transitions, &pairs, &seamless)?;
        progress.step("seamless variants");
        progress.finish();
    }
    let (bytes, report) = encode(character, &clips, &spaces, &transitions)?;
    let summary = MotionSummary {
        spaces: summaries,
        transitions: transitions.len(),
        pairs,
        bridges,
    };
    Ok((bytes, report, summary))
}

/// Every space, and every clip that is not a source of a space.
pub fn default_motions(pack: &Pack<'_>) -> Vec<Motion> {
    let mut sources = Vec::new();
    for s in 0..pack.space_count() {
        let space = pack.space(s).expect("space in range");
        sources.extend((0..space.source_count()).map(|k| space.source_clip(k)));
    }
    let mut motions: Vec<Motion> = (0..pack.space_count() as u32).map(Motion::Space).collect();
    motions.extend(
        (0..pack.clip_count())
            .filter(|c| !sources.contains(c))
            .map(|c| Motion::Clip(c as u32)),
    );
    motions
}
