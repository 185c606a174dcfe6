//! The pack's contents (format version 11). The owned types here are what the builder fills in;
//! rkyv derives the `Archived*` twins the runtime reads in place.
//!
//! Versioning rule: a change to any type in this file changes the archive layout, so it bumps
//! [`crate::FORMAT_VERSION`]; a reader refuses versions it does not know, naming both.
//! Version 2 added the optional sections after `clips` (learned bases, parametric spaces,
//! transitions); each is a list that is empty when the pack has none. Version 5 replaced the
//! per-vertex `uvs` and the `source_vertices` map by the [`RenderLayout`]: split render vertices
//! with texture coordinates, colours and a base-colour texture, kept exactly as the source had them.
//! Version 6 codes correction tables and bridges as weights over one [`DisplacementModes`] basis
//! per pack (issue 12). Version 7 moved the big `u16` streams (clip frames, modes, weights) out
//! of the archive into the bulk section after it ([`crate::bulk`]), so a pack plays without a
//! memory map. Version 8 stores the topology and render layout compactly ([`crate::compact`]):
//! indices in the fewest bytes, attributes as palettes, the welded triangles only when there is
//! no render layout to give them. Version 9 added skinned clips ([`SkinnedPositions`] over the
//! pack's [`Skin`]): a skinned source's joints per frame instead of its vertices. Version 10
//! shares the vertex parents between displacement modes and predictive clips. Version 11 added
//! modal clips ([`ModalPositions`]): a mean frame and weights over a displacement basis.

#[cfg(not(feature = "alloc"))]
use crate::absent::{String, Vec};
use crate::bulk::InBulk;
use crate::compact::{Compact, InOrder, Paletted, ParentDeltas, UvCoded};
#[cfg(feature = "alloc")]
use alloc::{string::String, vec::Vec};
use rkyv::with::Map;
use rkyv::Archive;
#[cfg(feature = "alloc")]
use rkyv::{Deserialize, Serialize};

/// The root of a pack.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default))]
#[rkyv(derive(Debug))]
pub struct PackContents {
    /// The character's name.
    pub name: String,
    pub topology: Topology,
    pub clips: Vec<Clip>,
    /// Learned deformation bases the builder used, so tools can edit again without recomputing.
    pub bases: Vec<LearnedBasis>,
    /// Parametric motion spaces: related clips blended by a high-level parameter.
    pub spaces: Vec<ParametricSpace>,
    /// Precomputed transition points between motions (clips and spaces).
    pub transitions: Vec<Transition>,
    /// The displacement bases correction tables, bridges and modal clips are coded against (the
    /// builder gives each space's table and each modal clip its own; bridges share some); each
    /// used by at least one.
    pub displacements: Vec<DisplacementModes>,
    /// Per vertex, the earlier vertex its values are predicted from: the mode values of every
    /// displacement basis, and the positions and motions of predictive clips with
    /// [`crate::coding::FLAG_PARENTS`] (format 10). Entry `v` is below `v`; entry 0 is 0, and vertex 0 is
    /// predicted as 0. The builder picks, among each vertex's earlier mesh neighbours, the one
    /// that predicts best. Empty when nothing uses it. Archived as how far back each parent is
    /// (`v - parent`, format 12: [`ParentDeltas`]).
    #[rkyv(with = ParentDeltas)]
    pub vertex_parents: Vec<u32>,
    /// How skinned clips ([`PositionEncoding::Skinned`]) place the vertices; `None` when no clip
    /// is skinned.
    pub skin: Option<Skin>,
}

