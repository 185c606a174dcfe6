//! Assets in and out: a pack's clip exported to glTF (`.glb`), OBJ and PC2 gives the source's
//! texture coordinates and colours back per corner, and its frames within the quantization
//! error. The `.glb` is read back with an independent reader (the `gltf` crate) and checked
//! against the Khronos validator's rules that can be checked here.

use crate::common;

use common::glb_rules::check_validator_rules;
use std::path::Path;
use surfpack_formats::write::aligned_copy;
use surfpack_offline::character::{Character, Sequence};
use surfpack_offline::encode::encode_character;
use surfpack_offline::export::{glb, obj, pc2, DecodedClip, VertexLayout};
use surfpack_offline::import::{self, gltf::GltfOptions};
use surfpack_runtime::Pack;

/// What an independent reader sees in a `.glb`.
struct GlbRead {
    /// Per morph target (one per frame): base + deltas, per file vertex.
    frames: Vec<Vec<[f32; 3]>>,
    uvs: Option<Vec<[f32; 2]>>,
    colors: Option<Vec<[f32; 4]>>,
    indices: Vec<u32>,
    image: Option<Vec<u8>>,
    /// Animation key times and the weights at each key.
    times: Vec<f32>,
    weights: Vec<Vec<f32>>,
}

fn read_glb(bytes: &[u8]) -> GlbRead {
    let gltf = gltf::Gltf::from_slice(bytes).expect("the gltf crate reads and validates the file");
    let blob = gltf.blob.clone().expect("a BIN chunk");
    let get = |_: gltf::Buffer| Some(blob.as_slice());
    let mesh = gltf.meshes().next().unwrap();
    let prim = mesh.primitives().next().unwrap();
    let reader = prim.reader(get);
    let base: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let mut frames = Vec::new();
    for (positions, _, _) in reader.read_morph_targets() {
        let d: Vec<[f32; 3]> = positions.unwrap().collect();
        frames.push(
            base.iter()
                .zip(&d)
                .map(|(b, d)| [b[0] + d[0], b[1] + d[1], b[2] + d[2]])
                .collect(),
        );
    }
    if frames.is_empty() {
        frames.push(base);
    }
    let image = gltf.images().next().map(|img| match img.source() {
        gltf::image::Source::View { view, .. } => blob[view.offset()..view.offset() + view.length()].to_vec(),
        _ => panic!("the image is in the buffer"),
    });
    let (mut times, mut weights) = (Vec::new(), Vec::new());
    if let Some(anim) = gltf.animations().next() {
        for ch in anim.channels() {
            if ch.target().property() != gltf::animation::Property::MorphTargetWeights {
                continue;
            }
            let r = ch.reader(get);
            times = r.read_inputs().unwrap().collect();
            let Some(gltf::animation::util::ReadOutputs::MorphTargetWeights(w)) = r.read_outputs() else {
                panic!("weights output")
            };
            let flat: Vec<f32> = w.into_f32().collect();
            weights = flat.chunks(frames.len()).map(|c| c.to_vec()).collect();
        }
    }
    GlbRead {
        frames,
        uvs: reader.read_tex_coords(0).map(|t| t.into_f32().collect()),
        colors: reader.read_colors(0).map(|c| c.into_rgba_f32().collect()),
        indices: reader.read_indices().unwrap().into_u32().collect(),
        image,
        times,
        weights,
    }
}

fn pack_bytes(character: &Character) -> (Vec<u8>, f32) {
    let (bytes, report) = encode_character(character).unwrap();
    (aligned_copy(&bytes).to_vec(), report.max_quantization_error)
}

/// Largest coordinate difference between two frames.
fn max_diff(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f32::max)
}

/// Per-corner texture coordinates of a mesh (render triangles resolved).
fn corner_uvs(triangles: &[[u32; 3]], uvs: &[[f32; 2]]) -> Vec<[f32; 2]> {
    triangles.iter().flatten().map(|&r| uvs[r as usize]).collect()
}

/// The `vt` of every face corner of OBJ text, as written (fan triangulated like the importer).
fn raw_corner_vts(text: &str) -> Vec<[f32; 2]> {
    let mut vt = Vec::new();
    let mut corners = Vec::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first() {
            Some(&"vt") => vt.push([w[1].parse().unwrap(), w[2].parse().unwrap()]),
            Some(&"f") => {
                let t: Vec<[f32; 2]> = w[1..]
                    .iter()
                    .map(|c| vt[c.split('/').nth(1).unwrap().parse::<usize>().unwrap() - 1])
                    .collect();
                for k in 1..t.len() - 1 {
                    corners.extend([t[0], t[k], t[k + 1]]);
                }
            }
            _ => {}
        }
    }
    corners
}

