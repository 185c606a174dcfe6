//! Reading a pack from any `&[u8]`: header, length, checksum, archive validation (bytecheck) and
//! semantic checks, in that order. After [`validate`] succeeds every later access is zero-copy
//! and cannot go out of bounds, and every number the runtime computes with is within the
//! bounds below, so that what opens plays finite (`docs/FORMAT.md`, "What opens, plays
//! finite"). Nothing here allocates.

use crate::coding;
use crate::header::{Header, HEADER_LEN, PAYLOAD_ALIGN};
use crate::message::{message, ArchiveError, Message};
use crate::pack::{
    ArchivedClip, ArchivedLearnedBasis, ArchivedMotion, ArchivedPackContents, ArchivedParametricSpace,
    ArchivedPositionEncoding, ArchivedPredictivePositions, ArchivedQuantizedPositions, ArchivedRenderLayout,
    ArchivedRootKey, ArchivedTopology, ArchivedTransition,
};
use crate::PackError;
use rkyv::rend::f32_le;

/// Largest magnitude of any length a pack stores or decodes to, in the pack's units: vertex
/// positions (every value a clip can decode to), root translations, the space parameter ranges,
/// texture coordinates, correction and bridge displacements.
pub const MAX_MAGNITUDE: f32 = 1.0e6;
/// Largest magnitude of a stored heading, in radians: root paths and a transition's
/// `align_yaw` (1,600 turns).
pub const MAX_ANGLE: f32 = 1.0e4;
/// Smallest lever of a [`crate::JointTree`] joint (a turn is divided by it).
pub const MIN_LEVER: f32 = 1.0e-6;
/// Frame rates of clips and bridges lie in `[MIN_FPS, MAX_FPS]`.
pub const MIN_FPS: f32 = 1.0e-3;
/// See [`MIN_FPS`].
pub const MAX_FPS: f32 = 1.0e4;
/// Cycle durations of space sources lie in `(0, MAX_SECONDS]`.
pub const MAX_SECONDS: f32 = 1.0e6;

/// Whether to hash the payload. Validation proves memory safety either way; only the checksum
/// catches corruption that still forms a well-typed archive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Checksum {
    Verify,
    /// For callers that already trust the bytes (e.g. they verified the file once).
    Skip,
}

/// Checks `bytes` (a whole pack file) and returns its archived root.
pub fn validate(bytes: &[u8], checksum: Checksum) -> Result<&ArchivedPackContents, PackError> {
    validate_parts(bytes, checksum).map(|(root, _)| root)
}

/// Checks `bytes` (a whole pack file) and returns its archived root and its bulk section (the
/// bytes every [`crate::ArchivedSpan`] of the root lies in).
pub fn validate_parts(bytes: &[u8], checksum: Checksum) -> Result<(&ArchivedPackContents, &[u8]), PackError> {
    let header = Header::parse(bytes)?;
    let payload = &bytes[HEADER_LEN..];
    if checksum == Checksum::Verify {
        let computed = crate::header::checksum(payload);
        if computed != header.checksum {
            return Err(PackError::ChecksumMismatch {
                stored: header.checksum,
                computed,
            });
        }
    }
    // `Header::parse` checked that both sections lie inside the payload.
    let archive = &payload[..header.archive_len as usize];
    let bulk = &payload[header.bulk_offset() as usize..];
    Ok((validate_archive(archive, &header)?, bulk))
}

/// Checks a pack's archive alone (the first `header.archive_len` bytes of its payload, 16-byte
/// aligned in memory), including that every span lies in the header's bulk section, and returns
/// its root. A streaming reader calls this on the archive it loaded; the bulk section's bytes are
/// not needed (validation reads only their lengths; the decoder reads any bytes in bounds).
pub fn validate_archive<'a>(archive: &'a [u8], header: &Header) -> Result<&'a ArchivedPackContents, PackError> {
    if !(archive.as_ptr() as usize).is_multiple_of(PAYLOAD_ALIGN) {
        return Err(PackError::Misaligned {
            offset: (archive.as_ptr() as usize % PAYLOAD_ALIGN) as u8,
        });
    }
    if archive.len() as u64 != header.archive_len {
        return Err(PackError::BadSections {
            reason: message!(
                "the archive has {} bytes, the header says {}",
                archive.len(),
                header.archive_len
            ),
        });
    }
    let root = rkyv::api::low::access::<ArchivedPackContents, ArchiveError>(archive)
        .map_err(|e| PackError::InvalidArchive { reason: e.0 })?;
    check_semantics(root, header.archive_len, header.bulk_len() / 2)?;
    Ok(root)
}

type Check = Result<(), Message>;

fn check_semantics(root: &ArchivedPackContents, archive_len: u64, bulk_words: u64) -> Result<(), PackError> {
    check_topology(&root.topology, archive_len).map_err(|reason| PackError::InconsistentTopology { reason })?;
    let vertex_count = root.topology.vertex_count.to_native() as u64;
    check_parents(&root.vertex_parents, vertex_count, archive_len).map_err(|reason| {
        PackError::InconsistentSection {
            section: message!("vertex parents"),
            reason,
        }
    })?;
    let parents = root.vertex_parents.len() as u64;
    if let Some(skin) = root.skin.as_ref() {
        check_skin(skin, vertex_count, archive_len).map_err(|reason| PackError::InconsistentSection {
            section: message!("skin"),
            reason,
        })?;
    }
    for (i, clip) in root.clips.iter().enumerate() {
        let named = |reason| PackError::InconsistentClip {
            clip: message!("{}", clip.name.as_str()),
            reason,
        };
        check_clip(
            clip,
            (vertex_count, parents),
            root.skin.as_ref(),
            (bulk_words, archive_len),
        )
        .map_err(named)?;
        if root.clips[..i].iter().any(|c| c.name == clip.name) {
            return Err(named(message!("two clips have this name")));
        }
    }
    let section = |kind: &str, index: usize, name: &str, reason: Message| PackError::InconsistentSection {
        section: if name.is_empty() {
            message!("{kind} {index}")
        } else {
            message!("{kind} {index} '{name}'")
        },
        reason,
    };
    for (i, basis) in root.bases.iter().enumerate() {
        check_basis(root, basis).map_err(|r| section("learned basis", i, "", r))?;
    }
    for (i, space) in root.spaces.iter().enumerate() {
        let name = space.name.as_str();
        check_space(root, space, bulk_words).map_err(|r| section("parametric space", i, name, r))?;
        if root.spaces[..i].iter().any(|s| s.name == space.name) {
            return Err(section(
                "parametric space",
                i,
                name,
                message!("two spaces have this name"),
            ));
        }
    }
    for (i, t) in root.transitions.iter().enumerate() {
        check_transition(root, t, bulk_words).map_err(|r| section("transition", i, "", r))?;
    }
    check_displacements(root, bulk_words).map_err(|reason| PackError::InconsistentSection {
        section: message!("displacement modes"),
        reason,
    })?;
    Ok(())
}

