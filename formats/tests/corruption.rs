//! Every damaged pack is refused with an `Err`: never a panic, never `Ok` with other data.

use surfpack_formats::write::{aligned_copy, encode_pack, frame_payload, quantize_clip};
use surfpack_formats::{
    validate, Checksum, PackContents, PackError, RenderLayout, RootKey, Texture, Topology, FORMAT_VERSION, HEADER_LEN,
};

/// A small but complete pack: a tetrahedron with UVs, a weld map and two clips, one with root
/// motion.
fn small_pack() -> PackContents {
    let rest = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let frames: Vec<Vec<[f32; 3]>> = (0..3)
        .map(|f| {
            rest.iter()
                .map(|p| [p[0] + f as f32 * 0.1, p[1], p[2] * (1.0 + f as f32)])
                .collect()
        })
        .collect();
    let refs: Vec<&[[f32; 3]]> = frames.iter().map(|f| f.as_slice()).collect();
    let root: Vec<RootKey> = (0..3)
        .map(|f| RootKey {
            translation: [f as f32, 0.0, 0.0],
            yaw: 0.1,
        })
        .collect();
    let walk = quantize_clip("walk", 30.0, true, 4, &refs, Some(&root)).unwrap().clip;
    let wave = quantize_clip("wave", 24.0, false, 4, &refs[..2], None).unwrap().clip;
    PackContents {
        name: "tetra".into(),
        topology: Topology {
            vertex_count: 4,
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
            // Vertex 1 is split at a seam: render vertices 1 and 4 show it.
            render: Some(RenderLayout {
                position: vec![0, 1, 2, 3, 1],
                triangles: vec![[0, 2, 1], [0, 4, 3], [0, 3, 2], [4, 2, 3]],
                uvs: Some(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]]),
                colors: Some(vec![[1.0, 0.5, 0.0, 1.0]; 5]),
                base_color: [1.0; 4],
                texture: Some(Texture {
                    mime_type: "image/png".into(),
                    data: b"\x89PNG".to_vec(),
                }),
            }),
        },
        clips: vec![walk, wave],
        ..Default::default()
    }
}

/// splitmix64: a tiny deterministic generator, so failures reproduce.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn the_intact_pack_is_accepted_and_reads_back() {
    let pack = small_pack();
    let bytes = aligned_copy(&encode_pack(&pack));
    validate(&bytes, Checksum::Verify).expect("intact pack");
    let back: PackContents = surfpack_formats::contents(&bytes, Checksum::Verify).unwrap();
    assert_eq!(back, pack);
}

#[test]
fn every_truncation_is_refused() {
    let bytes = encode_pack(&small_pack());
    let buf = aligned_copy(&bytes);
    for len in 0..bytes.len() {
        let err = validate(&buf[..len], Checksum::Verify).expect_err("truncated pack accepted");
        if len >= HEADER_LEN {
            assert_eq!(
                err,
                PackError::Truncated {
                    expected: bytes.len() as u64,
                    found: len as u64
                },
                "length {len}"
            );
        }
    }
}

#[test]
fn every_single_byte_flip_is_refused() {
    let bytes = encode_pack(&small_pack());
    for i in 0..bytes.len() {
        for mask in [0x01u8, 0x80, 0xff] {
            let mut damaged = bytes.clone();
            damaged[i] ^= mask;
            let buf = aligned_copy(&damaged);
            assert!(
                validate(&buf, Checksum::Verify).is_err(),
                "byte {i} ^ {mask:#x} accepted"
            );
        }
    }
}

#[test]
fn random_multi_byte_corruptions_are_refused() {
    let bytes = encode_pack(&small_pack());
    let mut rng = Rng(0x5eed);
    for case in 0..20_000 {
        let mut damaged = bytes.clone();
        let count = 2 + rng.below(16);
        let mut changed = false;
        for _ in 0..count {
            let i = rng.below(damaged.len());
            let v = rng.next() as u8;
            changed |= damaged[i] != v;
            damaged[i] = v;
        }
        // Sometimes also cut or extend the file.
        match rng.below(8) {
            0 => damaged.truncate(rng.below(damaged.len())),
            1 => damaged.extend((0..1 + rng.below(64)).map(|_| rng.next() as u8)),
            _ => {}
        }
        if !changed && damaged.len() == bytes.len() {
            continue;
        }
        let buf = aligned_copy(&damaged);
        assert!(validate(&buf, Checksum::Verify).is_err(), "case {case} accepted");
    }
}

