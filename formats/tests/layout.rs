//! The archive layout docs/FORMAT.md promises to readers in other languages. If this test
//! fails, the layout changed: bump FORMAT_VERSION and update docs/FORMAT.md.

use core::mem::{align_of, offset_of, size_of};
use surfpack_formats::pack::*;
use surfpack_formats::write::{encode_pack, quantize_clip};
use surfpack_formats::{ArchivedIndexList, ArchivedPaletteList, PackContents, Topology, HEADER_LEN};

#[test]
fn archived_layout_is_the_documented_one() {
    type Root = ArchivedPackContents;
    assert_eq!((size_of::<Root>(), align_of::<Root>()), (364, 4));
    assert_eq!(
        [
            offset_of!(Root, name),
            offset_of!(Root, topology),
            offset_of!(Root, clips),
            offset_of!(Root, bases),
            offset_of!(Root, spaces),
            offset_of!(Root, transitions),
            offset_of!(Root, displacements),
            offset_of!(Root, vertex_parents),
            offset_of!(Root, skin)
        ],
        [0, 8, 180, 188, 196, 204, 212, 220, 236]
    );
    // Skins (format 9, docs/FORMAT.md "Skinned clips"); the root's `skin` is an option: a tag
    // byte, the skin at +4.
    type S = ArchivedSkin;
    assert_eq!((size_of::<S>(), align_of::<S>()), (124, 4));
    assert_eq!(
        [
            offset_of!(S, joint_count),
            offset_of!(S, influences),
            offset_of!(S, bind),
            offset_of!(S, counts),
            offset_of!(S, joints),
            offset_of!(S, weights),
            offset_of!(S, joint_boxes),
            offset_of!(S, tree)
        ],
        [0, 4, 8, 16, 32, 48, 56, 64]
    );
    // Joint trees (format 14, docs/FORMAT.md "Joint trees"); the skin's `tree` is an option.
    type J = ArchivedJointTree;
    assert_eq!((size_of::<J>(), align_of::<J>()), (56, 4));
    assert_eq!(
        [
            offset_of!(J, parents),
            offset_of!(J, pivots),
            offset_of!(J, levers),
            offset_of!(J, corner),
            offset_of!(J, extent)
        ],
        [0, 16, 24, 32, 44]
    );
    type K = ArchivedSkinnedPositions;
    assert_eq!(size_of::<K>(), 128);
    assert_eq!(
        [
            offset_of!(K, min),
            offset_of!(K, max),
            offset_of!(K, max_error),
            offset_of!(K, points),
            offset_of!(K, translated)
        ],
        [0, 12, 24, 28, 108]
    );
    assert_eq!(size_of::<ArchivedTopology>(), 172);
    assert_eq!(
        [
            offset_of!(ArchivedTopology, vertex_count),
            offset_of!(ArchivedTopology, triangles),
            offset_of!(ArchivedTopology, render)
        ],
        [0, 4, 20]
    );
    // Index lists and palettes (format 8, docs/FORMAT.md "Compact lists").
    assert_eq!(
        (size_of::<ArchivedIndexList>(), align_of::<ArchivedIndexList>()),
        (16, 4)
    );
    assert_eq!(
        [
            offset_of!(ArchivedIndexList, width),
            offset_of!(ArchivedIndexList, count),
            offset_of!(ArchivedIndexList, bytes)
        ],
        [0, 4, 8]
    );
    type P = ArchivedPaletteList<2>;
    assert_eq!(
        (size_of::<P>(), offset_of!(P, values), offset_of!(P, index)),
        (24, 0, 8)
    );
    // Texture coordinate lists (format 14, docs/FORMAT.md "Texture coordinate lists").
    type U = surfpack_formats::compact::ArchivedUvList;
    assert_eq!((size_of::<U>(), align_of::<U>()), (48, 4));
    assert_eq!(
        [
            offset_of!(U, kind),
            offset_of!(U, bits),
            offset_of!(U, palette),
            offset_of!(U, count),
            offset_of!(U, frequencies),
            offset_of!(U, data)
        ],
        [0, 1, 4, 28, 32, 40]
    );
    type R = ArchivedRenderLayout;
    assert_eq!((size_of::<R>(), align_of::<R>()), (148, 4));
    assert_eq!(
        [
            offset_of!(R, position),
            offset_of!(R, triangles),
            offset_of!(R, uvs),
            offset_of!(R, colors),
            offset_of!(R, base_color),
            offset_of!(R, texture)
        ],
        [0, 16, 32, 84, 112, 128]
    );
    assert_eq!(size_of::<ArchivedTexture>(), 16);
    assert_eq!(
        [
            offset_of!(ArchivedTexture, mime_type),
            offset_of!(ArchivedTexture, data)
        ],
        [0, 8]
    );
    assert_eq!(size_of::<ArchivedClip>(), 164);
    assert_eq!(
        [
            offset_of!(ArchivedClip, name),
            offset_of!(ArchivedClip, fps),
            offset_of!(ArchivedClip, frame_count),
            offset_of!(ArchivedClip, looping),
            offset_of!(ArchivedClip, root_motion),
            offset_of!(ArchivedClip, positions)
        ],
        [0, 8, 12, 16, 20, 32]
    );
    assert_eq!(size_of::<ArchivedRootKey>(), 16);
    assert_eq!(size_of::<ArchivedPositionEncoding>(), 132);
    // Modal clips (format 11, docs/FORMAT.md "Modal clips").
    type M = ArchivedModalPositions;
    assert_eq!((size_of::<M>(), align_of::<M>()), (120, 4));
    assert_eq!(
        [
            offset_of!(M, min),
            offset_of!(M, max),
            offset_of!(M, max_error),
            offset_of!(M, mean),
            offset_of!(M, basis),
            offset_of!(M, weights)
        ],
        [0, 12, 24, 28, 108, 112]
    );
    assert_eq!(size_of::<ArchivedQuantizedPositions>(), 32);
    assert_eq!(
        [
            offset_of!(ArchivedQuantizedPositions, min),
            offset_of!(ArchivedQuantizedPositions, step),
            offset_of!(ArchivedQuantizedPositions, data)
        ],
        [0, 12, 24]
    );
    type Pp = ArchivedPredictivePositions;
    assert_eq!((size_of::<Pp>(), align_of::<Pp>()), (80, 4));
    assert_eq!(
        [
            offset_of!(Pp, min),
            offset_of!(Pp, max),
            offset_of!(Pp, origin),
            offset_of!(Pp, step),
            offset_of!(Pp, key_interval),
            offset_of!(Pp, flags),
            offset_of!(Pp, key_frequencies),
            offset_of!(Pp, inter_frequencies),
            offset_of!(Pp, frame_offsets),
            offset_of!(Pp, data)
        ],
        [0, 12, 24, 36, 40, 44, 48, 56, 64, 72]
    );
}

#[test]
fn section_layouts_are_the_documented_ones() {
    type B = ArchivedLearnedBasis;
    assert_eq!(size_of::<B>(), 36);
    assert_eq!(
        [
            offset_of!(B, clip),
            offset_of!(B, frame),
            offset_of!(B, variance_kept),
            offset_of!(B, mean),
            offset_of!(B, scale),
            offset_of!(B, components)
        ],
        [0, 4, 8, 12, 20, 28]
    );
    assert_eq!(size_of::<ArchivedMotion>(), 8);
    type P = ArchivedParameterAxis;
    assert_eq!(size_of::<P>(), 24);
    assert_eq!(
        [
            offset_of!(P, name),
            offset_of!(P, min),
            offset_of!(P, max),
            offset_of!(P, unit)
        ],
        [0, 8, 12, 16]
    );
    type S = ArchivedParametricSpace;
    assert_eq!(size_of::<S>(), 100);
    assert_eq!(
        [
            offset_of!(S, name),
            offset_of!(S, sources),
            offset_of!(S, grid),
            offset_of!(S, parameters),
            offset_of!(S, phase_samples),
            offset_of!(S, phase_to_frame),
            offset_of!(S, cycle_duration),
            offset_of!(S, root_path),
            offset_of!(S, inverse_grid),
            offset_of!(S, inverse_map),
            offset_of!(S, corrections)
        ],
        [0, 8, 16, 24, 32, 36, 44, 52, 60, 68, 76]
    );
    type C = ArchivedBlendCorrections;
    assert_eq!(size_of::<C>(), 20);
    assert_eq!(
        [
            offset_of!(C, samples_per_cell),
            offset_of!(C, phase_keys),
            offset_of!(C, basis),
            offset_of!(C, weights)
        ],
        [0, 4, 8, 12]
    );
    type D = ArchivedDisplacementModes;
    assert_eq!((size_of::<D>(), align_of::<D>()), (52, 4));
    assert_eq!(
        [
            offset_of!(D, rank),
            offset_of!(D, mode_steps),
            offset_of!(D, mode_limits),
            offset_of!(D, weight_step),
            offset_of!(D, weight_limit),
            offset_of!(D, mode_frequencies),
            offset_of!(D, weight_frequencies),
            offset_of!(D, modes)
        ],
        [0, 4, 12, 20, 24, 28, 36, 44]
    );
    type T = ArchivedTransition;
    assert_eq!(size_of::<T>(), 84);
    assert_eq!(
        [
            offset_of!(T, from),
            offset_of!(T, to),
            offset_of!(T, source_phase),
            offset_of!(T, source_u_min),
            offset_of!(T, source_u_max),
            offset_of!(T, target_phase),
            offset_of!(T, target_u),
            offset_of!(T, window),
            offset_of!(T, cost),
            offset_of!(T, align_yaw),
            offset_of!(T, bridge)
        ],
        [0, 8, 16, 20, 28, 36, 40, 48, 52, 56, 60]
    );
    type Br = ArchivedBridge;
    assert_eq!(size_of::<Br>(), 20);
    assert_eq!(
        [
            offset_of!(Br, fps),
            offset_of!(Br, frame_count),
            offset_of!(Br, basis),
            offset_of!(Br, weights)
        ],
        [0, 4, 8, 12]
    );
}

