//! The motion stage of a build: parametric spaces (alignment, corrections, parameter map) and
//! the transition graph, each computed on the pack as the runtime will play it. Called by
//! [`crate::build::pipeline`] when the manifest has `[[space]]` or `[transitions]`.

use crate::character::Character;
use crate::codec::displacements::{decode_blocks, mode_parents, quantize_blocks, QuantizedBlocks, RawBlock};
use crate::encode::{encode_pack_contents, quantize_character, CodedDisplacements, PackReport, QuantizedClips};
use crate::error::{Context, Error, OrFail, Result};
use crate::motion::blend::PoissonBlend;

use crate::motion::blend_table::{build_corrections, RawCorrections};
use crate::motion::parameter_map::{build_parameter_map, ParameterMap};
use crate::motion::pose_distance::DEFAULT_VELOCITY_WEIGHT;
use crate::motion::seamless::{add_bridges, BridgeFrames, BridgeReport, SeamlessSettings};
use crate::motion::space::{prepare_space, PreparedSpace};
use crate::motion::spec::{SpaceEntry, TransitionsSection};
use crate::motion::transitions::{find_transitions, PairReport, TransitionSettings};
use surfpack_formats::{write, BlendCorrections, Motion, ParametricSpace, Transition};
use surfpack_runtime::Pack;

/// What the motion stage built.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionSummary {
    pub spaces: Vec<SpaceSummary>,
    pub pairs: Vec<PairReport>,
    pub transitions: usize,
    /// The transitions given a seamless variant (pairs below `seamless_below`).
    pub bridges: Vec<BridgeReport>,
    /// How the correction tables and bridges were coded, when the pack has any.
    pub displacements: Option<DisplacementSummary>,
    /// The key intervals of the clips transitions enter (`codec::key_frames`), by clip name.
    pub key_intervals: Vec<(String, crate::codec::key_frames::KeyChoice<()>)>,
}

/// The pack's displacement bases (corrections and bridges, issue 12).
#[derive(Debug, Clone, PartialEq)]
pub struct DisplacementSummary {
    /// Modes of each basis (one per space's table, then one for the bridges).
    pub ranks: Vec<usize>,
    /// Bytes of the coded modes and of every table's and bridge's weights.
    pub mode_bytes: usize,
    pub weight_bytes: usize,
    /// Largest vertex error of any coded row, absolute.
    pub max_error: f32,
}

/// Fraction of a blend table's own tolerance its coding may add (at the lattice samples; the
/// hybrid error is re-measured with the coded table).
pub const TABLE_CODING_FRACTION: f32 = 0.05;

/// Fraction of a bridge's seamless tolerance its coding may take. Format 5 truncated each
/// bridge's own SVD at the whole tolerance; the whole is kept: at half, the Fox pack grew from
/// 224 to 239 KB and the transition smoothness figures of `tests/motion.rs` and
/// `tests/motion_fox.rs` did not change (0.0869 m, 5.31 units/frame^2; 9.43 -> 9.34).
pub const BRIDGE_CODING_FRACTION: f32 = 1.0;

/// Whether all bridges of a pack share one basis (smaller packs) or the bridges of each
/// transition pair share one as long as it stays within [`SHARED_BRIDGE_BYTES`] (fewer modes
/// applied per frame while a bridge plays). The latter: one basis for all made
/// every bridge frame apply all of its modes, and one controller frame during a seamless
/// transition took 4.87 ms instead of 77 us (`cargo bench -p surfpack-offline --bench
/// motion_frame`, 10,000 vertices, 2026-12-16). Sizes (`surfpack demo`, `surfpack build
/// examples/fox_motion.toml`, `surfpack inspect`): shared, the demo is 2,271,930 bytes with
/// 5.05 MB of scratch and up to 10.4 MB of decoded modes read per frame (84 modes), the Fox
/// 224 KB; one basis per bridge (2 to 9 modes each): 2,573,350 bytes, 7.14 MB of scratch (2.76 MB
/// since bridge bases decode into two slots when they first play, format 8),
/// 2.2 MB read per frame, and 280,562 bytes. A basis per transition pair within the budget:
/// the Fox motion pack 198,224 -> 144,538 bytes (format 9; bridge bases of 34 and 20 modes
/// instead of 48 of 3 to 9).
pub const BRIDGES_SHARE_A_BASIS: bool = false;

/// A table or bridge as coded: its basis, the decoded rows and their largest error (absolute).
struct CodedBlock {
    basis: usize,
    rows: Vec<Vec<f32>>,
    max_error: f32,
    bytes: usize,
}

