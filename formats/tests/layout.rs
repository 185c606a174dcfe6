//! The archive layout docs/FORMAT.md promises to readers in other languages. If this test
//! fails, the layout changed: bump FORMAT_VERSION and update docs/FORMAT.md.

use core::mem::{align_of, offset_of, size_of};
use surfpack_formats::pack::*;
use surfpack_formats::write::{encode_pack, quantize_clip};
use surfpack_formats::{PackContents, Topology, HEADER_LEN};

#[test]
fn archived_layout_is_the_documented_one() {
    type Root = ArchivedPackContents;
    assert_eq!((size_of::<Root>(), align_of::<Root>()), (76, 4));
    assert_eq!(
        [
            offset_of!(Root, name),
            offset_of!(Root, topology),
            offset_of!(Root, clips),
            offset_of!(Root, bases),
            offset_of!(Root, spaces),
            offset_of!(Root, transitions)
        ],
        [0, 8, 44, 52, 60, 68]
    );
    assert_eq!(size_of::<ArchivedTopology>(), 36);
    assert_eq!(
        [
            offset_of!(ArchivedTopology, vertex_count),
            offset_of!(ArchivedTopology, triangles),
            offset_of!(ArchivedTopology, uvs),
            offset_of!(ArchivedTopology, source_vertices)
        ],
        [0, 4, 12, 24]
    );
    assert_eq!(size_of::<ArchivedClip>(), 68);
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
    assert_eq!(size_of::<ArchivedPositionEncoding>(), 36);
    assert_eq!(size_of::<ArchivedQuantizedPositions>(), 32);
    assert_eq!(
        [
            offset_of!(ArchivedQuantizedPositions, min),
            offset_of!(ArchivedQuantizedPositions, step),
            offset_of!(ArchivedQuantizedPositions, data)
        ],
        [0, 12, 24]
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
    assert_eq!(size_of::<S>(), 104);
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
    assert_eq!(size_of::<C>(), 24);
    assert_eq!(
        [
            offset_of!(C, samples_per_cell),
            offset_of!(C, phase_keys),
            offset_of!(C, scale),
            offset_of!(C, data)
        ],
        [0, 4, 8, 16]
    );
    type T = ArchivedTransition;
    assert_eq!(size_of::<T>(), 96);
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
    assert_eq!(size_of::<Br>(), 32);
    assert_eq!(
        [
            offset_of!(Br, fps),
            offset_of!(Br, frame_count),
            offset_of!(Br, mode_scale),
            offset_of!(Br, modes),
            offset_of!(Br, weights)
        ],
        [0, 4, 8, 16, 24]
    );
}

/// Reads a pack the way docs/FORMAT.md tells a foreign reader to: raw offsets, no rkyv.
#[test]
fn a_reader_following_the_spec_finds_the_data() {
    let frames = [vec![[0.0f32, 1.0, 2.0]; 3], vec![[1.0f32, 1.0, 2.0]; 3]];
    let refs: Vec<&[[f32; 3]]> = frames.iter().map(|f| f.as_slice()).collect();
    let bytes = encode_pack(&PackContents {
        name: "a character name longer than eight bytes".into(),
        topology: Topology {
            vertex_count: 3,
            triangles: vec![[0, 1, 2]],
            uvs: None,
            source_vertices: None,
        },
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
    let root = p.len() - 76;
    assert_eq!(string_at(root), "a character name longer than eight bytes");
    assert_eq!(u32_at(root + 8), 3); // vertex_count
    assert_eq!(u32_at(root + 8 + 4 + 4), 1); // triangles.len
    let tris = target(root + 8 + 4);
    assert_eq!([u32_at(tris), u32_at(tris + 4), u32_at(tris + 8)], [0, 1, 2]);
    assert_eq!(p[root + 8 + 12], 0); // uvs: None
    assert_eq!(u32_at(root + 44 + 4), 1); // clips.len
    let clip = target(root + 44);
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
    assert_eq!(u32_at(root + 52 + 4), 0); // no bases
    let data = target(q + 24);
    let x_of_frame1 = u16::from_le_bytes([p[data + 18], p[data + 19]]);
    assert_eq!(x_of_frame1, 65535);
}