/// Most weights (rows times rank, over every table and bridge) a pack may decode: the scratch
/// they take is bounded whatever the (tiny) streams claim.
pub const MAX_WEIGHTS: u64 = 1 << 24;

/// Rows of a correction table (`samples * phase_keys`) of space `s`, as validated.
fn correction_rows(s: &crate::pack::ArchivedParametricSpace) -> u64 {
    let Some(c) = s.corrections.as_ref() else { return 0 };
    let [g0, g1] = s.grid.map(|g| g.to_native() as u64);
    let spc = c.samples_per_cell.to_native() as u64;
    let lattice = |g: u64| g.saturating_sub(1).saturating_mul(spc).saturating_add(1);
    lattice(g0)
        .saturating_mul(lattice(g1))
        .saturating_mul(c.phase_keys.to_native() as u64)
}

/// Every table, bridge and modal clip names an existing basis and every basis is used; a basis has a rank
/// in `1..=MAX_MODES`, positive finite steps, valid tables, and a largest displacement within
/// `MAX_MAGNITUDE`: every decoded integer of mode `j` is clamped to `mode_limits[j]` and weight
/// to `weight_limit`, so a row displaces a coordinate by at most `sum_j mode_steps[j] *
/// mode_limits[j] * weight_limit * weight_step`, and corrections, bridge frames and a modal
/// clip's samples (less the mean) are convex mixes of rows. The weights all decode into scratch: at most `MAX_WEIGHTS` of them.
fn check_displacements(root: &ArchivedPackContents, bulk_words: u64) -> Check {
    let bases = root.displacements.len();
    let users = root
        .spaces
        .iter()
        .filter_map(|s| {
            s.corrections
                .as_ref()
                .map(|c| (c.basis.to_native(), correction_rows(s)))
        })
        .chain(
            root.transitions
                .iter()
                .filter_map(|t| t.bridge.as_ref())
                .map(|b| (b.basis.to_native(), b.frame_count.to_native() as u64)),
        )
        .chain(root.clips.iter().filter_map(|c| match &c.positions {
            ArchivedPositionEncoding::Modal(m) => Some((m.basis.to_native(), c.frame_count.to_native() as u64)),
            _ => None,
        }));
    let mut weights = 0u64;
    for (basis, rows) in users.clone() {
        let Some(d) = root.displacements.get(basis as usize) else {
            return Err(message!(
                "a table, bridge or modal clip refers to basis {basis}, the pack has {bases}"
            ));
        };
        weights = weights.saturating_add(rows.saturating_mul(d.rank.to_native() as u64));
    }
    if weights > MAX_WEIGHTS {
        return Err(message!("{weights} weights to decode, more than {MAX_WEIGHTS}"));
    }
    if bases > 0 && root.vertex_parents.len() as u64 != root.topology.vertex_count.to_native() as u64 {
        return Err(message!(
            "{bases} bases need a parent per vertex, the pack has {} for {} vertices",
            root.vertex_parents.len(),
            root.topology.vertex_count.to_native()
        ));
    }
    for (b, d) in root.displacements.iter().enumerate() {
        if !users.clone().any(|(basis, _)| basis as usize == b) {
            return Err(message!("basis {b}: no correction table, bridge or modal clip uses it"));
        }
        check_basis_modes(d, bulk_words).map_err(|reason| message!("basis {b}: {reason}"))?;
    }
    Ok(())
}

fn check_basis_modes(d: &crate::pack::ArchivedDisplacementModes, bulk_words: u64) -> Check {
    let rank = d.rank.to_native();
    if rank == 0 || rank > coding::MAX_MODES {
        return Err(message!("rank {rank} is not in 1..={}", coding::MAX_MODES));
    }
    expect_len("mode_steps", d.mode_steps.len(), rank as u64)?;
    expect_len("mode_limits", d.mode_limits.len(), rank as u64)?;
    if let Some(j) = d
        .mode_limits
        .iter()
        .position(|l| l.to_native() as i32 > coding::MODE_LIMIT)
    {
        return Err(message!(
            "mode_limits[{j}] = {} is more than {}",
            d.mode_limits[j].to_native(),
            coding::MODE_LIMIT
        ));
    }
    let steps = d.mode_steps.iter().map(|s| s.to_native());
    for (what, step) in steps.enumerate().chain([(usize::MAX, d.weight_step.to_native())]) {
        if !(step > 0.0 && step <= MAX_MAGNITUDE) {
            return Err(match what {
                usize::MAX => message!("weight_step = {step:e} is not in (0, {MAX_MAGNITUDE:e}]"),
                j => message!("mode_steps[{j}] = {step:e} is not in (0, {MAX_MAGNITUDE:e}]"),
            });
        }
    }
    for (what, table) in [
        ("mode_frequencies", &d.mode_frequencies),
        ("weight_frequencies", &d.weight_frequencies),
    ] {
        if !coding::valid_table(table.iter().map(|f| f.to_native())) {
            return Err(message!(
                "{what} is not {} frequencies summing to {}",
                coding::SYMBOLS,
                1u32 << coding::SCALE_BITS
            ));
        }
    }
    check_span("modes", &d.modes, bulk_words)?;
    let largest = d
        .mode_steps
        .iter()
        .zip(d.mode_limits.iter())
        .map(|(s, l)| s.to_native() as f64 * l.to_native() as f64)
        .sum::<f64>()
        * d.weight_limit.to_native() as f64
        * d.weight_step.to_native() as f64;
    if largest > MAX_MAGNITUDE as f64 {
        return Err(message!(
            "a row can displace a coordinate by {largest:.4e} (sum of mode_steps x mode_limits, times weight_limit x weight_step), more than {MAX_MAGNITUDE:e}"
        ));
    }
    Ok(())
}

/// Whether `v` is finite (not NaN) with a magnitude of at most `limit`.
fn within(v: f32, limit: f32) -> bool {
    v.abs() <= limit
}

/// The index and value of the first entry that is not finite or has a magnitude above `limit`.
fn first_out_of_bounds<'a>(values: impl IntoIterator<Item = &'a f32_le>, limit: f32) -> Option<(usize, f32)> {
    values
        .into_iter()
        .map(|v| v.to_native())
        .enumerate()
        .find(|(_, v)| !within(*v, limit))
}

/// Every value finite with a magnitude of at most `limit`, or an error naming `what`, the entry
/// and its value.
fn bounded<'a>(what: &str, values: impl IntoIterator<Item = &'a f32_le>, limit: f32) -> Check {
    match first_out_of_bounds(values, limit) {
        None => Ok(()),
        Some((i, v)) => Err(message!(
            "{what}[{i}] = {v:e} is not finite with magnitude at most {limit:e}"
        )),
    }
}