#[test]
fn bad_magic_is_named() {
    let mut bytes = encode_pack(&small_pack());
    bytes[0] = b'X';
    let err = validate(&aligned_copy(&bytes), Checksum::Verify).unwrap_err();
    assert!(matches!(err, PackError::BadMagic { .. }), "{err:?}");
    assert!(err.to_string().starts_with("bad magic"), "{err}");
}

#[test]
fn a_future_version_is_refused_with_both_versions() {
    let mut bytes = encode_pack(&small_pack());
    bytes[8..12].copy_from_slice(&16u32.to_le_bytes());
    let err = validate(&aligned_copy(&bytes), Checksum::Verify).unwrap_err();
    assert_eq!(
        err,
        PackError::UnsupportedVersion {
            found: 16,
            supported: FORMAT_VERSION
        }
    );
    let msg = err.to_string();
    assert_eq!(
        msg,
        format!("unsupported version 16, this build reads {FORMAT_VERSION}")
    );
}

#[test]
fn version_3_to_14_packs_are_refused_naming_both_versions() {
    // Version 3 had no coded clips, version 4 no render layout, version 5 raw correction
    // tables and bridges, version 6 its streams inside the archive, version 7 its topology and
    // render layout in u32 and f32 lists, version 8 no skin, version 9 no clips predicted from
    // vertex parents, version 10 no modal clips, version 11 no coded triangle and palette
    // lists, version 12 no first-use or triangle-coded lists, version 13 no joint trees, runs
    // or grid texture coordinates, version 14 no prefix-coded clips; their packs are rebuilt, not read (docs/FORMAT.md).
    for old in [3u32, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14] {
        let mut bytes = encode_pack(&small_pack());
        bytes[8..12].copy_from_slice(&old.to_le_bytes());
        let err = validate(&aligned_copy(&bytes), Checksum::Verify).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!("unsupported version {old}, this build reads 15")
        );
    }
}

#[test]
fn truncation_reports_both_lengths() {
    let bytes = encode_pack(&small_pack());
    let buf = aligned_copy(&bytes);
    let err = validate(&buf[..bytes.len() - 5], Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("truncated: expected {} bytes, found {}", bytes.len(), bytes.len() - 5)
    );
}

#[test]
fn a_flipped_payload_byte_is_a_checksum_mismatch() {
    let mut bytes = encode_pack(&small_pack());
    let last = bytes.len() - 1;
    bytes[last] ^= 0x10;
    let err = validate(&aligned_copy(&bytes), Checksum::Verify).unwrap_err();
    assert!(matches!(err, PackError::ChecksumMismatch { .. }), "{err:?}");
    assert!(err.to_string().starts_with("checksum mismatch"));
}

#[test]
fn garbage_with_a_valid_checksum_is_an_invalid_archive() {
    // Random payload, honestly checksummed: only archive validation can catch it.
    let mut rng = Rng(42);
    let mut invalid = 0;
    for _ in 0..200 {
        // A whole number of 16-byte blocks, all archive (an empty bulk section).
        let payload: Vec<u8> = (0..16 * (4 + rng.below(32))).map(|_| rng.next() as u8).collect();
        let buf = aligned_copy(&frame_payload(&payload, payload.len()));
        match validate(&buf, Checksum::Verify) {
            Err(PackError::InvalidArchive { reason }) => {
                assert!(!reason.is_empty());
                invalid += 1;
            }
            other => panic!("garbage payload gave {other:?}"),
        }
    }
    assert_eq!(invalid, 200);
    let err = validate(&aligned_copy(&frame_payload(&[0u8; 16], 3)), Checksum::Verify).unwrap_err();
    assert!(err.to_string().starts_with("invalid archive: "), "{err}");
}

