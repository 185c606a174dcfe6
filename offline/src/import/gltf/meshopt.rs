//! `EXT_meshopt_compression` and `KHR_meshopt_compression` (what `gltfpack -c` / `-cc` write):
//! buffer views whose bytes are meshopt-coded in another buffer. Each such view is decoded with
//! meshoptimizer (the `meshopt` crate) into its own buffer at its own offset, before any
//! accessor is read, so everything downstream (animations, morph targets, skins,
//! `KHR_mesh_quantization`) reads plain buffer views and works unchanged.
//!
//! The rules checked before decoding are the extension's "For the extension object to be valid"
//! list (EXT_meshopt_compression README, "JSON schema updates"): the parent view's byteLength is
//! `byteStride * count`; ATTRIBUTES strides are multiples of 4 up to 256; TRIANGLES counts are
//! multiples of 3; index strides are 2 or 4; filters only on attributes, OCTAHEDRAL (and the KHR
//! version's COLOR) on 4 or 8 bytes, QUATERNION on 8, EXPONENTIAL on multiples of 4. meshoptimizer
//! asserts these, so they are checked here first: a bad file gets an error naming the view,
//! never an abort.
//!
//! Fallback buffers ("Fallback buffers" section): a buffer with no data (no URI outside the GLB
//! chunk) or tagged `fallback: true` only holds room for the decoded views. It is not read (a
//! `gltfpack -cf` fallback file may be absent); it starts zeroed and every view into it must be
//! a compressed one, else the importer would read zeros where the file has data.

use crate::error::{Error, Result};
use gltf::json::Root;
use serde_json::Value;

/// The two names of the extension: EXT (ratified vendor extension) and KHR (the same bitstream
/// plus the v1 attribute codec and the COLOR filter).
pub(super) const EXTENSIONS: &[&str] = &["EXT_meshopt_compression", "KHR_meshopt_compression"];

/// Largest total size of the fallback buffers, which are allocated (zeroed) before decoding. Far
/// above any real capture (the Fox's is 40 KB); above it is a corrupt or hostile file.
pub const MAX_FALLBACK_BYTES: u64 = 1 << 30;

/// How a view's data is coded (Appendix A: mode 0, 1, 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Attributes,
    Triangles,
    Indices,
}

/// What is applied after the attribute decoder (Appendix B: filters 0-3, and KHR's COLOR).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Filter {
    None,
    Octahedral,
    Quaternion,
    Exponential,
    Color,
}

/// One view's extension object, checked.
#[derive(Debug)]
struct Compressed {
    buffer: usize,
    offset: usize,
    length: usize,
    stride: usize,
    count: usize,
    mode: Mode,
    filter: Filter,
}

/// The extension object of one view (or buffer), and the name it goes by.
fn extension_of(others: Option<&serde_json::Map<String, Value>>) -> Option<(&'static str, &Value)> {
    let others = others?;
    EXTENSIONS.iter().find_map(|name| others.get(*name).map(|v| (*name, v)))
}

/// Which buffers hold no data of their own and take decoded views: tagged `fallback: true`, or
/// with no URI and not the GLB binary chunk (buffer 0 of a `.glb`). None when the file does not
/// list the extension in `extensionsUsed`.
pub(super) fn placeholder_buffers(root: &Root, has_blob: bool) -> Vec<bool> {
    let used = root.extensions_used.iter().any(|e| EXTENSIONS.contains(&e.as_str()));
    root.buffers
        .iter()
        .enumerate()
        .map(|(b, buffer)| {
            if !used {
                return false;
            }
            let others = buffer.extensions.as_ref().map(|e| &e.others);
            let tagged =
                extension_of(others).is_some_and(|(_, v)| v.get("fallback").and_then(Value::as_bool) == Some(true));
            let no_data = buffer.uri.is_none() && !(b == 0 && has_blob);
            tagged || no_data
        })
        .collect()
}

