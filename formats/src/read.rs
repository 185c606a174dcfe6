//! Reading a pack from any `&[u8]`: header, length, checksum, archive validation (bytecheck) and
//! semantic checks, in that order. After [`validate`] succeeds every later access is zero-copy
//! and cannot go out of bounds.

use crate::coding;
use crate::header::{Header, HEADER_LEN, PAYLOAD_ALIGN};
use crate::pack::{
    ArchivedClip, ArchivedLearnedBasis, ArchivedMotion, ArchivedPackContents, ArchivedParametricSpace,
    ArchivedPositionEncoding, ArchivedPredictivePositions, ArchivedQuantizedPositions, ArchivedRenderLayout,
    ArchivedTopology, ArchivedTransition,
};
use crate::PackError;
use alloc::format;
use alloc::string::{String, ToString};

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
    let header = Header::parse(bytes)?;
    let payload = &bytes[HEADER_LEN..];
    if !(payload.as_ptr() as usize).is_multiple_of(PAYLOAD_ALIGN) {
        return Err(PackError::Misaligned {
            offset: (payload.as_ptr() as usize % PAYLOAD_ALIGN) as u8,
        });
    }
    if checksum == Checksum::Verify {
        let computed = crate::header::checksum(payload);
        if computed != header.checksum {
            return Err(PackError::ChecksumMismatch {
                stored: header.checksum,
                computed,
            });
        }
    }
    let root = rkyv::access::<ArchivedPackContents, rkyv::rancor::Error>(payload)
        .map_err(|e| PackError::InvalidArchive { reason: e.to_string() })?;
    check_semantics(root)?;
    Ok(root)
}

fn check_semantics(root: &ArchivedPackContents) -> Result<(), PackError> {
    check_topology(&root.topology)?;
    let vertex_count = root.topology.vertex_count.to_native() as u64;
    for (i, clip) in root.clips.iter().enumerate() {
        check_clip(clip, vertex_count).map_err(|reason| PackError::InconsistentClip {
            clip: clip.name.as_str().into(),
            reason,
        })?;
        if root.clips[..i].iter().any(|c| c.name == clip.name) {
            return Err(PackError::InconsistentClip {
                clip: clip.name.as_str().into(),
                reason: "two clips have this name".into(),
            });
        }
    }
    let section = |kind: &str, index: usize, name: &str, reason: String| PackError::InconsistentSection {
        section: if name.is_empty() {
            format!("{kind} {index}")
        } else {
            format!("{kind} {index} '{name}'")
        },
        reason,
    };
    for (i, basis) in root.bases.iter().enumerate() {
        check_basis(root, basis).map_err(|r| section("learned basis", i, "", r))?;
    }
    for (i, space) in root.spaces.iter().enumerate() {
        check_space(root, space).map_err(|r| section("parametric space", i, space.name.as_str(), r))?;
    }
    for (i, t) in root.transitions.iter().enumerate() {
        check_transition(root, t).map_err(|r| section("transition", i, "", r))?;
    }
    Ok(())
}

fn all_finite<'a>(values: impl IntoIterator<Item = &'a rkyv::rend::f32_le>) -> bool {
    values.into_iter().all(|v| v.to_native().is_finite())
}

fn expect_len(what: &str, found: usize, expected: u64) -> Result<(), String> {
    if found as u64 == expected {
        Ok(())
    } else {
        Err(format!("{what} has {found} entries, expected {expected}"))
    }
}

fn check_basis(root: &ArchivedPackContents, b: &ArchivedLearnedBasis) -> Result<(), String> {
    let n3 = root.topology.vertex_count.to_native() as u64 * 3;
    let clip = root
        .clips
        .get(b.clip.to_native() as usize)
        .ok_or(format!("reference clip {} does not exist", b.clip))?;
    if b.frame.to_native() >= clip.frame_count.to_native() {
        return Err(format!(
            "reference frame {} is past the end of clip '{}'",
            b.frame, clip.name
        ));
    }
    expect_len("mean", b.mean.len(), n3)?;
    expect_len("components", b.components.len(), b.scale.len() as u64 * n3)?;
    if !(all_finite(b.mean.iter()) && all_finite(b.scale.iter()) && all_finite([&b.variance_kept])) {
        return Err("non-finite values".into());
    }
    Ok(())
}