#[test]
fn inconsistent_clips_are_named() {
    let mut pack = small_pack();
    let surfpack_formats::PositionEncoding::QuantizedU16(q) = &mut pack.clips[1].positions else {
        panic!("small_pack's clips are on the u16 grid");
    };
    q.data.pop();
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert!(
        matches!(err, PackError::InconsistentClip { ref clip, .. } if clip == "wave"),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "inconsistent clip 'wave': 23 quantized values, expected 24 (2 frames x 4 vertices x 3)"
    );

    let mut pack = small_pack();
    pack.clips[0].root_motion.as_mut().unwrap().pop();
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent clip 'walk': 2 root-motion keys for 3 frames"
    );

    let mut pack = small_pack();
    pack.clips[1].fps = f32::NAN;
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert!(err.to_string().contains("frame rate NaN"), "{err}");

    let mut pack = small_pack();
    pack.clips[1].name = "walk".into();
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert!(err.to_string().contains("two clips have this name"), "{err}");
}

#[test]
fn out_of_range_indices_are_inconsistent_topology() {
    let mut pack = small_pack();
    pack.topology.triangles[2] = [0, 4, 2];
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent topology: triangle 2 uses vertex 4, but there are 4 vertices"
    );

    let render_err = |edit: &dyn Fn(&mut RenderLayout)| {
        let mut pack = small_pack();
        edit(pack.topology.render.as_mut().unwrap());
        validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify)
            .unwrap_err()
            .to_string()
    };
    assert_eq!(
        render_err(&|r| r.position[1] = 9),
        "inconsistent topology: render layout: render vertex 1 shows vertex 9, but there are 4 vertices"
    );
    assert_eq!(
        render_err(&|r| {
            r.uvs.as_mut().unwrap().pop();
        }),
        "inconsistent topology: render layout: texture coordinates has 4 entries, expected 5"
    );
    assert_eq!(
        render_err(&|r| r.triangles[1] = [0, 2, 3]),
        "inconsistent topology: render layout: triangle 1 corner 1: render vertex 2 shows vertex 2, the triangle has 1"
    );
    assert_eq!(
        render_err(&|r| r.triangles[3] = [7, 2, 3]),
        "inconsistent topology: render layout: triangle 3 uses render vertex 7, but there are 5"
    );
    assert!(render_err(&|r| r.uvs.as_mut().unwrap()[2][0] = f32::NAN).contains("not finite"));
    assert!(render_err(&|r| r.colors.as_mut().unwrap()[0][3] = 1.5).contains("outside 0..=1"));
    assert!(render_err(&|r| r.base_color[0] = f32::INFINITY).contains("base colour"));
    assert!(render_err(&|r| r.texture.as_mut().unwrap().mime_type = "image/gif".into()).contains("image/gif"));
    assert!(render_err(&|r| r.uvs = None).contains("without texture coordinates"));
    assert!(render_err(&|r| {
        r.triangles.pop();
    })
    .contains("render triangle corners has 9 entries, expected 12"));
}

#[test]
fn header_flags_and_trailing_bytes_are_refused() {
    let mut bytes = encode_pack(&small_pack());
    bytes[12] = 1;
    let err = validate(&aligned_copy(&bytes), Checksum::Verify).unwrap_err();
    assert_eq!(err, PackError::UnknownFlags { flags: 1 });

    let mut bytes = encode_pack(&small_pack());
    bytes.push(0);
    let err = validate(&aligned_copy(&bytes), Checksum::Verify).unwrap_err();
    assert!(matches!(err, PackError::TrailingBytes { .. }), "{err:?}");
}

#[test]
fn a_misaligned_buffer_is_refused_not_read() {
    let bytes = encode_pack(&small_pack());
    let mut buf = rkyv::util::AlignedVec::<16>::new();
    buf.push(0);
    buf.extend_from_slice(&bytes);
    let err = validate(&buf[1..], Checksum::Verify).unwrap_err();
    assert_eq!(err, PackError::Misaligned { offset: 1 });
}