fn all_finite<'a>(what: &str, values: impl IntoIterator<Item = &'a f32_le>) -> Check {
    match first_out_of_bounds(values, f32::MAX) {
        None => Ok(()),
        Some((i, v)) => Err(message!("{what}[{i}] = {v} is not finite")),
    }
}

fn expect_len(what: &str, found: usize, expected: u64) -> Check {
    if found as u64 == expected {
        Ok(())
    } else {
        Err(message!("{what} has {found} entries, expected {expected}"))
    }
}

fn check_fps(what: &str, fps: f32) -> Check {
    if (MIN_FPS..=MAX_FPS).contains(&fps) {
        Ok(())
    } else {
        Err(message!("{what} {fps} is not in [{MIN_FPS}, {MAX_FPS}]"))
    }
}

/// Root placements: translations of at most [`MAX_MAGNITUDE`], headings of at most [`MAX_ANGLE`].
fn check_root_keys<'a>(what: &str, keys: impl IntoIterator<Item = &'a ArchivedRootKey>) -> Check {
    for (i, k) in keys.into_iter().enumerate() {
        let yaw = k.yaw.to_native();
        if !within(yaw, MAX_ANGLE) {
            return Err(message!(
                "{what}[{i}].yaw = {yaw:e} is not within +-{MAX_ANGLE:e} radians"
            ));
        }
        if let Some((a, v)) = first_out_of_bounds(k.translation.iter(), MAX_MAGNITUDE) {
            return Err(message!(
                "{what}[{i}].translation[{a}] = {v:e} is not finite with magnitude at most {MAX_MAGNITUDE:e}"
            ));
        }
    }
    Ok(())
}

fn check_basis(root: &ArchivedPackContents, b: &ArchivedLearnedBasis) -> Check {
    let n3 = root.topology.vertex_count.to_native() as u64 * 3;
    let clip = root
        .clips
        .get(b.clip.to_native() as usize)
        .ok_or_else(|| message!("reference clip {} does not exist", b.clip))?;
    if b.frame.to_native() >= clip.frame_count.to_native() {
        return Err(message!(
            "reference frame {} is past the end of clip '{}'",
            b.frame,
            clip.name.as_str()
        ));
    }
    expect_len("mean", b.mean.len(), n3)?;
    expect_len("components", b.components.len(), b.scale.len() as u64 * n3)?;
    all_finite("mean", b.mean.iter())?;
    all_finite("scale", b.scale.iter())?;
    all_finite("variance_kept", [&b.variance_kept])
}

fn check_space(root: &ArchivedPackContents, s: &ArchivedParametricSpace, bulk_words: u64) -> Check {
    let [g0, g1] = s.grid.map(|g| g.to_native() as u64);
    if g0 == 0 || g1 == 0 || g0 * g1 != s.sources.len() as u64 {
        return Err(message!(
            "grid {g0} x {g1} does not hold its {} sources",
            s.sources.len()
        ));
    }
    let dims = if g1 > 1 { 2 } else { 1 };
    if s.parameters.len() != dims {
        return Err(message!("{} parameter axes for a {dims}-D space", s.parameters.len()));
    }
    for axis in s.parameters.iter() {
        let (min, max) = (axis.min.to_native(), axis.max.to_native());
        let bounded = min.abs() <= MAX_MAGNITUDE && max.abs() <= MAX_MAGNITUDE;
        if !(bounded && min <= max) {
            return Err(message!(
                "parameter '{}' has range [{min:e}, {max:e}], not an ordered range within +-{MAX_MAGNITUDE:e}",
                axis.name.as_str()
            ));
        }
    }
    let n = s.sources.len() as u64;
    let p1 = s.phase_samples.to_native() as u64 + 1;
    if p1 < 2 {
        return Err(message!("no phase samples"));
    }
    expect_len("phase_to_frame", s.phase_to_frame.len(), n * p1)?;
    expect_len("cycle_duration", s.cycle_duration.len(), n)?;
    expect_len("root_path", s.root_path.len(), n * p1)?;
    for (i, &clip) in s.sources.iter().enumerate() {
        let clip = root
            .clips
            .get(clip.to_native() as usize)
            .ok_or_else(|| message!("source {i} is clip {clip}, which does not exist"))?;
        let frames = clip.frame_count.to_native() as f32;
        let table = &s.phase_to_frame[i * p1 as usize..(i + 1) * p1 as usize];
        if !table.iter().all(|f| (0.0..=frames).contains(&f.to_native())) {
            return Err(message!(
                "phase table of source {i} leaves clip '{}' ({frames} frames)",
                clip.name.as_str()
            ));
        }
        if table.windows(2).any(|w| w[1].to_native() < w[0].to_native()) {
            return Err(message!("phase table of source {i} goes backwards"));
        }
        let d = s.cycle_duration[i].to_native();
        if !(d > 0.0 && d <= MAX_SECONDS) {
            return Err(message!(
                "source {i} has cycle duration {d:e}, not in (0, {MAX_SECONDS:e}] s"
            ));
        }
    }
    check_root_keys("root_path", s.root_path.iter())?;
    let [i0, i1] = s.inverse_grid.map(|g| g.to_native() as u64);
    if i0 < 2 || i1 == 0 || (dims == 1 && i1 != 1) || (dims == 2 && i1 < 2) {
        return Err(message!("inverse grid {i0} x {i1} does not fit a {dims}-D space"));
    }
    expect_len("inverse_map", s.inverse_map.len(), i0 * i1)?;
    let u_max = [(g0 - 1) as f32, (g1 - 1) as f32];
    let in_grid = |u: &[f32_le; 2]| (0..2).all(|a| (0.0..=u_max[a]).contains(&u[a].to_native()));
    if let Some(e) = s.inverse_map.iter().position(|u| !in_grid(u)) {
        let u = s.inverse_map[e].map(|v| v.to_native());
        return Err(message!("inverse_map[{e}] = {u:?} leaves the source grid"));
    }
    if let Some(c) = s.corrections.as_ref() {
        check_span("correction weights", &c.weights, bulk_words)?;
        let spc = c.samples_per_cell.to_native() as u64;
        let keys = c.phase_keys.to_native() as u64;
        if spc == 0 || keys == 0 {
            return Err(message!(
                "corrections need at least one sample per cell and one phase key"
            ));
        }
        // The lattice's rows are weights over the displacement modes, bounded there
        // (check_displacements); an absurd lattice is refused before its size overflows.
        if spc > 1 << 16 || keys > 1 << 16 {
            return Err(message!(
                "corrections of {spc} samples per cell x {keys} phase keys: more than 65536 of either"
            ));
        }
    }
    Ok(())
}