fn check_space(root: &ArchivedPackContents, s: &ArchivedParametricSpace) -> Result<(), String> {
    let [g0, g1] = s.grid.map(|g| g.to_native() as u64);
    if g0 == 0 || g1 == 0 || g0 * g1 != s.sources.len() as u64 {
        return Err(format!(
            "grid {g0} x {g1} does not hold its {} sources",
            s.sources.len()
        ));
    }
    let dims = if g1 > 1 { 2 } else { 1 };
    if s.parameters.len() != dims {
        return Err(format!("{} parameter axes for a {dims}-D space", s.parameters.len()));
    }
    for axis in s.parameters.iter() {
        let (min, max) = (axis.min.to_native(), axis.max.to_native());
        if !(min.is_finite() && max.is_finite() && min <= max) {
            return Err(format!("parameter '{}' has range [{min}, {max}]", axis.name));
        }
    }
    let n = s.sources.len() as u64;
    let p1 = s.phase_samples.to_native() as u64 + 1;
    if p1 < 2 {
        return Err("no phase samples".into());
    }
    expect_len("phase_to_frame", s.phase_to_frame.len(), n * p1)?;
    expect_len("cycle_duration", s.cycle_duration.len(), n)?;
    expect_len("root_path", s.root_path.len(), n * p1)?;
    for (i, &clip) in s.sources.iter().enumerate() {
        let clip = root
            .clips
            .get(clip.to_native() as usize)
            .ok_or(format!("source {i} is clip {clip}, which does not exist"))?;
        let frames = clip.frame_count.to_native() as f32;
        let table = &s.phase_to_frame[i * p1 as usize..(i + 1) * p1 as usize];
        if !table.iter().all(|f| (0.0..=frames).contains(&f.to_native())) {
            return Err(format!(
                "phase table of source {i} leaves clip '{}' ({frames} frames)",
                clip.name
            ));
        }
        if table.windows(2).any(|w| w[1].to_native() < w[0].to_native()) {
            return Err(format!("phase table of source {i} goes backwards"));
        }
        let d = s.cycle_duration[i].to_native();
        if !(d.is_finite() && d > 0.0) {
            return Err(format!("source {i} has cycle duration {d}"));
        }
    }
    let root_finite = s
        .root_path
        .iter()
        .all(|k| k.yaw.to_native().is_finite() && all_finite(k.translation.iter()));
    if !root_finite {
        return Err("root path holds a non-finite value".into());
    }
    let [i0, i1] = s.inverse_grid.map(|g| g.to_native() as u64);
    if i0 < 2 || i1 == 0 || (dims == 1 && i1 != 1) || (dims == 2 && i1 < 2) {
        return Err(format!("inverse grid {i0} x {i1} does not fit a {dims}-D space"));
    }
    expect_len("inverse_map", s.inverse_map.len(), i0 * i1)?;
    let u_max = [(g0 - 1) as f32, (g1 - 1) as f32];
    let in_grid = |u: &[rkyv::rend::f32_le; 2]| (0..2).all(|a| (0.0..=u_max[a]).contains(&u[a].to_native()));
    if !s.inverse_map.iter().all(in_grid) {
        return Err("inverse parameter map leaves the source grid".into());
    }
    if let Some(c) = s.corrections.as_ref() {
        let spc = c.samples_per_cell.to_native() as u64;
        let keys = c.phase_keys.to_native() as u64;
        if spc == 0 || keys == 0 {
            return Err("corrections need at least one sample per cell and one phase key".into());
        }
        let samples = ((g0 - 1) * spc + 1) * ((g1 - 1) * spc + 1);
        expect_len("correction scales", c.scale.len(), samples * keys)?;
        let n3 = root.topology.vertex_count.to_native() as u64 * 3;
        expect_len("correction data", c.data.len(), samples * keys * n3)?;
        if !all_finite(c.scale.iter()) {
            return Err("non-finite correction scale".into());
        }
    }
    Ok(())
}