#[test]
fn quantization_refuses_non_finite_coordinates() {
    let frames = [vec![[0.0f32; 3]; 3], vec![[0.0, f32::NAN, 0.0]; 3]];
    let refs: Vec<&[[f32; 3]]> = frames.iter().map(|f| f.as_slice()).collect();
    let err = quantize_clip("bad", 30.0, false, 3, &refs, None).unwrap_err();
    assert_eq!(
        err.to_string(),
        "clip 'bad': frame 1, vertex 0 has a NaN or infinite coordinate"
    );
}

/// A minimal valid 1-D space over the two clips of `small_pack`, and a transition into it.
fn pack_with_space() -> PackContents {
    use surfpack_formats::{Motion, ParameterAxis, ParametricSpace, Transition};
    let mut pack = small_pack();
    pack.spaces.push(ParametricSpace {
        name: "loco".into(),
        sources: vec![0, 1],
        grid: [2, 1],
        parameters: vec![ParameterAxis {
            name: "speed".into(),
            min: 1.0,
            max: 3.0,
            unit: "m/s".into(),
        }],
        phase_samples: 2,
        phase_to_frame: vec![0.0, 1.5, 3.0, 0.0, 0.5, 1.0],
        cycle_duration: vec![0.1, 0.08],
        root_path: vec![RootKey::default(); 6],
        inverse_grid: [2, 1],
        inverse_map: vec![[0.0, 0.0], [1.0, 0.0]],
        corrections: None,
    });
    pack.transitions.push(Transition {
        from: Motion::Clip(1),
        to: Motion::Space(0),
        source_phase: 0.5,
        source_u_min: [0.0; 2],
        source_u_max: [0.0; 2],
        target_phase: 0.25,
        target_u: [0.5, 0.0],
        window: 5,
        cost: 0.1,
        align_yaw: 0.0,
        bridge: None,
    });
    pack
}

#[test]
fn sections_are_checked_against_the_pack() {
    let ok = pack_with_space();
    assert!(validate(&aligned_copy(&encode_pack(&ok)), Checksum::Verify).is_ok());

    let mut pack = ok.clone();
    pack.spaces[0].sources[1] = 7;
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent parametric space 0 'loco': source 1 is clip 7, which does not exist"
    );

    let mut pack = ok.clone();
    pack.spaces[0].phase_to_frame[4] = 9.0;
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert!(
        err.to_string().contains("phase table of source 1 leaves clip 'wave'"),
        "{err}"
    );

    let mut pack = ok.clone();
    pack.transitions[0].to = surfpack_formats::Motion::Space(3);
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert!(matches!(err, PackError::InconsistentSection { .. }), "{err:?}");
    assert!(err.to_string().starts_with("inconsistent transition 0:"), "{err}");

    let mut pack = ok.clone();
    let n3 = pack.topology.vertex_count as usize * 3;
    let modes: Vec<i32> = (0..2 * n3).map(|i| i as i32 % 5 - 2).collect();
    let parents = surfpack_formats::write::previous_vertex_parents(n3 / 3);
    let (basis, streams) = surfpack_formats::write::code_displacements(
        2,
        &[0.01, 0.02],
        0.5,
        (&modes, &parents),
        &[vec![2, 1, 1, 0, 0, 0]],
    );
    pack.transitions[0].bridge = Some(surfpack_formats::Bridge {
        fps: 30.0,
        frame_count: 3,
        basis: 0,
        weights: streams[0].clone(),
    });
    // A bridge needs its basis.
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent displacement modes: a table, bridge or modal clip refers to basis 0, the pack has 0"
    );
    pack.displacements.push(basis);
    // Its modes need a parent per vertex, each an earlier vertex (format 8).
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "inconsistent displacement modes: 1 bases need a parent per vertex, the pack has 0 for {} vertices",
            n3 / 3
        )
    );
    pack.vertex_parents = parents.clone();
    pack.vertex_parents[2] = 2;
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent vertex parents: vertex 2 is predicted from 0 vertices back, not an earlier vertex"
    );
    pack.vertex_parents = parents[1..].to_vec();
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "inconsistent vertex parents: vertex parents has {} entries, expected {}",
            n3 / 3 - 1,
            n3 / 3
        )
    );
    pack.vertex_parents = parents;
    assert!(validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).is_ok());
    pack.displacements[0].mode_steps.pop();
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent displacement modes: basis 0: mode_steps has 1 entries, expected 2"
    );
    pack.displacements[0].mode_steps.push(f32::NAN);
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent displacement modes: basis 0: mode_steps[1] = NaN is not in (0, 1e6]"
    );
    pack.displacements[0].mode_steps[1] = 0.02;
    pack.displacements[0].rank = 0;
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent displacement modes: basis 0: rank 0 is not in 1..=256"
    );
    pack.displacements[0].rank = 2;
    pack.transitions[0].bridge.as_mut().unwrap().frame_count = u32::MAX;
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent displacement modes: 8589934590 weights to decode, more than 16777216"
    );
    pack.transitions[0].bridge.as_mut().unwrap().frame_count = 3;
    pack.transitions[0].bridge.as_mut().unwrap().fps = 0.0;
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent transition 0: bridge frame rate 0 is not in [0.001, 10000]"
    );

    let mut pack = ok;
    pack.bases.push(surfpack_formats::LearnedBasis {
        clip: 0,
        frame: 1,
        variance_kept: 0.95,
        mean: vec![0.0; 12],
        scale: vec![1.0],
        components: vec![0; 11],
    });
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent learned basis 0: components has 11 entries, expected 12"
    );
}