/// A zeroed buffer for each placeholder (the total bounded by [`MAX_FALLBACK_BYTES`]).
pub(super) fn allocate_placeholders(root: &Root, placeholder: &[bool]) -> Result<Vec<Option<Vec<u8>>>> {
    let total: u64 = root
        .buffers
        .iter()
        .zip(placeholder)
        .filter(|(_, &p)| p)
        // Saturating: hostile lengths must not overflow the sum.
        .fold(0u64, |sum, (b, _)| sum.saturating_add(b.byte_length.0));
    if total > MAX_FALLBACK_BYTES {
        return Err(Error::malformed(format!(
            "the meshopt fallback buffers declare {total} bytes, above the import limit of {MAX_FALLBACK_BYTES}"
        )));
    }
    Ok(root
        .buffers
        .iter()
        .zip(placeholder)
        .map(|(b, &p)| p.then(|| vec![0u8; b.byte_length.0 as usize]))
        .collect())
}

/// Decodes every compressed view of `root` into `buffers` (see the module docs). `placeholder`
/// is [`placeholder_buffers`]'s answer. The error names the view and what is wrong.
pub(super) fn decode_views(root: &Root, buffers: &mut [Vec<u8>], placeholder: &[bool]) -> Result<()> {
    for (v, view) in root.buffer_views.iter().enumerate() {
        let others = view.extensions.as_ref().map(|e| &e.others);
        let Some((extension, json)) = extension_of(others) else {
            if placeholder.get(view.buffer.value()).copied().unwrap_or(false) {
                return Err(Error::malformed(format!(
                    "bufferViews[{v}] reads buffer {}, a meshopt fallback buffer with no data, but is not compressed",
                    view.buffer.value()
                )));
            }
            continue;
        };
        let what = || format!("bufferViews[{v}].extensions.{extension}");
        let c = parse(json, extension, &what)?;
        if c.buffer >= buffers.len() {
            return Err(Error::malformed(format!(
                "{}.buffer = {} names buffer {}, but the file has {}",
                what(),
                c.buffer,
                c.buffer,
                buffers.len()
            )));
        }
        if placeholder.get(c.buffer).copied().unwrap_or(false) {
            return Err(Error::malformed(format!(
                "{}.buffer = {} is a fallback buffer, which holds no compressed data",
                what(),
                c.buffer
            )));
        }
        check_layout(&c, view, &what)?;
        let source = c
            .offset
            .checked_add(c.length)
            .and_then(|end| buffers[c.buffer].get(c.offset..end))
            .ok_or_else(|| {
                Error::malformed(format!(
                    "{} (byteOffset {}, byteLength {}) runs past the end of buffer {} ({} bytes)",
                    what(),
                    c.offset,
                    c.length,
                    c.buffer,
                    buffers[c.buffer].len()
                ))
            })?;
        let decoded = decode(&c, source).map_err(|why| Error::malformed(format!("{}: {why}", what())))?;
        let start = view.byte_offset.map_or(0, |o| o.0) as usize;
        let target = buffers
            .get_mut(view.buffer.value())
            .and_then(|b| b.get_mut(start..start + decoded.len()))
            .ok_or_else(|| {
                Error::malformed(format!(
                    "bufferViews[{v}] (offset {start}, {} decoded bytes) runs past the end of buffer {}",
                    decoded.len(),
                    view.buffer.value()
                ))
            })?;
        target.copy_from_slice(&decoded);
    }
    Ok(())
}

/// Reads the extension object's fields; the error names the missing or bad one.
fn parse(json: &Value, extension: &'static str, what: &dyn Fn() -> String) -> Result<Compressed> {
    let int = |key: &str, default: Option<u64>| -> Result<u64> {
        match json.get(key) {
            None => default.ok_or_else(|| Error::malformed(format!("{} has no {key}", what()))),
            Some(v) => v
                .as_u64()
                .ok_or_else(|| Error::malformed(format!("{}.{key} = {v} is not a non-negative integer", what()))),
        }
    };
    let size = |key: &str, default: Option<u64>| -> Result<usize> {
        let n = int(key, default)?;
        usize::try_from(n).map_err(|_| Error::malformed(format!("{}.{key} = {n} is too large", what())))
    };
    let count = int("count", None)?;
    if count > super::MAX_ELEMENTS {
        return Err(Error::malformed(format!(
            "{}.count = {count} is above the import limit of {} elements",
            what(),
            super::MAX_ELEMENTS
        )));
    }
    let mode = match json.get("mode").and_then(Value::as_str) {
        Some("ATTRIBUTES") => Mode::Attributes,
        Some("TRIANGLES") => Mode::Triangles,
        Some("INDICES") => Mode::Indices,
        Some(other) => {
            return Err(Error::malformed(format!(
                "{}.mode = \"{other}\" (expected ATTRIBUTES, TRIANGLES or INDICES)",
                what()
            )))
        }
        None => return Err(Error::malformed(format!("{} has no mode (a string)", what()))),
    };
    let filter = match json.get("filter").map(|f| f.as_str()) {
        None | Some(Some("NONE")) => Filter::None,
        Some(Some("OCTAHEDRAL")) => Filter::Octahedral,
        Some(Some("QUATERNION")) => Filter::Quaternion,
        Some(Some("EXPONENTIAL")) => Filter::Exponential,
        Some(Some("COLOR")) if extension == "KHR_meshopt_compression" => Filter::Color,
        Some(_) => {
            return Err(Error::malformed(format!(
                "{}.filter = {} (expected NONE, OCTAHEDRAL, QUATERNION or EXPONENTIAL{})",
                what(),
                json["filter"],
                if extension == "KHR_meshopt_compression" {
                    " or COLOR"
                } else {
                    ""
                }
            )))
        }
    };
    Ok(Compressed {
        buffer: size("buffer", None)?,
        offset: size("byteOffset", Some(0))?,
        length: size("byteLength", None)?,
        stride: size("byteStride", None)?,
        count: count as usize,
        mode,
        filter,
    })
}

