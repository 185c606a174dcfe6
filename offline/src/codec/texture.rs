//! The pack's base-colour texture, made smaller without changing a pixel (issue 12): a PNG is
//! decoded and encoded again as lossless WebP with libwebp at `cwebp -z 5` (method 4, quality
//! 50: on the Fox's texture 17,260 bytes in 0.2 s, where the greatest effort, `-z 9`, gives
//! 17,324 in 1.5 s), and the WebP is kept only when it is smaller and decodes, with
//! `image-webp` (the player's decoder), to exactly the PNG's pixels. Anything else (a JPEG, a
//! PNG this does not take, an encoder failure, a larger WebP) keeps the source's bytes: the
//! build never fails here.

use crate::character::Texture;
use std::fmt;

/// Largest side a WebP can have (its header stores `side - 1` in 14 bits).
pub const MAX_WEBP_SIDE: u32 = 16383;

/// Largest PNG, in pixels, that is re-encoded (64 Mpx, 8192 x 8192: decoded as RGBA that is
/// 256 MiB, and libwebp and the check hold two more copies); a larger one keeps its PNG.
pub const MAX_RECODED_PIXELS: u64 = 8192 * 8192;

/// Why a texture kept the source's bytes.
#[derive(Debug, Clone, PartialEq)]
pub enum Kept {
    /// Not a PNG (a JPEG stays as it is).
    NotPng(String),
    /// The PNG does not decode (the player would not draw it either).
    Undecodable(String),
    /// A PNG this does not re-encode: 16 bits a channel, animated, too large.
    Unsupported(String),
    /// libwebp refused it or failed.
    EncoderFailed(String),
    /// The WebP is not smaller than the PNG.
    NotSmaller { png: usize, webp: usize },
    /// The WebP does not decode to the PNG's pixels (never seen: a safety net).
    Differs(String),
}

impl fmt::Display for Kept {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Kept::NotPng(mime) => write!(f, "{mime} kept as it is"),
            Kept::Undecodable(why) => write!(f, "PNG kept: it does not decode ({why})"),
            Kept::Unsupported(why) => write!(f, "PNG kept: {why}"),
            Kept::EncoderFailed(why) => write!(f, "PNG kept: libwebp failed ({why})"),
            Kept::NotSmaller { png, webp } => {
                write!(f, "PNG kept: {png} bytes, lossless WebP {webp}")
            }
            Kept::Differs(why) => write!(f, "PNG kept: the WebP does not decode to its pixels ({why})"),
        }
    }
}

/// 8-bit pixels, 3 or 4 channels, rows packed.
#[derive(Debug, Clone, PartialEq)]
struct Pixels {
    width: u32,
    height: u32,
    alpha: bool,
    data: Vec<u8>,
}

impl Pixels {
    /// Every pixel as RGBA (opaque where there is no alpha).
    fn rgba(&self) -> Vec<u8> {
        if self.alpha {
            return self.data.clone();
        }
        let mut out = Vec::with_capacity(self.data.len() / 3 * 4);
        for px in self.data.chunks_exact(3) {
            out.extend_from_slice(&[px[0], px[1], px[2], 255]);
        }
        out
    }
}

/// `texture` as lossless WebP when that is smaller and decodes to exactly its pixels; else why
/// it stays as it is. Never panics on any bytes.
pub fn lossless_webp(texture: &Texture) -> Result<Texture, Kept> {
    if texture.mime_type != "image/png" {
        return Err(Kept::NotPng(texture.mime_type.clone()));
    }
    let source = decode_png(&texture.data)?;
    let webp = encode_webp(&source).map_err(Kept::EncoderFailed)?;
    if webp.len() >= texture.data.len() {
        return Err(Kept::NotSmaller {
            png: texture.data.len(),
            webp: webp.len(),
        });
    }
    let decoded = decode_webp(&webp).map_err(Kept::Differs)?;
    if (decoded.width, decoded.height) != (source.width, source.height) {
        return Err(Kept::Differs(format!(
            "{}x{} pixels, the PNG has {}x{}",
            decoded.width, decoded.height, source.width, source.height
        )));
    }
    // RGBA on both sides: libwebp marks an image whose alpha is all opaque as having none.
    let (a, b) = (decoded.rgba(), source.rgba());
    if let Some(i) = a.chunks_exact(4).zip(b.chunks_exact(4)).position(|(x, y)| x != y) {
        return Err(Kept::Differs(format!("pixel {i} differs")));
    }
    Ok(Texture {
        mime_type: "image/webp".into(),
        data: webp,
    })
}