#[test]
fn found_by_the_long_fuzz_run_a_subnormal_grid_step_is_refused() {
    // 2026-12-16, seed 2 case 175548 and 19 more: a predictive clip's step mutated to 6.3e-44
    // passed `step > 0`; the decoder's clamp range (bounds in steps) became infinite, and
    // inf * 0 played NaN. Opening now refuses bounds more than 2^30 steps from the origin.
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/coded.pack")).unwrap();
    let aligned = aligned_copy(&bytes);
    let mut pack: PackContents = surfpack_formats::contents(&aligned, Checksum::Verify).unwrap();
    let index = pack
        .clips
        .iter()
        .position(|c| matches!(c.positions, surfpack_formats::PositionEncoding::Predictive(_)))
        .expect("coded.pack has a predictive clip");
    for step in [6.3e-44, 1e-30] {
        if let surfpack_formats::PositionEncoding::Predictive(p) = &mut pack.clips[index].positions {
            p.step = step;
        }
        let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).expect_err("refused");
        assert!(err.to_string().contains("steps from the origin"), "{err}");
    }
}

#[test]
fn a_render_layout_keeps_the_triangles_once_and_the_attributes_compactly() {
    // Format 8: with a render layout the welded triangles are left out (the position map gives
    // them back), indices take one byte here, and the five equal colours one palette entry.
    let full = small_pack();
    let mut pack = small_pack();
    let t = &full.topology;
    pack.topology = Topology::new(t.vertex_count, t.triangles.clone(), t.render.clone());
    let bytes = aligned_copy(&encode_pack(&pack));
    let root = validate(&bytes, Checksum::Verify).unwrap();
    let stored = &root.topology;
    assert!(stored.triangles.is_empty());
    let render = stored.render.as_ref().unwrap();
    assert_eq!((render.position.width, render.triangles.width), (1, 1));
    let colors = render.colors.as_ref().unwrap();
    assert_eq!((colors.values.len(), colors.index.width, colors.len()), (1, 1, 5));
    // Five distinct texture coordinates: a palette would be larger, so they are kept in order
    // (and a grid's table alone would be larger than the five).
    let uvs = render.uvs.as_ref().unwrap();
    assert_eq!(uvs.kind, surfpack_formats::compact::uvs::PALETTE);
    assert_eq!((uvs.palette.values.len(), uvs.palette.index.width), (5, 0));
    // Everything reads back as it went in, bit for bit.
    let back: PackContents = surfpack_formats::contents(&bytes, Checksum::Verify).unwrap();
    assert_eq!(back.topology.render, t.render);
    assert_eq!(back.topology.welded_triangles(), t.triangles);
    // The archive (before the bulk section's padding) is the 12 triangle bytes smaller.
    let archive_len = |b: &[u8]| u64::from_le_bytes(b[32..40].try_into().unwrap());
    assert!(archive_len(&bytes) < archive_len(&encode_pack(&full)));

    // Left out, the welded triangles still bound the vertex count by their corners.
    let mut few = pack;
    let r = few.topology.render.as_mut().unwrap();
    r.triangles.truncate(1);
    let err = validate(&aligned_copy(&encode_pack(&few)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent topology: vertex count 4 is more than the 3 corners of its 1 triangles"
    );
}

#[test]
fn a_damaged_skin_is_refused_naming_what_is_wrong() {
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/skinned.pack")).unwrap();
    let aligned = aligned_copy(&bytes);
    let good: PackContents = surfpack_formats::contents(&aligned, Checksum::Verify).unwrap();
    assert!(good.skin.is_some());
    type Damage = fn(&mut PackContents);
    let cases: [(Damage, &str); 11] = [
        (
            |p| p.skin.as_mut().unwrap().joints[5] = 2,
            "skin: influence 5 names joint 2, the skin has 2",
        ),
        (
            |p| {
                p.skin.as_mut().unwrap().weights.pop();
            },
            "skin: skin weights has",
        ),
        (
            |p| p.skin.as_mut().unwrap().counts[7] = 3,
            "skin: vertex 7 has 3 influences, not 1 to 2",
        ),
        (
            |p| p.skin.as_mut().unwrap().counts[7] = 0,
            "skin: vertex 7 has 0 influences, not 1 to 2",
        ),
        (
            |p| p.skin.as_mut().unwrap().joint_count = 0,
            "skin: 0 joints, not 1 to 1024",
        ),
        (
            |p| p.skin.as_mut().unwrap().joint_count = 21,
            "skin: 21 joints for 120 vertices",
        ),
        (
            |p| p.skin.as_mut().unwrap().influences = 5,
            "skin: 5 influences per vertex, not 1 to 4",
        ),
        (
            |p| {
                p.skin.as_mut().unwrap().bind.pop();
            },
            "skin: bind coordinates has 359 entries, expected 360",
        ),
        (
            |p| p.skin.as_mut().unwrap().joint_boxes[1][4] = f32::NAN,
            "skin: joint boxes[10] = NaN is not finite",
        ),
        (
            |p| p.skin = None,
            "clip 'bend': a skinned clip in a pack without a skin",
        ),
        (
            |p| {
                if let surfpack_formats::PositionEncoding::Skinned(s) = &mut p.clips[0].positions {
                    s.max[1] = f32::INFINITY;
                }
            },
            "skinned max[1] = inf",
        ),
    ];
    for (damage, expected) in cases {
        let mut pack = good.clone();
        damage(&mut pack);
        let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).expect_err(expected);
        assert!(err.to_string().contains(expected), "{expected}: {err}");
    }
}