/// The extension's validity rules (module docs) for `c` inside its parent `view`.
fn check_layout(c: &Compressed, view: &gltf::json::buffer::View, what: &dyn Fn() -> String) -> Result<()> {
    let bad = |why: String| Err(Error::malformed(format!("{}: {why}", what())));
    let stride = c.stride;
    match c.mode {
        Mode::Attributes if stride == 0 || !stride.is_multiple_of(4) || stride > 256 => {
            return bad(format!(
                "byteStride = {stride}, but ATTRIBUTES needs a multiple of 4 up to 256"
            ))
        }
        Mode::Triangles | Mode::Indices if stride != 2 && stride != 4 => {
            return bad(format!("byteStride = {stride}, but index data needs 2 or 4"))
        }
        Mode::Triangles if !c.count.is_multiple_of(3) => {
            return bad(format!("count = {} is not a multiple of 3 (TRIANGLES)", c.count))
        }
        Mode::Triangles | Mode::Indices if c.filter != Filter::None => {
            return bad(format!("filter {:?} on index data (only NONE is allowed)", c.filter))
        }
        _ => {}
    }
    let filter_ok = match c.filter {
        Filter::None => true,
        Filter::Octahedral | Filter::Color => stride == 4 || stride == 8,
        Filter::Quaternion => stride == 8,
        Filter::Exponential => stride.is_multiple_of(4),
    };
    if !filter_ok {
        return bad(format!("byteStride = {stride} does not fit the {:?} filter", c.filter));
    }
    if let Some(s) = view.byte_stride {
        if s.0 != stride {
            return bad(format!(
                "byteStride = {stride}, but the buffer view's byteStride is {}",
                s.0
            ));
        }
    }
    let decoded = (c.count as u64).checked_mul(stride as u64);
    if decoded != Some(view.byte_length.0) {
        return bad(format!(
            "count {} x byteStride {stride} is not the buffer view's byteLength {}",
            c.count, view.byte_length.0
        ));
    }
    Ok(())
}