/// Reads a pack the way docs/FORMAT.md tells a foreign reader to: raw offsets, no rkyv.
#[test]
fn a_reader_following_the_spec_finds_the_data() {
    let frames = [vec![[0.0f32, 1.0, 2.0]; 3], vec![[1.0f32, 1.0, 2.0]; 3]];
    let refs: Vec<&[[f32; 3]]> = frames.iter().map(|f| f.as_slice()).collect();
    let bytes = encode_pack(&PackContents {
        name: "a character name longer than eight bytes".into(),
        // With a render layout the welded triangles are left out (Topology::new).
        topology: Topology::new(
            3,
            vec![[0, 1, 2]],
            Some(RenderLayout {
                position: vec![0, 1, 2, 2],
                triangles: vec![[0, 1, 3]],
                uvs: Some(vec![[0.0, 0.0], [1.0, 0.0], [0.5, 1.0], [0.25, 0.75]]),
                colors: Some(vec![[1.0, 0.5, 0.0, 1.0]; 4]),
                base_color: [1.0, 0.5, 0.25, 1.0],
                texture: Some(Texture {
                    mime_type: "image/png".into(),
                    data: vec![0x89, b'P', b'N', b'G'],
                }),
            }),
        ),
        clips: vec![quantize_clip("walk", 30.0, true, 3, &refs, None).unwrap().clip],
        ..Default::default()
    });
    let p = &bytes[HEADER_LEN..];
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let i32_at = |o: usize| i32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    // A relative pointer at `o` points to `o + offset`.
    let target = |o: usize| (o as i64 + i32_at(o) as i64) as usize;
    let string_at = |o: usize| -> String {
        if p[o] & 0xc0 != 0x80 {
            let len = p[o..o + 8].iter().position(|&b| b == 0xff).unwrap_or(8);
            String::from_utf8(p[o..o + len].to_vec()).unwrap()
        } else {
            let raw = u32_at(o);
            let len = ((raw & 0x3f) | ((raw & !0xff) >> 2)) as usize;
            // The offset is relative to the start of the string field, not to itself.
            let start = (o as i64 + i32_at(o + 4) as i64) as usize;
            String::from_utf8(p[start..start + len].to_vec()).unwrap()
        }
    };
    // The archive is the first `archive_len` bytes of the payload (header bytes 32..40), its
    // root the last 364; the bulk section starts at the next multiple of 16.
    let archive_len = u64::from_le_bytes(bytes[32..40].try_into().unwrap()) as usize;
    let root = archive_len - 364;
    let bulk = archive_len.div_ceil(16) * 16;
    // A span at `o` of the bulk section: (first byte in the payload, words).
    let span_at = |o: usize| (bulk + 2 * u32_at(o) as usize, u32_at(o + 4) as usize);
    assert_eq!(string_at(root), "a character name longer than eight bytes");
    assert_eq!(u32_at(root + 8), 3); // vertex_count
                                     // An index list at `o`: entry `i`.
    let index_at = |o: usize, i: usize| match p[o] {
        0 => i as u32,
        1 => p[target(o + 8) + i] as u32,
        2 => u16::from_le_bytes([p[target(o + 8) + 2 * i], p[target(o + 8) + 2 * i + 1]]) as u32,
        4 => u32_at(target(o + 8) + 4 * i),
        w => panic!("width {w}"),
    };
    assert_eq!(u32_at(root + 8 + 4 + 4), 0); // triangles.count: given by the render layout
    let render = root + 8 + 24;
    assert_eq!(p[root + 8 + 20], 1); // render: Some
    assert_eq!((p[render], u32_at(render + 4)), (1, 4)); // position: 1 byte each, 4 entries
    assert_eq!(index_at(render, 3), 2); // render vertex 3 shows vertex 2
    let rt = render + 16;
    assert_eq!(u32_at(rt + 4), 3); // one triangle's corners
    assert_eq!([0, 1, 2].map(|c| index_at(rt, c)), [0, 1, 3]);
    // The welded triangle: the corners' positions.
    assert_eq!([0, 1, 2].map(|c| index_at(render, index_at(rt, c) as usize)), [0, 1, 2]);
    assert_eq!(p[render + 32], 1); // uvs: Some
                                   // A UvList: kind 0 (a palette, at + 4), then the entries' count at + 28.
    assert_eq!((p[render + 36], u32_at(render + 36 + 28)), (0, 4));
    let uvs = render + 36 + 4;
    assert_eq!((u32_at(uvs + 4), p[uvs + 8]), (4, 0)); // four distinct values, in order
    let uv3 = target(uvs) + 8 * index_at(uvs + 8, 3) as usize;
    assert_eq!([f32_at(uv3), f32_at(uv3 + 4)], [0.25, 0.75]);
    assert_eq!(p[render + 84], 1); // colors: Some
    let colors = render + 88;
    assert_eq!((u32_at(colors + 4), p[colors + 8], u32_at(colors + 12)), (1, 1, 4)); // a palette of one
    let color2 = target(colors) + 16 * index_at(colors + 8, 2) as usize;
    assert_eq!(f32_at(color2 + 4), 0.5);
    assert_eq!(f32_at(render + 112 + 4), 0.5); // base colour green
    assert_eq!(p[render + 128], 1); // texture: Some
    assert_eq!(string_at(render + 132), "image/png");
    assert_eq!(u32_at(render + 132 + 8 + 4), 4); // texture bytes
    assert_eq!(p[target(render + 140) + 1], b'P');
    assert_eq!(u32_at(root + 180 + 4), 1); // clips.len
    let clip = target(root + 180);
    assert_eq!(string_at(clip), "walk");
    assert_eq!(f32_at(clip + 8), 30.0);
    assert_eq!(u32_at(clip + 12), 2);
    assert_eq!(p[clip + 16], 1); // looping
    assert_eq!(p[clip + 20], 0); // no root motion
    assert_eq!(p[clip + 32], 0); // QuantizedU16
    let q = clip + 36;
    assert_eq!(f32_at(q), 0.0); // min x
    assert_eq!(f32_at(q + 12), 1.0 / 65535.0); // step x
    assert_eq!(u32_at(q + 24 + 4), 18); // 2 frames x 3 vertices x 3
    assert_eq!(u32_at(root + 188 + 4), 0); // no bases
    let (data, _) = span_at(q + 24);
    let x_of_frame1 = u16::from_le_bytes([p[data + 18], p[data + 19]]);
    assert_eq!(x_of_frame1, 65535);
}