#[test]
fn a_damaged_joint_tree_or_run_is_refused_naming_what_is_wrong() {
    // Format 14: skinned.pack's clip is turns down its skin's tree, its frames in runs.
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/skinned.pack")).unwrap();
    let good: PackContents = surfpack_formats::contents(&aligned_copy(&bytes), Checksum::Verify).unwrap();
    fn tree(p: &mut PackContents) -> &mut surfpack_formats::JointTree {
        p.skin
            .as_mut()
            .unwrap()
            .tree
            .as_mut()
            .expect("skinned.pack's skin has a tree")
    }
    fn skinned(p: &mut PackContents) -> &mut surfpack_formats::SkinnedPositions {
        match &mut p.clips[0].positions {
            surfpack_formats::PositionEncoding::Skinned(s) => s,
            _ => panic!("skinned.pack's clip is skinned"),
        }
    }
    assert!(skinned(&mut good.clone()).translated.is_some());
    assert_ne!(
        skinned(&mut good.clone()).points.flags & surfpack_formats::coding::FLAG_RUNS,
        0
    );
    type Damage = fn(&mut PackContents);
    let cases: [(Damage, &str); 10] = [
        (
            |p| tree(p).parents[0] = 1,
            "skin: joint tree: joint 0's parent is 1 back, before the first joint",
        ),
        (
            |p| tree(p).levers[1] = 0.0,
            "skin: joint tree: joint 1's lever 0e0 is not in",
        ),
        (
            |p| tree(p).levers[0] = f32::NAN,
            "skin: joint tree: joint 0's lever NaN is not in",
        ),
        (
            |p| {
                tree(p).pivots.pop();
            },
            "skin: joint tree: pivots has 5 entries, expected 6",
        ),
        (
            |p| tree(p).extent[2] = -1.0,
            "skin: joint tree: bind extent on axis 2 is negative",
        ),
        (
            |p| tree(p).corner[0] = f32::INFINITY,
            "skin: joint tree: bind corner[0] = inf",
        ),
        (
            |p| p.skin.as_mut().unwrap().tree = None,
            "clip 'bend': turns down a joint tree, but the skin has none",
        ),
        (
            |p| skinned(p).translated = Some(vec![2]),
            "clip 'bend': translated joint 0 is 2: not below 2",
        ),
        (
            |p| skinned(p).translated = Some(vec![1, 1]),
            "clip 'bend': translated joint 1 is 1: not below 2 and after the one before",
        ),
        (
            |p| {
                skinned(p).points.frame_offsets.push(u32::MAX);
            },
            "clip 'bend': joint points: frame offsets has",
        ),
    ];
    for (damage, expected) in cases {
        let mut pack = good.clone();
        damage(&mut pack);
        let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).expect_err(expected);
        assert!(err.to_string().contains(expected), "{expected}: {err}");
    }
    // Runs are for a skinned clip's joints only.
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/coded.pack")).unwrap();
    let mut pack: PackContents = surfpack_formats::contents(&aligned_copy(&bytes), Checksum::Verify).unwrap();
    let surfpack_formats::PositionEncoding::Predictive(p) = &mut pack.clips[0].positions else {
        panic!("coded.pack's clip is predictive");
    };
    p.flags |= surfpack_formats::coding::FLAG_RUNS;
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent clip 'wave': frames coded in runs, which only a skinned clip's joints may be"
    );
}

