//! The player draws a pack's render layout (issue 15): vertex colours split at a seam stay
//! apart, a checker texture shows both its colours where its cells project (perspective-
//! correct, repeating; PNG, JPEG and lossless WebP), a texture that does not decode falls back
//! to the base colour with a notice, and the Fox's texture (stored as WebP, decoding to the
//! source PNG's texels) shows its white and dark brown where the plain albedo has none.

use glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};
use glam::{Mat4, Vec3, Vec4};
use surfpack_formats::{write, PackContents, RenderLayout, Texture, Topology};
use surfpack_player::headless::{self, Control, HeadlessOptions};
use surfpack_player::raster::{rgb, Rasterizer, Rgb, Shading};
use surfpack_player::script::Script;
use surfpack_player::surface::Surface;
use surfpack_player::App;
use surfpack_runtime::{vertex_normals, Pack};

/// Aligned pack bytes of a static mesh (two identical frames) with `render` as its layout.
fn pack_with_layout(positions: &[[f32; 3]], triangles: &[[u32; 3]], render: RenderLayout) -> Vec<u8> {
    let frames = [positions, positions];
    let clip = write::quantize_clip("still", 30.0, true, positions.len(), &frames, None)
        .unwrap()
        .clip;
    let pack = PackContents {
        name: "layout".into(),
        topology: Topology {
            vertex_count: positions.len() as u32,
            triangles: triangles.to_vec(),
            render: Some(render),
        },
        clips: vec![clip],
        ..PackContents::default()
    };
    write::aligned_copy(&write::encode_pack(&pack)).to_vec()
}

/// Looking down -Z from z = 3 with a 90 degree field of view.
fn front_camera() -> Mat4 {
    perspective(core::f32::consts::FRAC_PI_2, 1.0, 0.1, 100.0)
        * look_at_mat4(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y)
}

/// Full ambient: every pixel is its surface colour, unlit.
fn unlit() -> Shading {
    Shading {
        ambient: 1.0,
        ..Shading::default()
    }
}

/// Draws the pack's surface with `camera` into a `size` x `size` image on black.
fn draw(pack: &Pack<'_>, positions: &[[f32; 3]], camera: &Mat4, size: usize) -> Rasterizer {
    let (surface, notice) = Surface::open(pack.render().unwrap());
    assert_eq!(notice, None);
    let surface = surface.expect("the layout has something to colour with");
    let triangles: Vec<[u32; 3]> = pack.triangles().collect();
    let mut normals = vec![[0.0; 3]; positions.len()];
    vertex_normals(positions, triangles.iter().copied(), &mut normals);
    let mut image = Rasterizer::new(size, size);
    image.clear_to(0);
    image.draw_surface(
        camera,
        &Mat4::IDENTITY,
        positions,
        &normals,
        &triangles,
        &surface,
        &unlit(),
        false,
    );
    image
}

/// The pixel `p` (world space) projects to.
fn pixel_of(camera: &Mat4, p: Vec3, size: usize) -> (usize, usize) {
    let c = *camera * Vec4::new(p.x, p.y, p.z, 1.0);
    let (x, y) = (c.x / c.w, c.y / c.w);
    (
        ((x * 0.5 + 0.5) * size as f32) as usize,
        ((0.5 - y * 0.5) * size as f32) as usize,
    )
}

