//! Texture coordinates with no texture to sample are dropped from the pack, as gltfpack drops
//! unused attributes, unless `[character] keep_uvs = true`.

use surfpack_offline::build::build_manifest;
use surfpack_offline::build::manifest::Manifest;
use surfpack_offline::progress::Silent;
use surfpack_runtime::MappedPack;

/// Two frames of a textured quad (UVs, no material) as OBJ files in `dir/frames`.
fn write_quad(dir: &std::path::Path) {
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    for f in 0..2 {
        let z = 0.1 * f as f32;
        let obj = format!(
            "v 0 0 0\nv 1 0 {z}\nv 1 1 0\nv 0 1 {z}\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n"
        );
        std::fs::write(frames.join(format!("quad_{f:03}.obj")), obj).unwrap();
    }
}

fn build(dir: &std::path::Path, extra: &str) -> bool {
    let text =
        format!("[character]\nname = \"quad\"\n{extra}\n[[clip]]\nname = \"wave\"\nsource = {{ obj = \"frames\" }}\n");
    let out = dir.join("quad.pack");
    build_manifest(&Manifest::parse(&text, dir).unwrap(), &out, &Silent).unwrap();
    let mapped = MappedPack::open(&out).unwrap();
    let render = mapped.pack().render().expect("the OBJ source has a render layout");
    render.has_uvs()
}

#[test]
fn uvs_without_a_texture_are_dropped_unless_kept() {
    let dir = tempfile::tempdir().unwrap();
    write_quad(dir.path());
    assert!(!build(dir.path(), ""), "no texture: the UVs are dropped by default");
    assert!(build(dir.path(), "keep_uvs = true"), "keep_uvs = true keeps them");
}

/// The Fox's texture coordinates as the pack gives them back, built with `extra` in
/// `[character]`, and the source's (per render vertex of the source: the pack merges repeated
/// render vertices, so each source corner is matched through the triangles).
fn fox_uvs(extra: &str) -> (Vec<[f32; 2]>, Vec<[f32; 2]>, u8) {
    let dir = tempfile::tempdir().unwrap();
    let fox = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/Fox.glb");
    let text = format!(
        "[character]\nname = \"fox\"\n{extra}\n[[clip]]\nname = \"walk\"\nsource = {{ gltf = \"{fox}\", animation = \"Walk\" }}\nfps = 30\n"
    );
    let out = dir.path().join("fox.pack");
    build_manifest(&Manifest::parse(&text, dir.path()).unwrap(), &out, &Silent).unwrap();
    let mapped = MappedPack::open(&out).unwrap();
    let pack = mapped.pack();
    let render = pack.render().unwrap();
    let uvs: Vec<[f32; 2]> = render.uvs().unwrap().collect();
    let kind = pack
        .archive()
        .topology
        .render
        .as_ref()
        .unwrap()
        .uvs
        .as_ref()
        .unwrap()
        .kind;
    // Per corner, in the pack's triangle order.
    let corners: Vec<[f32; 2]> = render.triangles().flatten().map(|r| uvs[r as usize]).collect();
    let source = surfpack_offline::import::gltf::load(std::path::Path::new(fox), &Default::default()).unwrap();
    let layout = source.render.unwrap();
    let source_uvs = layout.uvs.unwrap();
    let mut source_corners: Vec<[f32; 2]> = layout
        .triangles
        .iter()
        .flatten()
        .map(|&r| source_uvs[r as usize])
        .collect();
    // The pack reorders triangles: compare the corners as sorted sets.
    let mut packed = corners;
    let key = |u: &[f32; 2]| (u[0].to_bits(), u[1].to_bits());
    packed.sort_by_key(key);
    source_corners.sort_by_key(key);
    (packed, source_corners, kind)
}

#[test]
fn texture_coordinates_move_at_most_a_sixteenth_of_a_texel_and_code_as_a_grid() {
    use surfpack_formats::compact::uvs::{GRID, PALETTE};
    // The Fox's texture is 1024 x 1024: the default grid is 2^-13, each coordinate moves at
    // most 2^-14 (a sixteenth of a texel).
    let (packed, source, kind) = fox_uvs("");
    assert_eq!(kind, GRID);
    assert_eq!(packed.len(), source.len());
    assert!(
        packed.iter().flatten().all(|c| (c * 8192.0).fract() == 0.0),
        "on the grid"
    );
    // Every source corner has a packed one within half a step on each axis, and every packed
    // corner a source one.
    let apart = |p: &[f32; 2], s: &[f32; 2]| (p[0] - s[0]).abs().max((p[1] - s[1]).abs());
    let nearest = |u: &[f32; 2], among: &[[f32; 2]]| among.iter().map(|v| apart(u, v)).fold(f32::INFINITY, f32::min);
    let worst = source.iter().map(|s| nearest(s, &packed)).fold(0.0f32, f32::max);
    let worst_back = packed.iter().map(|p| nearest(p, &source)).fold(0.0f32, f32::max);
    assert!(
        worst.max(worst_back) <= 0.5 / 8192.0 + 1e-7,
        "moved {worst} / {worst_back}"
    );
    assert!(worst > 0.0, "the source's coordinates are off the grid");
    // uv_step = 0 keeps them exactly (a palette).
    let (exact, source, kind) = fox_uvs("uv_step = 0");
    assert_eq!(kind, PALETTE);
    assert_eq!(exact, source);
}

#[test]
fn a_uv_step_out_of_range_is_refused_naming_it() {
    let text = "[character]\nname = \"quad\"\nuv_step = 2\n[[clip]]\nsource = { obj = \"frames\" }\n";
    let err = Manifest::parse(text, std::path::Path::new(".")).unwrap_err();
    assert!(
        err.to_string()
            .contains("uv_step = 2 must be a number of texels in [0, 1]"),
        "{err}"
    );
}
