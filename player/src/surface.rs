//! A pack's render layout made ready to draw (issue 15): per render vertex the position vertex
//! it shows, its linear colour times the base colour and its texture coordinate, and the
//! base-colour texture decoded once at open into texels with a linear lookup. Everything is
//! sized here, so drawing a frame allocates nothing.
//!
//! Colours are linear (glTF `COLOR_0`, `baseColorFactor`), and glTF base-colour textures are
//! sRGB-encoded (glTF 2.0 spec, section 3.9.2 "Metallic-Roughness Material"): texels are
//! decoded to linear, multiplied with the colour and the light, and the product is encoded to
//! sRGB for the framebuffer (IEC 61966-2-1 transfer function).

use surfpack_runtime::RenderView;

/// Largest texture side the player decodes (a 16384 x 16384 RGBA image is 1 GiB decoded).
pub const MAX_TEXTURE_SIDE: u32 = 8192;

/// Entries of the linear to sRGB table: 12 bits keep every 8-bit sRGB level reachable (the
/// steepest step, near black, is 1 / 12.92 per 1/255).
const ENCODE_LEVELS: usize = 4096;

/// The base-colour image, decoded.
#[derive(PartialEq)]
pub struct Texture {
    width: usize,
    height: usize,
    /// `0x00RRGGBB`, sRGB-encoded as stored, row 0 at the top (glTF `v = 0`).
    texels: Vec<u32>,
}

impl Texture {
    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// Decodes PNG bytes (any bit depth and colour type; alpha is ignored: the player draws
    /// opaque surfaces).
    pub fn decode_png(bytes: &[u8]) -> Result<Texture, String> {
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        decoder.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = decoder.read_info().map_err(|e| format!("not a readable PNG ({e})"))?;
        let (w, h) = (reader.info().width, reader.info().height);
        if w == 0 || h == 0 || w > MAX_TEXTURE_SIDE || h > MAX_TEXTURE_SIDE {
            return Err(format!("{w}x{h} pixels (at most {MAX_TEXTURE_SIDE} a side)"));
        }
        let size = reader
            .output_buffer_size()
            .ok_or_else(|| format!("{w}x{h} pixels is too large to decode"))?;
        let mut buf = vec![0u8; size];
        let info = reader
            .next_frame(&mut buf)
            .map_err(|e| format!("the PNG's pixels do not decode ({e})"))?;
        let channels = info.color_type.samples();
        let (width, height) = (info.width as usize, info.height as usize);
        let mut texels = Vec::with_capacity(width * height);
        for row in buf.chunks(info.line_size).take(height) {
            for px in row.chunks_exact(channels).take(width) {
                let (r, g, b) = if channels >= 3 {
                    (px[0], px[1], px[2])
                } else {
                    (px[0], px[0], px[0])
                };
                texels.push(crate::raster::rgb(r, g, b));
            }
        }
        if texels.len() != width * height {
            return Err(format!("the PNG holds fewer pixels than its {width}x{height}"));
        }
        Ok(Texture { width, height, texels })
    }

    /// Decodes JPEG bytes (baseline and progressive, `zune-jpeg`) to RGB.
    pub fn decode_jpeg(bytes: &[u8]) -> Result<Texture, String> {
        use zune_jpeg::zune_core::{colorspace::ColorSpace, options::DecoderOptions};
        let side = MAX_TEXTURE_SIDE as usize;
        let options = DecoderOptions::default()
            .jpeg_set_out_colorspace(ColorSpace::RGB)
            .set_max_width(side)
            .set_max_height(side);
        let mut decoder = zune_jpeg::JpegDecoder::new_with_options(std::io::Cursor::new(bytes), options);
        let pixels = decoder.decode().map_err(|e| format!("not a readable JPEG ({e:?})"))?;
        let info = decoder.info().ok_or("the JPEG has no frame header")?;
        let (width, height) = (info.width as usize, info.height as usize);
        let channels = match decoder.output_colorspace() {
            Some(c) => c.num_components(),
            None => 3,
        };
        if width == 0 || height == 0 || pixels.len() < width * height * channels || channels == 0 {
            return Err(format!("the JPEG holds fewer pixels than its {width}x{height}"));
        }
        let texels = pixels
            .chunks_exact(channels)
            .take(width * height)
            .map(|px| {
                if channels >= 3 {
                    crate::raster::rgb(px[0], px[1], px[2])
                } else {
                    crate::raster::rgb(px[0], px[0], px[0])
                }
            })
            .collect();
        Ok(Texture { width, height, texels })
    }