#[test]
fn vertex_colours_split_at_a_seam_stay_apart() {
    // Two unit quads side by side sharing the edge x = 0 (welded: 6 positions), the left one's
    // render vertices red, the right one's blue (8 render vertices: the shared edge is split).
    let positions = [
        [-1.0, -1.0, 0.0],
        [0.0, -1.0, 0.0],
        [1.0, -1.0, 0.0],
        [-1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
    ];
    let triangles = [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]];
    let (red, blue) = ([1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]);
    let render = RenderLayout {
        // Render 0..4: left quad (0, 1, 4, 3); 4..8: right quad (1, 2, 5, 4).
        position: vec![0, 1, 4, 3, 1, 2, 5, 4],
        triangles: vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]],
        uvs: None,
        colors: Some(vec![red, red, red, red, blue, blue, blue, blue]),
        base_color: [1.0; 4],
        texture: None,
    };
    let bytes = pack_with_layout(&positions, &triangles, render);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let size = 120;
    let image = draw(&pack, &positions, &front_camera(), size);
    let count = |c: Rgb| image.pixels().iter().filter(|&&p| p == c).count();
    let (reds, blues, covered) = (count(rgb(255, 0, 0)), count(rgb(0, 0, 255)), image.count_pixels_not(0));
    println!("seam quads: {reds} red, {blues} blue of {covered} covered pixels");
    // Each quad is 1 x 2 units of the 6-unit-wide view: 20 x 40 pixels.
    assert!(reds.abs_diff(800) < 40 && blues.abs_diff(800) < 40, "{reds} {blues}");
    assert_eq!(reds + blues, covered, "no colour bleeds across the seam");
    let (lx, ly) = pixel_of(&front_camera(), Vec3::new(-0.5, 0.0, 0.0), size);
    let (rx, ry) = pixel_of(&front_camera(), Vec3::new(0.5, 0.0, 0.0), size);
    assert_eq!(image.pixels()[ly * size + lx], rgb(255, 0, 0));
    assert_eq!(image.pixels()[ry * size + rx], rgb(0, 0, 255));

    // The base colour multiplies the vertex colours: half of red is linear 0.5, sRGB 188.
    let render = RenderLayout {
        base_color: [0.5, 1.0, 1.0, 1.0],
        ..pack_render(&pack)
    };
    let bytes = pack_with_layout(&positions, &triangles, render);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let image = draw(&pack, &positions, &front_camera(), size);
    assert_eq!(image.pixels()[ly * size + lx], rgb(188, 0, 0));
    assert_eq!(image.pixels()[ry * size + rx], rgb(0, 0, 255));
}

/// The layout of `pack` back as an owned value.
fn pack_render(pack: &Pack<'_>) -> RenderLayout {
    let r = pack.render().unwrap();
    RenderLayout {
        position: (0..r.vertex_count()).map(|i| r.position_of(i)).collect(),
        triangles: r.triangles().collect(),
        uvs: r.uvs().map(|u| u.collect()),
        colors: r.colors().map(|c| c.collect()),
        base_color: r.base_color(),
        texture: r.texture().map(|(mime, data)| Texture {
            mime_type: mime.into(),
            data: data.to_vec(),
        }),
    }
}

const CHECKER_A: [u8; 3] = [230, 40, 20];
const CHECKER_B: [u8; 3] = [20, 200, 60];

/// A 64 x 64 PNG of 2 x 2 cells of 32 pixels: A at the top left and bottom right.
fn checker_png() -> Vec<u8> {
    let mut data = Vec::new();
    for y in 0..64 {
        for x in 0..64 {
            let cell = if (x < 32) == (y < 32) { CHECKER_A } else { CHECKER_B };
            data.extend_from_slice(&cell);
        }
    }
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, 64, 64);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.write_header().unwrap().write_image_data(&data).unwrap();
    out
}

/// A floor quad 4 x 4 units at y = 0 with texture coordinates 0..2 (the texture repeats twice
/// each way: 4 x 4 cells of one unit each) and a texture of `data`.
fn floor_pack(mime: &str, data: Vec<u8>, base_color: [f32; 4]) -> (Vec<u8>, [[f32; 3]; 4]) {
    let positions = [[-2.0, 0.0, 2.0], [2.0, 0.0, 2.0], [2.0, 0.0, -2.0], [-2.0, 0.0, -2.0]];
    let triangles = [[0, 1, 2], [0, 2, 3]];
    // glTF's v = 0 is the image's top row: the far edge (z = -2) shows the top.
    let uvs = vec![[0.0, 2.0], [2.0, 2.0], [2.0, 0.0], [0.0, 0.0]];
    let render = RenderLayout {
        position: vec![0, 1, 2, 3],
        triangles: triangles.to_vec(),
        uvs: Some(uvs),
        colors: None,
        base_color,
        texture: Some(Texture {
            mime_type: mime.into(),
            data,
        }),
    };
    (pack_with_layout(&positions, &triangles, render), positions)
}

/// The texture colour at world point (x, 0, z) of the floor quad: which cell, A or B.
fn checker_at(x: f32, z: f32) -> [u8; 3] {
    // u = (x + 2) / 2, v = (z + 2) / 2; one texture period per 2 units, A where both halves agree.
    let (cu, cv) = (((x + 2.0) / 1.0).floor() as i32, ((z + 2.0) / 1.0).floor() as i32);
    if (cu % 2 == 0) == (cv % 2 == 0) {
        CHECKER_A
    } else {
        CHECKER_B
    }
}