/// Linear blend skinning of the character, the form a skinned source (a glTF skin) has: vertex
/// `v` of a skinned clip's frame is `sum_k weight_vk * M_j(v, k) * bind_v` for the affine maps
/// `M_j` of the joints at that frame. Each `M_j` is given by where it puts four fixed reference
/// points `r_ji` (a box corner and one extent along each axis from it, around the vertices the
/// joint moves), so with the bind position written in the box's coordinates,
/// `bind_v = r_j0 + sum_i c_vji * (r_ji - r_j0)`, `M_j * bind_v = P_j0 + sum_i c_vji * (P_ji -
/// P_j0)` where `P_ji = M_j * r_ji`: the runtime needs only the `P` a clip's frame stores, each
/// vertex's coordinates `c` in the bind pose's box and each joint's box in those coordinates
/// (`joint_boxes`), never the points `r` themselves.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default))]
#[rkyv(derive(Debug))]
pub struct Skin {
    /// Joints each skinned clip moves, 1 to [`crate::coding::MAX_JOINTS`]; at most
    /// `9 * vertex_count / 52` (a clip's points and the joints' maps decode in one source's
    /// scratch: 36 + 16 words a joint, of its `9 * vertex_count`).
    pub joint_count: u32,
    /// Most influences of a vertex, 1 to [`crate::coding::MAX_INFLUENCES`].
    pub influences: u32,
    /// Per vertex its bind coordinates `c_v = bind[3 v + i] / 65535`, `i` in 0..3.
    pub bind: Vec<u16>,
    /// Per vertex how many joints move it, 1 to `influences`.
    #[rkyv(with = Compact)]
    pub counts: Vec<u32>,
    /// Every vertex's joints, vertex after vertex (`counts[v]` each), each below `joint_count`.
    #[rkyv(with = Compact)]
    pub joints: Vec<u32>,
    /// Every vertex's weights but its last, vertex after vertex (`counts[v] - 1` each), in
    /// 65535ths summing to at most 65535; the last is what makes them 65535 (so a vertex of one
    /// joint stores none).
    pub weights: Vec<u16>,
    /// Per joint `[a0, a1, a2, b0, b1, b2]`: its four points surround the vertices it moves
    /// rather than the whole bind pose, and a vertex's coordinates in the joint's own
    /// tetrahedron are `a_i + b_i * c_vi`; so with `D_i = P_ji - P_j0`,
    /// `M_j * bind_v = (P_j0 + sum_i a_i D_i) + sum_i c_vi * (b_i D_i)`.
    pub joint_boxes: Vec<[f32; 6]>,
    /// The joints as a tree (format 14), for clips whose poses are turns down it
    /// ([`SkinnedPositions::translated`]); `None` when no clip's are.
    pub tree: Option<JointTree>,
}

/// A tree of joints (format 14): a clip stored as turns moves joint `j` by its parent's map
/// after a turn `R_j` about its pivot `c_j` and, for the clip's translated joints, a shift
/// `e_j`: `M_j x = M_parent (R_j (x - c_j) + c_j + e_j)`, a root's parent being the identity.
/// A joint's turn is small where a skeleton's bone turns (its parent carries the rest), and it
/// is three numbers a frame against the twelve of [`Skin::joint_boxes`]' four points.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default))]
#[rkyv(derive(Debug))]
pub struct JointTree {
    /// Per joint how far back its parent is, `j - parent` (1 to `j`), or 0 for a root: parents
    /// come first.
    #[rkyv(with = Compact)]
    pub parents: Vec<u32>,
    /// Per joint its pivot in bind coordinates: `c_j[i] = corner[i] + extent[i] * pivots[3 j +
    /// i] / 65535`.
    pub pivots: Vec<u16>,
    /// Per joint the length its turn is scaled by: a frame stores `lever_j * angle * axis`, so
    /// one grid step turns the joint's farthest vertex about one step; in
    /// [`crate::MIN_LEVER`]`..=`[`crate::MAX_MAGNITUDE`].
    pub levers: Vec<f32>,
    /// The bind pose's box: a vertex's bind position is `corner + extent * c_v` (its bind
    /// coordinates); magnitudes at most [`crate::MAX_MAGNITUDE`], `extent >= 0`.
    pub corner: [f32; 3],
    pub extent: [f32; 3],
}