/// OBJ's `v` is flipped on the way in and out (`1 - (1 - v)`), which rounds below 0.5 by at
/// most half an f32 step at 1.0.
const FLIP_ROUNDING: f32 = f32::EPSILON / 2.0;

/// A unit cube with one UV island per face (24 corners' worth of seams) and colours per
/// position, moving over 4 frames, as OBJ text per frame.
fn seam_cube_objs(dir: &Path) {
    let corners = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ];
    let faces = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [1, 2, 6, 5],
        [0, 4, 7, 3],
    ];
    for f in 0..4 {
        let mut s = String::new();
        for (i, c) in corners.iter().enumerate() {
            let w = 0.1 * f as f32 * c[1];
            let color = [i as f32 / 7.0, 1.0 - i as f32 / 7.0, 0.3];
            s += &format!(
                "v {} {} {} {} {} {}\n",
                c[0] + w,
                c[1],
                c[2] - w,
                color[0],
                color[1],
                color[2]
            );
        }
        // Each face its own quarter-ish island: 6 faces x 4 corners = 24 texture coordinates.
        for (k, _) in faces.iter().enumerate() {
            let (u0, v0) = ((k % 3) as f32 / 3.0, (k / 3) as f32 / 2.0);
            for (du, dv) in [(0.0, 0.0), (0.3, 0.0), (0.3, 0.45), (0.0, 0.45)] {
                s += &format!("vt {} {}\n", u0 + du + 0.01, v0 + dv + 0.02);
            }
        }
        for (k, face) in faces.iter().enumerate() {
            s += "f";
            for (j, v) in face.iter().enumerate() {
                s += &format!(" {}/{}", v + 1, 4 * k + j + 1);
            }
            s += "\n";
        }
        std::fs::write(dir.join(format!("cube_{f:02}.obj")), s).unwrap();
    }
}