/// The fixture's source positions (offline/tests/all/codec.rs has the same formula and writes
/// tests/data/coded.pack from it at tolerance 1e-3): a strip whose vertex `v` sits at place
/// `7 v mod 40`, so the clip is predicted from vertex parents, with a bump travelling along it,
/// a jitter (a clip of high rank: a smooth one would be stored modal) and the whole strip lifted
/// by a random amount each frame (so each vertex's motion is predicted from its parent's).
fn fixture_position(f: usize, v: usize) -> [f32; 3] {
    let jitter = 2.0 * ((((f * 40 + v) as u32).wrapping_mul(2_654_435_761) >> 24) as f32 / 255.0 - 0.5);
    let lift = 8.0 * (((f as u32 + 1000).wrapping_mul(2_654_435_761) >> 24) as f32 / 255.0 - 0.5);
    let (f, u) = (f as f32, ((7 * v) % 40) as f32);
    let jump = if f == 3.0 && u == 2.0 { 40.0 } else { 0.0 };
    let bump = 2.0 * (-(u - f).powi(2) / 4.0).exp();
    [
        u + 0.1 * f,
        (u * 0.7 + f * 0.3).sin() + jump + bump + jitter + lift,
        0.05 * f * u,
    ]
}

/// Decodes the predictive clip of tests/data/coded.pack the way docs/FORMAT.md describes, with
/// raw offsets and no code of this crate.
#[test]
fn a_reader_following_the_spec_decodes_predictive_positions() {
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/coded.pack")).unwrap();
    assert_eq!(&bytes[0..8], b"SURFPACK");
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 15);
    let p = &bytes[HEADER_LEN..];
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let i32_at = |o: usize| i32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let target = |o: usize| (o as i64 + i32_at(o) as i64) as usize;
    // The archive is the first `archive_len` bytes of the payload (header bytes 32..40), its
    // root the last 364; the bulk section starts at the next multiple of 16.
    let archive_len = u64::from_le_bytes(bytes[32..40].try_into().unwrap()) as usize;
    let root = archive_len - 364;
    let bulk = archive_len.div_ceil(16) * 16;
    let n = u32_at(root + 8) as usize;
    assert_eq!(n, 40);
    assert_eq!(p[root + 236], 0, "no skin");
    let clip = target(root + 180);
    let frames = u32_at(clip + 12) as usize;
    assert_eq!(frames, 40);
    assert_eq!(u32_at(clip + 36 + 40), 32, "frames 0 and 32 are key frames");
    assert_eq!(p[clip + 32], 1, "Predictive");
    assert_eq!(u32_at(clip + 36 + 44) & 4, 4, "predicted from vertex parents");
    assert_eq!(
        u32_at(clip + 36 + 44) & 1,
        1,
        "motions predicted from the parents' motions"
    );
    assert_eq!(u32_at(clip + 36 + 44) & 16, 16, "prefix-coded");
    let frames = u32_at(clip + 12) as usize;
    let (q, origin, step) = spec_predictive(p, (bulk, root), clip + 36, n, frames);
    // Every coordinate within half a step of the source (plus float rounding).
    for (f, frame) in q.iter().enumerate() {
        for v in 0..n {
            let want = fixture_position(f, v);
            for a in 0..3 {
                let got = origin[a] + frame[3 * v + a] as f32 * step;
                assert!(
                    (got - want[a]).abs() <= 0.5 * step * 1.001,
                    "frame {f} vertex {v} axis {a}: {got} vs {}",
                    want[a]
                );
            }
        }
    }
}

/// The skinned fixture's source (offline/tests/all/codec.rs has the same formula and writes
/// tests/data/skinned.pack from it at tolerance 1e-3): a strip of 120 vertices along x bending
/// at x = 30 about z, joint 1's weight rising from 0 at x = 24 to 1 at x = 36.
fn skinned_fixture_position(f: usize, v: usize) -> [f32; 3] {
    let (x, y) = ((v / 2) as f32, (v % 2) as f32);
    let w1 = ((x - 24.0) / 12.0).clamp(0.0, 1.0);
    let (s, c) = (0.03 * f as f32).sin_cos();
    let (dx, dy) = (x - 30.0, y - 0.5);
    let bent = [30.0 + c * dx - s * dy, 0.5 + s * dx + c * dy];
    [(1.0 - w1) * x + w1 * bent[0], (1.0 - w1) * y + w1 * bent[1], 0.0]
}

/// Decodes the skinned clip of tests/data/skinned.pack the way docs/FORMAT.md describes
/// ("Skinned clips"), with raw offsets and no code of this crate.
#[test]
fn a_reader_following_the_spec_decodes_skinned_positions() {
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/skinned.pack")).unwrap();
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 15);
    let p = &bytes[HEADER_LEN..];
    let u16_at = |o: usize| u16::from_le_bytes(p[o..o + 2].try_into().unwrap());
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let i32_at = |o: usize| i32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let target = |o: usize| (o as i64 + i32_at(o) as i64) as usize;
    let vec_at = |o: usize| (target(o), u32_at(o + 4) as usize);
    let archive_len = u64::from_le_bytes(bytes[32..40].try_into().unwrap()) as usize;
    let root = archive_len - 364;
    let bulk = archive_len.div_ceil(16) * 16;
    let n = u32_at(root + 8) as usize;
    assert_eq!(n, 120);
    // The skin: an option at root + 236 (tag 1, the skin at + 4).
    assert_eq!(p[root + 236], 1, "a skin");
    let skin = root + 240;
    let joints = u32_at(skin) as usize;
    assert_eq!((joints, u32_at(skin + 4)), (2, 2), "two joints, at most two a vertex");
    let (bind, bind_len) = vec_at(skin + 8);
    assert_eq!(bind_len, 3 * n);
    // Index lists: width, count, bytes.
    let list = |o: usize| {
        let (width, count, (bytes, _)) = (p[o] as usize, u32_at(o + 4) as usize, vec_at(o + 8));
        (0..count)
            .map(|i| match width {
                0 => i,
                1 => p[bytes + i] as usize,
                2 => u16_at(bytes + 2 * i) as usize,
                _ => u32_at(bytes + 4 * i) as usize,
            })
            .collect::<Vec<usize>>()
    };
    let (counts, joint) = (list(skin + 16), list(skin + 32));
    assert_eq!(counts.len(), n);
    assert_eq!(joint.len(), counts.iter().sum::<usize>());
    let (weights, _) = vec_at(skin + 48);
    let (_, boxes_len) = vec_at(skin + 56);
    assert_eq!(boxes_len, joints);
    // The clip: Skinned is variant 2 of the encoding (tag at clip + 32, value at + 36).
    let clip = target(root + 180);
    assert_eq!(p[clip + 32], 2, "Skinned");
    let e = clip + 36;
    let (min, max) = (
        [f32_at(e), f32_at(e + 4), f32_at(e + 8)],
        [f32_at(e + 12), f32_at(e + 16), f32_at(e + 20)],
    );
    let max_error = f32_at(e + 24);
    let frames = u32_at(clip + 12) as usize;
    // Turns down the skin's joint tree (format 14): the skin's tree an option at skin + 64 (the
    // tree at + 68), the clip's translated joints an option at + 108 (the list at + 112).
    assert_eq!(p[skin + 64], 1, "a joint tree");
    assert_eq!(p[e + 108], 1, "turns down the tree");
    let tree = skin + 68;
    let (parents, shifted) = (list(tree), list(e + 112));
    assert_eq!(parents.len(), joints);
    let (pivots, _) = vec_at(tree + 16);
    let (levers, _) = vec_at(tree + 24);
    let corner = [0, 1, 2].map(|a| f32_at(tree + 32 + 4 * a));
    let extent = [0, 1, 2].map(|a| f32_at(tree + 44 + 4 * a));
    let (q, origin, step) = spec_predictive(p, (bulk, root), e + 28, joints + shifted.len(), frames);
    assert_eq!(q.len(), frames);
    let unit = 1.0 / 65535.0;
    let first_joint: Vec<usize> = counts
        .iter()
        .scan(0, |at, &c| Some(std::mem::replace(at, *at + c)))
        .collect();
    let first_weight: Vec<usize> = counts
        .iter()
        .scan(0, |at, &c| Some(std::mem::replace(at, *at + c - 1)))
        .collect();
    let mut worst = 0.0f32;
    for (f, frame) in q.iter().enumerate() {
        let value = |point: usize, a: usize| origin[a] + frame[3 * point + a] as f32 * step;
        // Each joint's `M x = A x + b`: its parent's after the turn `R` about its pivot `c` and
        // its shift `e`, `M_j x = M_p (R (x - c) + c + e)`.
        let mut placed: Vec<([[f32; 3]; 3], [f32; 3])> = Vec::new();
        for j in 0..joints {
            let lever = f32_at(levers + 4 * j);
            let v = [0, 1, 2].map(|a| value(j, a) / lever);
            let t = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let axis = if t > 0.0 { v.map(|x| x / t) } else { [1.0, 0.0, 0.0] };
            let (sin, cos) = t.sin_cos();
            // Rodrigues: R = cos I + sin [axis]x + (1 - cos) axis axis^T, by columns.
            let cross = |r: usize, i: usize| match (r, i) {
                (1, 0) => axis[2],
                (2, 0) => -axis[1],
                (0, 1) => -axis[2],
                (2, 1) => axis[0],
                (0, 2) => axis[1],
                (1, 2) => -axis[0],
                _ => 0.0,
            };
            let r: [[f32; 3]; 3] = std::array::from_fn(|i| {
                std::array::from_fn(|row| {
                    (if row == i { cos } else { 0.0 }) + sin * cross(row, i) + (1.0 - cos) * axis[row] * axis[i]
                })
            });
            let c = [0, 1, 2].map(|a| corner[a] + extent[a] * u16_at(pivots + 2 * (3 * j + a)) as f32 * unit);
            let shift = shifted
                .iter()
                .position(|&k| k == j)
                .map_or([0.0; 3], |k| [0, 1, 2].map(|a| value(joints + k, a)));
            let d: [f32; 3] =
                std::array::from_fn(|a| c[a] + shift[a] - (r[0][a] * c[0] + r[1][a] * c[1] + r[2][a] * c[2]));
            placed.push(match parents[j] {
                0 => (r, d),
                back => {
                    let (ap, bp) = placed[j - back];
                    let apply = |x: [f32; 3]| -> [f32; 3] {
                        std::array::from_fn(|a| ap[0][a] * x[0] + ap[1][a] * x[1] + ap[2][a] * x[2])
                    };
                    let ad = apply(d);
                    (r.map(apply), std::array::from_fn(|a| ad[a] + bp[a]))
                }
            });
        }
        // Each joint's map of bind coordinates: `M (corner + extent * c)`.
        let maps: Vec<[f32; 12]> = placed
            .iter()
            .map(|(a, b)| {
                let mut m = [0.0f32; 12];
                for k in 0..3 {
                    m[k] = b[k] + a[0][k] * corner[0] + a[1][k] * corner[1] + a[2][k] * corner[2];
                    for i in 0..3 {
                        m[3 * (i + 1) + k] = a[i][k] * extent[i];
                    }
                }
                m
            })
            .collect();
        for v in 0..n {
            let c = [0, 1, 2].map(|i| u16_at(bind + 2 * (3 * v + i)) as f32 * unit);
            let mut got = [0.0f32; 3];
            let mut rest = 65535u32;
            for i in 0..counts[v] {
                // The last weight is what the stored ones leave of 65535.
                let w = if i + 1 < counts[v] {
                    let w = u16_at(weights + 2 * (first_weight[v] + i)) as u32;
                    rest -= w;
                    w
                } else {
                    rest
                };
                let w = w as f32 * unit;
                let m = &maps[joint[first_joint[v] + i]];
                for a in 0..3 {
                    got[a] += w * (m[a] + c[0] * m[3 + a] + c[1] * m[6 + a] + c[2] * m[9 + a]);
                }
            }
            let want = skinned_fixture_position(f, v);
            for a in 0..3 {
                assert!(
                    (min[a]..=max[a]).contains(&got[a]),
                    "frame {f} vertex {v} outside the bounds"
                );
            }
            let d = (0..3).map(|a| (got[a] - want[a]).powi(2)).sum::<f32>().sqrt();
            worst = worst.max(d);
            for a in 0..3 {
                assert!(
                    (got[a] - want[a]).abs() <= max_error * 1.001,
                    "frame {f} vertex {v}: more than the stated error"
                );
            }
        }
    }
    // Tolerance 1e-3 of the diagonal of all frames (over 60 units).
    assert!(worst <= 0.06, "largest vertex error {worst}");
    assert!(worst > 0.0, "a lossy grid leaves some error");
}