#[test]
fn damaged_prefix_codes_are_refused_naming_what_is_wrong() {
    // Format 15: coded.pack's clip is prefix-coded, its tables code lengths.
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/coded.pack")).unwrap();
    let good: PackContents = surfpack_formats::contents(&aligned_copy(&bytes), Checksum::Verify).unwrap();
    fn coded(p: &mut PackContents) -> &mut surfpack_formats::PredictivePositions {
        match &mut p.clips[0].positions {
            surfpack_formats::PositionEncoding::Predictive(p) => p,
            _ => panic!("coded.pack's clip is predictive"),
        }
    }
    assert_ne!(
        coded(&mut good.clone()).flags & surfpack_formats::coding::FLAG_PREFIX,
        0
    );
    let lengths = "code lengths are not 300 four-bit lengths of at most 11 bits that make a prefix code";
    type Damage = fn(&mut PackContents);
    let cases: [(Damage, String); 6] = [
        // Too many codes: every symbol one bit long.
        (|p| coded(p).key_frequencies.fill(0x1111), format!("key {lengths}")),
        (|p| coded(p).inter_frequencies[3] = 0xc, format!("inter {lengths}")),
        (|p| coded(p).inter_frequencies.fill(0), format!("inter {lengths}")),
        (
            |p| {
                coded(p).key_frequencies.pop();
            },
            format!("key {lengths}"),
        ),
        (
            |p| {
                let offsets = &mut coded(p).frame_offsets;
                offsets[1] = offsets[0] + 5;
            },
            "frame 0's stream is shorter than its 6 words of parts' offsets".into(),
        ),
        (
            |p| coded(p).flags |= surfpack_formats::coding::FLAG_RUNS,
            "frames coded in runs, which only a skinned clip's joints may be".into(),
        ),
    ];
    for (damage, expected) in cases {
        let mut pack = good.clone();
        damage(&mut pack);
        let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).expect_err(&expected);
        assert!(err.to_string().contains(&expected), "{expected}: {err}");
    }
    // An incomplete code (room left over) is a usable one.
    let mut pack = good.clone();
    let p = coded(&mut pack);
    p.key_frequencies.fill(0);
    p.key_frequencies[0] = 1;
    let lengths = surfpack_formats::coding::prefix_lengths(p.key_frequencies.iter().copied());
    assert!(lengths.and_then(surfpack_formats::coding::canonical_codes).is_some());
}