/// Decodes `source` as `c` says: `count * stride` bytes, filtered. The error says why
/// meshoptimizer refused the stream (a truncated or corrupt one).
fn decode(c: &Compressed, source: &[u8]) -> std::result::Result<Vec<u8>, String> {
    let bytes = c.count * c.stride;
    // u32 words: the filters read 16- and 32-bit components in place, so the output is aligned.
    let mut words = vec![0u32; bytes.div_ceil(4)];
    let out = words.as_mut_ptr().cast::<std::ffi::c_void>();
    let code = match c.mode {
        // SAFETY (all three): `out` has room for `count * stride` bytes (rounded up to words),
        // `source` is a live slice of its length; meshoptimizer's decoders are written for
        // untrusted input ("safe to use for untrusted input, but it may produce garbage data")
        // and return non-zero instead of reading or writing out of bounds. Their asserted
        // preconditions (stride, count % 3) were checked by `check_layout`.
        Mode::Attributes => unsafe {
            meshopt::ffi::meshopt_decodeVertexBuffer(out, c.count, c.stride, source.as_ptr(), source.len())
        },
        Mode::Triangles => unsafe {
            meshopt::ffi::meshopt_decodeIndexBuffer(out, c.count, c.stride, source.as_ptr(), source.len())
        },
        Mode::Indices => unsafe {
            meshopt::ffi::meshopt_decodeIndexSequence(out, c.count, c.stride, source.as_ptr(), source.len())
        },
    };
    if code != 0 {
        return Err(format!(
            "meshopt decoding of {} bytes ({} x {}, {:?}) failed (code {code}): the stream is truncated or corrupt",
            source.len(),
            c.count,
            c.stride,
            c.mode
        ));
    }
    // SAFETY: the filters rewrite `count` elements of `stride` bytes in place, inside `words`;
    // their stride preconditions were checked by `check_layout`, and `words` is 4-byte aligned.
    unsafe {
        match c.filter {
            Filter::None => {}
            Filter::Octahedral => meshopt::ffi::meshopt_decodeFilterOct(out, c.count, c.stride),
            Filter::Quaternion => meshopt::ffi::meshopt_decodeFilterQuat(out, c.count, c.stride),
            Filter::Exponential => meshopt::ffi::meshopt_decodeFilterExp(out, c.count, c.stride),
            Filter::Color => meshopt::ffi::meshopt_decodeFilterColor(out, c.count, c.stride),
        }
    }
    // meshoptimizer writes the glTF's little-endian bytes on little-endian hosts (its only
    // supported byte order); `to_ne_bytes` copies them out as stored.
    let mut data: Vec<u8> = words.iter().flat_map(|w| w.to_ne_bytes()).collect();
    data.truncate(bytes);
    Ok(data)
}

#[cfg(test)]
mod tests {
    //! Streams made by meshoptimizer's own encoders (the `meshopt` crate), decoded through the
    //! importer's path: exact for the three modes, within the filter's precision for the four
    //! filters, and a named error for each way a view can be wrong.
    use super::*;
    use serde_json::json;

    /// Bytes of `values` as stored in a glTF buffer.
    fn bytes_of<T: Copy, const N: usize>(values: &[[T; N]], to_le: impl Fn(T) -> Vec<u8>) -> Vec<u8> {
        values.iter().flatten().flat_map(|&v| to_le(v)).collect()
    }

    /// A document with `compressed` in buffer 0 and one view of `count * stride` bytes in the
    /// fallback buffer 1 (after 8 bytes of padding, so the view's offset is tested), described
    /// by `extension` with `fields` added. Returns the decoded view or the error.
    fn decode_one(
        compressed: &[u8],
        count: usize,
        stride: usize,
        extension: &str,
        fields: serde_json::Value,
    ) -> Result<Vec<u8>> {
        let mut ext = json!({
            "buffer": 0, "byteOffset": 0, "byteLength": compressed.len(),
            "byteStride": stride, "count": count,
        });
        for (k, v) in fields.as_object().unwrap() {
            if v.is_null() {
                ext.as_object_mut().unwrap().remove(k);
            } else {
                ext[k] = v.clone();
            }
        }
        let doc = json!({
            "asset": { "version": "2.0" },
            "extensionsUsed": [extension],
            "buffers": [
                { "byteLength": compressed.len() },
                { "byteLength": 8 + count * stride, "extensions": { extension: { "fallback": true } } },
            ],
            "bufferViews": [
                { "buffer": 1, "byteOffset": 8, "byteLength": count * stride,
                  "extensions": { extension: ext } },
            ],
        });
        let root: Root = serde_json::from_value(doc).unwrap();
        let placeholder = placeholder_buffers(&root, true);
        assert_eq!(placeholder, [false, true]);
        let zeroed = allocate_placeholders(&root, &placeholder)?;
        let mut buffers = vec![compressed.to_vec(), zeroed[1].clone().unwrap()];
        decode_views(&root, &mut buffers, &placeholder)?;
        assert_eq!(&buffers[1][..8], &[0; 8], "nothing written before the view");
        Ok(buffers[1][8..].to_vec())
    }

    /// A deterministic byte pattern that is neither constant nor random.
    fn pattern(n: usize) -> Vec<u8> {
        (0..n).map(|i| ((i * 37) ^ (i / 5)) as u8).collect()
    }