/// Displacement modes shared by correction tables, bridges and modal clips of a pack: a
/// displacement (a correction sample, a bridge frame, a modal clip's frame less its mean) is `sum_j w_j * mode_j`, `3 * vertex_count` values
/// (xyz interleaved per vertex). Corrections and bridges are smooth in parameter and phase, so
/// a few modes span them all (the leading right singular vectors of every stored
/// displacement). Mode value `c` of mode `j` is `mode_steps[j] * m_j[c]`, a weight is
/// `weight_step * w`, for integers coded with [`crate::coding`]'s rANS stream
/// ([`crate::coding::parented_modes`] and [`crate::coding::strided_values`] give the
/// predictions).
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default))]
#[rkyv(derive(Debug))]
pub struct DisplacementModes {
    /// Number of modes `r`, at least 1 and at most [`crate::coding::MAX_MODES`].
    pub rank: u32,
    /// Grid step of each mode's values (`r` entries; minor modes get coarser grids); finite,
    /// > 0.
    pub mode_steps: Vec<f32>,
    /// Decoded integers of mode `j` are clamped to `[-mode_limits[j], mode_limits[j]]` (the
    /// largest the encoder stored; `r` entries, each at most [`crate::coding::MODE_LIMIT`]).
    pub mode_limits: Vec<u16>,
    /// Grid step of weights; finite, > 0.
    pub weight_step: f32,
    /// Decoded integer weights are clamped to `[-weight_limit, weight_limit]` (the largest the
    /// encoder stored), so that any stream displaces by a bounded amount.
    pub weight_limit: u32,
    /// Symbol frequencies of the modes' stream ([`crate::coding::SYMBOLS`] entries summing to
    /// `1 << SCALE_BITS`).
    pub mode_frequencies: Vec<u16>,
    /// Symbol frequencies of every weight stream on this basis.
    pub weight_frequencies: Vec<u16>,
    /// One stream of `r * 3n` integers, mode after mode, each predicted from the same axis of
    /// the vertex's parent ([`PackContents::vertex_parents`]); decoded values are clamped to their
    /// mode's limit. In the bulk section.
    #[rkyv(with = InBulk)]
    pub modes: Vec<u16>,
}

/// The triangle topology shared by every frame of every clip.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default))]
#[rkyv(derive(Debug))]
pub struct Topology {
    pub vertex_count: u32,
    /// Counter-clockwise triangles, indices below `vertex_count`. Empty when `render` is present
    /// and the builder left them out ([`Topology::new`]): triangle `i` is then the render
    /// triangle `i`'s corners' positions ([`Topology::welded_triangles`]). Read in order (may be
    /// coded).
    #[rkyv(with = InOrder)]
    pub triangles: Vec<[u32; 3]>,
    /// How the source drew the surface: its own vertices (split at UV and colour seams) with
    /// their attributes. `None` when the source had no attributes and was not welded.
    pub render: Option<RenderLayout>,
}

#[cfg(feature = "alloc")]
impl Topology {
    /// A topology that stores its triangles once: in render vertices when there is a render
    /// layout (whose position map gives the welded triangles back), else as they are.
    pub fn new(vertex_count: u32, triangles: Vec<[u32; 3]>, render: Option<RenderLayout>) -> Self {
        let triangles = if render.is_some() { Vec::new() } else { triangles };
        Topology {
            vertex_count,
            triangles,
            render,
        }
    }

    /// The welded triangles, whether stored or given by the render layout.
    pub fn welded_triangles(&self) -> Vec<[u32; 3]> {
        match &self.render {
            Some(r) if self.triangles.is_empty() => {
                r.triangles.iter().map(|t| t.map(|c| r.position[c as usize])).collect()
            }
            _ => self.triangles.clone(),
        }
    }
}

