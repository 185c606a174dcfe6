//! What the commands report, as typed structs: `inspect`, `verify`, `build`, `play` and `demo`
//! print them as text or, with `--json`, serialize them (serde), so numbers stay numbers.

use serde::Serialize;
use std::path::Path;
use surfpack_formats::{ArchivedPositionEncoding, Header};
use surfpack_runtime::{motion_of, Event, MappedPack, Motion, Pack};

/// Everything `surfpack inspect` shows about a pack.
#[derive(Debug, Clone, Serialize)]
pub struct PackDescription {
    pub file: String,
    pub format_version: u32,
    pub flags: u32,
    pub payload_bytes: u64,
    /// xxh3-64 of the payload, hexadecimal.
    pub checksum: String,
    pub name: String,
    pub bytes: usize,
    pub vertex_count: usize,
    pub triangle_count: usize,
    /// Caller scratch to decode coded clips (`Pack::scratch_len` words x 4).
    pub scratch_bytes: usize,
    /// The runtime memory playing the pack takes besides its bytes (`Pack::footprint`).
    pub runtime_memory: RuntimeMemory,
    pub has_uvs: bool,
    /// Whether the source's vertices carry colours (`COLOR_0`, OBJ `v x y z r g b`).
    pub has_colors: bool,
    /// Whether the pack stores a base-colour texture (its mime type).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texture: Option<String>,
    /// Vertices of the source (its render layout, split at seams), when the pack keeps it.
    pub source_vertex_count: Option<usize>,
    pub bases: usize,
    pub sections: Vec<Section>,
    pub clips: Vec<ClipInfo>,
    pub spaces: Vec<SpaceInfo>,
    /// The transition graph: one edge per ordered pair of motions with transition points.
    pub transitions: Vec<TransitionEdge>,
}

/// `Pack::footprint` in bytes.
#[derive(Debug, Clone, Serialize)]
pub struct RuntimeMemory {
    /// State, scratch and vertex buffers together.
    pub total: usize,
    /// A `Controller` (a lone `ClipPlayer` needs `clip_player_state`).
    pub controller_state: usize,
    pub clip_player_state: usize,
    /// Caller scratch for coded clips and the decoded displacement bases (as `scratch_bytes`).
    pub scratch: usize,
    /// The output buffer and the one for the motion a transition leaves (12 bytes per vertex each).
    pub vertex_buffers: usize,
    /// Pack bytes one controller frame reads at most in steady playback.
    pub touched_per_frame: usize,
    /// Scratch bytes of decoded displacement modes one controller frame reads at most.
    pub displacement_bytes_per_frame: usize,
    /// The archive (index), which playing from storage without a map keeps in memory.
    pub index_bytes: usize,
    /// All the memory playing from storage takes with the default 16 KiB page buffer
    /// (`total` + index + page).
    pub streamed_total: usize,
}

impl From<surfpack_runtime::Footprint> for RuntimeMemory {
    fn from(f: surfpack_runtime::Footprint) -> Self {
        RuntimeMemory {
            total: f.runtime_bytes(),
            controller_state: f.controller_bytes,
            clip_player_state: f.clip_player_bytes,
            scratch: f.scratch_bytes,
            vertex_buffers: f.vertex_buffer_bytes,
            touched_per_frame: f.touched_per_frame,
            displacement_bytes_per_frame: f.displacement_bytes_per_frame,
            index_bytes: f.index_bytes,
            streamed_total: f.streamed_bytes(2 * surfpack_runtime::DEFAULT_PAGE_WORDS),
        }
    }
}