/// Codes the correction tables `tables` (by space, each with its absolute tolerance) against a
/// basis of their own each and the bridge frames `bridges` (by transition) against one basis
/// for all, fills in their weight streams and returns the bases and the coded blocks (tables,
/// then bridges).
/// Where `clips` use vertex parents the modes use them too, or with `joint` a choice weighing
/// the clips' and the modes' costs (the clips are then coded again from it,
/// [`crate::encode::reparent_clips`]).
fn code_displacements(
    (character, clips, joint): (&Character, &QuantizedClips, bool),
    spaces: &mut [ParametricSpace],
    transitions: &mut [Transition],
    tables: &[Option<(RawCorrections, f32)>],
    bridges: &[(usize, BridgeFrames)],
) -> Result<(CodedDisplacements, Vec<CodedBlock>)> {
    let n3 = 3 * character.vertex_count;
    // Every block, tables then bridges (the order of the returned blocks).
    let mut raw: Vec<RawBlock> = tables
        .iter()
        .flatten()
        .map(|(t, tolerance)| RawBlock {
            truncation_share: crate::codec::displacements::TABLE_TRUNCATION_SHARE,
            rows: t.diffs.clone(),
            tolerance: *tolerance,
        })
        .collect();
    let table_count = raw.len();
    raw.extend(bridges.iter().map(|(_, b)| RawBlock {
        truncation_share: crate::codec::displacements::BRIDGE_TRUNCATION_SHARE,
        rows: b.rows.clone(),
        tolerance: BRIDGE_CODING_FRACTION * b.tolerance,
    }));
    // Each table its own basis; bridges share one per transition pair where it stays small.
    let mut groups: Vec<(Vec<usize>, QuantizedBlocks)> = Vec::new();
    for t in 0..table_count {
        groups.push((vec![t], quantize_blocks(&raw[t..t + 1], n3)?));
    }
    let bridge_ids: Vec<usize> = (table_count..raw.len()).collect();
    let pairs: Vec<Vec<usize>> = if BRIDGES_SHARE_A_BASIS {
        vec![bridge_ids]
    } else {
        let mut pairs: Vec<((Motion, Motion), Vec<usize>)> = Vec::new();
        for id in bridge_ids {
            let t = &transitions[bridges[id - table_count].0];
            let key = (t.from, t.to);
            match pairs.iter_mut().find(|(k, _)| *k == key) {
                Some((_, ids)) => ids.push(id),
                None => pairs.push((key, vec![id])),
            }
        }
        pairs.into_iter().map(|(_, ids)| ids).collect()
    };
    for ids in pairs.into_iter().filter(|ids| !ids.is_empty()) {
        shared_bridge_bases(&raw, ids, n3, &mut groups)?;
    }
    let (groups, quantized): (Vec<Vec<usize>>, Vec<QuantizedBlocks>) = groups.into_iter().unzip();
    // One set of parents for every basis and clip: the clips' where they use them, else chosen
    // on all of the modes.
    let parents = if groups.is_empty() {
        Vec::new()
    } else if clips.parents.is_empty() {
        mode_parents(character.vertex_count, &character.triangles, &quantized)
    } else if let (true, Some(costs)) = (joint, &clips.parent_costs) {
        let mut costs = costs.clone();
        for q in &quantized {
            q.add_costs(&mut costs, 3 * character.vertex_count);
        }
        costs.choose()
    } else {
        clips.parents.clone()
    };
    let mut bases = Vec::new();
    let mut coded_blocks: Vec<Option<(CodedBlock, Vec<u16>)>> = (0..raw.len()).map(|_| None).collect();
    for (ids, q) in groups.iter().zip(&quantized) {
        let coded = q.code(&parents);
        let rows: Vec<usize> = ids.iter().map(|&id| raw[id].rows.len()).collect();
        let views: Vec<&[u16]> = coded.streams.iter().map(Vec::as_slice).collect();
        let decoded = decode_blocks((&coded.modes, &parents), &views, &rows, n3);
        for (((&id, rows), stream), max_error) in ids.iter().zip(decoded).zip(&coded.streams).zip(&coded.max_errors) {
            let block = CodedBlock {
                basis: bases.len(),
                rows,
                max_error: *max_error,
                bytes: stream.len() * 2,
            };
            coded_blocks[id] = Some((block, stream.clone()));
        }
        bases.push(coded.modes);
    }
    let (blocks, streams): (Vec<CodedBlock>, Vec<Vec<u16>>) = coded_blocks
        .into_iter()
        .map(|b| b.expect("every block is in a group"))
        .unzip();
    let mut next = blocks.iter().zip(streams);
    for (space, t) in spaces.iter_mut().zip(tables) {
        if let Some((t, _)) = t {
            let (block, weights) = next.next().expect("a stream per block");
            space.corrections = Some(BlendCorrections {
                samples_per_cell: t.samples_per_cell,
                phase_keys: t.phase_keys,
                basis: block.basis as u32,
                weights,
            });
        }
    }
    for (index, _) in bridges {
        let (block, weights) = next.next().expect("a stream per block");
        let bridge = transitions[*index]
            .bridge
            .as_mut()
            .or_fail(Error::inconsistent, "internal error: bridge missing")?;
        bridge.basis = block.basis as u32;
        bridge.weights = weights;
    }
    Ok((CodedDisplacements { bases, parents }, blocks))
}