/// The source's vertex layout, kept beside the welded topology the algorithms use: render
/// vertex `r` shows position vertex `position[r]` with its own texture coordinate and colour,
/// so seams and colours come back out exactly. Archived compactly ([`crate::compact`]): indices
/// in the fewest bytes, attributes as a palette when that is smaller.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default))]
#[rkyv(derive(Debug))]
pub struct RenderLayout {
    /// Per render vertex, the position vertex it shows (below `vertex_count`).
    #[rkyv(with = Compact)]
    pub position: Vec<u32>,
    /// Triangle `i` of the topology drawn with render vertices: corner `c` shows position
    /// `Topology::triangles[i][c]` (when those are stored: the same count). Read in order (may
    /// be coded).
    #[rkyv(with = InOrder)]
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates per render vertex (glTF convention: `v = 0` is the image's top row);
    /// coded on a power-of-two grid when they are on one (format 14, [`crate::compact::UvList`]).
    #[rkyv(with = Map<UvCoded>)]
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Linear RGBA colour per render vertex, each channel in `0..=1`.
    #[rkyv(with = Map<Paletted>)]
    pub colors: Option<Vec<[f32; 4]>>,
    /// Linear RGBA factor the surface colour is multiplied by (glTF `baseColorFactor`).
    pub base_color: [f32; 4],
    /// The base-colour image (PNG, JPEG or lossless WebP bytes), sampled at `uvs`.
    pub texture: Option<Texture>,
}

/// An encoded image, kept as it came (decoding is the player's business, not the runtime's).
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq, Default))]
#[rkyv(derive(Debug))]
pub struct Texture {
    /// `image/png`, `image/jpeg` or `image/webp`.
    pub mime_type: String,
    pub data: Vec<u8>,
}

/// One playable clip.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct Clip {
    pub name: String,
    /// Frames per second, finite and positive.
    pub fps: f32,
    /// Number of stored frames, at least 1.
    pub frame_count: u32,
    /// Whether the last frame flows back into the first.
    pub looping: bool,
    /// Optional root placement per frame (`frame_count` entries). Positions are relative to it.
    pub root_motion: Option<Vec<RootKey>>,
    pub positions: PositionEncoding,
}

/// Where the character's root is at one frame: ground-plane translation and heading (radians
/// about +Y).
#[derive(Archive, Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize))]
#[rkyv(derive(Debug))]
pub struct RootKey {
    pub translation: [f32; 3],
    pub yaw: f32,
}

/// How a clip's vertex positions are stored. New encodings are new variants (and a new format
/// version).
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub enum PositionEncoding {
    /// Each coordinate quantized to u16 against the clip's bounds.
    QuantizedU16(QuantizedPositions),
    /// Quantized to an error bound, predicted and entropy coded (see [`crate::coding`]).
    Predictive(PredictivePositions),
    /// The joints of the pack's [`Skin`] per frame (version 9).
    Skinned(SkinnedPositions),
    /// A mean frame plus per-frame weights over one of the pack's [`DisplacementModes`]
    /// (version 11): for clips of low rank, such as a glTF source's morph targets.
    Modal(ModalPositions),
}

/// A clip of low rank (format 11): frame `f` is the mean frame plus `sum_j w_fj * mode_j` over
/// the modes of one of the pack's [`DisplacementModes`] bases, the way correction tables and
/// bridges are stored. A morph-target source is exactly such a clip (its frames mix a few
/// target shapes). The runtime keeps a source's two decoded frames in its scratch slot, so only
/// a new frame applies the modes.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct ModalPositions {
    /// Bounds of the clip's positions (for culling and cameras).
    pub min: [f32; 3],
    pub max: [f32; 3],
    /// The largest vertex distance the builder measured between the decoded clip and its source
    /// (finite, >= 0).
    pub max_error: f32,
    /// The mean frame: a predictive clip of one (key) frame on a grid of its own.
    pub mean: PredictivePositions,
    /// Index of the [`PackContents::displacements`] basis the weights refer to.
    pub basis: u32,
    /// One rANS stream of `frame_count * r` integer weights, coded as
    /// [`BlendCorrections::weights`]. In the bulk section.
    #[rkyv(with = InBulk)]
    pub weights: Vec<u16>,
}