/// Decodes the predictive positions at payload offset `e` (`n` points a frame) the way
/// docs/FORMAT.md describes: the grid integers of every frame, the origin and the step.
fn spec_predictive(
    p: &[u8],
    (bulk, root): (usize, usize),
    e: usize,
    n: usize,
    frames: usize,
) -> (Vec<Vec<i32>>, [f32; 3], f32) {
    let u16_at = |o: usize| u16::from_le_bytes(p[o..o + 2].try_into().unwrap());
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let i32_at = |o: usize| i32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let target = |o: usize| (o as i64 + i32_at(o) as i64) as usize;
    let vec_at = |o: usize| (target(o), u32_at(o + 4) as usize);
    let span_at = |o: usize| (bulk + 2 * u32_at(o) as usize, u32_at(o + 4) as usize);
    let origin = [f32_at(e + 24), f32_at(e + 28), f32_at(e + 32)];
    let step = f32_at(e + 36);
    let key_interval = u32_at(e + 40) as usize;
    let neighbour = u32_at(e + 44) & 1 == 1;
    let order2 = u32_at(e + 44) & 2 == 2;
    // With flag 4, "the vertex before" is the vertex's parent: the root's vertex_parents, an
    // index list at 196 (width, count, bytes).
    let parents: Option<Vec<usize>> = (u32_at(e + 44) & 4 == 4).then(|| {
        let (width, count, (bytes, _)) = (p[root + 220] as usize, u32_at(root + 224) as usize, vec_at(root + 228));
        assert_eq!(count, n);
        // Stored as how far back each parent is: parent = v - entry v.
        (0..count)
            .map(|v| {
                v - (0..width)
                    .map(|k| (p[bytes + width * v + k] as usize) << (8 * k))
                    .sum::<usize>()
            })
            .collect()
    });
    let before = |v: usize| parents.as_ref().map_or(v - 1, |p| p[v]);
    // 44 frequencies, or with flag 16 (format 15) 75 words of code lengths.
    let table = |o: usize| {
        let (at, len) = vec_at(o);
        assert_eq!(len, if u32_at(e + 44) & 16 == 16 { 75 } else { 44 });
        (0..len).map(|s| u16_at(at + 2 * s) as u32).collect::<Vec<u32>>()
    };
    let (key_table, inter_table) = (table(e + 48), table(e + 56));
    let (offsets, offsets_len) = vec_at(e + 64);
    // With flag 8 (format 14) the frames from a key frame to the next share one stream: an
    // offset per run, the run's values in frame order, the key frame's with the key table.
    let runs = u32_at(e + 44) & 8 == 8;
    // With flag 16 (format 15) each frame is prefix-coded and the tables are code lengths.
    let prefix = u32_at(e + 44) & 16 == 16;
    assert_eq!(
        offsets_len - 1,
        if runs { frames.div_ceil(key_interval) } else { frames }
    );
    let (data, _) = span_at(e + 72);
    let stream = |i: usize| {
        let (first, end) = (u32_at(offsets + 4 * i) as usize, u32_at(offsets + 4 * i + 4) as usize);
        move |w: usize| {
            if first + w < end {
                u16_at(data + 2 * (first + w)) as u32
            } else {
                0
            }
        }
    };
    let mut run_residuals = Vec::new();
    let mut q = vec![vec![0i32; 3 * n]; frames];
    for f in 0..frames {
        let freq = if f % key_interval == 0 {
            &key_table
        } else {
            &inter_table
        };
        let residuals = if runs {
            let (run, at) = (f / key_interval, f % key_interval);
            if at == 0 {
                let len = (frames - f).min(key_interval) * 3 * n;
                let table = |c: usize| if c < 3 * n { &key_table[..] } else { &inter_table[..] };
                run_residuals = spec_residuals_with(stream(run), table, len);
            }
            run_residuals[at * 3 * n..(at + 1) * 3 * n].to_vec()
        } else if prefix {
            spec_prefix_residuals(stream(f), freq, 3 * n)
        } else {
            spec_residuals(stream(f), freq, 3 * n)
        };
        // The motion of every coordinate beyond the predicted one (inter frames).
        let mut d = vec![0i32; 3 * n];
        for c in 0..3 * n {
            let (v, a) = (c / 3, c % 3);
            q[f][c] = if f % key_interval == 0 {
                (if v == 0 { 0 } else { q[f][3 * before(v) + a] }).wrapping_add(residuals[c])
            } else {
                let predicted = if neighbour && v > 0 { d[3 * before(v) + a] } else { 0 };
                d[c] = residuals[c].wrapping_add(predicted);
                let m = if order2 && f % key_interval >= 2 {
                    q[f - 1][c].wrapping_sub(q[f - 2][c])
                } else {
                    0
                };
                q[f - 1][c].wrapping_add(m).wrapping_add(d[c])
            };
        }
    }
    (q, origin, step)
}