fn check_transition(root: &ArchivedPackContents, t: &ArchivedTransition) -> Result<(), String> {
    let exists = |m: &ArchivedMotion| match m {
        ArchivedMotion::Clip(i) => (i.to_native() as usize) < root.clips.len(),
        ArchivedMotion::Space(i) => (i.to_native() as usize) < root.spaces.len(),
    };
    if !exists(&t.from) || !exists(&t.to) {
        return Err(format!(
            "connects {:?} to {:?}, which are not both in the pack",
            t.from, t.to
        ));
    }
    let phases = [t.source_phase.to_native(), t.target_phase.to_native()];
    if !phases.iter().all(|p| (0.0..=1.0).contains(p)) {
        return Err(format!("phases {phases:?} are not in [0, 1]"));
    }
    let values = [
        &t.cost,
        &t.align_yaw,
        &t.target_u[0],
        &t.target_u[1],
        &t.source_u_min[0],
        &t.source_u_max[1],
    ];
    if !all_finite(values) || !all_finite(t.source_u_min.iter().chain(t.source_u_max.iter())) {
        return Err("non-finite values".into());
    }
    if t.window.to_native() == 0 {
        return Err("a blend window of 0 frames".into());
    }
    if let Some(b) = t.bridge.as_ref() {
        let frames = b.frame_count.to_native() as u64;
        let fps = b.fps.to_native();
        if frames == 0 || !(fps.is_finite() && fps > 0.0) {
            return Err(format!("bridge of {frames} frames at {fps} fps"));
        }
        let rank = b.mode_scale.len() as u64;
        let n3 = root.topology.vertex_count.to_native() as u64 * 3;
        expect_len("bridge modes", b.modes.len(), rank * n3)?;
        expect_len("bridge weights", b.weights.len(), frames * rank)?;
        if !all_finite(b.mode_scale.iter().chain(b.weights.iter())) {
            return Err("non-finite bridge scale or weight".into());
        }
    }
    Ok(())
}

fn check_topology(t: &ArchivedTopology) -> Result<(), PackError> {
    let n = t.vertex_count.to_native();
    let bad = |reason: String| Err(PackError::InconsistentTopology { reason });
    if n == 0 {
        return bad("vertex count is 0".into());
    }
    for (i, tri) in t.triangles.iter().enumerate() {
        if let Some(v) = tri.iter().map(|v| v.to_native()).find(|&v| v >= n) {
            return bad(format!("triangle {i} uses vertex {v}, but there are {n} vertices"));
        }
    }
    if let Some(render) = t.render.as_ref() {
        check_render(t, render).map_err(|reason| PackError::InconsistentTopology {
            reason: format!("render layout: {reason}"),
        })?;
    }
    Ok(())
}

/// The render layout agrees with the topology corner by corner, and every attribute a player
/// reads is finite (colours in `0..=1`).
fn check_render(t: &ArchivedTopology, r: &ArchivedRenderLayout) -> Result<(), String> {
    let n = t.vertex_count.to_native();
    let count = r.position.len() as u64;
    if let Some((i, v)) = r
        .position
        .iter()
        .map(|v| v.to_native())
        .enumerate()
        .find(|&(_, v)| v >= n)
    {
        return Err(format!(
            "render vertex {i} shows vertex {v}, but there are {n} vertices"
        ));
    }
    expect_len("render triangles", r.triangles.len(), t.triangles.len() as u64)?;
    for (i, (rt, tri)) in r.triangles.iter().zip(t.triangles.iter()).enumerate() {
        for c in 0..3 {
            let rv = rt[c].to_native() as u64;
            if rv >= count {
                return Err(format!("triangle {i} uses render vertex {rv}, but there are {count}"));
            }
            if r.position[rv as usize] != tri[c] {
                return Err(format!(
                    "triangle {i} corner {c}: render vertex {rv} shows vertex {}, the triangle has {}",
                    r.position[rv as usize].to_native(),
                    tri[c].to_native()
                ));
            }
        }
    }
    if let Some(uvs) = r.uvs.as_ref() {
        expect_len("texture coordinates", uvs.len(), count)?;
        if !all_finite(uvs.iter().flatten()) {
            return Err("a texture coordinate is not finite".into());
        }
    }
    let unit = |v: &rkyv::rend::f32_le| (0.0..=1.0).contains(&v.to_native());
    if let Some(colors) = r.colors.as_ref() {
        expect_len("colours", colors.len(), count)?;
        if !colors.iter().flatten().all(unit) {
            return Err("a colour channel is outside 0..=1".into());
        }
    }
    if !r.base_color.iter().all(unit) {
        return Err("a base colour channel is outside 0..=1".into());
    }
    if let Some(texture) = r.texture.as_ref() {
        if !matches!(texture.mime_type.as_str(), "image/png" | "image/jpeg") {
            return Err(format!(
                "texture type '{}' is not image/png or image/jpeg",
                texture.mime_type
            ));
        }
        if texture.data.is_empty() {
            return Err("the texture has no bytes".into());
        }
        if r.uvs.is_none() {
            return Err("a texture without texture coordinates".into());
        }
    }
    Ok(())
}

