//! Learned bases to and from the pack's optional bases section (since format version 2): the mean in
//! f32, each component quantized to i16 against its largest magnitude (`value = scale * q /
//! 32767`). Reading re-orthonormalises the components, which quantization leaves very slightly
//! off, so eq. 7's closed form holds exactly for the stored space.

use surfpack_formats::{ArchivedLearnedBasis, LearnedBasis as PackedBasis};

use crate::edit::basis::LearnedBasis;

const Q: f64 = 32767.0;

/// Quantizes a basis whose reference is frame `frame` of clip `clip`.
pub fn to_pack(clip: usize, frame: usize, basis: &LearnedBasis) -> PackedBasis {
    let dim = 3 * basis.vertex_count();
    let mut scale = Vec::with_capacity(basis.len());
    let mut components = Vec::with_capacity(dim * basis.len());
    for k in 0..basis.len() {
        let e = &basis.vectors[k * dim..(k + 1) * dim];
        let largest = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let s = if largest > 0.0 { largest } else { 1.0 };
        scale.push(s as f32);
        components.extend(e.iter().map(|x| (x / s * Q).round().clamp(-Q, Q) as i16));
    }
    PackedBasis {
        clip: clip as u32,
        frame: frame as u32,
        variance_kept: basis.kept_variance as f32,
        mean: basis.mean.iter().map(|&m| m as f32).collect(),
        scale,
        components,
    }
}

/// Reads a stored basis back (the pack has been validated, so lengths match `vertex_count`).
pub fn from_pack(stored: &ArchivedLearnedBasis, vertex_count: usize) -> LearnedBasis {
    let dim = 3 * vertex_count;
    let mean: Vec<f64> = stored.mean.iter().map(|m| m.to_native() as f64).collect();
    let mut vectors: Vec<f64> = Vec::with_capacity(stored.components.len());
    for (k, s) in stored.scale.iter().enumerate() {
        let s = s.to_native() as f64;
        vectors.extend(
            stored.components[k * dim..(k + 1) * dim]
                .iter()
                .map(|q| q.to_native() as f64 * s / Q),
        );
    }
    orthonormalise(&mut vectors, dim);
    LearnedBasis::from_parts(vertex_count, mean, vectors, stored.variance_kept.to_native() as f64)
}

/// Modified Gram-Schmidt on the columns (each `dim` long).
fn orthonormalise(vectors: &mut [f64], dim: usize) {
    let l = vectors.len() / dim.max(1);
    for k in 0..l {
        let (done, rest) = vectors.split_at_mut(k * dim);
        let e = &mut rest[..dim];
        for j in 0..k {
            let prev = &done[j * dim..(j + 1) * dim];
            let d: f64 = prev.iter().zip(e.iter()).map(|(a, b)| a * b).sum();
            e.iter_mut().zip(prev).for_each(|(x, p)| *x -= d * p);
        }
        let norm = e.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 0.0 {
            e.iter_mut().for_each(|x| *x /= norm);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::limb::{self, LimbSpec};
    use crate::geometry::laplacian::to_dvec3;
    use surfpack_formats::{write, PackContents, Topology};

    #[test]
    fn bases_survive_the_pack() {
        let spec = LimbSpec {
            rings: 20,
            segments: 12,
            frames: 12,
            ..LimbSpec::default()
        };
        let c = limb::limb_character(&spec);
        let reference = to_dvec3(&c.sequences[0].frames[3]);
        let examples = c.sequences.iter().flat_map(|s| s.frames.iter().map(|f| f.as_slice()));
        let basis = LearnedBasis::learn(&reference, &c.triangles, examples, 0.99).unwrap();
        let frames: Vec<&[[f32; 3]]> = c.sequences[0].frames.iter().map(|f| f.as_slice()).collect();
        let clip = write::quantize_clip("flex", 24.0, true, c.vertex_count, &frames, None)
            .unwrap()
            .clip;
        let contents = PackContents {
            name: "limb".into(),
            topology: Topology {
                vertex_count: c.vertex_count as u32,
                triangles: c.triangles.clone(),
                render: None,
            },
            clips: vec![clip],
            bases: vec![to_pack(0, 3, &basis)],
            ..Default::default()
        };
        let bytes = write::aligned_copy(&write::encode_pack(&contents));
        let pack = surfpack_formats::validate(&bytes, surfpack_formats::Checksum::Verify).unwrap();
        let back = from_pack(&pack.bases[0], c.vertex_count);
        assert_eq!(back.len(), basis.len());
        let worst_mean = basis
            .mean
            .iter()
            .zip(&back.mean)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let worst = basis
            .vectors
            .iter()
            .zip(&back.vectors)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let largest = basis.vectors.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(
            worst < 1e-3 * largest,
            "components differ by {worst} (largest {largest})"
        );
        assert!(worst_mean < 1e-5, "mean differs by {worst_mean}");
        let e = back.matrix();
        let gram = e.transpose() * e;
        for i in 0..back.len() {
            for j in 0..back.len() {
                assert!((gram[(i, j)] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }
}