/// The residuals of one rANS stream of `count` values with frequencies `freq`, as
/// docs/FORMAT.md describes ("The rANS stream"): `word(i)` is the stream's word `i` (0 past the
/// end).
fn spec_residuals(word: impl Fn(usize) -> u32, freq: &[u32], count: usize) -> Vec<i32> {
    spec_residuals_with(word, |_| freq, count)
}

/// The residuals of one prefix-coded frame of `count` values with the code lengths packed in
/// `table` (75 words, four bits a symbol, lowest first), as docs/FORMAT.md describes
/// ("Prefix-coded frames"): 300 symbols (44 of a value each, then 256 pairs of direct values),
/// canonical codes, four parts of `ceil(count / 4)` values from the byte offsets in the frame's
/// first six words, bits lowest first in each byte, a code most significant bit first, then a
/// single value's extra bits.
fn spec_prefix_residuals(word: impl Fn(usize) -> u32, table: &[u32], count: usize) -> Vec<i32> {
    assert_eq!(table.len(), 75);
    let lengths: Vec<u32> = (0..300).map(|s| table[s / 4] >> (4 * (s % 4)) & 15).collect();
    let mut codes = [0u32; 300];
    let mut code = 0u32;
    for length in 1..=11 {
        for s in 0..300 {
            if lengths[s] == length {
                codes[s] = code;
                code += 1;
            }
        }
        code <<= 1;
    }
    let byte = |b: usize| (word(b / 2) >> (8 * (b % 2))) & 0xff;
    let part = count.div_ceil(4);
    let unzigzag = |z: u32| ((z >> 1) as i32) ^ -((z & 1) as i32);
    let mut residuals = Vec::new();
    for j in 0..4 {
        let start = if j == 0 {
            0
        } else {
            word(2 * (j - 1)) | word(2 * (j - 1) + 1) << 16
        } as usize;
        let mut bit = 8 * (12 + start);
        let mut next = || {
            let b = byte(bit / 8) >> (bit % 8) & 1;
            bit += 1;
            b
        };
        let values = ((j + 1) * part).min(count) - (j * part).min(count);
        let mut decoded = Vec::new();
        while decoded.len() < values {
            let (mut value, mut length) = (0u32, 0u32);
            let s = loop {
                value = value << 1 | next();
                length += 1;
                assert!(length <= 11, "no code matches");
                if let Some(s) = (0..300).find(|&s| lengths[s] == length && codes[s] == value) {
                    break s;
                }
            };
            if s >= 44 {
                // A pair of direct values: zigzag values (s - 44) / 16 and (s - 44) % 16.
                decoded.push(unzigzag((s as u32 - 44) / 16));
                decoded.push(unzigzag((s as u32 - 44) % 16));
            } else if s < 16 {
                decoded.push(unzigzag(s as u32));
            } else {
                let b = s as u32 - 12;
                decoded.push(unzigzag((1 << b) | (0..b).fold(0, |extra, i| extra | next() << i)));
            }
        }
        assert_eq!(decoded.len(), values, "a pair runs past part {j}'s end");
        residuals.extend(decoded);
    }
    residuals
}

/// [`spec_residuals`] with value `c`'s own frequencies `freq(c)` (a run's key frame and inter
/// frames).
fn spec_residuals_with<'f>(
    word: impl Fn(usize) -> u32,
    freq_of: impl Fn(usize) -> &'f [u32],
    count: usize,
) -> Vec<i32> {
    let mut x: Vec<u32> = (0..4).map(|j| word(2 * j) | (word(2 * j + 1) << 16)).collect();
    let mut cursor = 8;
    let mut next = |x: &mut u32| {
        if *x < 65536 {
            *x = (*x << 16) | word(cursor);
            cursor += 1;
        }
    };
    let mut residuals = Vec::new();
    for c in 0..count {
        let freq = freq_of(c);
        let x = &mut x[c % 4];
        let slot = *x & 4095;
        let (mut s, mut start) = (0, 0);
        while slot >= start + freq[s] {
            start += freq[s];
            s += 1;
        }
        *x = freq[s] * (*x >> 12) + slot - start;
        next(x);
        let z = if s < 16 {
            s as u32
        } else {
            let b = s as u32 - 12;
            let mut extra = 0;
            let mut shift = 0;
            while shift < b {
                let k = (b - shift).min(16);
                extra |= (*x & ((1 << k) - 1)) << shift;
                *x >>= k;
                next(x);
                shift += k;
            }
            (1 << b) | extra
        };
        residuals.push(((z >> 1) as i32) ^ -((z & 1) as i32));
    }
    residuals
}

/// A pack with a correction table and a bridge on two bases, read and decoded with raw offsets
/// as docs/FORMAT.md ("Displacement modes") describes.
#[test]
fn a_reader_following_the_spec_decodes_displacements() {
    use surfpack_formats::write::code_displacements;
    let n = 5usize;
    let n3 = 3 * n;
    // Basis 0: two modes, with a large value (escape symbols) and negative ones.
    let modes0: Vec<i32> = (0..2 * n3)
        .map(|i| (i as i32 * 37 % 23) - 11 + if i == 7 { 9000 } else { 0 })
        .collect();
    let table_weights: Vec<i32> = (0..6).flat_map(|r| [r * 3 - 4, 100 - r]).collect();
    // Each vertex's modes are predicted from its parent's (vertex 0 from 0).
    let parents = vec![0u32, 0, 1, 0, 2];
    let (b0, s0) = code_displacements(
        2,
        &[0.25, 0.5],
        0.125,
        (&modes0, &parents),
        std::slice::from_ref(&table_weights),
    );
    // Basis 1: one mode, a bridge of 3 frames.
    let modes1: Vec<i32> = (0..n3).map(|i| i as i32 - 7).collect();
    let bridge_weights = vec![8, 4, 1];
    let (b1, s1) = code_displacements(
        1,
        &[0.01],
        1.0,
        (&modes1, &parents),
        std::slice::from_ref(&bridge_weights),
    );
    let space = ParametricSpace {
        name: "s".into(),
        sources: vec![0, 0],
        grid: [2, 1],
        parameters: vec![],
        phase_samples: 1,
        phase_to_frame: vec![],
        cycle_duration: vec![],
        root_path: vec![],
        inverse_grid: [0, 0],
        inverse_map: vec![],
        corrections: Some(BlendCorrections {
            samples_per_cell: 2,
            phase_keys: 2,
            basis: 0,
            weights: s0[0].clone(),
        }),
    };
    let transition = Transition {
        from: Motion::Clip(0),
        to: Motion::Clip(0),
        source_phase: 0.0,
        source_u_min: [0.0; 2],
        source_u_max: [0.0; 2],
        target_phase: 0.0,
        target_u: [0.0; 2],
        window: 1,
        cost: 0.0,
        align_yaw: 0.0,
        bridge: Some(Bridge {
            fps: 30.0,
            frame_count: 3,
            basis: 1,
            weights: s1[0].clone(),
        }),
    };
    let bytes = encode_pack(&PackContents {
        name: "d".into(),
        topology: Topology {
            vertex_count: n as u32,
            triangles: vec![[0, 1, 2]],
            render: None,
        },
        spaces: vec![space],
        transitions: vec![transition],
        displacements: vec![b0, b1],
        vertex_parents: parents.clone(),
        ..Default::default()
    });
    let p = &bytes[HEADER_LEN..];
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let i32_at = |o: usize| i32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let target = |o: usize| (o as i64 + i32_at(o) as i64) as usize;
    let vec_at = |o: usize| (target(o), u32_at(o + 4) as usize);
    // The archive is the first `archive_len` bytes of the payload (header bytes 32..40), its
    // root the last 364; the bulk section starts at the next multiple of 16.
    let archive_len = u64::from_le_bytes(bytes[32..40].try_into().unwrap()) as usize;
    let root = archive_len - 364;
    let bulk = archive_len.div_ceil(16) * 16;
    let (bases, count) = vec_at(root + 212);
    assert_eq!(count, 2);
    // vertex_parents: an index list at 196, one byte per vertex here.
    assert_eq!((p[root + 220], u32_at(root + 220 + 4)), (1, n as u32));
    let (parent_bytes, _) = vec_at(root + 220 + 8);
    let parent = |v: usize| v - p[parent_bytes + v] as usize; // stored as v - parent
    assert_eq!((0..n).map(|v| parent(v) as u32).collect::<Vec<_>>(), parents);
    let basis = |b: usize| spec_basis(p, bulk, bases + 52 * b, n3, parent);
    let weights = |o: usize, rows: usize, b: &SpecBasis| spec_weights(p, bulk, o, rows, b);
    let (b0, b1) = (basis(0), basis(1));
    assert_eq!((b0.rank, b1.rank), (2, 1));
    assert_eq!(b0.modes, modes0);
    assert_eq!(b1.modes, modes1);
    assert_eq!((b0.mode_steps.clone(), b0.weight_step), (vec![0.25, 0.5], 0.125));
    // The space's table: (grid 2 - 1) * 2 + 1 = 3 samples x 2 keys = 6 rows.
    let space = target(root + 196);
    assert_eq!(p[space + 76], 1); // corrections: Some
    let c = space + 80;
    assert_eq!([u32_at(c), u32_at(c + 4), u32_at(c + 8)], [2, 2, 0]);
    assert_eq!(weights(c + 12, 6, &b0), table_weights);
    let t = target(root + 204);
    assert_eq!(p[t + 60], 1); // bridge: Some
    let br = t + 64;
    assert_eq!((f32_at(br), u32_at(br + 4), u32_at(br + 8)), (30.0, 3, 1));
    assert_eq!(weights(br + 12, 3, &b1), bridge_weights);
}