fn check_transition(root: &ArchivedPackContents, t: &ArchivedTransition, bulk_words: u64) -> Check {
    let exists = |m: &ArchivedMotion| match m {
        ArchivedMotion::Clip(i) => (i.to_native() as usize) < root.clips.len(),
        ArchivedMotion::Space(i) => (i.to_native() as usize) < root.spaces.len(),
    };
    if !exists(&t.from) || !exists(&t.to) {
        return Err(message!(
            "connects {:?} to {:?}, which are not both in the pack",
            t.from,
            t.to
        ));
    }
    let phases = [t.source_phase.to_native(), t.target_phase.to_native()];
    if !phases.iter().all(|p| (0.0..=1.0).contains(p)) {
        return Err(message!("phases {phases:?} are not in [0, 1]"));
    }
    all_finite("cost", [&t.cost])?;
    let yaw = t.align_yaw.to_native();
    if !within(yaw, MAX_ANGLE) {
        return Err(message!("align_yaw = {yaw:e} is not within +-{MAX_ANGLE:e} radians"));
    }
    // Blend coordinates: inside the target's source grid (a clip has none: 0); the source's
    // range only ever compares, but stays finite.
    all_finite("source_u_min", t.source_u_min.iter())?;
    all_finite("source_u_max", t.source_u_max.iter())?;
    let u_max = match &t.to {
        ArchivedMotion::Space(i) => root.spaces[i.to_native() as usize]
            .grid
            .map(|g| (g.to_native() - 1) as f32),
        ArchivedMotion::Clip(_) => [f32::MAX; 2],
    };
    for (a, u) in t.target_u.iter().enumerate() {
        let u = u.to_native();
        if !(u.abs() <= MAX_MAGNITUDE && (matches!(t.to, ArchivedMotion::Clip(_)) || (0.0..=u_max[a]).contains(&u))) {
            return Err(message!("target_u[{a}] = {u:e} is outside the target's source grid"));
        }
    }
    if t.window.to_native() == 0 {
        return Err(message!("a blend window of 0 frames"));
    }
    if let Some(b) = t.bridge.as_ref() {
        check_span("bridge weights", &b.weights, bulk_words)?;
        let frames = b.frame_count.to_native() as u64;
        if frames == 0 {
            return Err(message!("bridge of 0 frames"));
        }
        check_fps("bridge frame rate", b.fps.to_native())?;
        // Its frames are weights over the displacement modes, bounded there.
    }
    Ok(())
}

fn check_topology(t: &ArchivedTopology, archive_len: u64) -> Check {
    let n = t.vertex_count.to_native();
    if n == 0 {
        return Err(message!("vertex count is 0"));
    }
    triangle_list("triangles", &t.triangles, archive_len)?;
    // The welded triangles are stored, or given by the render layout's (checked in
    // check_render).
    let corners = match t.render.as_ref() {
        Some(r) if t.triangles.is_empty() => r.triangles.len() as u64,
        _ => t.triangles.len() as u64,
    };
    // Every vertex can be a corner of a triangle, so the file's own bytes bound what a reader
    // must allocate for a frame (coded clips do not otherwise tie the count to their size).
    if n as u64 > corners {
        return Err(message!(
            "vertex count {n} is more than the {corners} corners of its {} triangles",
            corners / 3
        ));
    }
    if let Some(c) = t.triangles.iter().position(|v| v >= n) {
        return Err(message!(
            "triangle {} uses vertex {}, but there are {n} vertices",
            c / 3,
            t.triangles.get(c)
        ));
    }
    if let Some(render) = t.render.as_ref() {
        check_render(t, render, corners, archive_len)?;
    }
    Ok(())
}

/// [`in_order`] (triangle-coded allowed), and the list holds whole triangles.
fn triangle_list(what: &str, list: &crate::ArchivedIndexList, archive_len: u64) -> Check {
    if list.width == crate::compact::TRIANGLES && !list.is_well_formed() {
        return Err(message!(
            "{what}: a triangle-coded list without valid frequency tables or of {} corners, not whole triangles",
            list.len()
        ));
    }
    in_order(what, list, archive_len)?;
    if !list.len().is_multiple_of(3) {
        return Err(message!("{what}: {} corners are not whole triangles", list.len()));
    }
    Ok(())
}

/// A list read only in order: [`well_formed`], or coded (or triangle-coded) with valid tables
/// and at most eight entries per archive byte (so that decoding it at open, and what a reader
/// allocates, stay bounded by the file). The callers decode every entry to check its range.
fn in_order(what: &str, list: &crate::ArchivedIndexList, archive_len: u64) -> Check {
    if !list.is_coded() {
        return well_formed(what, list, archive_len);
    }
    if !list.is_well_formed() {
        return Err(message!("{what}: a coded list without a valid frequency table"));
    }
    if list.len() as u64 > 8 * archive_len {
        return Err(message!(
            "{what}: {} coded entries, more than eight per byte of the archive's {archive_len}",
            list.len()
        ));
    }
    Ok(())
}

/// An index list's width and length are consistent (a list read at any place is never coded),
/// and one stored in no bytes (entry `i` is `i`) has at most eight entries per byte of the
/// archive (as a coded list), so that what a reader allocates per entry stays bounded by the
/// file.
fn well_formed(what: &str, list: &crate::ArchivedIndexList, archive_len: u64) -> Check {
    if list.is_coded() {
        return Err(message!("{what}: a coded list where entries are read at any place"));
    }
    if list.width == crate::compact::FIRST_USE && !list.is_well_formed() {
        return Err(message!(
            "{what}: a first-use list of {} entries whose bits, counts and {} bytes disagree",
            list.len(),
            list.bytes.len()
        ));
    }
    if !list.is_well_formed() {
        return Err(message!(
            "{what}: {} bytes do not hold {} entries of {} bytes",
            list.bytes.len(),
            list.len(),
            list.width
        ));
    }
    if list.width == 0 && list.len() as u64 > 8 * archive_len {
        return Err(message!(
            "{what}: {} entries stored in no bytes, more than eight per byte of the archive's {archive_len}",
            list.len()
        ));
    }
    Ok(())
}

/// A palette list is well formed, has `count` entries, and each names one of its values.
fn check_palette<const N: usize>(
    what: &str,
    list: &crate::ArchivedPaletteList<N>,
    count: u64,
    archive_len: u64,
) -> Check {
    if list.index.width == crate::compact::TRIANGLES {
        return Err(message!("{what}: a triangle-coded list that does not hold triangles"));
    }
    in_order(what, &list.index, archive_len)?;
    expect_len(what, list.len(), count)?;
    let values = list.values.len() as u32;
    if let Some(i) = list.index.iter().position(|v| v >= values) {
        return Err(message!(
            "{what}: render vertex {i} names value {}, but there are {values}",
            list.index.get(i)
        ));
    }
    Ok(())
}