#[test]
fn a_checker_texture_shows_its_cells_where_they_project() {
    checker_cells_where_they_project("image/png", checker_png(), 1);
}

#[test]
fn a_jpeg_checker_texture_shows_its_cells_too() {
    // tests/data/checker.jpg: the same 64 x 64 checker as `checker_png`, saved by Pillow at
    // quality 95 without chroma subsampling (806 bytes); JPEG is lossy, so a few levels off.
    let jpeg = std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/checker.jpg")).unwrap();
    checker_cells_where_they_project("image/jpeg", jpeg, 8);
}

#[test]
fn a_lossless_webp_checker_texture_shows_its_cells_exactly() {
    // tests/data/checker.webp: the same 64 x 64 checker, saved lossless by Pillow (libwebp 1.6.0,
    // method 6): the same tolerance as the PNG.
    let webp = std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/checker.webp")).unwrap();
    checker_cells_where_they_project("image/webp", webp, 1);
}

/// Draws the floor quad with a checker texture (`CHECKER_A`/`CHECKER_B` cells, as encoded in
/// `data`) and checks each of its 16 cells' centres shows its colour within `tolerance` levels.
fn checker_cells_where_they_project(mime: &str, data: Vec<u8>, tolerance: u8) {
    let (bytes, positions) = floor_pack(mime, data, [1.0; 4]);
    let pack = Pack::from_bytes(&bytes).unwrap();
    // A low, oblique view: the far cells are much smaller on screen than the near ones, so
    // affine (not perspective-correct) interpolation would put their centres elsewhere.
    let size = 200;
    let camera =
        perspective(1.2, 1.0, 0.1, 100.0) * look_at_mat4(Vec3::new(0.0, 1.5, 4.5), Vec3::new(0.0, 0.0, -0.5), Vec3::Y);
    let image = draw(&pack, &positions, &camera, size);
    let (mut checked, mut seen_a, mut seen_b) = (0, 0, 0);
    for cz in 0..4 {
        for cx in 0..4 {
            let (x, z) = (-1.5 + cx as f32, -1.5 + cz as f32);
            let (px, py) = pixel_of(&camera, Vec3::new(x, 0.0, z), size);
            assert!(px < size && py < size, "cell ({cx}, {cz}) in view: ({px}, {py})");
            let expect = checker_at(x, z);
            let got = image.pixels()[py * size + px];
            let got = [(got >> 16) as u8, (got >> 8) as u8, got as u8];
            let close = got.iter().zip(expect).all(|(&g, e)| g.abs_diff(e) <= tolerance);
            assert!(
                close,
                "cell ({cx}, {cz}) at pixel ({px}, {py}): {got:?}, expected {expect:?}"
            );
            checked += 1;
            seen_a += (expect == CHECKER_A) as usize;
            seen_b += (expect == CHECKER_B) as usize;
        }
    }
    assert_eq!((checked, seen_a, seen_b), (16, 8, 8));
}

#[test]
fn a_texture_that_does_not_decode_falls_back_to_the_base_colour_with_a_notice() {
    let (bytes, _) = floor_pack("image/png", b"\x89PNG but not really".to_vec(), [0.0, 0.0, 1.0, 1.0]);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let (surface, notice) = Surface::open(pack.render().unwrap());
    let notice = notice.expect("a notice");
    assert!(notice.contains("texture") && notice.contains("base colour"), "{notice}");
    assert!(surface.unwrap().texture().is_none());
    let mut app = App::new(pack).unwrap();
    assert_eq!(app.notice(), Some(notice.as_str()), "the HUD shows it");
    let mut image = Rasterizer::new(160, 120);
    app.render(&mut image);
    // Blue base colour, lit: no red or green in any floor pixel; the sky and ground have both.
    let blue = image
        .pixels()
        .iter()
        .filter(|&&c| (c >> 16) & 0xff == 0 && (c >> 8) & 0xff == 0 && c & 0xff > 0)
        .count();
    assert!(blue > 500, "{blue} blue pixels");

    // A truncated JPEG: the same fallback.
    let (bytes, _) = floor_pack("image/jpeg", vec![0xff, 0xd8, 0xff], [0.0, 0.0, 1.0, 1.0]);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let (surface, notice) = Surface::open(pack.render().unwrap());
    assert!(notice.unwrap().contains("JPEG"));
    assert!(surface.unwrap().texture().is_none());
}