#[test]
fn an_obj_sequence_with_uv_seams_and_colours_comes_back_per_corner_in_obj_and_glb() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    std::fs::create_dir(&src).unwrap();
    seam_cube_objs(&src);
    let mut source = import::obj::load_sequence(&src, "bend", 24.0, false).unwrap();
    assert_eq!(source.vertex_count, 8);
    let source_render = source.render.clone().expect("the OBJ has vt and colours");
    assert_eq!(
        source_render.position.len(),
        24,
        "one render vertex per (v, vt) corner pair"
    );
    let tolerance = import::weld::default_tolerance(&source);
    import::weld::weld(&mut source, tolerance);
    let (bytes, quant) = pack_bytes(&source);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let decoded = DecodedClip::decode(&pack, 0, 0..4).unwrap();
    let clip = decoded.as_export();
    let source_uvs = corner_uvs(&source_render.triangles, source_render.uvs.as_ref().unwrap());
    let raw_source_vts = raw_corner_vts(&std::fs::read_to_string(src.join("cube_00.obj")).unwrap());
    let source_colors: Vec<[f32; 4]> = source_render
        .triangles
        .iter()
        .flatten()
        .map(|&r| source_render.colors.as_ref().unwrap()[r as usize])
        .collect();
    // Source corner positions per frame.
    let source_frame = |f: usize| -> Vec<[f32; 3]> {
        let text = std::fs::read_to_string(src.join(format!("cube_{f:02}.obj"))).unwrap();
        import::obj::parse(&text).unwrap().positions
    };

    // OBJ: colours force the render layout (OBJ keeps colours per `v`).
    let layout = obj::layout_for(&clip, false);
    assert_eq!(layout, VertexLayout::Render);
    let out = dir.path().join("obj");
    let files = obj::write_clip(&clip, layout, 0..4, &out, &|f| format!("bend_{f:04}.obj")).unwrap();
    for (f, file) in files.iter().enumerate() {
        let text = std::fs::read_to_string(file).unwrap();
        assert_eq!(text.lines().filter(|l| l.starts_with("vn ")).count(), 24, "normals");
        let back = import::obj::parse(&text).unwrap();
        let render = back.render.unwrap();
        let uvs = raw_corner_vts(&text);
        assert_eq!(uvs.len(), raw_source_vts.len());
        for (c, (a, b)) in uvs.iter().zip(&raw_source_vts).enumerate() {
            for k in 0..2 {
                assert!(
                    (a[k] - b[k]).abs() <= FLIP_ROUNDING,
                    "frame {f} corner {c}: {a:?} vs {b:?}"
                );
            }
        }
        let colors: Vec<[f32; 4]> = render
            .triangles
            .iter()
            .flatten()
            .map(|&r| render.colors.as_ref().unwrap()[r as usize])
            .collect();
        assert_eq!(colors, source_colors, "frame {f}: colours per corner");
        // Positions per corner within the quantization error.
        let src_pos = source_frame(f);
        let corner_pos = |tris: &[[u32; 3]], pos: &[[f32; 3]]| -> Vec<[f32; 3]> {
            tris.iter().flatten().map(|&v| pos[v as usize]).collect()
        };
        let err = max_diff(
            &corner_pos(&back.triangles, &back.positions),
            &corner_pos(
                &import::obj::parse(&std::fs::read_to_string(src.join(format!("cube_{f:02}.obj"))).unwrap())
                    .unwrap()
                    .triangles,
                &src_pos,
            ),
        );
        assert!(err <= quant + 1e-6, "frame {f}: {err} > {quant}");
    }

    // Without colours the OBJ keeps one `v` per pack vertex and UVs per corner.
    let mut plain = decoded.clone();
    plain.render.colors = None;
    let text = obj::clip_obj_text(&plain.as_export(), 2, VertexLayout::Welded);
    let back = import::obj::parse(&text).unwrap();
    assert_eq!(back.positions.len(), 8, "seams stay closed");
    for (a, b) in raw_corner_vts(&text).iter().zip(&raw_source_vts) {
        assert!(a[0] == b[0] && (a[1] - b[1]).abs() <= FLIP_ROUNDING, "{a:?} vs {b:?}");
    }

    // glTF: the pack's convention (v down), per corner, and colours exactly.
    let glb_bytes = glb::glb_bytes(&clip).unwrap();
    check_validator_rules(&glb_bytes);
    let read = read_glb(&glb_bytes);
    let uvs: Vec<[f32; 2]> = read
        .indices
        .iter()
        .map(|&i| read.uvs.as_ref().unwrap()[i as usize])
        .collect();
    assert_eq!(uvs, source_uvs, "the pack's UVs per corner, exactly");
    for (a, b) in uvs.iter().zip(&raw_source_vts) {
        assert!(
            a[0] == b[0] && (1.0 - a[1] - b[1]).abs() <= FLIP_ROUNDING,
            "{a:?} is {b:?} with v flipped"
        );
    }
    let colors: Vec<[f32; 4]> = read
        .indices
        .iter()
        .map(|&i| read.colors.as_ref().unwrap()[i as usize])
        .collect();
    assert_eq!(colors, source_colors);
    assert_eq!(read.frames.len(), 4);
    for f in 0..4 {
        let corner: Vec<[f32; 3]> = read.indices.iter().map(|&i| read.frames[f][i as usize]).collect();
        let want: Vec<[f32; 3]> = source_render
            .triangles
            .iter()
            .flatten()
            .map(|&r| source_frame(f)[source_render.position[r as usize] as usize])
            .collect();
        let err = max_diff(&corner, &want);
        assert!(err <= quant + 1e-6, "glb frame {f}: {err} > {quant}");
    }
    // The weights animation steps through the frames: weight 1 on frame k at key k.
    assert_eq!(read.times.len(), 4);
    for (k, w) in read.weights.iter().enumerate() {
        assert!((read.times[k] - k as f32 / 24.0).abs() < 1e-6);
        for (t, &x) in w.iter().enumerate() {
            assert_eq!(x, if t == k { 1.0 } else { 0.0 });
        }
    }

    // PC2: the points of the OBJ layout, frame after frame.
    let pc2_bytes = pc2::pc2_bytes(&clip, layout, 0..4).unwrap();
    let (start, rate, frames) = pc2::read_pc2(&pc2_bytes).unwrap();
    assert_eq!((start, rate, frames.len()), (0.0, 1.0, 4));
    let obj_positions = import::obj::parse(&std::fs::read_to_string(&files[3]).unwrap())
        .unwrap()
        .positions;
    assert_eq!(frames[3], obj_positions, "the cache's points are the OBJ's vertices");
    assert!(pc2::read_pc2(&pc2_bytes[..40])
        .unwrap_err()
        .to_string()
        .contains("bytes"));
}

