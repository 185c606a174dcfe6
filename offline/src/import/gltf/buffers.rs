//! The file's buffers: the GLB binary chunk, data URIs and files beside the glTF.

use crate::error::{Error, IoContext, Result};
use base64::Engine as _;
use std::path::Path;

/// The bytes of every buffer: the GLB blob, `data:` URIs, or files next to the glTF.
pub(super) fn load_buffers(gltf: &gltf::Gltf, base_dir: &Path) -> Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    for buffer in gltf.buffers() {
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
                let file = base_dir.join(percent_decode(uri));
                std::fs::read(&file).at(&format!("buffer {}: cannot read '{uri}' as", buffer.index()), &file)?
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
    Ok(out)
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