#[test]
fn the_fox_shows_its_texture() {
    let dir = std::env::temp_dir().join(format!("surfpack-player-surface-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fox = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/Fox.glb");
    let out = dir.join("fox.pack");
    let manifest = surfpack_offline::build::manifest::Manifest::for_source(&fox).unwrap();
    surfpack_offline::build::pipeline::build_manifest(&manifest, &out, &surfpack_offline::progress::Silent).unwrap();
    let bytes = write::aligned_copy(&std::fs::read(&out).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
    let pack = Pack::from_bytes(&bytes).unwrap();
    // The builder stores the Fox's PNG as a smaller lossless WebP: the player decodes it to the
    // texels of the source's PNG.
    let (mime, data) = pack.render().unwrap().texture().unwrap();
    assert_eq!(mime, "image/webp");
    let source = surfpack_offline::import::gltf::load(
        &fox,
        &surfpack_offline::import::gltf::GltfOptions {
            animation: Some("Walk".into()),
            ..Default::default()
        },
    )
    .unwrap();
    let png = source.render.unwrap().texture.unwrap();
    assert_eq!(png.mime_type, "image/png");
    assert!(data.len() < png.data.len());
    let from_png = surfpack_player::surface::Texture::decode_png(&png.data).unwrap();
    let from_webp = surfpack_player::surface::Texture::decode_webp(data).unwrap();
    assert!(from_webp == from_png, "the WebP's texels are the PNG's");
    let mut app = App::new(pack).unwrap();
    let texture = app.surface().and_then(|s| s.texture()).expect("the Fox's WebP decodes");
    assert_eq!((texture.width(), texture.height()), (1024, 1024));
    app.view.ground = false;
    app.shading.ambient = 1.0;
    let mut image = Rasterizer::new(320, 240);
    app.render(&mut image);
    // The texture's white (chest, tail tip) and dark brown (legs) show up; the plain albedo
    // (0.93, 0.72, 0.52), fully lit, has neither.
    let class = |f: &dyn Fn(u32, u32, u32) -> bool| {
        image
            .pixels()
            .iter()
            .filter(|&&c| f((c >> 16) & 0xff, (c >> 8) & 0xff, c & 0xff))
            .count()
    };
    let white = class(&|r, g, b| r > 240 && g > 240 && b > 240);
    let dark = class(&|r, g, b| r < 110 && r > g + 20 && g > b);
    let orange = class(&|r, g, b| r > 200 && g > 80 && g < 170 && b < 60);
    println!("Fox at 320x240: {white} white, {dark} dark brown, {orange} orange pixels");
    assert!(white > 30 && dark > 30 && orange > 300, "{white} {dark} {orange}");
}

#[test]
fn headless_frames_of_a_textured_pack_are_identical_on_every_run() {
    let mesh = surfpack_player::shapes::uv_sphere(0.6, 16, 32);
    let texture = surfpack_player::shapes::checker_png(64, 8);
    let bytes = write::aligned_copy(&surfpack_player::shapes::colored_pack("c", &mesh, 24, Some(texture)));
    let dir = std::env::temp_dir().join(format!("surfpack-player-surface-runs-{}", std::process::id()));
    let run = |name: &str, antialias: usize| {
        let mut app = App::new(Pack::from_bytes(&bytes).unwrap()).unwrap();
        let options = HeadlessOptions {
            frames: 8,
            out_dir: dir.join(name),
            width: 160,
            height: 120,
            fps: 30.0,
            antialias,
            script_mode: Default::default(),
        };
        let report = headless::render(&mut app, &options, Control::Script(&Script::default()), None).unwrap();
        let mut files: Vec<Vec<u8>> = report.frames.iter().map(|p| std::fs::read(p).unwrap()).collect();
        files.push(std::fs::read(&report.contact_sheet).unwrap());
        files
    };
    for antialias in [1, 2] {
        let (a, b) = (run("a", antialias), run("b", antialias));
        assert_eq!(a.len(), 9);
        assert!(a == b, "two runs differ (aa {antialias})");
        assert_ne!(a[1], a[5], "the sphere moves");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