/// A displacement basis as decoded by [`spec_basis`].
struct SpecBasis {
    rank: usize,
    mode_steps: Vec<f32>,
    /// `rank * n3` mode integers, mode after mode.
    modes: Vec<i32>,
    weight_step: f32,
    weight_limit: i32,
    weight_table: Vec<u32>,
}

/// Decodes the `DisplacementModes` at payload offset `d` (its modes predicted from `parent`)
/// the way docs/FORMAT.md ("Displacement modes") describes; `bulk` is the bulk section's start.
fn spec_basis(p: &[u8], bulk: usize, d: usize, n3: usize, parent: impl Fn(usize) -> usize) -> SpecBasis {
    let u16_at = |o: usize| u16::from_le_bytes(p[o..o + 2].try_into().unwrap());
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let i32_at = |o: usize| i32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let vec_at = |o: usize| ((o as i64 + i32_at(o) as i64) as usize, u32_at(o + 4) as usize);
    let span_at = |o: usize| (bulk + 2 * u32_at(o) as usize, u32_at(o + 4) as usize);
    let rank = u32_at(d) as usize;
    let (steps, len) = vec_at(d + 4);
    assert_eq!(len, rank);
    let mode_steps: Vec<f32> = (0..rank).map(|j| f32_at(steps + 4 * j)).collect();
    let (limits, _) = vec_at(d + 12);
    let limits: Vec<i32> = (0..rank).map(|j| u16_at(limits + 2 * j) as i32).collect();
    let table = |o: usize| {
        let (at, len) = vec_at(o);
        assert_eq!(len, 44);
        (0..len).map(|s| u16_at(at + 2 * s) as u32).collect::<Vec<u32>>()
    };
    let (mode_table, weight_table) = (table(d + 28), table(d + 36));
    let (words, len) = span_at(d + 44);
    let word = |i: usize| if i < len { u16_at(words + 2 * i) as u32 } else { 0 };
    let r = spec_residuals(word, &mode_table, rank * n3);
    let mut modes = vec![0i32; rank * n3];
    for i in 0..rank * n3 {
        let (j, v, a) = (i / n3, i % n3 / 3, i % 3);
        let predicted = if v == 0 { 0 } else { modes[j * n3 + 3 * parent(v) + a] };
        let l = limits[j];
        modes[i] = predicted.wrapping_add(r[i]).clamp(-l, l);
    }
    SpecBasis {
        rank,
        mode_steps,
        modes,
        weight_step: f32_at(d + 20),
        weight_limit: u32_at(d + 24) as i32,
        weight_table,
    }
}

/// The `rows * rank` weights of the stream whose span is at payload offset `o`, each predicted
/// from the same mode's weight a row before (docs/FORMAT.md, "Displacement modes").
fn spec_weights(p: &[u8], bulk: usize, o: usize, rows: usize, b: &SpecBasis) -> Vec<i32> {
    let u16_at = |o: usize| u16::from_le_bytes(p[o..o + 2].try_into().unwrap());
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let (words, len) = (bulk + 2 * u32_at(o) as usize, u32_at(o + 4) as usize);
    let word = |i: usize| if i < len { u16_at(words + 2 * i) as u32 } else { 0 };
    let (rank, limit) = (b.rank, b.weight_limit);
    let r = spec_residuals(word, &b.weight_table, rows * rank);
    let mut w = vec![0i32; rows * rank];
    for i in 0..rows * rank {
        let predicted = if i >= rank { w[i - rank] } else { 0 };
        w[i] = predicted.wrapping_add(r[i]).clamp(-limit, limit);
    }
    w
}

/// The modal fixture's source (offline/tests/all/codec.rs has the same formula and writes
/// tests/data/modal.pack from it at tolerance 1e-3): 40 vertices along x, 30 frames of a mean
/// plus two shapes.
fn modal_fixture_position(f: usize, v: usize) -> [f32; 3] {
    let (t, u) = (f as f32 * 0.2, v as f32);
    [u, (0.3 * u).sin() * (1.0 + 0.5 * t.sin()), 0.1 * u * (2.0 * t).cos()]
}

/// Decodes the modal clip of tests/data/modal.pack the way docs/FORMAT.md describes ("Modal
/// clips"), with raw offsets and no code of this crate: the mean as a one-frame predictive clip,
/// then the clip's weights over its basis.
#[test]
fn a_reader_following_the_spec_decodes_modal_positions() {
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/modal.pack")).unwrap();
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()), 15);
    let p = &bytes[HEADER_LEN..];
    let u16_at = |o: usize| u16::from_le_bytes(p[o..o + 2].try_into().unwrap());
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let i32_at = |o: usize| i32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let f32_at = |o: usize| f32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let target = |o: usize| (o as i64 + i32_at(o) as i64) as usize;
    let vec_at = |o: usize| (target(o), u32_at(o + 4) as usize);
    let archive_len = u64::from_le_bytes(bytes[32..40].try_into().unwrap()) as usize;
    let root = archive_len - 364;
    let bulk = archive_len.div_ceil(16) * 16;
    let n = u32_at(root + 8) as usize;
    let n3 = 3 * n;
    assert_eq!(n, 40);
    let (clip, clips) = vec_at(root + 180);
    assert_eq!(clips, 1);
    let frames = u32_at(clip + 12) as usize;
    assert_eq!(frames, 30);
    // Modal is variant 3 of the encoding (tag at clip + 32, value at + 36).
    assert_eq!(p[clip + 32], 3, "modal");
    let m = clip + 36;
    let (mean, origin, step) = spec_predictive(p, (bulk, root), m + 28, n, 1);
    assert_eq!(mean.len(), 1, "the mean is one frame");
    let basis = u32_at(m + 108) as usize;
    // The vertex parents (an index list at root + 220: width, count, bytes).
    let (width, (parent_bytes, _)) = (p[root + 220] as usize, vec_at(root + 220 + 8));
    // Stored as how far back each parent is: parent = v - entry v.
    let parent = |v: usize| {
        v - match width {
            1 => p[parent_bytes + v] as usize,
            2 => u16_at(parent_bytes + 2 * v) as usize,
            _ => u32_at(parent_bytes + 4 * v) as usize,
        }
    };
    // The basis (52 bytes each, from root + 212): modes predicted from the parent's; the
    // weights, `frames * rank`, each from the same mode's weight a frame before.
    let (bases, _) = vec_at(root + 212);
    let basis = spec_basis(p, bulk, bases + 52 * basis, n3, parent);
    let (rank, modes) = (basis.rank, &basis.modes);
    let w = spec_weights(p, bulk, m + 112, frames, &basis);
    // Frame f = mean + sum_j w[f][j] * (weight_step * mode_steps[j]) * m_j, within the stated
    // error of the source.
    let max_error = f32_at(m + 24);
    let mut largest = 0.0f32;
    for f in 0..frames {
        for v in 0..n {
            let want = modal_fixture_position(f, v);
            let mut d2 = 0.0f32;
            for a in 0..3 {
                let c = 3 * v + a;
                let mut x = origin[a] + mean[0][c] as f32 * step;
                for j in 0..rank {
                    x += w[f * rank + j] as f32 * (basis.weight_step * basis.mode_steps[j]) * modes[j * n3 + c] as f32;
                }
                d2 += (x - want[a]).powi(2);
            }
            largest = largest.max(d2.sqrt());
        }
    }
    assert!(
        largest <= max_error * 1.001,
        "largest error {largest:e}, stated {max_error:e}"
    );
    assert!(max_error > 0.0 && max_error < 0.05, "{max_error}");
}