/// Texture coordinates are a bounded palette, or a grid list (format 14) of `count` entries on
/// a grid of at most `2^-24` with a usable table and a stream at least as long as its states
/// (its decoded coordinates are clamped, so any stream reads bounded).
fn check_uvs(uvs: &crate::compact::ArchivedUvList, count: u64, archive_len: u64) -> Check {
    let what = "render layout: texture coordinates";
    expect_len(what, uvs.len(), count)?;
    match uvs.kind {
        crate::compact::uvs::PALETTE => {
            check_palette(what, &uvs.palette, count, archive_len)?;
            bounded("render layout: uvs", uvs.palette.values.iter().flatten(), MAX_MAGNITUDE)
        }
        crate::compact::uvs::GRID => {
            if uvs.bits > crate::compact::uvs::MAX_BITS {
                return Err(message!(
                    "{what}: a grid of 2^-{}, finer than 2^-{}",
                    uvs.bits,
                    crate::compact::uvs::MAX_BITS
                ));
            }
            if !coding::valid_table(uvs.frequencies.iter().map(|f| f.to_native())) {
                return Err(message!("{what}: the frequency table is not a usable one"));
            }
            if count > 0 && (uvs.data.len() as u64) < 2 * coding::STATES as u64 {
                return Err(message!("{what}: the stream is shorter than its states"));
            }
            if !uvs.palette.is_empty() || !uvs.palette.values.is_empty() {
                return Err(message!("{what}: a grid list with a palette"));
            }
            Ok(())
        }
        kind => Err(message!("{what}: unknown kind {kind}")),
    }
}

/// The render layout agrees with the topology corner by corner, and every attribute a player
/// reads is bounded (colours in `0..=1`).
fn check_render(t: &ArchivedTopology, r: &ArchivedRenderLayout, corners: u64, archive_len: u64) -> Check {
    let n = t.vertex_count.to_native();
    well_formed("render layout: position map", &r.position, archive_len)?;
    triangle_list("render layout: render triangles", &r.triangles, archive_len)?;
    let count = r.position.len() as u64;
    if let Some(i) = r.position.iter().position(|v| v >= n) {
        return Err(message!(
            "render layout: render vertex {i} shows vertex {}, but there are {n} vertices",
            r.position.get(i)
        ));
    }
    expect_len("render layout: render triangle corners", r.triangles.len(), corners)?;
    // Both lists in order (either may be coded); the stored welded triangles when there are.
    let mut stored = t.triangles.iter();
    for (c, rv) in r.triangles.iter().enumerate() {
        let (i, corner) = (c / 3, c % 3);
        if rv as u64 >= count {
            return Err(message!(
                "render layout: triangle {i} uses render vertex {rv}, but there are {count}"
            ));
        }
        let shown = r.position.get(rv as usize);
        if let Some(welded) = stored.next().filter(|&w| w != shown) {
            return Err(message!(
                "render layout: triangle {i} corner {corner}: render vertex {rv} shows vertex {shown}, the triangle has {welded}"
            ));
        }
    }
    if let Some(uvs) = r.uvs.as_ref() {
        check_uvs(uvs, count, archive_len)?;
    }
    let unit = |v: &f32_le| (0.0..=1.0).contains(&v.to_native());
    if let Some(colors) = r.colors.as_ref() {
        check_palette("render layout: colours", colors, count, archive_len)?;
        if let Some((i, _)) = colors.values.iter().enumerate().find(|(_, c)| !c.iter().all(unit)) {
            return Err(message!("render layout: colour {i} has a channel outside 0..=1"));
        }
    }
    if !r.base_color.iter().all(unit) {
        return Err(message!("render layout: a base colour channel is outside 0..=1"));
    }
    if let Some(texture) = r.texture.as_ref() {
        if !matches!(texture.mime_type.as_str(), "image/png" | "image/jpeg" | "image/webp") {
            return Err(message!(
                "render layout: texture type '{}' is not image/png, image/jpeg or image/webp",
                texture.mime_type.as_str()
            ));
        }
        if texture.data.is_empty() {
            return Err(message!("render layout: the texture has no bytes"));
        }
        if r.uvs.is_none() {
            return Err(message!("render layout: a texture without texture coordinates"));
        }
    }
    Ok(())
}

/// A span lies inside the bulk section of `bulk_words` words.
fn check_span(what: &str, span: &crate::ArchivedSpan, bulk_words: u64) -> Check {
    if span.range_in(bulk_words).is_none() {
        return Err(message!(
            "{what}: words {} + {} run past the bulk section's {bulk_words}",
            span.offset.to_native(),
            span.len.to_native()
        ));
    }
    Ok(())
}

/// A skin has `1..=MAX_JOINTS` joints, few enough for their points to decode in one source's
/// scratch (`52 * joints <= 9 * vertex_count`), `1..=MAX_INFLUENCES` influences, a count in
/// `1..=influences` per vertex, joint and weight lists as long as the counts say, every joint in
/// range, and per vertex stored weights summing to at most 1 (65535). Bind coordinates are any
/// u16: a decoded vertex is clamped to its clip's bounds anyway.
fn check_skin(skin: &crate::ArchivedSkin, vertex_count: u64, archive_len: u64) -> Check {
    let joints = skin.joint_count.to_native() as u64;
    if !(1..=coding::MAX_JOINTS as u64).contains(&joints) {
        return Err(message!("{joints} joints, not 1 to {}", coding::MAX_JOINTS));
    }
    if 52 * joints > 9 * vertex_count {
        return Err(message!(
            "{joints} joints for {vertex_count} vertices: more than 9/52 of them (their points would not decode in a source's scratch)"
        ));
    }
    let k = skin.influences.to_native() as u64;
    if !(1..=coding::MAX_INFLUENCES as u64).contains(&k) {
        return Err(message!(
            "{k} influences per vertex, not 1 to {}",
            coding::MAX_INFLUENCES
        ));
    }
    expect_len("bind coordinates", skin.bind.len(), 3 * vertex_count)?;
    well_formed("skin counts", &skin.counts, archive_len)?;
    well_formed("skin joints", &skin.joints, archive_len)?;
    expect_len("skin counts", skin.counts.len(), vertex_count)?;
    if let Some(v) = skin.counts.iter().position(|c| !(1..=k).contains(&(c as u64))) {
        return Err(message!(
            "vertex {v} has {} influences, not 1 to {k}",
            skin.counts.get(v)
        ));
    }
    let total: u64 = skin.counts.iter().map(|c| c as u64).sum();
    expect_len("skin joints", skin.joints.len(), total)?;
    expect_len("skin weights", skin.weights.len(), total - vertex_count)?;
    if let Some(i) = skin.joints.iter().position(|j| j as u64 >= joints) {
        return Err(message!(
            "influence {i} names joint {}, the skin has {joints}",
            skin.joints.get(i)
        ));
    }
    let mut at = 0usize;
    for (v, c) in skin.counts.iter().enumerate() {
        let stored = &skin.weights[at..at + c as usize - 1];
        at += c as usize - 1;
        if stored.iter().map(|w| w.to_native() as u32).sum::<u32>() > 65535 {
            return Err(message!("vertex {v}'s weights sum to more than 1"));
        }
    }
    expect_len("joint boxes", skin.joint_boxes.len(), joints)?;
    bounded("joint boxes", skin.joint_boxes.iter().flatten(), MAX_MAGNITUDE)?;
    match skin.tree.as_ref() {
        Some(tree) => check_tree(tree, joints, archive_len).map_err(|m| message!("joint tree: {m}")),
        None => Ok(()),
    }
}