/// A skinned clip: per frame, where every joint of the pack's [`Skin`] puts the four reference
/// points, as a predictive clip of `4 * joint_count` points (point `4 j + i` is `P_ji`). A
/// blend of two frames blends the points first: skinning is linear in them, so that is the
/// blend of the two frames' vertices.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct SkinnedPositions {
    /// Bounds of the decoded vertex positions; every decoded vertex is clamped into them (so a
    /// corrupt pack still decodes inside them).
    pub min: [f32; 3],
    pub max: [f32; 3],
    /// The largest coordinate error the builder measured between the decoded clip and its
    /// source (the bound a grid step gives other encodings; finite, >= 0).
    pub max_error: f32,
    /// The joints' poses frame by frame, a predictive clip: each joint's four points, or (with
    /// `translated`) each joint's turn and then each translated joint's shift.
    pub points: PredictivePositions,
    /// `None`: `points` holds `4 * joints` points a frame, each joint's `P_j0..P_j3`. `Some(list)`
    /// (format 14): the poses are turns down the skin's [`JointTree`], and `points` holds
    /// `joints + list.len()` points a frame: joint `j`'s `lever_j * angle * axis`, then the shift
    /// `e_j` of each joint in `list` (strictly increasing; every other joint's is 0).
    #[rkyv(with = Map<Compact>)]
    pub translated: Option<Vec<u32>>,
}

/// `value = min[axis] + q * step[axis]`, `q` in `0..=65535`. Frame-major: frame `f`, vertex `v`,
/// axis `a` is `data[(f * vertex_count + v) * 3 + a]`.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct QuantizedPositions {
    pub min: [f32; 3],
    /// `(max - min) / 65535` per axis; finite and non-negative.
    pub step: [f32; 3],
    /// In the bulk section.
    #[rkyv(with = InBulk)]
    pub data: Vec<u16>,
}

/// Positions on a uniform grid (`value = origin[a] + q * step`, `q` an integer), coded frame by
/// frame: a key frame every `key_interval` frames stands alone, the frames after it are
/// predicted from the frame before. Each frame's prediction residuals are rANS coded
/// (four interleaved states) with the clip's static frequency tables. [`crate::coding`] gives
/// the residuals, alphabet and stream precisely; `docs/FORMAT.md` repeats it for other readers.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct PredictivePositions {
    /// Bounds of the clip's positions (for culling and cameras; decoding does not use them).
    pub min: [f32; 3],
    pub max: [f32; 3],
    pub origin: [f32; 3],
    /// Grid step, the same on every axis; finite and positive. The decoding error is at most
    /// `step / 2` per coordinate.
    pub step: f32,
    /// Frames `0, K, 2K, ...` are key frames; at least 1.
    pub key_interval: u32,
    /// Bit 0: inter frames also predict each vertex's motion from the vertex before it
    /// ([`crate::coding::FLAG_NEIGHBOUR`]); bit 1: from the vertex's own previous motion
    /// ([`crate::coding::FLAG_ORDER2`]).
    pub flags: u32,
    /// Frequencies of the [`crate::coding::SYMBOLS`] symbols in key frames, summing to
    /// `1 << SCALE_BITS`.
    pub key_frequencies: Vec<u16>,
    /// The same for the other frames (inter frames).
    pub inter_frequencies: Vec<u16>,
    /// Frame `f`'s stream is `data[frame_offsets[f]..frame_offsets[f + 1]]` (`frame_count + 1`
    /// entries, from 0 to `data.len()`).
    pub frame_offsets: Vec<u32>,
    /// The streams, 16-bit words, in the bulk section.
    #[rkyv(with = InBulk)]
    pub data: Vec<u16>,
}

/// A learned deformation space (paper eq. 5-6): differential coordinates of any pose of the
/// character, relative to a reference frame, are about `mean + sum_k r_k * component_k`.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct LearnedBasis {
    /// The reference frame: clip index and frame.
    pub clip: u32,
    pub frame: u32,
    /// Fraction of the example variance the kept components explain.
    pub variance_kept: f32,
    /// Mean differential coordinates, `3 * vertex_count` values: all x, then all y, then all z.
    pub mean: Vec<f32>,
    /// Per component: value = `scale[k] * q / 32767`.
    pub scale: Vec<f32>,
    /// Components (orthonormal before quantization), each `3 * vertex_count` i16, laid out like
    /// `mean`, one after another.
    pub components: Vec<i16>,
}