fn check_clip(clip: &ArchivedClip, vertex_count: u64) -> Result<(), String> {
    let fps = clip.fps.to_native();
    if !(fps.is_finite() && fps > 0.0) {
        return Err(format!("frame rate {fps} is not a positive number"));
    }
    let frames = clip.frame_count.to_native() as u64;
    if frames == 0 {
        return Err("no frames".into());
    }
    if let Some(keys) = clip.root_motion.as_ref() {
        if keys.len() as u64 != frames {
            return Err(format!("{} root-motion keys for {frames} frames", keys.len()));
        }
        let finite = keys
            .iter()
            .all(|k| k.yaw.to_native().is_finite() && k.translation.iter().all(|v| v.to_native().is_finite()));
        if !finite {
            return Err("root motion holds a non-finite value".into());
        }
    }
    match &clip.positions {
        ArchivedPositionEncoding::QuantizedU16(q) => check_quantized(q, frames, vertex_count),
        ArchivedPositionEncoding::Predictive(p) => check_predictive(p, frames),
    }
}

fn check_quantized(q: &ArchivedQuantizedPositions, frames: u64, vertex_count: u64) -> Result<(), String> {
    let axes_ok = (0..3).all(|a| {
        let (min, step) = (q.min[a].to_native(), q.step[a].to_native());
        min.is_finite() && step.is_finite() && step >= 0.0
    });
    if !axes_ok {
        return Err("quantization bounds are not finite".into());
    }
    let expected = frames * vertex_count * 3;
    if q.data.len() as u64 != expected {
        return Err(format!(
            "{} quantized values, expected {expected} ({frames} frames x {vertex_count} vertices x 3)",
            q.data.len()
        ));
    }
    Ok(())
}

/// The coded streams themselves are not parsed here: the decoder reads any bytes without
/// leaving a frame's stream (a corrupt stream decodes to wrong positions, never out of bounds),
/// and the checksum catches corruption.
fn check_predictive(p: &ArchivedPredictivePositions, frames: u64) -> Result<(), String> {
    let step = p.step.to_native();
    if !all_finite(p.min.iter().chain(p.max.iter())) {
        return Err("clip bounds are not finite".into());
    }
    if !(all_finite(p.origin.iter()) && step.is_finite() && step > 0.0) {
        return Err(format!("grid origin or step {step} is not finite and positive"));
    }
    if p.key_interval.to_native() == 0 {
        return Err("key frame interval 0".into());
    }
    if p.flags.to_native() & !coding::FLAGS != 0 {
        return Err(format!("unknown coding flags {:#x}", p.flags.to_native()));
    }
    for (name, table) in [("key", &p.key_frequencies), ("inter", &p.inter_frequencies)] {
        if !coding::valid_table(table.iter().map(|f| f.to_native())) {
            return Err(format!(
                "{name} frequency table has {} entries or does not sum to {}",
                table.len(),
                1u32 << coding::SCALE_BITS
            ));
        }
    }
    expect_len("frame offsets", p.frame_offsets.len(), frames + 1)?;
    let offsets = &p.frame_offsets;
    let words = p.data.len() as u64;
    if offsets[0].to_native() != 0 || offsets[frames as usize].to_native() as u64 != words {
        return Err(format!("frame offsets do not run from 0 to the {words} stream words"));
    }
    if let Some(f) = offsets
        .windows(2)
        .position(|w| w[1].to_native() < w[0].to_native() + 2 * coding::STATES as u32)
    {
        return Err(format!(
            "frame {f}'s stream is shorter than its {} states",
            coding::STATES
        ));
    }
    Ok(())
}