/// A PNG's pixels as 8-bit RGB or RGBA: palettes and bit depths below 8 expanded, grey
/// replicated into RGB, a `tRNS` colour into alpha. 16-bit and animated PNGs are not taken (their
/// pixels are not 8-bit ones, or not one image).
fn decode_png(bytes: &[u8]) -> Result<Pixels, Kept> {
    let undecodable = |e: png::DecodingError| Kept::Undecodable(e.to_string());
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let header = decoder.read_header_info().map_err(undecodable)?;
    let (width, height) = (header.width, header.height);
    if header.bit_depth == png::BitDepth::Sixteen {
        return Err(Kept::Unsupported("16 bits a channel".into()));
    }
    if header.animation_control.is_some() {
        return Err(Kept::Unsupported("an animated PNG".into()));
    }
    if width == 0 || height == 0 || width > MAX_WEBP_SIDE || height > MAX_WEBP_SIDE {
        return Err(Kept::Unsupported(format!(
            "{width}x{height} pixels (a WebP has at most {MAX_WEBP_SIDE} a side)"
        )));
    }
    if u64::from(width) * u64::from(height) > MAX_RECODED_PIXELS {
        return Err(Kept::Unsupported(format!(
            "{width}x{height} pixels (at most {MAX_RECODED_PIXELS} are re-encoded)"
        )));
    }
    // RGBA8 of the largest image taken, with room for the decoder's own row buffers.
    decoder.set_limits(png::Limits {
        bytes: (MAX_RECODED_PIXELS as usize) * 4 + (64 << 20),
    });
    let mut reader = decoder.read_info().map_err(undecodable)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| Kept::Unsupported(format!("{width}x{height} pixels is too large to decode")))?;
    let mut buf = vec![0u8; size];
    let info = reader.next_frame(&mut buf).map_err(undecodable)?;
    if info.bit_depth != png::BitDepth::Eight {
        return Err(Kept::Unsupported(format!(
            "{:?} bits a channel decoded",
            info.bit_depth
        )));
    }
    let (w, h) = (info.width as usize, info.height as usize);
    let (channels, alpha) = match info.color_type {
        png::ColorType::Rgb => (3, false),
        png::ColorType::Rgba => (4, true),
        png::ColorType::Grayscale => (1, false),
        png::ColorType::GrayscaleAlpha => (2, true),
        png::ColorType::Indexed => return Err(Kept::Unsupported("a palette left unexpanded".into())),
    };
    let row = w * channels;
    if info.line_size < row || buf.len() < info.line_size * (h - 1) + row {
        return Err(Kept::Undecodable(format!("fewer pixels than its {w}x{h}")));
    }
    let out_channels = if alpha { 4 } else { 3 };
    let mut data = Vec::with_capacity(w * h * out_channels);
    for y in 0..h {
        let line = &buf[y * info.line_size..][..row];
        match channels {
            1 => line.iter().for_each(|&g| data.extend_from_slice(&[g, g, g])),
            2 => line
                .chunks_exact(2)
                .for_each(|p| data.extend_from_slice(&[p[0], p[0], p[0], p[1]])),
            _ => data.extend_from_slice(line),
        }
    }
    Ok(Pixels {
        width: info.width,
        height: info.height,
        alpha,
        data,
    })
}