/// A joint tree has per joint a parent before it (or none), three pivot coordinates and a lever
/// in `MIN_LEVER..=MAX_MAGNITUDE`, and a bounded bind box of no negative extent.
fn check_tree(tree: &crate::ArchivedJointTree, joints: u64, archive_len: u64) -> Check {
    well_formed("parents", &tree.parents, archive_len)?;
    expect_len("parents", tree.parents.len(), joints)?;
    if let Some(j) = tree
        .parents
        .iter()
        .enumerate()
        .position(|(j, back)| back as u64 > j as u64)
    {
        return Err(message!(
            "joint {j}'s parent is {} back, before the first joint",
            tree.parents.get(j)
        ));
    }
    expect_len("pivots", tree.pivots.len(), 3 * joints)?;
    expect_len("levers", tree.levers.len(), joints)?;
    if let Some(j) = tree
        .levers
        .iter()
        .position(|l| !(MIN_LEVER..=MAX_MAGNITUDE).contains(&l.to_native()))
    {
        return Err(message!(
            "joint {j}'s lever {:e} is not in [{MIN_LEVER:e}, {MAX_MAGNITUDE:e}]",
            tree.levers[j].to_native()
        ));
    }
    bounded("bind corner", tree.corner.iter(), MAX_MAGNITUDE)?;
    bounded("bind extent", tree.extent.iter(), MAX_MAGNITUDE)?;
    if let Some(a) = (0..3).find(|&a| tree.extent[a].to_native() < 0.0) {
        return Err(message!("bind extent on axis {a} is negative"));
    }
    Ok(())
}

/// The vertex parents are empty or one per vertex, each vertex's an earlier one (vertex 0's is 0):
/// stored as `v - parent`, 1 to `v` (0 for vertex 0).
fn check_parents(parents: &crate::ArchivedIndexList, vertex_count: u64, archive_len: u64) -> Check {
    well_formed("vertex parents", parents, archive_len)?;
    // The decoders read the parents' bytes in a plain width (or none).
    if parents.width == crate::compact::FIRST_USE {
        return Err(message!(
            "vertex parents: a first-use list, which only a position map may be"
        ));
    }
    if !parents.is_empty() {
        expect_len("vertex parents", parents.len(), vertex_count)?;
    }
    let back = |v: usize| parents.get(v) as usize;
    if !parents.is_empty() && back(0) != 0 {
        return Err(message!("vertex 0 is predicted from {} vertices back", back(0)));
    }
    if let Some(v) = (1..parents.len()).find(|&v| !(1..=v).contains(&back(v))) {
        return Err(message!(
            "vertex {v} is predicted from {} vertices back, not an earlier vertex",
            back(v)
        ));
    }
    Ok(())
}

/// `(vertex_count, parents)`: the pack's vertices and how many vertex parents it has;
/// `(bulk_words, archive_len)`: the bulk section's words and the archive's bytes.
fn check_clip(
    clip: &ArchivedClip,
    (vertex_count, parents): (u64, u64),
    skin: Option<&crate::ArchivedSkin>,
    (bulk_words, archive_len): (u64, u64),
) -> Check {
    check_fps("frame rate", clip.fps.to_native())?;
    let frames = clip.frame_count.to_native() as u64;
    if frames == 0 {
        return Err(message!("no frames"));
    }
    if let Some(keys) = clip.root_motion.as_ref() {
        if keys.len() as u64 != frames {
            return Err(message!("{} root-motion keys for {frames} frames", keys.len()));
        }
        check_root_keys("root_motion", keys.iter())?;
    }
    match &clip.positions {
        ArchivedPositionEncoding::QuantizedU16(q) => check_quantized(q, frames, vertex_count, bulk_words),
        ArchivedPositionEncoding::Predictive(p) => {
            if p.flags.to_native() & coding::FLAG_PARENTS != 0 && parents != vertex_count {
                return Err(message!(
                    "predicted from vertex parents, the pack has {parents} for {vertex_count} vertices"
                ));
            }
            if p.flags.to_native() & coding::FLAG_RUNS != 0 {
                return Err(message!(
                    "frames coded in runs, which only a skinned clip's joints may be"
                ));
            }
            check_predictive(p, frames, bulk_words)
        }
        ArchivedPositionEncoding::Skinned(s) => {
            let Some(skin) = skin else {
                return Err(message!("a skinned clip in a pack without a skin"));
            };
            bounded("skinned min", s.min.iter(), MAX_MAGNITUDE)?;
            bounded("skinned max", s.max.iter(), MAX_MAGNITUDE)?;
            bounded("skinned max error", [&s.max_error], MAX_MAGNITUDE)?;
            if s.max_error.to_native() < 0.0 {
                return Err(message!("skinned max error {:e} is negative", s.max_error.to_native()));
            }
            if let Some(a) = (0..3).find(|&a| s.min[a].to_native() > s.max[a].to_native()) {
                return Err(message!("skinned bounds on axis {a} run backwards"));
            }
            if s.points.flags.to_native() & coding::FLAG_PARENTS != 0 {
                return Err(message!(
                    "joint points: predicted from vertex parents, but they are not vertices"
                ));
            }
            if let Some(list) = s.translated.as_ref() {
                // The skin is checked before the clips.
                if skin.tree.is_none() {
                    return Err(message!("turns down a joint tree, but the skin has none"));
                }
                let joints = skin.joint_count.to_native() as u64;
                well_formed("translated joints", list, archive_len)?;
                let mut last = None;
                for (i, j) in list.iter().enumerate() {
                    if j as u64 >= joints || last.is_some_and(|l| j <= l) {
                        return Err(message!(
                            "translated joint {i} is {j}: not below {joints} and after the one before"
                        ));
                    }
                    last = Some(j);
                }
            }
            let joints = skin.joint_count.to_native() as u64;
            let shifts = s.translated.as_ref().map(|t| t.len() as u64);
            let words = coding::skinned_words(joints, shifts, s.points.flags.to_native() & coding::FLAG_RUNS != 0);
            if words > 9 * vertex_count {
                return Err(message!(
                    "its joints decode in {words} words, more than a source's {} (9 a vertex)",
                    9 * vertex_count
                ));
            }
            check_predictive(&s.points, frames, bulk_words).map_err(|m| message!("joint points: {m}"))
        }
        ArchivedPositionEncoding::Modal(m) => {
            // The basis and the weights' count are checked with the other displacements.
            bounded("modal min", m.min.iter(), MAX_MAGNITUDE)?;
            bounded("modal max", m.max.iter(), MAX_MAGNITUDE)?;
            bounded("modal max error", [&m.max_error], MAX_MAGNITUDE)?;
            if m.max_error.to_native() < 0.0 {
                return Err(message!("modal max error {:e} is negative", m.max_error.to_native()));
            }
            if let Some(a) = (0..3).find(|&a| m.min[a].to_native() > m.max[a].to_native()) {
                return Err(message!("modal bounds on axis {a} run backwards"));
            }
            if m.mean.flags.to_native() & coding::FLAG_PARENTS != 0 && parents != vertex_count {
                return Err(message!(
                    "mean frame: predicted from vertex parents, the pack has {parents} for {vertex_count} vertices"
                ));
            }
            if m.mean.flags.to_native() & coding::FLAG_RUNS != 0 {
                return Err(message!(
                    "mean frame: coded in runs, which only a skinned clip's joints may be"
                ));
            }
            check_span("modal weights", &m.weights, bulk_words)?;
            check_predictive(&m.mean, 1, bulk_words).map_err(|e| message!("mean frame: {e}"))
        }
    }
}