    #[test]
    fn attributes_decode_exactly_under_both_names() {
        for stride in [4usize, 12, 64, 256] {
            let data = pattern(37 * stride);
            let elements: Vec<[u8; 4]> = data.chunks(4).map(|c| c.try_into().unwrap()).collect();
            // One stream of `stride`-byte elements: encode through the raw entry point.
            let mut encoded = vec![0u8; unsafe { meshopt::ffi::meshopt_encodeVertexBufferBound(37, stride) }];
            let size = unsafe {
                meshopt::ffi::meshopt_encodeVertexBuffer(
                    encoded.as_mut_ptr(),
                    encoded.len(),
                    elements.as_ptr().cast(),
                    37,
                    stride,
                )
            };
            encoded.truncate(size);
            for name in EXTENSIONS {
                let out = decode_one(&encoded, 37, stride, name, json!({ "mode": "ATTRIBUTES" })).unwrap();
                assert_eq!(out, data, "{name}, stride {stride}");
            }
        }
    }

    #[test]
    fn triangles_and_indices_decode_exactly_at_both_widths() {
        let triangles: Vec<u32> = (0..60u32).flat_map(|t| [t, t + 1, t + 2]).collect();
        let sequence: Vec<u32> = (0..50u32).map(|i| (i * 7) % 23).collect();
        // The triangle codec keeps each triangle and its winding but may start it at another
        // corner (meshoptimizer's index codec rotates triangles for compression).
        let rotated = |t: &[u32]| {
            let r = (0..3).min_by_key(|&k| t[k]).unwrap();
            [t[r], t[(r + 1) % 3], t[(r + 2) % 3]]
        };
        for (mode, indices) in [("TRIANGLES", &triangles), ("INDICES", &sequence)] {
            let encoded = if mode == "TRIANGLES" {
                meshopt::encode_index_buffer(indices, 62).unwrap()
            } else {
                meshopt::encode_index_sequence(indices, 62).unwrap()
            };
            for width in [2usize, 4] {
                let out = decode_one(
                    &encoded,
                    indices.len(),
                    width,
                    "EXT_meshopt_compression",
                    json!({ "mode": mode }),
                )
                .unwrap();
                let decoded: Vec<u32> = out
                    .chunks(width)
                    .map(|c| {
                        if width == 2 {
                            u16::from_le_bytes([c[0], c[1]]) as u32
                        } else {
                            u32::from_le_bytes(c.try_into().unwrap())
                        }
                    })
                    .collect();
                if mode == "TRIANGLES" {
                    let a: Vec<_> = indices.chunks(3).map(rotated).collect();
                    let b: Vec<_> = decoded.chunks(3).map(rotated).collect();
                    assert_eq!(a, b, "{mode} at {width} bytes");
                } else {
                    assert_eq!(&decoded, indices, "{mode} at {width} bytes");
                }
            }
        }
    }