#[test]
fn a_looping_clip_with_root_motion_keys_back_to_frame_0_and_moves_the_node() {
    let mut c =
        surfpack_offline::fixtures::limb::limb_character(&surfpack_offline::fixtures::limb::LimbSpec::default());
    let seq: &mut Sequence = &mut c.sequences[0];
    seq.looping = true;
    let n = seq.frames.len();
    seq.root_motion = Some(
        (0..n)
            .map(|f| surfpack_offline::character::RootKey {
                translation: [0.1 * f as f32, 0.0, 0.0],
                yaw: 0.05 * f as f32,
            })
            .collect(),
    );
    let (bytes, _) = pack_bytes(&c);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let decoded = DecodedClip::decode(&pack, 0, 0..n).unwrap();
    let glb_bytes = glb::glb_bytes(&decoded.as_export()).unwrap();
    check_validator_rules(&glb_bytes);
    let read = read_glb(&glb_bytes);
    assert_eq!(read.times.len(), n + 1, "one more key closes the loop");
    assert_eq!(read.weights[n][0], 1.0, "the loop key is frame 0");
    let gltf = gltf::Gltf::from_slice(&glb_bytes).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let anim = gltf.animations().next().unwrap();
    let mut paths = Vec::new();
    for ch in anim.channels() {
        paths.push(format!("{:?}", ch.target().property()));
        if let Some(gltf::animation::util::ReadOutputs::Rotations(r)) =
            ch.reader(|_| Some(blob.as_slice())).read_outputs()
        {
            let q: Vec<[f32; 4]> = r.into_f32().collect();
            let yaw: f32 = 2.0 * q[n - 1][1].atan2(q[n - 1][3]);
            assert!((yaw - 0.05 * (n - 1) as f32).abs() < 1e-5f32);
        }
    }
    assert_eq!(paths, ["MorphTargetWeights", "Translation", "Rotation"]);
}

#[test]
fn the_fox_comes_back_with_every_uv_and_its_texture_in_glb_and_obj() {
    let Some(data) = surfpack_offline::fixtures::shared_data_dir() else {
        eprintln!("skipped: no shared data (Fox.glb)");
        return;
    };
    let path = data.join("khronos-fox-skinned/Fox.glb");
    let options = GltfOptions {
        animation: Some("Walk".into()),
        ..Default::default()
    };
    let source = import::gltf::load(&path, &options).unwrap();
    let mut welded = source.clone();
    let tolerance = import::weld::default_tolerance(&welded);
    import::weld::weld(&mut welded, tolerance);
    assert!(welded.vertex_count < 1728, "welded for the algorithms");
    let (bytes, quant) = pack_bytes(&welded);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let count = pack.clip(0).unwrap().frame_count();
    let decoded = DecodedClip::decode(&pack, 0, 0..count).unwrap();
    let clip = decoded.as_export();

    // The source as the gltf crate reads it: 1728 vertices, non-indexed, one PNG.
    let file = std::fs::read(&path).unwrap();
    let src = gltf::Gltf::from_slice(&file).unwrap();
    let src_blob = src.blob.clone().unwrap();
    let src_prim = src.meshes().next().unwrap().primitives().next().unwrap();
    let src_uvs: Vec<[f32; 2]> = src_prim
        .reader(|_| Some(src_blob.as_slice()))
        .read_tex_coords(0)
        .unwrap()
        .into_f32()
        .collect();
    assert_eq!(src_uvs.len(), 1728);
    let src_image = match src.images().next().unwrap().source() {
        gltf::image::Source::View { view, .. } => src_blob[view.offset()..view.offset() + view.length()].to_vec(),
        _ => unreachable!(),
    };

    let glb_bytes = glb::glb_bytes(&clip).unwrap();
    check_validator_rules(&glb_bytes);
    let read = read_glb(&glb_bytes);
    let corner_uvs_out: Vec<[f32; 2]> = read
        .indices
        .iter()
        .map(|&i| read.uvs.as_ref().unwrap()[i as usize])
        .collect();
    // Non-indexed source: corner k is vertex k.
    assert_eq!(corner_uvs_out, src_uvs, "every UV of the Fox, per corner, exactly");
    assert_eq!(read.image.as_deref(), Some(src_image.as_slice()), "the PNG as it came");
    assert_eq!(read.frames.len(), count);
    for (f, frame) in read.frames.iter().enumerate() {
        let corner: Vec<[f32; 3]> = read.indices.iter().map(|&i| frame[i as usize]).collect();
        let err = max_diff(&corner, &source.sequences[0].frames[f]);
        assert!(err <= quant * 1.01 + 1e-4, "frame {f}: {err} > {quant}");
    }

    let text = obj::clip_obj_text(&clip, 3, obj::layout_for(&clip, false));
    let back = import::obj::parse(&text).unwrap();
    assert_eq!(back.positions.len(), welded.vertex_count, "seams closed in the OBJ");
    let render = back.render.unwrap();
    let uvs = corner_uvs(&render.triangles, render.uvs.as_ref().unwrap());
    assert_eq!(uvs.len(), 1728);
    for (c, (a, b)) in uvs.iter().zip(&src_uvs).enumerate() {
        assert!(
            a[0] == b[0] && (a[1] - b[1]).abs() <= FLIP_ROUNDING,
            "corner {c}: {a:?} vs {b:?}"
        );
    }
}