/// `image`'s pixels as lossless WebP, libwebp at `-z 5` (method 4, quality 50); with alpha,
/// `exact` (the colour under a transparent pixel stays as it is).
fn encode_webp(image: &Pixels) -> Result<Vec<u8>, String> {
    use libwebp_sys as webp;
    use std::mem::MaybeUninit;
    let channels = if image.alpha { 4 } else { 3 };
    let stride = image.width as usize * channels;
    if image.data.len() != stride * image.height as usize || image.width > MAX_WEBP_SIDE || image.height > MAX_WEBP_SIDE
    {
        return Err("the pixels do not match their size".into());
    }
    // Every call below is libwebp's documented sequence for the advanced encoding API
    // (`encode.h`): init config and picture with the library's ABI version, import the pixels
    // (which copies them into the picture's own ARGB buffer), encode through the memory writer,
    // free the picture and the writer. The pointers given are to locals and to `image.data`,
    // which outlive every call; no pointer libwebp returns is kept past `WebPMemoryWriterClear`.
    unsafe {
        let mut config = MaybeUninit::<webp::WebPConfig>::uninit();
        if webp::WebPConfigInitInternal(
            config.as_mut_ptr(),
            webp::WebPPreset::WEBP_PRESET_DEFAULT,
            75.0,
            webp::WEBP_ENCODER_ABI_VERSION as _,
        ) == 0
        {
            return Err("libwebp's ABI does not match its header".into());
        }
        let mut config = config.assume_init();
        // `cwebp -z 5`: lossless, method 4, quality 50 (a lossless WebP's size is not monotonic
        // in the effort: on the Fox's texture it is smaller than `-z 9`'s, eight times faster).
        if webp::WebPConfigLosslessPreset(&mut config, 5) == 0 {
            return Err("no lossless preset 5".into());
        }
        config.exact = image.alpha as _;
        config.thread_level = 1;
        if webp::WebPValidateConfig(&config) == 0 {
            return Err("the configuration is refused".into());
        }
        let mut picture = MaybeUninit::<webp::WebPPicture>::uninit();
        if webp::WebPPictureInitInternal(picture.as_mut_ptr(), webp::WEBP_ENCODER_ABI_VERSION as _) == 0 {
            return Err("libwebp's ABI does not match its header".into());
        }
        let mut picture = picture.assume_init();
        picture.use_argb = 1;
        picture.width = image.width as _;
        picture.height = image.height as _;
        let imported = if image.alpha {
            webp::WebPPictureImportRGBA(&mut picture, image.data.as_ptr(), stride as _)
        } else {
            webp::WebPPictureImportRGB(&mut picture, image.data.as_ptr(), stride as _)
        };
        if imported == 0 {
            webp::WebPPictureFree(&mut picture);
            return Err("out of memory importing the pixels".into());
        }
        let mut writer = MaybeUninit::<webp::WebPMemoryWriter>::uninit();
        webp::WebPMemoryWriterInit(writer.as_mut_ptr());
        let mut writer = writer.assume_init();
        picture.writer = Some(webp::WebPMemoryWrite);
        picture.custom_ptr = (&mut writer as *mut webp::WebPMemoryWriter).cast();
        let ok = webp::WebPEncode(&config, &mut picture);
        let code = picture.error_code;
        webp::WebPPictureFree(&mut picture);
        let out = if ok == 0 {
            Err(format!("error {code:?}"))
        } else if writer.mem.is_null() || writer.size == 0 {
            Err("no bytes written".into())
        } else {
            Ok(std::slice::from_raw_parts(writer.mem, writer.size).to_vec())
        };
        webp::WebPMemoryWriterClear(&mut writer);
        out
    }
}

/// A lossless WebP's pixels, decoded by `image-webp` (as the player does).
fn decode_webp(bytes: &[u8]) -> Result<Pixels, String> {
    let mut decoder = image_webp::WebPDecoder::new(std::io::Cursor::new(bytes)).map_err(|e| e.to_string())?;
    if decoder.is_lossy() || decoder.is_animated() {
        return Err("not one lossless image".into());
    }
    let (width, height) = decoder.dimensions();
    let size = decoder.output_buffer_size().ok_or("too large")?;
    let mut data = vec![0u8; size];
    decoder.read_image(&mut data).map_err(|e| e.to_string())?;
    Ok(Pixels {
        width,
        height,
        alpha: decoder.has_alpha(),
        data,
    })
}