/// Bytes a basis shared by several bridges may take decoded (`6 * vertex_count` a mode): a
/// bridge frame applies every mode of its basis, and the controller's two bridge slots are each
/// as large as the largest bridge basis, so sharing trades the modes' bytes for work per frame
/// and scratch. 64 KiB: the Fox's 290 vertices may share up to 37 modes (its bridges share
/// bases of 34 and 20: the pack 198,224 -> 144,538 bytes), the demo's 5,136 vertices 2 (the
/// size of its bridge bases, so they stay as they were: at 256 KiB its bridges shared up to 8
/// modes, which saved 6 KB of its 2.2 MB and took 250 KB more memory streamed at 2,000
/// vertices).
pub const SHARED_BRIDGE_BYTES: usize = 64 * 1024;

/// Most modes a basis shared by several bridges may have at `vertex_count` vertices
/// ([`SHARED_BRIDGE_BYTES`], at most 64).
pub fn max_shared_bridge_rank(vertex_count: usize) -> usize {
    (SHARED_BRIDGE_BYTES / (6 * vertex_count.max(1))).min(64)
}

/// Bases for the bridges `ids` (of one transition pair, in order), the fewest modes in all: one
/// for all when it has at most [`max_shared_bridge_rank`] modes and fewer than the best bases of
/// each half have together, else those (down to a basis per bridge).
fn shared_bridge_bases(
    raw: &[RawBlock],
    ids: Vec<usize>,
    n3: usize,
    groups: &mut Vec<(Vec<usize>, QuantizedBlocks)>,
) -> Result<()> {
    groups.extend(fewest_modes(raw, ids, n3)?.0);
    Ok(())
}