#[test]
fn a_clip_predicted_from_vertex_parents_needs_them_and_joint_points_never_are() {
    // Format 10: coded.pack's clip is predicted from vertex parents.
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/coded.pack")).unwrap();
    let mut pack: PackContents = surfpack_formats::contents(&aligned_copy(&bytes), Checksum::Verify).unwrap();
    let n = pack.topology.vertex_count;
    pack.vertex_parents.clear();
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("inconsistent clip 'wave': predicted from vertex parents, the pack has 0 for {n} vertices")
    );
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/skinned.pack")).unwrap();
    let mut pack: PackContents = surfpack_formats::contents(&aligned_copy(&bytes), Checksum::Verify).unwrap();
    pack.vertex_parents = (0..pack.topology.vertex_count).map(|v| v.saturating_sub(1)).collect();
    assert!(validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).is_ok());
    let surfpack_formats::PositionEncoding::Skinned(s) = &mut pack.clips[0].positions else {
        panic!("skinned.pack's clip is skinned");
    };
    s.points.flags |= surfpack_formats::coding::FLAG_PARENTS;
    let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).unwrap_err();
    assert_eq!(
        err.to_string(),
        "inconsistent clip 'bend': joint points: predicted from vertex parents, but they are not vertices"
    );
}

#[test]
fn a_modal_clip_needs_its_basis_and_sane_bounds() {
    // Format 11: modal.pack's clip is a mean and weights over basis 0.
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/modal.pack")).unwrap();
    let good: PackContents = surfpack_formats::contents(&aligned_copy(&bytes), Checksum::Verify).unwrap();
    fn modal(p: &mut PackContents) -> &mut surfpack_formats::ModalPositions {
        match &mut p.clips[0].positions {
            surfpack_formats::PositionEncoding::Modal(m) => m,
            _ => panic!("modal.pack's clip is modal"),
        }
    }
    type Damage = fn(&mut PackContents);
    let cases: [(Damage, &str); 7] = [
        (
            |p| modal(p).basis = 5,
            "a table, bridge or modal clip refers to basis 5, the pack has 1",
        ),
        (
            |p| {
                let extra = p.displacements[0].clone();
                p.displacements.push(extra);
            },
            "basis 1: no correction table, bridge or modal clip uses it",
        ),
        (|p| modal(p).max_error = -1.0, "modal max error -1e0 is negative"),
        (|p| modal(p).max_error = f32::NAN, "modal max error"),
        (
            |p| {
                let m = modal(p);
                m.min[2] = m.max[2] + 1.0;
            },
            "modal bounds on axis 2 run backwards",
        ),
        (|p| modal(p).min[0] = f32::INFINITY, "modal min"),
        (
            |p| {
                modal(p).mean.frame_offsets.pop();
            },
            "mean frame",
        ),
    ];
    for (damage, expected) in cases {
        let mut pack = good.clone();
        damage(&mut pack);
        let err = validate(&aligned_copy(&encode_pack(&pack)), Checksum::Verify).expect_err(expected);
        assert!(err.to_string().contains(expected), "{expected}: {err}");
    }
    // A weights' stream cut short still opens: streams are not parsed at open (the decoder
    // reads zeros past the end and clamps to the basis's limits).
    let mut short = good.clone();
    modal(&mut short).weights.truncate(1);
    assert!(validate(&aligned_copy(&encode_pack(&short)), Checksum::Verify).is_ok());
}