/// A pack of `topology` and one still clip of two frames (for the lists' reference readers).
fn still_pack(name: &str, topology: Topology) -> Vec<u8> {
    let n = topology.vertex_count as usize;
    let frames = [vec![[0.0f32, 1.0, 2.0]; n], vec![[1.0f32, 1.0, 2.0]; n]];
    let refs: Vec<&[[f32; 3]]> = frames.iter().map(|f| f.as_slice()).collect();
    encode_pack(&PackContents {
        name: name.into(),
        topology,
        clips: vec![quantize_clip("still", 30.0, true, n, &refs, None).unwrap().clip],
        ..Default::default()
    })
}

/// The entries of a first-use index list (`width = 6`) from its `bytes` and `count`, as
/// docs/FORMAT.md ("Compact lists") describes.
fn spec_first_use_list(bytes: &[u8], count: usize) -> Vec<u32> {
    let w = bytes[0] as usize;
    let blocks = count.div_ceil(64);
    let int = |o: usize| (0..w).map(|k| (bytes[o + k] as u32) << (8 * k)).sum::<u32>();
    let bits = |b: usize| u64::from_le_bytes(bytes[1 + 8 * b..9 + 8 * b].try_into().unwrap());
    (0..count)
        .map(|i| {
            let (b, bit) = (i / 64, i % 64);
            let k = int(1 + 8 * blocks + w * b) as usize + (bits(b) & ((1u64 << bit) - 1)).count_ones() as usize;
            if bits(b) >> bit & 1 == 1 {
                k as u32
            } else {
                int(1 + blocks * (8 + w) + w * (i - k))
            }
        })
        .collect()
}

/// A pack whose render vertices repeat a vertex at a seam every fifth one, the vertices
/// numbered in the order the render vertices first show them: the position map is a first-use
/// list, which a reader following docs/FORMAT.md reads back at any place.
#[test]
fn a_reader_following_the_spec_decodes_a_first_use_position_map() {
    let mut position = Vec::new();
    let mut next = 0u32;
    for r in 0..400u32 {
        if r % 5 == 4 {
            position.push((r * 37) % next);
        } else {
            position.push(next);
            next += 1;
        }
    }
    let n = next;
    let render_triangles: Vec<[u32; 3]> = (0..398).map(|r| [r, r + 1, r + 2]).collect();
    let welded: Vec<[u32; 3]> = render_triangles
        .iter()
        .map(|t| t.map(|r| position[r as usize]))
        .collect();
    let bytes = still_pack(
        "seams",
        Topology::new(
            n,
            welded,
            Some(RenderLayout {
                position: position.clone(),
                triangles: render_triangles,
                uvs: None,
                colors: None,
                base_color: [1.0; 4],
                texture: None,
            }),
        ),
    );
    let p = &bytes[HEADER_LEN..];
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let target = |o: usize| (o as i64 + i32::from_le_bytes(p[o..o + 4].try_into().unwrap()) as i64) as usize;
    let archive_len = u64::from_le_bytes(bytes[32..40].try_into().unwrap()) as usize;
    let root = archive_len - 364;
    assert_eq!(p[root + 8 + 20], 1, "render: Some");
    let list = root + 8 + 24; // RenderLayout.position
    assert_eq!(p[list], 6, "a first-use list");
    let count = u32_at(list + 4) as usize;
    assert_eq!(count, position.len());
    let stored = &p[target(list + 8)..target(list + 8) + u32_at(list + 12) as usize];
    assert!(stored.len() < count, "{} bytes for {count} entries", stored.len());
    assert_eq!(spec_first_use_list(stored, count), position);
}

/// The entries of a coded index list (`width = 3`) from its `bytes` and `count`, as
/// docs/FORMAT.md ("Compact lists") describes, with [`spec_residuals`] for its rANS stream.
fn spec_coded_list(bytes: &[u8], count: usize) -> Vec<u32> {
    let k = bytes[0] as usize;
    let mut freq = vec![0u32; 44];
    for (s, f) in freq.iter_mut().enumerate().take(k) {
        *f = u16::from_le_bytes([bytes[1 + 2 * s], bytes[2 + 2 * s]]) as u32;
    }
    assert_eq!(freq.iter().sum::<u32>(), 4096);
    let words = &bytes[1 + 2 * k..];
    let word = |i: usize| {
        words
            .get(2 * i..2 * i + 2)
            .map_or(0, |w| u16::from_le_bytes([w[0], w[1]]) as u32)
    };
    // spec_residuals undoes the zigzag step; a coded list's values are `z` themselves.
    let values = spec_residuals(word, &freq, count)
        .into_iter()
        .map(|r| ((r << 1) ^ (r >> 31)) as u32);
    let (mut recent, mut next) = (Vec::<u32>::new(), 0i64);
    values
        .map(|z| {
            let entry = if z < 8 {
                recent.remove(z as usize)
            } else {
                let d = (((z - 8) >> 1) as i64) ^ -(((z - 8) & 1) as i64);
                u32::try_from(next + d).unwrap()
            };
            recent.insert(0, entry);
            recent.truncate(8);
            next = next.max(entry as i64 + 1);
            entry
        })
        .collect()
}

/// A pack whose triangles are a long strip: the builder codes them, and a reader following
/// docs/FORMAT.md gets every corner back with raw offsets and no code of this crate.
#[test]
fn a_reader_following_the_spec_decodes_coded_triangles() {
    let n = 302u32;
    let triangles: Vec<[u32; 3]> = (0..n - 2).map(|i| [i, i + 1 + i % 2, i + 2 - i % 2]).collect();
    let bytes = still_pack("strip", Topology::new(n, triangles.clone(), None));
    let p = &bytes[HEADER_LEN..];
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let target = |o: usize| (o as i64 + i32::from_le_bytes(p[o..o + 4].try_into().unwrap()) as i64) as usize;
    let archive_len = u64::from_le_bytes(bytes[32..40].try_into().unwrap()) as usize;
    let root = archive_len - 364;
    assert_eq!(u32_at(root + 8), n); // vertex_count
    let list = root + 8 + 4; // Topology.triangles
    let count = u32_at(list + 4) as usize;
    assert_eq!(count, 3 * triangles.len());
    let coded = &p[target(list + 8)..target(list + 8) + u32_at(list + 12) as usize];
    assert!(coded.len() < count, "{} bytes for {count} corners", coded.len());
    // Coded, or triangle-coded where that is smaller (a strip is).
    let corners = match p[list] {
        3 => spec_coded_list(coded, count),
        5 => spec_triangle_list(coded, count),
        w => panic!("width {w}: not coded"),
    };
    assert_eq!(corners, triangles.iter().flatten().copied().collect::<Vec<_>>());
}

/// One rANS stream whose values each name their table, as docs/FORMAT.md ("The rANS stream")
/// describes: value `i` with state `i % 4`.
struct SpecStream<'a> {
    words: &'a [u8],
    x: [u32; 4],
    cursor: usize,
    i: usize,
}

impl<'a> SpecStream<'a> {
    fn new(words: &'a [u8]) -> Self {
        let mut s = SpecStream {
            words,
            x: [0; 4],
            cursor: 8,
            i: 0,
        };
        s.x = core::array::from_fn(|j| s.word(2 * j) | (s.word(2 * j + 1) << 16));
        s
    }

    fn word(&self, i: usize) -> u32 {
        self.words
            .get(2 * i..2 * i + 2)
            .map_or(0, |w| u16::from_le_bytes([w[0], w[1]]) as u32)
    }

    fn renormalize(&mut self, j: usize) {
        if self.x[j] < 65536 {
            self.x[j] = (self.x[j] << 16) | self.word(self.cursor);
            self.cursor += 1;
        }
    }

    /// The next value `z`, with frequencies `freq` (44 of them).
    fn value(&mut self, freq: &[u32]) -> u32 {
        let j = self.i % 4;
        self.i += 1;
        let slot = self.x[j] & 4095;
        let (mut s, mut start) = (0, 0);
        while slot >= start + freq[s] {
            start += freq[s];
            s += 1;
        }
        self.x[j] = freq[s] * (self.x[j] >> 12) + slot - start;
        self.renormalize(j);
        if s < 16 {
            return s as u32;
        }
        let b = s as u32 - 12;
        let (mut extra, mut shift) = (0, 0);
        while shift < b {
            let k = (b - shift).min(16);
            extra |= (self.x[j] & ((1 << k) - 1)) << shift;
            self.x[j] >>= k;
            self.renormalize(j);
            shift += k;
        }
        (1 << b) | extra
    }
}