/// Which motion a transition leaves or enters.
#[derive(Archive, Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize))]
#[rkyv(derive(Debug, Clone, Copy, PartialEq, Eq))]
pub enum Motion {
    /// A clip, by index.
    Clip(u32),
    /// A parametric space, by index.
    Space(u32),
}

/// One axis of a space's high-level parameter (e.g. speed in m/s).
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct ParameterAxis {
    pub name: String,
    /// The range the space covers; requests outside it are clamped.
    pub min: f32,
    pub max: f32,
    /// The unit of the values for display (`m/s`), empty when not known.
    pub unit: String,
}

/// Related clips blended by a parameter (paper section IV). Sources lie on a `grid[0]` x
/// `grid[1]` lattice (a 1-D space has `grid[1] == 1`); the blend coordinate `u` is a point in
/// `[0, grid[0]-1] x [0, grid[1]-1]` and weights the (up to four) surrounding sources
/// bilinearly. All sources are time-aligned to one common cycle, the phase.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct ParametricSpace {
    pub name: String,
    /// Clip index of each source, row-major on the grid.
    pub sources: Vec<u32>,
    pub grid: [u32; 2],
    /// One axis for a 1-D space, two for a 2-D space.
    pub parameters: Vec<ParameterAxis>,
    /// Number of phase samples `P` of the common cycle.
    pub phase_samples: u32,
    /// Per source, `P + 1` fractional frame positions: where the source is at phase `p / P`
    /// (the last entry closes the cycle). Increasing.
    pub phase_to_frame: Vec<f32>,
    /// Per source, seconds per cycle. The blend's cycle lasts the weighted sum.
    pub cycle_duration: Vec<f32>,
    /// Per source, `P + 1` root placements along the cycle relative to its start; blended by
    /// the weights and accumulated by the runtime.
    pub root_path: Vec<RootKey>,
    /// Inverse parameter map on a regular grid over the parameter axes: `inverse_grid[0]` x
    /// `inverse_grid[1]` entries, each the blend coordinate `u` that gives that parameter value.
    pub inverse_grid: [u32; 2],
    pub inverse_map: Vec<[f32; 2]>,
    /// Differences between the full nonlinear blend and the linear one at sample points, for the
    /// runtime's hybrid blend. `None`: the space blends linearly.
    pub corrections: Option<BlendCorrections>,
}

/// Nonlinear-minus-linear blend differences on a regular lattice: `samples_per_cell`
/// subdivisions per grid cell and axis (10 = weight step 0.1), at `phase_keys` evenly spaced
/// phases. Sample `s` (row-major over the lattice), key `k` is row `s * phase_keys + k`: a
/// displacement given by its `r` weights over one of the pack's [`DisplacementModes`].
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct BlendCorrections {
    pub samples_per_cell: u32,
    pub phase_keys: u32,
    /// Index of the [`PackContents::displacements`] basis the weights refer to.
    pub basis: u32,
    /// One rANS stream of `rows * r` integer weights, row after row, each predicted from the
    /// same mode's weight in the row before (stride `r`). In the bulk section.
    #[rkyv(with = InBulk)]
    pub weights: Vec<u16>,
}

/// A precomputed transition point (paper section V-B).
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct Transition {
    pub from: Motion,
    pub to: Motion,
    /// Where in the source the transition starts, as a phase in `[0, 1)` of its cycle (a clip's
    /// phase is time over duration).
    pub source_phase: f32,
    /// The source's blend coordinate range `[min_u, max_u]` per axis for which this point holds.
    pub source_u_min: [f32; 2],
    pub source_u_max: [f32; 2],
    /// Where the target starts (phase) and at which blend coordinate (spaces only).
    pub target_phase: f32,
    pub target_u: [f32; 2],
    /// Blend length in frames.
    pub window: u32,
    /// Dissimilarity of the two poses, 0 = identical; lower is better.
    pub cost: f32,
    /// Heading (radians about +Y) added to the target's root so its pose lines up with the
    /// source's at the transition.
    pub align_yaw: f32,
    /// The seamless variant (paper section V-C): when the best point of a pair is not similar
    /// enough, the target is space-time edited offline so that it starts in the source's pose;
    /// the edit is stored as displacements added to the target while they last.
    pub bridge: Option<Bridge>,
}