    /// `encoded` filter data, vertex-coded, then decoded with `filter`.
    fn filtered(raw: &[u8], count: usize, stride: usize, extension: &str, filter: &str) -> Vec<u8> {
        let words: Vec<u32> = raw
            .chunks(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let mut encoded = vec![0u8; unsafe { meshopt::ffi::meshopt_encodeVertexBufferBound(count, stride) }];
        let size = unsafe {
            meshopt::ffi::meshopt_encodeVertexBuffer(
                encoded.as_mut_ptr(),
                encoded.len(),
                words.as_ptr().cast(),
                count,
                stride,
            )
        };
        encoded.truncate(size);
        decode_one(
            &encoded,
            count,
            stride,
            extension,
            json!({ "mode": "ATTRIBUTES", "filter": filter }),
        )
        .unwrap()
    }

    fn i16s(bytes: &[u8]) -> Vec<f32> {
        bytes
            .chunks(2)
            .map(|c| i16::from_le_bytes([c[0], c[1]]) as f32 / 32767.0)
            .collect()
    }

    #[test]
    fn filters_give_back_what_was_encoded_within_their_precision() {
        // Unit vectors (OCTAHEDRAL, 12 bits in 16-bit components): within a few 1/2047 steps.
        let normals: Vec<[f32; 4]> = (0..40)
            .map(|i| {
                let (a, b) = (i as f32 * 0.37, i as f32 * 0.11 - 2.0);
                [a.cos() * b.cos(), a.sin() * b.cos(), b.sin(), 0.0]
            })
            .collect();
        let raw = bytes_of(&meshopt::encode_filter_oct::<i16>(&normals, 12), |v: i16| {
            v.to_le_bytes().to_vec()
        });
        let out = i16s(&filtered(&raw, 40, 8, "EXT_meshopt_compression", "OCTAHEDRAL"));
        for (n, d) in normals.iter().zip(out.chunks(4)) {
            for k in 0..3 {
                assert!((n[k] - d[k]).abs() < 4.0 / 2047.0, "{n:?} vs {d:?}");
            }
        }
        // Rotations (QUATERNION, 12 bits): the same rotation, either sign, each component within
        // two 12-bit steps of sqrt(2) / 4095 (the fourth is rebuilt from the other three).
        let quats: Vec<[f32; 4]> = (0..40)
            .map(|i| {
                let q = glam::Quat::from_euler(glam::EulerRot::XYZ, i as f32 * 0.3, i as f32 * -0.2, 1.0);
                q.to_array()
            })
            .collect();
        let raw = bytes_of(&meshopt::encode_filter_quat(&quats, 12), |v: i16| {
            v.to_le_bytes().to_vec()
        });
        let out = i16s(&filtered(&raw, 40, 8, "EXT_meshopt_compression", "QUATERNION"));
        for (q, d) in quats.iter().zip(out.chunks(4)) {
            let sign = q.iter().zip(d).map(|(a, b)| a * b).sum::<f32>().signum();
            for k in 0..4 {
                assert!(
                    (q[k] - sign * d[k]).abs() <= 2.0 * std::f32::consts::SQRT_2 / 4095.0,
                    "{q:?} vs {d:?}"
                );
            }
        }
        // Floats (EXPONENTIAL, 15-bit mantissas): within 2^-14 relative.
        let values: Vec<[f32; 3]> = (0..40)
            .map(|i| [i as f32 * 1.7 - 30.0, 0.001 * i as f32, 1e4 / (i + 1) as f32])
            .collect();
        let raw = bytes_of(
            &meshopt::encode_filter_exp(&values, 15, meshopt::EncodeExpMode::Separate),
            |v: u32| v.to_le_bytes().to_vec(),
        );
        let out = filtered(&raw, 40, 12, "EXT_meshopt_compression", "EXPONENTIAL");
        let floats: Vec<f32> = out
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        for (v, d) in values.iter().flatten().zip(&floats) {
            assert!((v - d).abs() <= v.abs() * 2f32.powi(-14) + 1e-30, "{v} vs {d}");
        }
        // Colours (KHR's COLOR, 8 bits): within 2/255.
        let colors: Vec<[f32; 4]> = (0..40)
            .map(|i| [i as f32 / 40.0, 1.0 - i as f32 / 50.0, 0.5, (i % 3) as f32 / 2.0])
            .collect();
        let raw = bytes_of(&meshopt::encode_filter_color::<u8>(&colors, 8), |v: u8| vec![v]);
        let out = filtered(&raw, 40, 4, "KHR_meshopt_compression", "COLOR");
        for (c, d) in colors.iter().zip(out.chunks(4)) {
            for k in 0..4 {
                assert!((c[k] - d[k] as f32 / 255.0).abs() <= 2.0 / 255.0, "{c:?} vs {d:?}");
            }
        }
    }

    #[test]
    fn bad_views_are_named_errors() {
        let data = pattern(30 * 12);
        let words: Vec<u32> = data
            .chunks(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let mut encoded = vec![0u8; unsafe { meshopt::ffi::meshopt_encodeVertexBufferBound(30, 12) }];
        let size = unsafe {
            meshopt::ffi::meshopt_encodeVertexBuffer(encoded.as_mut_ptr(), encoded.len(), words.as_ptr().cast(), 30, 12)
        };
        encoded.truncate(size);
        let ext = "EXT_meshopt_compression";
        let err = |bytes: &[u8], count: usize, stride: usize, fields: serde_json::Value| {
            let e = decode_one(bytes, count, stride, ext, fields).expect_err("should fail");
            let text = e.to_string();
            assert!(
                text.contains("bufferViews[0].extensions.EXT_meshopt_compression"),
                "{text}"
            );
            text
        };
        let attributes = json!({ "mode": "ATTRIBUTES" });
        // Truncated stream and a corrupt header byte.
        let e = err(&encoded[..encoded.len() - 9], 30, 12, attributes.clone());
        assert!(e.contains("truncated or corrupt"), "{e}");
        let mut bad = encoded.clone();
        bad[0] = 0x17;
        assert!(err(&bad, 30, 12, attributes.clone()).contains("truncated or corrupt"));
        // Strides meshoptimizer would assert on.
        assert!(
            err(&encoded, 20, 18, attributes.clone()).contains("byteStride = 18, but ATTRIBUTES needs a multiple of 4")
        );
        assert!(err(&encoded, 120, 3, json!({ "mode": "INDICES" })).contains("index data needs 2 or 4"));
        assert!(err(&encoded, 10, 4, json!({ "mode": "TRIANGLES" })).contains("not a multiple of 3"));
        assert!(err(&encoded, 60, 4, json!({ "mode": "TRIANGLES", "filter": "OCTAHEDRAL" })).contains("on index data"));
        assert!(
            err(&encoded, 90, 4, json!({ "mode": "ATTRIBUTES", "filter": "QUATERNION" }))
                .contains("does not fit the Quaternion filter")
        );
        assert!(
            err(&encoded, 30, 12, json!({ "mode": "ATTRIBUTES", "filter": "COLOR" })).contains("filter = \"COLOR\"")
        );
        assert!(err(&encoded, 30, 12, json!({ "mode": "VERTICES" })).contains("mode = \"VERTICES\""));
        assert!(err(&encoded, 30, 12, json!({})).contains("has no mode"));
        assert!(err(&encoded, 30, 12, json!({ "mode": "ATTRIBUTES", "count": null })).contains("has no count"));
        assert!(err(&encoded, 30, 12, json!({ "mode": "ATTRIBUTES", "count": -3 }))
            .contains("count = -3 is not a non-negative integer"));
        // The parent view's length must be count x stride.
        assert!(err(&encoded, 30, 12, json!({ "mode": "ATTRIBUTES", "count": 29 }))
            .contains("is not the buffer view's byteLength 360"));
        // The compressed range must be inside its buffer, and not in a fallback buffer.
        assert!(err(&encoded, 30, 12, json!({ "mode": "ATTRIBUTES", "byteOffset": 5 }))
            .contains("runs past the end of buffer 0"));
        assert!(err(&encoded, 30, 12, json!({ "mode": "ATTRIBUTES", "buffer": 7 }))
            .contains("names buffer 7, but the file has 2"));
        assert!(err(&encoded, 30, 12, json!({ "mode": "ATTRIBUTES", "buffer": 1 })).contains("is a fallback buffer"));
        assert!(
            err(&encoded, 30, 12, json!({ "mode": "ATTRIBUTES", "count": 1u64 << 40 }))
                .contains("above the import limit")
        );
    }

    #[test]
    fn an_uncompressed_view_into_a_fallback_buffer_is_refused() {
        let doc = json!({
            "asset": { "version": "2.0" },
            "extensionsUsed": ["EXT_meshopt_compression"],
            "buffers": [{ "byteLength": 4 }, { "byteLength": 16 }],
            "bufferViews": [{ "buffer": 1, "byteLength": 16 }],
        });
        let root: Root = serde_json::from_value(doc).unwrap();
        // Buffer 1 has no URI and is not the GLB chunk: a placeholder even without the tag.
        let placeholder = placeholder_buffers(&root, true);
        assert_eq!(placeholder, [false, true]);
        let mut buffers = vec![vec![0; 4], vec![0; 16]];
        let e = decode_views(&root, &mut buffers, &placeholder).unwrap_err().to_string();
        assert!(
            e.contains("bufferViews[0] reads buffer 1, a meshopt fallback buffer with no data, but is not compressed"),
            "{e}"
        );

        let doc = json!({
            "asset": { "version": "2.0" },
            "extensionsUsed": ["EXT_meshopt_compression"],
            "buffers": [{ "byteLength": 4 }, { "byteLength": MAX_FALLBACK_BYTES + 1 }, { "byteLength": u64::MAX }],
        });
        let root: Root = serde_json::from_value(doc).unwrap();
        let e = allocate_placeholders(&root, &placeholder_buffers(&root, true))
            .unwrap_err()
            .to_string();
        assert!(e.contains("above the import limit"), "{e}");
    }
}