    /// Decodes WebP bytes (`image-webp`: lossless VP8L, as the builder writes, and lossy VP8) to
    /// RGB; alpha is ignored, as for PNG.
    pub fn decode_webp(bytes: &[u8]) -> Result<Texture, String> {
        let mut decoder = image_webp::WebPDecoder::new(std::io::Cursor::new(bytes))
            .map_err(|e| format!("not a readable WebP ({e})"))?;
        let (w, h) = decoder.dimensions();
        if w == 0 || h == 0 || w > MAX_TEXTURE_SIDE || h > MAX_TEXTURE_SIDE {
            return Err(format!("{w}x{h} pixels (at most {MAX_TEXTURE_SIDE} a side)"));
        }
        let channels = if decoder.has_alpha() { 4 } else { 3 };
        let size = decoder
            .output_buffer_size()
            .ok_or_else(|| format!("{w}x{h} pixels is too large to decode"))?;
        let mut buf = vec![0u8; size];
        decoder
            .read_image(&mut buf)
            .map_err(|e| format!("the WebP's pixels do not decode ({e})"))?;
        let texels = buf
            .chunks_exact(channels)
            .map(|px| crate::raster::rgb(px[0], px[1], px[2]))
            .collect();
        Ok(Texture {
            width: w as usize,
            height: h as usize,
            texels,
        })
    }

    /// Bilinear sample at `(u, v)` with wrap = repeat (glTF's default sampler), linear RGB.
    #[inline]
    fn sample(&self, u: f32, v: f32, to_linear: &[f32; 256]) -> [f32; 3] {
        let (x0, tx) = floor_split(u * self.width as f32 - 0.5);
        let (y0, ty) = floor_split(v * self.height as f32 - 0.5);
        // Wrap = repeat; the neighbour wraps without a second division.
        let (xa, ya) = (
            x0.rem_euclid(self.width as i64) as usize,
            y0.rem_euclid(self.height as i64) as usize,
        );
        let xb = if xa + 1 == self.width { 0 } else { xa + 1 };
        let yb = if ya + 1 == self.height { 0 } else { ya + 1 };
        let at = |x: usize, y: usize| {
            let c = self.texels[y * self.width + x];
            [
                to_linear[(c >> 16) as usize & 0xff],
                to_linear[(c >> 8) as usize & 0xff],
                to_linear[c as usize & 0xff],
            ]
        };
        let (a, b, c, d) = (at(xa, ya), at(xb, ya), at(xa, yb), at(xb, yb));
        core::array::from_fn(|i| {
            let top = a[i] + (b[i] - a[i]) * tx;
            let bottom = c[i] + (d[i] - c[i]) * tx;
            top + (bottom - top) * ty
        })
    }
}

/// `(floor(f), f - floor(f))` without `floorf` (a libm call without SSE4.1). Texture
/// coordinates are at most 1e6 (`formats::read::MAX_MAGNITUDE`) times a side of at most
/// [`MAX_TEXTURE_SIDE`], well inside `i64`; NaN gives 0.
#[inline]
fn floor_split(f: f32) -> (i64, f32) {
    let i = f as i64;
    let i = if (i as f32) > f { i - 1 } else { i };
    (i, f - i as f32)
}

/// The render layout of a pack, ready for [`crate::raster::Rasterizer::draw_surface`].
pub struct Surface {
    /// Per render vertex, the position vertex it shows.
    pub(crate) position: Vec<u32>,
    /// Render triangles, in the pack's triangle order.
    pub(crate) triangles: Vec<[u32; 3]>,
    /// Per render vertex, linear RGB times the base colour (the base colour alone without
    /// vertex colours).
    pub(crate) colors: Vec<[f32; 3]>,
    /// Per render vertex texture coordinates; empty without a (decoded) texture.
    pub(crate) uvs: Vec<[f32; 2]>,
    pub(crate) texture: Option<Texture>,
    /// sRGB level (0..=255) to linear.
    to_linear: [f32; 256],
    /// Linear `0..=1` in [`ENCODE_LEVELS`] steps to an 8-bit sRGB level.
    to_srgb: Vec<u8>,
}