/// Every value the grid can decode to, `min + q * step` for `q` in `0..=65535`, within
/// [`MAX_MAGNITUDE`].
fn check_quantized(q: &ArchivedQuantizedPositions, frames: u64, vertex_count: u64, bulk_words: u64) -> Check {
    for a in 0..3 {
        let (min, step) = (q.min[a].to_native(), q.step[a].to_native());
        let top = min as f64 + 65535.0 * step as f64;
        if !(min.abs() <= MAX_MAGNITUDE && step >= 0.0 && top.abs() <= MAX_MAGNITUDE as f64) {
            return Err(message!(
                "axis {a}: grid min {min:e} step {step:e} reaches {top:.4e}, outside +-{MAX_MAGNITUDE:e}"
            ));
        }
    }
    check_span("quantized values", &q.data, bulk_words)?;
    let expected = frames.saturating_mul(vertex_count).saturating_mul(3);
    if q.data.words() != expected {
        return Err(message!(
            "{} quantized values, expected {expected} ({frames} frames x {vertex_count} vertices x 3)",
            q.data.words()
        ));
    }
    Ok(())
}

/// The coded streams themselves are not parsed here: the decoder reads any bytes without
/// leaving a frame's stream and clamps what it decodes to the clip's bounds (a corrupt stream
/// decodes to wrong positions inside the bounds, never out of bounds), and the checksum catches
/// corruption.
/// The most grid steps a predictive clip's bounds may lie from its origin (2^30: grid
/// coordinates and the decoder's clamp range stay within an i32).
const MAX_GRID_STEPS: f64 = (1u64 << 30) as f64;