/// Bytes of one part of the pack (the archive adds a little framing around them).
#[derive(Debug, Clone, Serialize)]
pub struct Section {
    /// `header`, `triangles`, `render_layout`, `uvs`, `colors`, `texture`, `bases`, `spaces`,
    /// `transitions`, `clip`.
    pub kind: String,
    /// The clip's name for `clip` sections.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Items in the section (bases, spaces, transitions), where that means something.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub count: Option<usize>,
    pub bytes: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct ClipInfo {
    pub name: String,
    pub frames: usize,
    pub fps: f32,
    pub looping: bool,
    /// Seconds.
    pub duration: f32,
    pub root_motion: bool,
    pub bounds: Bounds,
    /// Largest quantization step of the clip's grid (the error bound is half of it).
    pub max_quantization_step: f32,
    /// `u16` (a plain grid), `predictive` (the clip codec) or `skinned` (joints per frame).
    pub encoding: String,
    /// For predictive clips: a key frame every this many frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub key_interval: Option<u32>,
    /// A predictive clip predicted from the pack's vertex parents (format 10) rather than from
    /// the vertex before.
    pub vertex_parents: bool,
    pub bytes: usize,
}

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Bounds {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

#[derive(Debug, Clone, Serialize)]
pub struct SpaceInfo {
    pub name: String,
    /// The clips it blends.
    pub sources: Vec<String>,
    /// Source grid (columns, rows).
    pub grid: [usize; 2],
    pub parameters: Vec<Parameter>,
    pub has_corrections: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct Parameter {
    pub name: String,
    pub min: f32,
    pub max: f32,
    /// Empty when the build did not say.
    pub unit: String,
}

/// All transition points from one motion to another.
#[derive(Debug, Clone, Serialize)]
pub struct TransitionEdge {
    pub from: String,
    pub to: String,
    pub points: usize,
    /// Of the best point: `1 - sqrt(cost)`, 1 = identical poses (the build's similarity).
    pub best_similarity: f32,
    /// Points with a seamless (space-time edited) variant.
    pub seamless: usize,
    /// Every point, in the pack's order.
    pub details: Vec<TransitionPoint>,
}

#[derive(Debug, Clone, Serialize)]
pub struct TransitionPoint {
    /// Index in the pack's transition list.
    pub index: usize,
    /// Phase in `[0, 1]` of the source where it leaves.
    pub source_phase: f32,
    /// Phase of the target where it starts.
    pub target_phase: f32,
    /// Blend length, frames.
    pub window_frames: u32,
    /// Pose dissimilarity, 0 = identical.
    pub cost: f32,
    pub similarity: f32,
    pub seamless: bool,
}

/// The build's similarity of a transition point of this cost.
pub fn similarity(cost: f32) -> f32 {
    1.0 - cost.max(0.0).sqrt()
}

impl PackDescription {
    /// Describes the pack mapped from `path`.
    pub fn of(path: &Path, mapped: &MappedPack) -> anyhow::Result<PackDescription> {
        let pack = mapped.pack();
        let header = Header::parse(mapped.bytes())?;
        let archive = pack.archive();
        let topology = &archive.topology;
        let render = topology.render.as_ref();
        // Stored bytes of the compact lists (surfpack_formats::compact).
        let uv_bytes = render.and_then(|r| r.uvs.as_ref()).map_or(0, |u| u.bytes());
        let color_bytes = render
            .and_then(|r| r.colors.as_ref())
            .map_or(0, |c| c.values.len() * 16 + c.index.bytes.len());
        let texture = render.and_then(|r| r.texture.as_ref());
        let source_count = render.map(|r| r.position.len());
        let section = |kind: &str, count: Option<usize>, bytes: usize| Section {
            kind: kind.to_string(),
            name: None,
            count,
            bytes,
        };
        let bases_bytes: usize = archive
            .bases
            .iter()
            .map(|b| b.mean.len() * 4 + b.scale.len() * 4 + b.components.len() * 2)
            .sum();
        let spaces_bytes: usize = archive
            .spaces
            .iter()
            .map(|s| {
                let corrections = s.corrections.as_ref().map_or(0, |c| c.weights.words() as usize * 2);
                s.phase_to_frame.len() * 4 + s.root_path.len() * 16 + s.inverse_map.len() * 8 + corrections
            })
            .sum();
        let bridge_bytes: usize = archive
            .transitions
            .iter()
            .filter_map(|t| t.bridge.as_ref().map(|b| b.weights.words() as usize * 2))
            .sum();
        let mut sections = vec![
            section("header", None, surfpack_formats::HEADER_LEN),
            section("triangles", None, topology.triangles.bytes.len()),
            section(
                "render_layout",
                source_count,
                render.map_or(0, |r| r.position.bytes.len() + r.triangles.bytes.len()),
            ),
            section("uvs", None, uv_bytes),
            section("colors", None, color_bytes),
            section("texture", None, texture.map_or(0, |t| t.data.len())),
            section(
                "skin",
                archive.skin.as_ref().map(|s| s.joint_count.to_native() as usize),
                archive.skin.as_ref().map_or(0, |s| s.list_bytes()),
            ),
            section("bases", Some(archive.bases.len()), bases_bytes),
            section("spaces", Some(archive.spaces.len()), spaces_bytes),
            section(
                "transitions",
                Some(archive.transitions.len()),
                archive.transitions.len() * std::mem::size_of::<surfpack_formats::ArchivedTransition>() + bridge_bytes,
            ),
            // Per vertex, the earlier vertex modes and parented clips are predicted from.
            section(
                "vertex_parents",
                Some(archive.vertex_parents.len()),
                archive.vertex_parents.bytes.len(),
            ),
            // The bases every table's, bridge's and modal clip's weights (counted above and with
            // the clips) refer to.
            section(
                "displacement_modes",
                Some(archive.displacements.iter().map(|d| d.rank.to_native() as usize).sum()),
                archive
                    .displacements
                    .iter()
                    .map(|d| d.modes.words() as usize * 2 + (d.mode_frequencies.len() + d.weight_frequencies.len()) * 2)
                    .sum(),
            ),
        ];
        let mut clips = Vec::new();
        for i in 0..pack.clip_count() {
            let clip = pack.clip(i).expect("index below clip_count");
            let parented = |p: &surfpack_formats::ArchivedPredictivePositions| {
                p.flags.to_native() & surfpack_formats::coding::FLAG_PARENTS != 0
            };
            let vertex_parents = match clip.encoding() {
                ArchivedPositionEncoding::Predictive(p) => parented(p),
                ArchivedPositionEncoding::Modal(m) => parented(&m.mean),
                _ => false,
            };
            let (encoding, key_interval, positions) = match clip.encoding() {
                ArchivedPositionEncoding::QuantizedU16(q) => ("u16", None, q.data.words() as usize * 2),
                ArchivedPositionEncoding::Predictive(p) => {
                    ("predictive", Some(p.key_interval.to_native()), predictive_bytes(p))
                }
                ArchivedPositionEncoding::Skinned(s) => (
                    "skinned",
                    Some(s.points.key_interval.to_native()),
                    predictive_bytes(&s.points) + s.translated.as_ref().map_or(0, |t| t.bytes.len()),
                ),
                // The mean and the weights; the clip's modes are under displacement_modes.
                ArchivedPositionEncoding::Modal(m) => (
                    "modal",
                    None,
                    predictive_bytes(&m.mean) + m.weights.words() as usize * 2,
                ),
            };
            let root = if clip.has_root_motion() {
                clip.frame_count() * 16
            } else {
                0
            };
            sections.push(Section {
                kind: "clip".into(),
                name: Some(clip.name().to_string()),
                count: None,
                bytes: positions + root,
            });
            let (min, max) = clip.bounds();
            clips.push(ClipInfo {
                name: clip.name().to_string(),
                frames: clip.frame_count(),
                fps: clip.fps(),
                looping: clip.looping(),
                duration: clip.duration(),
                root_motion: clip.has_root_motion(),
                bounds: Bounds { min, max },
                max_quantization_step: clip.max_step(),
                encoding: encoding.to_string(),
                key_interval,
                vertex_parents,
                bytes: positions + root,
            });
        }
        Ok(PackDescription {
            file: path.display().to_string(),
            format_version: header.version,
            flags: header.flags,
            payload_bytes: header.payload_len,
            checksum: format!("{:016x}", header.checksum),
            name: pack.name().to_string(),
            bytes: pack.byte_len(),
            vertex_count: pack.vertex_count(),
            triangle_count: pack.triangle_count(),
            scratch_bytes: pack.scratch_len() * 4,
            runtime_memory: pack.footprint().into(),
            has_uvs: render.is_some_and(|r| r.uvs.as_ref().is_some_and(|u| !u.is_empty())),
            has_colors: render.is_some_and(|r| r.colors.as_ref().is_some_and(|c| !c.is_empty())),
            texture: texture.map(|t| t.mime_type.to_string()),
            source_vertex_count: source_count,
            bases: archive.bases.len(),
            sections,
            clips,
            spaces: spaces(&pack),
            transitions: transition_graph(&pack),
        })
    }
}

fn spaces(pack: &Pack<'_>) -> Vec<SpaceInfo> {
    (0..pack.space_count())
        .filter_map(|s| pack.space(s).map(|v| (s, v)))
        .map(|(s, space)| SpaceInfo {
            name: space.name().to_string(),
            sources: (0..space.source_count())
                .map(|i| pack.motion_name(Motion::Clip(space.source_clip(i) as u32)).to_string())
                .collect(),
            grid: space.grid(),
            parameters: (0..space.dimensions())
                .filter_map(|a| {
                    let (name, min, max) = space.parameter(a)?;
                    Some(Parameter {
                        name: name.to_string(),
                        min,
                        max,
                        unit: space.parameter_unit(a).unwrap_or("").to_string(),
                    })
                })
                .collect(),
            has_corrections: pack.archive().spaces[s].corrections.is_some(),
        })
        .collect()
}

fn transition_graph(pack: &Pack<'_>) -> Vec<TransitionEdge> {
    let mut edges: Vec<TransitionEdge> = Vec::new();
    for index in 0..pack.transition_count() {
        let t = pack.transition(index).expect("index below transition_count");
        let (from, to) = (pack.motion_name(motion_of(&t.from)), pack.motion_name(motion_of(&t.to)));
        let cost = t.cost.to_native();
        let point = TransitionPoint {
            index,
            source_phase: t.source_phase.to_native(),
            target_phase: t.target_phase.to_native(),
            window_frames: t.window.to_native(),
            cost,
            similarity: similarity(cost),
            seamless: t.bridge.is_some(),
        };
        match edges.iter_mut().find(|e| e.from == from && e.to == to) {
            Some(e) => e.details.push(point),
            None => edges.push(TransitionEdge {
                from: from.to_string(),
                to: to.to_string(),
                points: 0,
                best_similarity: 0.0,
                seamless: 0,
                details: vec![point],
            }),
        }
    }
    for e in &mut edges {
        e.points = e.details.len();
        e.seamless = e.details.iter().filter(|p| p.seamless).count();
        e.best_similarity = e.details.iter().map(|p| p.similarity).fold(f32::NEG_INFINITY, f32::max);
    }
    edges
}

/// A controller event with motion names, for logs and JSON.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct NamedEvent {
    /// The frame it was reported at.
    pub frame: usize,
    /// `scheduled`, `rejected`, `started` or `finished`.
    pub kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub from: Option<String>,
    pub to: String,
    /// The transition's index in the pack.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transition: Option<u16>,
    /// Seconds until the transition starts (`scheduled`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wait: Option<f32>,
}

impl NamedEvent {
    pub fn of(pack: &Pack<'_>, frame: usize, event: &Event) -> NamedEvent {
        let name = |m: Motion| pack.motion_name(m).to_string();
        let (kind, from, to, transition, wait) = match *event {
            Event::Scheduled { to, transition, wait } => ("scheduled", None, to, Some(transition), Some(wait)),
            Event::Rejected { to } => ("rejected", None, to, None, None),
            Event::Started { from, to, transition } => ("started", Some(name(from)), to, Some(transition), None),
            Event::Finished { to } => ("finished", None, to, None, None),
        };
        NamedEvent {
            frame,
            kind,
            from,
            to: name(to),
            transition,
            wait,
        }
    }
}

impl std::fmt::Display for NamedEvent {
    /// `Started locomotion -> jump (transition 3)`, `Scheduled jump in 0.23 s`, ...
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.kind {
            "scheduled" => write!(
                f,
                "Scheduled {} in {:.2} s (transition {})",
                self.to,
                self.wait.unwrap_or(0.0),
                self.transition.unwrap_or(0)
            ),
            "rejected" => write!(f, "Rejected {} (no transition leads there)", self.to),
            "started" => write!(
                f,
                "Started {} -> {} (transition {})",
                self.from.as_deref().unwrap_or("?"),
                self.to,
                self.transition.unwrap_or(0)
            ),
            _ => write!(f, "Finished, {} plays", self.to),
        }
    }
}

/// What `surfpack build --json` prints: the build's own figures, then the pack it wrote.
#[derive(Debug, Clone, Serialize)]
pub struct BuildDescription {
    pub file: String,
    /// Wall-clock seconds of the build.
    pub seconds: f64,
    pub clips: Vec<BuiltClip>,
    /// Vertices of the sources before welding, when the manifest welds.
    pub welded_from: Option<usize>,
    /// Largest |decoded - source| over every clip.
    pub largest_quantization_error: f32,
    pub spaces: Vec<BuiltSpace>,
    pub pack: PackDescription,
}

#[derive(Debug, Clone, Serialize)]
pub struct BuiltClip {
    pub name: String,
    pub frames: usize,
    pub fps: f32,
    pub looping: bool,
    /// Largest |decoded by the runtime - source| over every coordinate of the clip.
    pub max_error: f32,
    /// How the pack stores the clip: `u16`, `predictive` or `skinned`.
    pub encoding: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct BuiltSpace {
    pub name: String,
    pub phase_samples: u32,
    /// Seconds per source.
    pub cycle_durations: Vec<f32>,
    /// The parameter measured at each source clip.
    pub source_values: Vec<SourceValue>,
    /// Largest error of the parameter map's inversion.
    pub inverse_map_error: f32,
    pub corrections: Option<BuiltCorrections>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SourceValue {
    pub clip: String,
    pub values: Vec<f32>,
}

#[derive(Debug, Clone, Serialize)]
pub struct BuiltCorrections {
    pub samples_per_cell: u32,
    pub phase_keys: u32,
    pub bytes: usize,
    /// Hybrid blend error, fraction of the bounding-box diagonal.
    pub max_error: f32,
    /// Linear blend error on the same probes.
    pub max_linear_error: f32,
    pub converged: bool,
}

impl BuildDescription {
    pub fn of(
        path: &Path,
        mapped: &MappedPack,
        summary: &surfpack_offline::build::pipeline::BuildSummary,
        seconds: f64,
    ) -> anyhow::Result<BuildDescription> {
        let spaces = summary.motion.as_ref().map_or(Vec::new(), |m| {
            m.spaces
                .iter()
                .map(|s| {
                    let dims = s.map.ranges.len();
                    BuiltSpace {
                        name: s.name.clone(),
                        phase_samples: s.phase_samples,
                        cycle_durations: s.cycle_durations.clone(),
                        source_values: s
                            .source_values
                            .iter()
                            .map(|(clip, v)| SourceValue {
                                clip: clip.clone(),
                                values: v[..dims].to_vec(),
                            })
                            .collect(),
                        inverse_map_error: s.map.max_inversion_error,
                        corrections: s.corrections.as_ref().map(|c| BuiltCorrections {
                            samples_per_cell: c.samples_per_cell,
                            phase_keys: c.phase_keys,
                            bytes: c.bytes,
                            max_error: c.max_error,
                            max_linear_error: c.max_linear_error,
                            converged: c.converged,
                        }),
                    }
                })
                .collect()
        });
        Ok(BuildDescription {
            file: path.display().to_string(),
            seconds,
            clips: summary
                .clips
                .iter()
                .map(|c| BuiltClip {
                    name: c.name.clone(),
                    frames: c.frames,
                    fps: c.fps,
                    looping: c.looping,
                    max_error: c.max_error,
                    encoding: c.encoding.to_string(),
                })
                .collect(),
            welded_from: summary.weld.as_ref().map(|w| w.vertices_before),
            largest_quantization_error: summary.clips.iter().map(|c| c.max_error).fold(0.0f32, f32::max),
            spaces,
            pack: PackDescription::of(path, mapped)?,
        })
    }
}

/// What `surfpack verify --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct VerifyDescription {
    pub file: String,
    pub ok: bool,
    /// Why the pack is refused (when `ok` is false).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    pub bytes: Option<usize>,
    pub clips: Option<usize>,
    /// Frames decoded.
    pub frames: Option<usize>,
    pub vertex_count: Option<usize>,
}

/// Bytes of a predictive clip's arrays.
fn predictive_bytes(p: &surfpack_formats::ArchivedPredictivePositions) -> usize {
    p.data.words() as usize * 2 + p.frame_offsets.len() * 4 + (p.key_frequencies.len() + p.inter_frequencies.len()) * 2
}