/// The pixels of a lossless WebP `bytes` (as `image-webp` decodes them) as a PNG, 8-bit RGB or
/// RGBA: for a glTF export, whose core spec takes PNG and JPEG only.
pub fn webp_to_png(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let image = decode_webp(bytes)?;
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, image.width, image.height);
    encoder.set_color(if image.alpha {
        png::ColorType::Rgba
    } else {
        png::ColorType::Rgb
    });
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::High);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(&image.data).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_of(width: u32, height: u32, color: png::ColorType, depth: png::BitDepth, data: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(color);
        encoder.set_depth(depth);
        encoder.write_header().unwrap().write_image_data(data).unwrap();
        out
    }

    fn texture(data: Vec<u8>) -> Texture {
        Texture {
            mime_type: "image/png".into(),
            data,
        }
    }

    /// A 64 x 64 image of few colours in blocks, with `channels` channels: WebP's palette and
    /// predictors make it much smaller than the PNG crate's default deflate.
    fn blocks(channels: usize) -> Vec<u8> {
        let mut data = Vec::new();
        for y in 0..64u32 {
            for x in 0..64u32 {
                let k = ((x / 8) * 3 + (y / 8) * 5) % 7;
                let px = [
                    40 * k as u8,
                    255 - 30 * k as u8,
                    17 * k as u8,
                    if k == 3 { 0 } else { 255 },
                ];
                data.extend_from_slice(&px[..channels]);
            }
        }
        data
    }

    #[test]
    fn an_rgba_png_with_transparent_pixels_keeps_every_channel() {
        let data = blocks(4);
        let png = png_of(64, 64, png::ColorType::Rgba, png::BitDepth::Eight, &data);
        let webp = lossless_webp(&texture(png.clone())).expect("smaller");
        assert_eq!(webp.mime_type, "image/webp");
        assert!(webp.data.len() < png.len());
        let decoded = decode_webp(&webp.data).unwrap();
        assert!(decoded.alpha);
        // The colour under the transparent pixels too (`exact`).
        assert_eq!(decoded.data, data);
    }

    #[test]
    fn grey_and_palette_pngs_are_expanded_and_kept_exact() {
        let grey: Vec<u8> = blocks(3).chunks_exact(3).map(|p| p[0]).collect();
        let png = png_of(64, 64, png::ColorType::Grayscale, png::BitDepth::Eight, &grey);
        let webp = lossless_webp(&texture(png)).expect("smaller");
        let decoded = decode_webp(&webp.data).unwrap();
        let expected: Vec<u8> = grey.iter().flat_map(|&g| [g, g, g]).collect();
        assert_eq!(decoded.data, expected);

        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, 64, 64);
        encoder.set_color(png::ColorType::Indexed);
        encoder.set_depth(png::BitDepth::Eight);
        let palette: Vec<u8> = (0..7u8).flat_map(|k| [40 * k, 255 - 30 * k, 17 * k]).collect();
        encoder.set_palette(palette.clone());
        let indices: Vec<u8> = (0..64u32 * 64)
            .map(|i| (((i % 64) / 8 * 3 + (i / 64) / 8 * 5) % 7) as u8)
            .collect();
        encoder.write_header().unwrap().write_image_data(&indices).unwrap();
        let webp = lossless_webp(&texture(out)).expect("smaller");
        let decoded = decode_webp(&webp.data).unwrap();
        let expected: Vec<u8> = indices
            .iter()
            .flat_map(|&i| palette[3 * i as usize..][..3].to_vec())
            .collect();
        assert_eq!(decoded.data, expected);
    }

    #[test]
    fn what_is_not_re_encoded_says_why() {
        let jpeg = Texture {
            mime_type: "image/jpeg".into(),
            data: vec![0xFF, 0xD8, 0xFF],
        };
        assert_eq!(lossless_webp(&jpeg), Err(Kept::NotPng("image/jpeg".into())));
        // Malformed PNGs: no panic, the bytes stay.
        let mut png = png_of(64, 64, png::ColorType::Rgb, png::BitDepth::Eight, &blocks(3));
        for cut in [0, 8, 20, 40, png.len() / 2, png.len() - 13] {
            let kept = lossless_webp(&texture(png[..cut].to_vec()));
            assert!(matches!(kept, Err(Kept::Undecodable(_))), "cut at {cut}: {kept:?}");
        }
        let last = png.len() / 2;
        png[last] ^= 0x5a;
        assert!(lossless_webp(&texture(png)).is_err());
        let wide: Vec<u8> = blocks(3).iter().flat_map(|&b| [b, b]).collect();
        let png16 = png_of(64, 64, png::ColorType::Rgb, png::BitDepth::Sixteen, &wide);
        assert!(matches!(lossless_webp(&texture(png16)), Err(Kept::Unsupported(_))));
        // Noise: lossless WebP is no smaller than the PNG's stored bytes.
        let mut state = 0x9E37_79B9u32;
        let noise: Vec<u8> = (0..16 * 16 * 3)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                state as u8
            })
            .collect();
        let png = png_of(16, 16, png::ColorType::Rgb, png::BitDepth::Eight, &noise);
        assert!(matches!(lossless_webp(&texture(png)), Err(Kept::NotSmaller { .. })));
    }

    #[test]
    fn webp_back_to_png_has_the_same_pixels() {
        let data = blocks(3);
        let png = png_of(64, 64, png::ColorType::Rgb, png::BitDepth::Eight, &data);
        let webp = lossless_webp(&texture(png)).unwrap();
        let back = webp_to_png(&webp.data).unwrap();
        assert_eq!(decode_png(&back).unwrap().data, data);
        assert!(webp_to_png(b"RIFF\0\0\0\0WEBPVP8L").is_err());
    }
}