fn check_predictive(p: &ArchivedPredictivePositions, frames: u64, bulk_words: u64) -> Check {
    let step = p.step.to_native();
    bounded("min", p.min.iter(), MAX_MAGNITUDE)?;
    bounded("max", p.max.iter(), MAX_MAGNITUDE)?;
    bounded("origin", p.origin.iter(), MAX_MAGNITUDE)?;
    if let Some(a) = (0..3).find(|&a| p.min[a].to_native() > p.max[a].to_native()) {
        return Err(message!(
            "bounds on axis {a} run backwards: min {:e} > max {:e}",
            p.min[a].to_native(),
            p.max[a].to_native()
        ));
    }
    if !(step > 0.0 && step <= MAX_MAGNITUDE) {
        return Err(message!("grid step {step:e} is not in (0, {MAX_MAGNITUDE:e}]"));
    }
    // The decoder clamps grid coordinates to the bounds in steps; those must be finite numbers
    // of steps that fit an i32 (a tiny step made them infinite, and inf * 0 gave NaN).
    for a in 0..3 {
        let o = p.origin[a].to_native() as f64;
        let reach = (p.min[a].to_native() as f64 - o)
            .abs()
            .max((p.max[a].to_native() as f64 - o).abs())
            / step as f64;
        if reach.is_nan() || reach > MAX_GRID_STEPS {
            return Err(message!(
                "grid step {step:e} puts the bounds of axis {a} {reach:e} steps from the origin (at most {MAX_GRID_STEPS:e})"
            ));
        }
    }
    if p.key_interval.to_native() == 0 {
        return Err(message!("key frame interval 0"));
    }
    if p.flags.to_native() & !coding::FLAGS != 0 {
        return Err(message!("unknown coding flags {:#x}", p.flags.to_native()));
    }
    let prefix = p.flags.to_native() & coding::FLAG_PREFIX != 0;
    if prefix && p.flags.to_native() & coding::FLAG_RUNS != 0 {
        return Err(message!("prefix-coded frames in runs (runs are rANS-coded only)"));
    }
    for (name, table) in [("key", &p.key_frequencies), ("inter", &p.inter_frequencies)] {
        if prefix {
            let lengths = coding::prefix_lengths(table.iter().map(|l| l.to_native()));
            if lengths.and_then(coding::canonical_codes).is_none() {
                return Err(message!(
                    "{name} code lengths are not {} four-bit lengths of at most {} bits that make a prefix code",
                    coding::PREFIX_SYMBOLS,
                    coding::PREFIX_BITS
                ));
            }
        } else if !coding::valid_table(table.iter().map(|f| f.to_native())) {
            return Err(message!(
                "{name} frequency table has {} entries or does not sum to {}",
                table.len(),
                1u32 << coding::SCALE_BITS
            ));
        }
    }
    // One stream a frame, or one a run of frames from a key frame (FLAG_RUNS).
    let streams = if p.flags.to_native() & coding::FLAG_RUNS != 0 {
        frames.div_ceil(p.key_interval.to_native() as u64)
    } else {
        frames
    };
    expect_len("frame offsets", p.frame_offsets.len(), streams + 1)?;
    let offsets = &p.frame_offsets;
    check_span("frame streams", &p.data, bulk_words)?;
    let words = p.data.words();
    if offsets[0].to_native() != 0 || offsets[streams as usize].to_native() as u64 != words {
        return Err(message!("frame offsets do not run from 0 to the {words} stream words"));
    }
    // A rANS stream starts with its states, a prefix-coded frame with its parts' offsets.
    let (header, what) = if prefix {
        (coding::PREFIX_HEADER_WORDS as u64, "parts' offsets")
    } else {
        (2 * coding::STATES as u64, "states")
    };
    if let Some(f) = offsets
        .windows(2)
        .position(|w| (w[1].to_native() as u64) < w[0].to_native() as u64 + header)
    {
        return Err(message!(
            "frame {f}'s stream is shorter than its {header} words of {what}"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::IndexList;
    use alloc::vec;

    fn archived(list: &IndexList) -> rkyv::util::AlignedVec {
        rkyv::to_bytes::<rkyv::rancor::Error>(list).unwrap()
    }

    #[test]
    fn index_lists_must_hold_their_entries_and_an_identity_is_bounded_by_the_archive() {
        let check = |list: IndexList, archive_len: u64| {
            let bytes = archived(&list);
            let a = rkyv::access::<crate::ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
            triangle_list("triangles", a, archive_len).map_err(|m| alloc::string::ToString::to_string(m.as_str()))
        };
        let list = |width, count, bytes| IndexList { width, count, bytes };
        assert!(check(list(1, 3, vec![0, 1, 2]), 100).is_ok());
        assert_eq!(
            check(list(7, 1, vec![0, 1, 2, 3, 4, 5, 6]), 100).unwrap_err(),
            "triangles: 7 bytes do not hold 1 entries of 7 bytes"
        );
        // Width 6 is a first-use list: its bits, counts and length must agree.
        assert_eq!(
            check(list(6, 3, vec![1, 0b101, 0, 0, 0, 0, 0, 0, 0, 0]), 100).unwrap_err(),
            "triangles: a first-use list of 3 entries whose bits, counts and 10 bytes disagree"
        );
        // Ten triangles over new vertices and one seen before each: mostly first uses.
        let first_use = IndexList::random_access(&(0..10).flat_map(|i| [2 * i, 2 * i + 1, i]).collect::<vec::Vec<_>>());
        assert_eq!(first_use.width, crate::compact::FIRST_USE);
        assert!(check(first_use.clone(), 100).is_ok());
        // Width 3 is a coded list: it needs a frequency table, and at most eight entries per
        // archive byte; where entries are read at any place it is refused.
        assert_eq!(
            check(list(3, 1, vec![0, 1, 2]), 100).unwrap_err(),
            "triangles: a coded list without a valid frequency table"
        );
        let coded = IndexList::sequential(&(0..300).flat_map(|i| [i, i + 1, i + 2]).collect::<vec::Vec<_>>());
        assert_eq!(coded.width, crate::compact::CODED);
        assert!(check(coded.clone(), 1000).is_ok());
        assert_eq!(
            check(coded.clone(), 100).unwrap_err(),
            "triangles: 900 coded entries, more than eight per byte of the archive's 100"
        );
        let bytes = archived(&coded);
        let a = rkyv::access::<crate::ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
        assert_eq!(
            well_formed("vertex parents", a, 1000).unwrap_err().as_str(),
            "vertex parents: a coded list where entries are read at any place"
        );
        assert_eq!(
            check(list(2, 3, vec![0; 4]), 100).unwrap_err(),
            "triangles: 4 bytes do not hold 3 entries of 2 bytes"
        );
        assert_eq!(
            check(list(1, 2, vec![0; 2]), 100).unwrap_err(),
            "triangles: 2 corners are not whole triangles"
        );
        // Width 5 is a triangle-coded list: tables and whole triangles, the same bound.
        let grid: vec::Vec<[u32; 3]> = (0..300)
            .flat_map(|i| [[i, i + 1, i + 301], [i + 1, i + 302, i + 301]])
            .collect();
        let edges = IndexList::triangles(&grid);
        assert_eq!(edges.width, crate::compact::TRIANGLES);
        assert!(check(edges.clone(), 1000).is_ok());
        assert_eq!(
            check(edges.clone(), 200).unwrap_err(),
            "triangles: 1800 coded entries, more than eight per byte of the archive's 200"
        );
        assert_eq!(
            check(list(5, 3, vec![0, 1, 2]), 100).unwrap_err(),
            "triangles: a triangle-coded list without valid frequency tables or of 3 corners, not whole triangles"
        );
        assert_eq!(
            check(
                IndexList {
                    count: 1799,
                    ..edges.clone()
                },
                1000
            )
            .unwrap_err(),
            "triangles: a triangle-coded list without valid frequency tables or of 1799 corners, not whole triangles"
        );
        let bytes = archived(&edges);
        let a = rkyv::access::<crate::ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
        assert_eq!(
            well_formed("vertex parents", a, 1000).unwrap_err().as_str(),
            "vertex parents: a coded list where entries are read at any place"
        );
        // Vertex parents are read in a plain width: a first-use list is refused there, an
        // identity (every parent vertex 0) is fine.
        let bytes = archived(&first_use);
        let a = rkyv::access::<crate::ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
        assert_eq!(
            check_parents(a, 30, 1000).unwrap_err().as_str(),
            "vertex parents: a first-use list, which only a position map may be"
        );
        let bytes = archived(&IndexList::new(&[0, 1, 2, 3]));
        let a = rkyv::access::<crate::ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
        assert!(check_parents(a, 4, 1000).is_ok());
        assert!(check(list(0, 798, vec![]), 100).is_ok());
        assert_eq!(
            check(list(0, 3_000_000_000, vec![]), 100).unwrap_err(),
            "triangles: 3000000000 entries stored in no bytes, more than eight per byte of the archive's 100"
        );
    }

    /// A triangle-coded list damaged anywhere opens only when every corner it decodes is a
    /// vertex: a corrupt value decodes to `u32::MAX`, which the range check refuses.
    #[test]
    fn a_corrupt_triangle_coded_list_is_refused_or_in_range() {
        let grid: vec::Vec<[u32; 3]> = (0..200)
            .flat_map(|i| [[i, i + 1, i + 201], [i + 1, i + 202, i + 201]])
            .collect();
        let topology = crate::Topology::new(402, grid, None);
        let intact = rkyv::to_bytes::<rkyv::rancor::Error>(&topology).unwrap();
        let a = rkyv::access::<crate::pack::ArchivedTopology, rkyv::rancor::Error>(&intact).unwrap();
        assert_eq!(a.triangles.width, crate::compact::TRIANGLES);
        assert!(check_topology(a, 100_000).is_ok());
        let start = a.triangles.bytes.as_ptr() as usize - intact.as_ptr() as usize;
        let len = a.triangles.bytes.len();
        let (mut refused, mut x) = (0, 0x1234_5678_9abc_def1u64);
        for round in 0..2000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let mut broken = intact.clone();
            let at = start + (x % len as u64) as usize;
            broken[at] ^= 1 << (round % 8);
            let a = rkyv::access::<crate::pack::ArchivedTopology, rkyv::rancor::Error>(&broken).unwrap();
            match check_topology(a, 100_000) {
                Ok(()) => assert!(a.triangles.iter().all(|v| v < 402)),
                Err(_) => refused += 1,
            }
        }
        assert!(refused > 1000, "{refused} of 2000 refused");
    }
}