#[test]
fn a_webp_texture_goes_out_to_glb_as_a_png_of_the_same_pixels() {
    use common::pixels::{fox_texture, png_rgba};
    let fox = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/Fox.glb");
    let text = format!(
        "[character]\nname = \"fox\"\n[[clip]]\nname = \"walk\"\nsource = {{ gltf = {:?}, animation = \"Walk\" }}\nloop = true\n",
        fox.display().to_string()
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fox.pack");
    let manifest = surfpack_offline::build::manifest::Manifest::parse(&text, dir.path()).unwrap();
    surfpack_offline::build::build_manifest(&manifest, &out, &surfpack_offline::progress::Silent).unwrap();
    let bytes = aligned_copy(&std::fs::read(&out).unwrap());
    let pack = Pack::from_bytes(&bytes).unwrap();
    assert_eq!(pack.render().unwrap().texture().unwrap().0, "image/webp");
    let decoded = DecodedClip::decode(&pack, 0, 0..2).unwrap();
    let glb_bytes = glb::glb_bytes(&decoded.as_export()).unwrap();
    check_validator_rules(&glb_bytes);
    let gltf = gltf::Gltf::from_slice(&glb_bytes).unwrap();
    let image = gltf.images().next().expect("the texture is exported");
    let gltf::image::Source::View { mime_type, .. } = image.source() else {
        panic!("the image is in the buffer")
    };
    assert_eq!(mime_type, "image/png", "glTF's core types only");
    assert!(gltf.extensions_used().next().is_none(), "no EXT_texture_webp");
    let png = read_glb(&glb_bytes).image.unwrap();
    assert!(png_rgba(&png) == png_rgba(&fox_texture().data), "the source's pixels");
}

#[test]
fn the_horse_keeps_its_vertex_colours_through_the_pack() {
    let Some(data) = surfpack_offline::fixtures::shared_data_dir() else {
        eprintln!("skipped: no shared data (Horse.glb)");
        return;
    };
    let path = data.join("threejs-horse-morph/Horse.glb");
    let mut horse = import::gltf::load(&path, &GltfOptions::default()).unwrap();
    let file = std::fs::read(&path).unwrap();
    let src = gltf::Gltf::from_slice(&file).unwrap();
    let blob = src.blob.clone().unwrap();
    let prim = src.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|_| Some(blob.as_slice()));
    let src_colors: Vec<[f32; 4]> = reader.read_colors(0).unwrap().into_rgba_f32().collect();
    let src_indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    let tolerance = import::weld::default_tolerance(&horse);
    import::weld::weld(&mut horse, tolerance);
    let (bytes, _) = pack_bytes(&horse);
    let pack = Pack::from_bytes(&bytes).unwrap();
    let render = pack.render().unwrap();
    assert!(render.has_colors());
    let decoded = DecodedClip::decode(&pack, 0, 0..2).unwrap();
    let read = read_glb(&glb::glb_bytes(&decoded.as_export()).unwrap());
    let out: Vec<[f32; 4]> = read
        .indices
        .iter()
        .map(|&i| read.colors.as_ref().unwrap()[i as usize])
        .collect();
    let want: Vec<[f32; 4]> = src_indices
        .iter()
        .filter(|_| true)
        .map(|&i| src_colors[i as usize])
        .collect();
    // Welding may drop degenerate triangles; the Horse has none, so every corner is there.
    assert_eq!(out, want, "COLOR_0 per corner");
}
