//! The file's buffers (the GLB binary chunk, data URIs and files beside the glTF) and images.

use super::meshopt;
use crate::error::{Context, Error, Result};
use base64::Engine as _;
use std::path::Path;

/// The bytes of every buffer: the GLB blob, `data:` URIs, or files next to the glTF; then the
/// meshopt-compressed buffer views decoded into their buffers ([`super::meshopt`]), so accessors
/// read plain data whatever the file's compression.
pub(super) fn load_buffers(gltf: &gltf::Gltf, base_dir: &Path) -> Result<Vec<Vec<u8>>> {
    let root = gltf.document.as_json();
    let placeholder = meshopt::placeholder_buffers(root, gltf.blob.is_some());
    let mut zeroed = meshopt::allocate_placeholders(root, &placeholder)?;
    let mut out = Vec::new();
    for buffer in gltf.buffers() {
        // A fallback buffer holds no data of its own (its file, if named, is not read).
        if let Some(data) = zeroed.get_mut(buffer.index()).and_then(Option::take) {
            out.push(data);
            continue;
        }
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                Error::malformed(format!(
                    "buffer {} refers to the GLB binary chunk, which is missing",
                    buffer.index()
                ))
            })?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                let (_, payload) = uri.split_once(";base64,").ok_or_else(|| {
                    Error::malformed(format!(
                        "unsupported glTF feature: buffer {} data URI is not base64",
                        buffer.index()
                    ))
                })?;
                base64::engine::general_purpose::STANDARD
                    .decode(payload)
                    .map_err(|e| Error::malformed(format!("buffer {}: bad base64 data: {e}", buffer.index())))?
            }
            gltf::buffer::Source::Uri(uri) => {
                let file =
                    base_dir
                        .join(relative_uri(uri).map_err(|why| {
                            Error::malformed(format!("buffer {}: uri '{uri}' {why}", buffer.index()))
                        })?);
                crate::import::read_file(&file).with_context(|| format!("buffer {} (uri '{uri}')", buffer.index()))?
            }
        };
        if data.len() < buffer.length() {
            return Err(Error::malformed(format!(
                "buffer {} has {} bytes, the file declares {}",
                buffer.index(),
                data.len(),
                buffer.length()
            )));
        }
        out.push(data);
    }
    meshopt::decode_views(root, &mut out, &placeholder)?;
    Ok(out)
}

/// An image's encoded bytes, as stored: from a buffer view, a `data:` URI or a file beside the
/// glTF. Only PNG and JPEG (the core spec's types) are taken.
pub(super) fn load_image(
    image: &gltf::Image,
    buffers: &[Vec<u8>],
    base_dir: &Path,
) -> Result<crate::character::Texture> {
    let (data, declared) = match image.source() {
        gltf::image::Source::View { view, mime_type } => {
            let buffer = buffers.get(view.buffer().index()).ok_or_else(|| {
                Error::malformed(format!("image {}: no buffer {}", image.index(), view.buffer().index()))
            })?;
            let bytes = buffer
                .get(view.offset()..view.offset() + view.length())
                .ok_or_else(|| {
                    Error::malformed(format!("image {}: its buffer view runs past its buffer", image.index()))
                })?;
            (bytes.to_vec(), Some(mime_type.to_string()))
        }
        gltf::image::Source::Uri { uri, mime_type } if uri.starts_with("data:") => {
            let (head, payload) = uri
                .split_once(";base64,")
                .ok_or_else(|| Error::malformed(format!("image {}: data URI is not base64", image.index())))?;
            let bytes = base64::engine::general_purpose::STANDARD
                .decode(payload)
                .map_err(|e| Error::malformed(format!("image {}: bad base64 data: {e}", image.index())))?;
            (
                bytes,
                mime_type
                    .map(str::to_string)
                    .or_else(|| head.strip_prefix("data:").map(str::to_string)),
            )
        }
        gltf::image::Source::Uri { uri, mime_type } => {
            let file = base_dir.join(
                relative_uri(uri)
                    .map_err(|why| Error::malformed(format!("image {}: uri '{uri}' {why}", image.index())))?,
            );
            let bytes =
                crate::import::read_file(&file).with_context(|| format!("image {} (uri '{uri}')", image.index()))?;
            (bytes, mime_type.map(str::to_string))
        }
    };
    // The bytes decide: a file's declared type can be missing or wrong.
    let mime_type = if data.starts_with(b"\x89PNG\r\n\x1a\n") {
        "image/png"
    } else if data.starts_with(&[0xFF, 0xD8, 0xFF]) {
        "image/jpeg"
    } else {
        return Err(Error::unsupported(format!(
            "image {} is not PNG or JPEG (declared {})",
            image.index(),
            declared.as_deref().unwrap_or("no type")
        )));
    };
    Ok(crate::character::Texture {
        mime_type: mime_type.into(),
        data,
    })
}

/// The path a buffer URI names inside the glTF's folder. A glTF names its files relative to
/// itself; an absolute path, a scheme (`file:`, `http:`) or `..` reaching outside the folder would
/// let a file read anything on the machine, so they are refused.
pub(super) fn relative_uri(uri: &str) -> std::result::Result<std::path::PathBuf, &'static str> {
    let decoded = percent_decode(uri);
    if decoded.contains(':') {
        return Err("has a scheme or drive (only data: URIs and paths inside the glTF's folder are read)");
    }
    let path = Path::new(&decoded);
    let mut depth = 0i32;
    for part in path.components() {
        match part {
            std::path::Component::Normal(_) => depth += 1,
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => depth -= 1,
            _ => return Err("is an absolute path (only paths inside the glTF's folder are read)"),
        }
        if depth < 0 {
            return Err("leaves the glTF's folder (only paths inside it are read)");
        }
    }
    Ok(path.to_path_buf())
}

/// Decodes `%20`-style escapes in a relative URI.
pub(super) fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let Ok(b) = u8::from_str_radix(&uri[i + 1..i + 3], 16) {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}
