//! Decoded texture pixels for comparing a texture across encodings, as RGBA8 (opaque where the
//! image has no alpha): PNG with the `png` crate (palettes and low bit depths expanded), WebP
//! with `image-webp` (the player's decoder).

/// `(width, height, RGBA8 pixels)` of a PNG.
pub fn png_rgba(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let channels = info.color_type.samples();
    let mut out = Vec::new();
    for row in buf.chunks(info.line_size).take(info.height as usize) {
        for px in row[..info.width as usize * channels].chunks_exact(channels) {
            out.extend_from_slice(&match channels {
                1 => [px[0], px[0], px[0], 255],
                2 => [px[0], px[0], px[0], px[1]],
                3 => [px[0], px[1], px[2], 255],
                _ => [px[0], px[1], px[2], px[3]],
            });
        }
    }
    (info.width, info.height, out)
}

/// `(width, height, RGBA8 pixels)` of a WebP.
pub fn webp_rgba(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let mut decoder = image_webp::WebPDecoder::new(std::io::Cursor::new(bytes)).unwrap();
    let (w, h) = decoder.dimensions();
    let mut buf = vec![0; decoder.output_buffer_size().unwrap()];
    decoder.read_image(&mut buf).unwrap();
    let out = if decoder.has_alpha() {
        buf
    } else {
        buf.chunks_exact(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect()
    };
    (w, h, out)
}

/// The Khronos Fox's texture as the file stores it (`tests/data/Fox.glb`: a 1024 x 1024 PNG).
pub fn fox_texture() -> surfpack_offline::character::Texture {
    let fox = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/Fox.glb");
    let options = surfpack_offline::import::gltf::GltfOptions {
        animation: Some("Walk".into()),
        ..Default::default()
    };
    let source = surfpack_offline::import::gltf::load(&fox, &options).unwrap();
    source.render.unwrap().texture.expect("the Fox has a texture")
}