/// Displacements that turn the first frames of a transition's target into its space-time
/// edited, seamless variant. Frame `k` applies `k / fps` seconds after the transition starts,
/// interpolated linearly, in the target's root-relative coordinates; after the last frame the
/// displacement is zero (the edit has faded out, so the target plays unchanged).
///
/// The frames are weights over one of the pack's [`DisplacementModes`]: frame `k` is row `k`.
#[derive(Archive)]
#[cfg_attr(feature = "alloc", derive(Serialize, Deserialize, Debug, Clone, PartialEq))]
#[rkyv(derive(Debug))]
pub struct Bridge {
    pub fps: f32,
    pub frame_count: u32,
    /// Index of the [`PackContents::displacements`] basis the weights refer to.
    pub basis: u32,
    /// One rANS stream of `frame_count * r` integer weights, coded as [`BlendCorrections::weights`].
    /// In the bulk section.
    #[rkyv(with = InBulk)]
    pub weights: Vec<u16>,
}

impl Clip {
    /// Largest quantization step of the clip's positions.
    pub fn max_step(&self) -> f32 {
        match &self.positions {
            PositionEncoding::QuantizedU16(q) => q.max_step(),
            PositionEncoding::Predictive(p) => p.step,
            PositionEncoding::Skinned(s) => 2.0 * s.max_error,
            PositionEncoding::Modal(m) => 2.0 * m.max_error,
        }
    }
}

impl QuantizedPositions {
    /// Largest quantization step of the three axes: the decoding error is at most half of it.
    pub fn max_step(&self) -> f32 {
        self.step[0].max(self.step[1]).max(self.step[2])
    }
}

impl ArchivedQuantizedPositions {
    /// Largest quantization step of the three axes, as [`QuantizedPositions::max_step`].
    pub fn max_step(&self) -> f32 {
        let s = self.step.map(|v| v.to_native());
        s[0].max(s[1]).max(s[2])
    }
}

impl ArchivedSkin {
    /// Bytes of the skin's per-vertex lists and joint tree (what a skinned frame reads besides
    /// its points).
    pub fn list_bytes(&self) -> usize {
        let tree = self.tree.as_ref().map_or(0, |t| {
            t.parents.bytes.len() + 2 * t.pivots.len() + 4 * t.levers.len() + 24
        });
        2 * (self.bind.len() + self.weights.len()) + self.joints.bytes.len() + self.counts.bytes.len() + tree
    }
}

impl ArchivedClip {
    /// Duration in seconds as played: a looping clip includes the step from the last frame back
    /// to the first.
    pub fn duration(&self) -> f32 {
        let n = self.frame_count.to_native() as f32;
        let fps = self.fps.to_native();
        if self.looping {
            n / fps
        } else {
            (n - 1.0) / fps
        }
    }

    /// Largest quantization step of the clip's positions: the decoding error is at most half of
    /// it per coordinate.
    pub fn max_step(&self) -> f32 {
        match &self.positions {
            ArchivedPositionEncoding::QuantizedU16(q) => q.max_step(),
            ArchivedPositionEncoding::Predictive(p) => p.step.to_native(),
            ArchivedPositionEncoding::Skinned(s) => 2.0 * s.max_error.to_native(),
            ArchivedPositionEncoding::Modal(m) => 2.0 * m.max_error.to_native(),
        }
    }

    /// The root placement at `frame`, when the clip has root motion.
    pub fn root_key(&self, frame: usize) -> Option<RootKey> {
        let keys = self.root_motion.as_ref()?;
        let k = keys.get(frame)?;
        Some(RootKey {
            translation: k.translation.map(|v| v.to_native()),
            yaw: k.yaw.to_native(),
        })
    }
}
