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