/// The corners of a triangle-coded index list (`width = 5`) from its `bytes` and `count`, as
/// docs/FORMAT.md ("Compact lists", "Triangle-coded IndexList") describes.
fn spec_triangle_list(bytes: &[u8], count: usize) -> Vec<u32> {
    assert_eq!(count % 3, 0);
    // Ops, rotations, vertices.
    let mut at = 0;
    let tables: Vec<Vec<u32>> = (0..3)
        .map(|_| {
            let k = bytes[at] as usize;
            let mut freq = vec![0u32; 44];
            for (s, f) in freq.iter_mut().enumerate().take(k) {
                *f = u16::from_le_bytes([bytes[at + 1 + 2 * s], bytes[at + 2 + 2 * s]]) as u32;
            }
            assert_eq!(freq.iter().sum::<u32>(), 4096);
            at += 1 + 2 * k;
            freq
        })
        .collect();
    let mut stream = SpecStream::new(&bytes[at..]);
    let (mut edges, mut vertices) = (Vec::<(u32, u32)>::new(), Vec::<u32>::new());
    let (mut next, mut last) = (0u64, u32::MAX);
    let push_edge = |edges: &mut Vec<(u32, u32)>, e| {
        edges.insert(0, e);
        edges.truncate(15);
    };
    let mut vertex = |stream: &mut SpecStream| {
        let z = stream.value(&tables[2]);
        let v = if z == 0 {
            u32::try_from(next).unwrap()
        } else if z <= 12 {
            vertices[z as usize - 1]
        } else {
            let u = z - 13;
            let d = ((u >> 1) as i32) ^ -((u & 1) as i32);
            last = last.wrapping_add(1).wrapping_add(d as u32);
            last
        };
        if z == 0 || z > 12 {
            vertices.insert(0, v);
            vertices.truncate(12);
        }
        next = next.max(v as u64 + 1);
        v
    };
    let mut corners = Vec::new();
    while corners.len() < count {
        let o = stream.value(&tables[0]);
        if o < 15 {
            let (p, q) = edges[o as usize];
            let r = stream.value(&tables[1]);
            let t = vertex(&mut stream);
            corners.extend(match r {
                0 => [p, q, t],
                1 => [q, t, p],
                2 => [t, p, q],
                _ => panic!("rotation {r}"),
            });
            push_edge(&mut edges, (t, q));
            push_edge(&mut edges, (p, t));
        } else {
            assert_eq!(o, 15, "op");
            let [a, b, c] = [(); 3].map(|_| vertex(&mut stream));
            corners.extend([a, b, c]);
            push_edge(&mut edges, (b, a));
            push_edge(&mut edges, (c, b));
            push_edge(&mut edges, (a, c));
        }
    }
    corners
}

/// A UV-sphere-like mesh: `rings` x `segments` quads between poles, rows in order, each quad's
/// two triangles sharing their diagonal (a cache-friendly order), plus the pole fans.
fn sphere(rings: u32, segments: u32) -> Vec<[u32; 3]> {
    let at = |r: u32, s: u32| 1 + r * segments + s % segments;
    let south = 1 + (rings + 1) * segments;
    let mut t: Vec<[u32; 3]> = (0..segments).map(|s| [0, at(0, s + 1), at(0, s)]).collect();
    for r in 0..rings {
        for s in 0..segments {
            let (a, b, c, d) = (at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s));
            t.extend([[a, b, d], [b, c, d]]);
        }
    }
    t.extend((0..segments).map(|s| [south, at(rings, s), at(rings, s + 1)]));
    t
}

/// A reader following docs/FORMAT.md decodes a triangle-coded list to what the crate's
/// `IndexList` gives back, for a sphere in a cache-friendly order and shuffled.
#[test]
fn a_reader_following_the_spec_decodes_triangle_coded_lists() {
    use surfpack_formats::rkyv;
    let mesh = sphere(20, 24);
    let mut shuffled = mesh.clone();
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for i in (1..shuffled.len()).rev() {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        shuffled.swap(i, (x % (i as u64 + 1)) as usize);
        shuffled[i].rotate_left((x % 3) as usize);
    }
    for (name, triangles) in [("in order", &mesh), ("shuffled", &shuffled)] {
        let list = surfpack_formats::IndexList::triangles(triangles);
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let bytes = rkyv::to_bytes::<rkyv::rancor::Error>(&list).unwrap();
        let a = rkyv::access::<ArchivedIndexList, rkyv::rancor::Error>(&bytes).unwrap();
        assert_eq!(a.iter().collect::<Vec<_>>(), flat, "{name}");
        match list.width {
            5 => assert_eq!(spec_triangle_list(&list.bytes, flat.len()), flat, "{name}"),
            3 => assert_eq!(spec_coded_list(&list.bytes, flat.len()), flat, "{name}"),
            w => panic!("{name}: width {w}"),
        }
        if name == "in order" {
            assert_eq!(list.width, 5, "a cache-friendly sphere is triangle-coded");
            let bits = list.bytes.len() as f64 * 8.0 / triangles.len() as f64;
            assert!(bits < 4.0, "{bits:.2} bits a triangle");
        }
    }
}

/// Texture coordinates on a power-of-two grid (format 14, docs/FORMAT.md "Compact lists",
/// `UvList` kind 1), read with raw offsets: the residuals from the render vertex before.
#[test]
fn a_reader_following_the_spec_decodes_grid_texture_coordinates() {
    // 200 render vertices along a chart, on the grid of 2^-13 (an eighth of a texel of 1024).
    let n = 200usize;
    let uvs: Vec<[f32; 2]> = (0..n)
        .map(|r| [(1000 + 5 * r) as f32 / 8192.0, (3000 + (r * 37) % 50) as f32 / 8192.0])
        .collect();
    let frames = [vec![[0.0f32, 1.0, 2.0]; 3]];
    let refs: Vec<&[[f32; 3]]> = frames.iter().map(|f| f.as_slice()).collect();
    let bytes = encode_pack(&PackContents {
        name: "uvs".into(),
        topology: Topology::new(
            3,
            vec![[0, 1, 2]],
            Some(RenderLayout {
                position: (0..n as u32).map(|r| r % 3).collect(),
                triangles: vec![[0, 1, 2]],
                uvs: Some(uvs.clone()),
                colors: None,
                base_color: [1.0; 4],
                texture: None,
            }),
        ),
        clips: vec![quantize_clip("still", 30.0, false, 3, &refs, None).unwrap().clip],
        ..Default::default()
    });
    let p = &bytes[HEADER_LEN..];
    let u16_at = |o: usize| u16::from_le_bytes(p[o..o + 2].try_into().unwrap());
    let u32_at = |o: usize| u32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let i32_at = |o: usize| i32::from_le_bytes(p[o..o + 4].try_into().unwrap());
    let target = |o: usize| (o as i64 + i32_at(o) as i64) as usize;
    let vec_at = |o: usize| (target(o), u32_at(o + 4) as usize);
    let archive_len = u64::from_le_bytes(bytes[32..40].try_into().unwrap()) as usize;
    let root = archive_len - 364;
    assert_eq!(p[root + 8 + 20], 1, "render: Some");
    let render = root + 8 + 24;
    assert_eq!(p[render + 32], 1, "uvs: Some");
    let list = render + 36;
    // kind 1 (a grid) of 2^-bits, `count` entries, the table and the stream.
    let (kind, bits, count) = (p[list], p[list + 1] as u32, u32_at(list + 28) as usize);
    assert_eq!((kind, bits, count), (1, 13, n));
    let (table, table_len) = vec_at(list + 32);
    assert_eq!(table_len, 44);
    let freq: Vec<u32> = (0..44).map(|s| u16_at(table + 2 * s) as u32).collect();
    let (data, words) = vec_at(list + 40);
    let word = |i: usize| if i < words { u16_at(data + 2 * i) as u32 } else { 0 };
    let residuals = spec_residuals(word, &freq, 2 * count);
    let mut q = [0i32; 2];
    for (r, want) in uvs.iter().enumerate() {
        for a in 0..2 {
            q[a] = q[a].wrapping_add(residuals[2 * r + a]);
            let got = q[a] as f32 / (1u32 << bits) as f32;
            assert_eq!(got, want[a], "render vertex {r} axis {a}");
        }
    }
    // Far fewer bytes than two f32 each.
    assert!(
        2 * words + 2 * table_len < n * 8 / 3,
        "{} bytes",
        2 * words + 2 * table_len
    );
}