/// [`shared_bridge_bases`]'s choice for `ids` and its modes in all.
#[allow(clippy::type_complexity)]
fn fewest_modes(raw: &[RawBlock], ids: Vec<usize>, n3: usize) -> Result<(Vec<(Vec<usize>, QuantizedBlocks)>, usize)> {
    let blocks: Vec<RawBlock> = ids.iter().map(|&id| raw[id].clone()).collect();
    let shared = quantize_blocks(&blocks, n3)?;
    let rank = shared.rank();
    if ids.len() == 1 {
        return Ok((vec![(ids, shared)], rank));
    }
    let (first, second) = ids.split_at(ids.len() / 2);
    let (mut split, a) = fewest_modes(raw, first.to_vec(), n3)?;
    let (rest, b) = fewest_modes(raw, second.to_vec(), n3)?;
    if rank <= max_shared_bridge_rank(n3 / 3) && rank < a + b {
        return Ok((vec![(ids, shared)], rank));
    }
    split.extend(rest);
    Ok((split, a + b))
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
    displacements: &CodedDisplacements,
) -> Result<(Vec<u8>, PackReport)> {
    encode_pack_contents(
        character,
        clips.clone(),
        spaces.to_vec(),
        transitions.to_vec(),
        displacements.clone(),
    )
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
    let mut clips = quantize_character(character, tolerance)?;
    let mut spaces: Vec<ParametricSpace> = prepared.iter().map(|p| p.space.clone()).collect();
    let mut summaries = Vec::new();
    // Tables are coded to a twentieth of their own tolerance, bridges to theirs.
    let diagonal = crate::codec::bounds(character).1;
    let mut tables: Vec<Option<(RawCorrections, f32)>> = vec![None; spaces.len()];
    let mut displacements = CodedDisplacements::default();
    let mut blenders = Vec::new();
    for (i, (entry, prep)) in space_entries.iter().zip(&prepared).enumerate() {
        let label = format!("[[space]] '{}'", entry.name);
        let corrections = if entry.nonlinear {
            let (bytes, _) = encode(character, &clips, &spaces, &[], &displacements)?;
            let aligned = open(&bytes)?;
            let pack = Pack::from_bytes(&aligned).map_err(|e| Error::invalid(format!("internal error: {e}")))?;
            let tolerance = entry.tolerance.unwrap_or(crate::motion::spec::DEFAULT_TOLERANCE);
            let blender = PoissonBlend::new(character.vertex_count, &character.triangles)?;
            let (table, report) = build_corrections(&pack, i, &blender, tolerance).with_context(|| label.clone())?;
            tables[i] = Some((table, TABLE_CODING_FRACTION * tolerance * diagonal));
            // Later stages play the table as the pack codes it.
            displacements = code_displacements((character, &clips, false), &mut spaces, &mut [], &tables, &[])?.0;
            blenders.push((i, blender));
            Some(report)
        } else {
            None
        };
        let (bytes, _) = encode(character, &clips, &spaces, &[], &displacements)?;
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
    let mut bridge_frames: Vec<(usize, BridgeFrames)> = Vec::new();
    if let Some(section) = transition_section {
        progress.stage("transitions", 2);
        let (bytes, _) = encode(character, &clips, &spaces, &[], &displacements)?;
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
        let (reports, frames) = add_bridges(&pack, &character.triangles, &mut transitions, &pairs, &seamless)?;
        bridge_frames = reports.iter().map(|r| r.transition).zip(frames).collect();
        bridges = reports;
        progress.step("seamless variants");
        progress.finish();
    }
    // The final coding: every table and bridge against one basis.
    let (coded_displacements, coded) = code_displacements(
        (character, &clips, true),
        &mut spaces,
        &mut transitions,
        &tables,
        &bridge_frames,
    )?;
    let bases = &coded_displacements.bases;
    let mut displacement_summary = None;
    if !bases.is_empty() {
        // The hybrid error re-measured with the tables as coded, against the linear blend.
        let linear: Vec<ParametricSpace> = spaces
            .iter()
            .cloned()
            .map(|mut s| {
                s.corrections = None;
                s
            })
            .collect();
        let (bytes, _) = encode(character, &clips, &linear, &[], &CodedDisplacements::default())?;
        let aligned = open(&bytes)?;
        let linear_pack = Pack::from_bytes(&aligned).map_err(|e| Error::invalid(format!("internal error: {e}")))?;
        let mut blocks = coded.iter();
        for (i, table) in tables.iter().enumerate() {
            let Some((table, _)) = table else { continue };
            let block = blocks.next().expect("a block per table");
            let blender = &blenders.iter().find(|(s, _)| *s == i).expect("a blender per table").1;
            let probes = crate::motion::blend_table::measure(&linear_pack, i, blender, table, block.rows.clone())?;
            if let Some(report) = summaries[i].corrections.as_mut() {
                report.probe_errors = probes;
                report.max_error = probes[0].max(probes[1]).max(probes[2]);
                report.coding_error = block.max_error / diagonal;
                report.bytes = block.bytes;
            }
        }
        for (report, block) in bridges.iter_mut().zip(blocks) {
            report.rank = bases[block.basis].rank as usize;
            report.max_error = block.max_error;
        }
        displacement_summary = Some(DisplacementSummary {
            ranks: bases.iter().map(|b| b.rank as usize).collect(),
            mode_bytes: bases
                .iter()
                .map(|b| b.modes.len() * 2 + (b.mode_frequencies.len() + b.weight_frequencies.len()) * 2)
                .sum(),
            weight_bytes: coded.iter().map(|b| b.bytes).sum(),
            max_error: coded.iter().map(|b| b.max_error).fold(0.0, f32::max),
        });
    }
    displacements = coded_displacements;
    if !clips.parents.is_empty() && !displacements.parents.is_empty() && clips.parents != displacements.parents {
        crate::encode::reparent_clips(character, &mut clips, tolerance, displacements.parents.clone());
    }
    // Last, as the parents are final: the frames stay the same, only where key frames are.
    let key_intervals = crate::encode::key_clips_for_entries(character, &mut clips, tolerance, &spaces, &transitions);
    let (bytes, report) = encode(character, &clips, &spaces, &transitions, &displacements)?;
    let summary = MotionSummary {
        spaces: summaries,
        transitions: transitions.len(),
        pairs,
        bridges,
        displacements: displacement_summary,
        key_intervals,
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