/// sRGB-encoded `0..=1` to linear (IEC 61966-2-1).
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear `0..=1` to sRGB-encoded (IEC 61966-2-1).
pub fn linear_to_srgb(l: f32) -> f32 {
    if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

impl Surface {
    /// The surface `render` describes, and a line for the HUD when its texture could not be
    /// decoded (the surface is then drawn with its colours and base colour only). `None` when
    /// the layout has nothing to colour with (no colours, no texture, a white base colour):
    /// such a pack is drawn like one without a layout.
    pub fn open(render: RenderView<'_>) -> (Option<Surface>, Option<String>) {
        let base = render.base_color();
        if !render.has_colors() && render.texture().is_none() && base[..3] == [1.0; 3] {
            return (None, None);
        }
        let n = render.vertex_count();
        let position = (0..n).map(|r| render.position_of(r)).collect();
        let tint = |c: [f32; 4]| [c[0] * base[0], c[1] * base[1], c[2] * base[2]];
        let colors = match render.colors() {
            Some(colors) => colors.map(tint).collect(),
            None => vec![tint([1.0; 4]); n],
        };
        let (texture, notice) = match render.texture() {
            None => (None, None),
            Some((mime, bytes)) => {
                let decoded = match mime {
                    "image/png" => Texture::decode_png(bytes),
                    "image/jpeg" => Texture::decode_jpeg(bytes),
                    "image/webp" => Texture::decode_webp(bytes),
                    other => Err(format!(
                        "{other} is not decoded by this player (PNG, JPEG and WebP only)"
                    )),
                };
                match decoded {
                    Ok(t) => (Some(t), None),
                    Err(why) => (None, Some(format!("texture not drawn: {why}; showing the base colour"))),
                }
            }
        };
        let uvs = match render.uvs() {
            Some(uvs) if texture.is_some() => uvs.collect(),
            _ if texture.is_some() => vec![[0.0; 2]; n],
            _ => Vec::new(),
        };
        let surface = Surface {
            position,
            triangles: render.triangles().collect(),
            colors,
            uvs,
            texture,
            to_linear: core::array::from_fn(|i| srgb_to_linear(i as f32 / 255.0)),
            to_srgb: (0..ENCODE_LEVELS)
                .map(|i| (linear_to_srgb(i as f32 / (ENCODE_LEVELS - 1) as f32) * 255.0 + 0.5) as u8)
                .collect(),
        };
        (Some(surface), notice)
    }

    /// The decoded texture, if the layout has one that decoded.
    pub fn texture(&self) -> Option<&Texture> {
        self.texture.as_ref()
    }

    /// Number of render vertices.
    pub fn vertex_count(&self) -> usize {
        self.position.len()
    }

    /// The linear colour of a pixel with texture coordinate `uv` and interpolated vertex colour
    /// `color` (the texture is sampled only when there is one).
    #[inline]
    pub(crate) fn albedo(&self, color: [f32; 3], uv: [f32; 2]) -> [f32; 3] {
        match &self.texture {
            Some(t) => {
                let s = t.sample(uv[0], uv[1], &self.to_linear);
                [color[0] * s[0], color[1] * s[1], color[2] * s[2]]
            }
            None => color,
        }
    }

    /// Linear RGB to the framebuffer's sRGB `0x00RRGGBB`.
    #[inline]
    pub(crate) fn encode(&self, linear: [f32; 3]) -> crate::raster::Rgb {
        let level = |l: f32| {
            let i = (l.clamp(0.0, 1.0) * (ENCODE_LEVELS - 1) as f32 + 0.5) as usize;
            self.to_srgb[i.min(ENCODE_LEVELS - 1)]
        };
        crate::raster::rgb(level(linear[0]), level(linear[1]), level(linear[2]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_round_trips_every_level() {
        for level in 0..=255u8 {
            let l = srgb_to_linear(level as f32 / 255.0);
            assert_eq!((linear_to_srgb(l) * 255.0 + 0.5) as u8, level);
        }
    }

    #[test]
    fn floor_split_floors_negative_and_positive() {
        assert_eq!(floor_split(2.25), (2, 0.25));
        assert_eq!(floor_split(-0.25), (-1, 0.75));
        assert_eq!(floor_split(-3.0), (-3, 0.0));
        assert_eq!(floor_split(f32::NAN).0, 0);
    }

    #[test]
    fn sampling_wraps_and_blends_between_texels() {
        // 2x1: black | white. Texel centres at u = 0.25 and 0.75; u = 0 lies half way between
        // the last texel (wrapped) and the first.
        let t = Texture {
            width: 2,
            height: 1,
            texels: vec![0x000000, 0xffffff],
        };
        let lut: [f32; 256] = core::array::from_fn(|i| i as f32 / 255.0);
        assert_eq!(t.sample(0.25, 0.5, &lut), [0.0; 3]);
        assert_eq!(t.sample(0.75, 0.5, &lut), [1.0; 3]);
        assert_eq!(t.sample(1.75, 0.5, &lut), [1.0; 3], "repeat");
        assert_eq!(t.sample(-0.25, 0.5, &lut), [1.0; 3], "repeat below 0");
        assert_eq!(t.sample(0.0, 0.5, &lut), [0.5; 3]);
    }

    #[test]
    fn a_lossless_webp_decodes_to_its_exact_texels() {
        // tests/data/checker.webp: the 64 x 64 checker of `tests/surface.rs` (230, 40, 20 at the
        // top left and bottom right, 20, 200, 60 elsewhere), saved lossless by Pillow with
        // libwebp 1.6.0 at method 6 (52 bytes: a two-colour palette).
        let t = Texture::decode_webp(include_bytes!("../tests/data/checker.webp")).unwrap();
        assert_eq!((t.width(), t.height()), (64, 64));
        for y in 0..64 {
            for x in 0..64 {
                let expect = if (x < 32) == (y < 32) {
                    crate::raster::rgb(230, 40, 20)
                } else {
                    crate::raster::rgb(20, 200, 60)
                };
                assert_eq!(t.texels[y * 64 + x], expect, "texel ({x}, {y})");
            }
        }
        // With alpha (image-webp's own encoder here): RGB kept, alpha ignored as for PNG.
        let rgba: Vec<u8> = (0..16u8 * 8).flat_map(|i| [i, 255 - i, i / 2, i % 3 * 100]).collect();
        let mut bytes = Vec::new();
        image_webp::WebPEncoder::new(&mut bytes)
            .encode(&rgba, 16, 8, image_webp::ColorType::Rgba8)
            .unwrap();
        let t = Texture::decode_webp(&bytes).unwrap();
        assert_eq!((t.width(), t.height()), (16, 8));
        let expect: Vec<u32> = rgba
            .chunks_exact(4)
            .map(|p| crate::raster::rgb(p[0], p[1], p[2]))
            .collect();
        assert_eq!(t.texels, expect);
    }

    #[test]
    fn a_bad_webp_is_an_error_not_a_panic() {
        let good = include_bytes!("../tests/data/checker.webp");
        // Its VP8L chunk is 31 bytes: the last byte of the file is RIFF's padding, not needed.
        for cut in 0..good.len() - 1 {
            assert!(Texture::decode_webp(&good[..cut]).is_err(), "cut at {cut}");
        }
        assert!(Texture::decode_webp(b"RIFF\x20\0\0\0WEBPVP8L").is_err());
        // Any byte flipped: an error or some texels, never a panic.
        for i in 0..good.len() {
            let mut bad = good.to_vec();
            bad[i] ^= 0xa5;
            let _ = Texture::decode_webp(&bad);
        }
    }

    #[test]
    fn a_bad_png_is_an_error_not_a_panic() {
        assert!(Texture::decode_png(b"not a png").is_err());
        assert!(Texture::decode_png(&[]).is_err());
        assert!(Texture::decode_jpeg(b"not a jpeg").is_err());
        assert!(Texture::decode_jpeg(&[0xff, 0xd8, 0xff]).is_err());
        assert!(Texture::decode_jpeg(&[]).is_err());
    }
}
