//! An independent evaluator of glTF 2.0 animations, straight from the spec, for checking the
//! importer. It shares no code with `surfpack_offline::import::gltf`: it reads accessors itself
//! per vertex, finds keys by linear search, has its own slerp and Hermite, and computes world
//! matrices by walking up the parent chain. Slow and simple on purpose.
//!
//! Vertices come in the same order as the importer's merged topology: nodes depth-first in scene
//! order, primitives in mesh order, vertices in accessor order.

use base64::Engine as _;
use glam::{Mat4, Quat, Vec3};
use gltf::animation::{Interpolation, Property};
use std::path::Path;

/// A glTF file opened for reference evaluation.
pub struct Reference {
    gltf: gltf::Gltf,
    buffers: Vec<Vec<u8>>,
    parent: Vec<Option<usize>>,
}

impl Reference {
    /// Opens `path` (panics on any problem: this is a test helper).
    pub fn open(path: &Path) -> Reference {
        let bytes = std::fs::read(path).unwrap();
        let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
        let mut buffers = Vec::new();
        for b in gltf.buffers() {
            buffers.push(match b.source() {
                gltf::buffer::Source::Bin => gltf.blob.clone().unwrap(),
                gltf::buffer::Source::Uri(uri) => match uri.find(";base64,") {
                    Some(i) => base64::engine::general_purpose::STANDARD.decode(&uri[i + 8..]).unwrap(),
                    None => std::fs::read(path.parent().unwrap().join(uri)).unwrap(),
                },
            });
        }
        let mut parent = vec![None; gltf.nodes().count()];
        for n in gltf.nodes() {
            for c in n.children() {
                parent[c.index()] = Some(n.index());
            }
        }
        Reference { gltf, buffers, parent }
    }

    /// Index of the animation called `name`.
    pub fn animation(&self, name: &str) -> usize {
        self.gltf
            .animations()
            .position(|a| a.name() == Some(name))
            .unwrap_or_else(|| panic!("no animation {name}"))
    }

    /// Names of the animations, in file order.
    pub fn animation_names(&self) -> Vec<String> {
        self.gltf
            .animations()
            .map(|a| a.name().unwrap_or_default().to_string())
            .collect()
    }

    /// First and last key time over all channels of animation `a`.
    pub fn time_range(&self, a: usize) -> (f32, f32) {
        let anim = self.gltf.animations().nth(a).unwrap();
        let mut range = (f32::INFINITY, f32::NEG_INFINITY);
        for ch in anim.channels() {
            let times = self.floats(&ch.sampler().input());
            range.0 = range.0.min(times[0]);
            range.1 = range.1.max(*times.last().unwrap());
        }
        range
    }

    /// The position of every source vertex at time `t` of animation `anim` (`None`: rest pose).
    pub fn positions(&self, anim: Option<usize>, t: f32) -> Vec<[f32; 3]> {
        let scene = self.gltf.default_scene().or_else(|| self.gltf.scenes().next()).unwrap();
        let mut out = Vec::new();
        for root in scene.nodes() {
            self.visit(root, anim, t, &mut out);
        }
        out
    }

    /// The source vertex of every triangle corner, in the order of [`Reference::positions`]'s
    /// vertices (triangle lists only; a primitive without indices is a triangle soup).
    pub fn corners(&self) -> Vec<u32> {
        let scene = self.gltf.default_scene().or_else(|| self.gltf.scenes().next()).unwrap();
        let (mut out, mut base) = (Vec::new(), 0u32);
        for root in scene.nodes() {
            self.visit_corners(root, &mut base, &mut out);
        }
        out
    }

    fn visit_corners(&self, node: gltf::Node, base: &mut u32, out: &mut Vec<u32>) {
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let reader = prim.reader(|b| Some(&self.buffers[b.index()][..]));
                let count = reader.read_positions().unwrap().len() as u32;
                let list: Vec<u32> = match reader.read_indices() {
                    Some(indices) => indices.into_u32().collect(),
                    None => (0..count).collect(),
                };
                // Strips and fans as the spec turns them into triangles, each triangle's corners
                // starting where the importer starts them (the same triangle either way).
                let triangles: Vec<[u32; 3]> = match prim.mode() {
                    gltf::mesh::Mode::TriangleStrip => (0..list.len().saturating_sub(2))
                        .map(|i| match i % 2 {
                            0 => [list[i], list[i + 1], list[i + 2]],
                            _ => [list[i + 1], list[i], list[i + 2]],
                        })
                        .collect(),
                    gltf::mesh::Mode::TriangleFan => (1..list.len().saturating_sub(1))
                        .map(|i| [list[0], list[i], list[i + 1]])
                        .collect(),
                    _ => list.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
                };
                out.extend(triangles.iter().flatten().map(|&i| *base + i));
                *base += count;
            }
        }
        for child in node.children() {
            self.visit_corners(child, base, out);
        }
    }

    fn visit(&self, node: gltf::Node, anim: Option<usize>, t: f32, out: &mut Vec<[f32; 3]>) {
        if let Some(mesh) = node.mesh() {
            let weights = self.weights(&node, anim, t);
            for prim in mesh.primitives() {
                self.primitive(&node, &prim, &weights, anim, t, out);
            }
        }
        for child in node.children() {
            self.visit(child, anim, t, out);
        }
    }

    fn primitive(
        &self,
        node: &gltf::Node,
        prim: &gltf::Primitive,
        weights: &[f32],
        anim: Option<usize>,
        t: f32,
        out: &mut Vec<[f32; 3]>,
    ) {
        let reader = prim.reader(|b| Some(&self.buffers[b.index()][..]));
        let base: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        let deltas: Vec<Vec<[f32; 3]>> = reader
            .read_morph_targets()
            .map(|(p, _, _)| p.map(|p| p.collect()).unwrap_or_default())
            .collect();
        let skin = node.skin();
        let joint_matrices: Vec<Mat4> = match &skin {
            Some(skin) => {
                let ibms: Vec<Mat4> = match skin.inverse_bind_matrices() {
                    Some(acc) => self.floats(&acc).chunks(16).map(Mat4::from_cols_slice).collect(),
                    None => vec![Mat4::IDENTITY; skin.joints().count()],
                };
                skin.joints()
                    .zip(ibms)
                    .map(|(j, ibm)| self.world(j.index(), anim, t) * ibm)
                    .collect()
            }
            None => Vec::new(),
        };
        let mut influences: Vec<Vec<(usize, f32)>> = vec![Vec::new(); base.len()];
        if skin.is_some() {
            for set in 0.. {
                let (Some(j), Some(w)) = (reader.read_joints(set), reader.read_weights(set)) else {
                    break;
                };
                for (v, (j, w)) in j.into_u16().zip(w.into_f32()).enumerate() {
                    for c in 0..4 {
                        influences[v].push((j[c] as usize, w[c]));
                    }
                }
            }
        }
        let node_world = self.world(node.index(), anim, t);
        for (v, b) in base.iter().enumerate() {
            let mut p = Vec3::from(*b);
            for (k, d) in deltas.iter().enumerate() {
                if !d.is_empty() {
                    p += Vec3::from(d[v]) * weights.get(k).copied().unwrap_or(0.0);
                }
            }
            let placed = if skin.is_some() {
                let mut sum = Mat4::ZERO;
                for &(j, w) in &influences[v] {
                    sum += joint_matrices[j] * w;
                }
                sum.transform_point3(p)
            } else {
                node_world.transform_point3(p)
            };
            out.push(placed.to_array());
        }
    }

    /// World matrix of node `n`: the product of local matrices up the parent chain.
    fn world(&self, n: usize, anim: Option<usize>, t: f32) -> Mat4 {
        let local = self.local(n, anim, t);
        match self.parent[n] {
            Some(p) => self.world(p, anim, t) * local,
            None => local,
        }
    }

    fn local(&self, n: usize, anim: Option<usize>, t: f32) -> Mat4 {
        let node = self.gltf.nodes().nth(n).unwrap();
        let (mut tr, r, mut sc) = node.transform().decomposed();
        let mut rot = Quat::from_array(r);
        if let Some(a) = anim {
            for ch in self.gltf.animations().nth(a).unwrap().channels() {
                if ch.target().node().index() != n {
                    continue;
                }
                let v = self.sample(&ch, t);
                match ch.target().property() {
                    Property::Translation => tr = [v[0], v[1], v[2]],
                    Property::Scale => sc = [v[0], v[1], v[2]],
                    Property::Rotation => rot = Quat::from_xyzw(v[0], v[1], v[2], v[3]),
                    Property::MorphTargetWeights => {}
                }
            }
        }
        Mat4::from_translation(Vec3::from(tr)) * Mat4::from_quat(rot.normalize()) * Mat4::from_scale(Vec3::from(sc))
    }

    fn weights(&self, node: &gltf::Node, anim: Option<usize>, t: f32) -> Vec<f32> {
        if let Some(a) = anim {
            for ch in self.gltf.animations().nth(a).unwrap().channels() {
                if ch.target().node().index() == node.index() && ch.target().property() == Property::MorphTargetWeights
                {
                    return self.sample(&ch, t);
                }
            }
        }
        node.weights()
            .or_else(|| node.mesh().and_then(|m| m.weights()))
            .map(|w| w.to_vec())
            .unwrap_or_default()
    }

    /// Evaluates one channel at `t` per the spec's appendix on interpolation.
    fn sample(&self, ch: &gltf::animation::Channel, t: f32) -> Vec<f32> {
        let times = self.floats(&ch.sampler().input());
        let values = self.floats(&ch.sampler().output());
        let interp = ch.sampler().interpolation();
        let cubic = interp == Interpolation::CubicSpline;
        let keys = times.len();
        let width = values.len() / keys / if cubic { 3 } else { 1 };
        // Element e of key k: for cubic splines element 0 = in-tangent, 1 = value, 2 = out-tangent.
        let get = |k: usize, e: usize| -> Vec<f32> {
            let start = if cubic { (3 * k + e) * width } else { k * width };
            values[start..start + width].to_vec()
        };
        let value = |k: usize| get(k, 1);
        if t <= times[0] {
            return value(0);
        }
        if t >= times[keys - 1] {
            return value(keys - 1);
        }
        let mut k = 0;
        while times[k + 1] <= t {
            k += 1;
        }
        let dt = times[k + 1] - times[k];
        let s = (t - times[k]) / dt;
        let rotation = ch.target().property() == Property::Rotation;
        match interp {
            Interpolation::Step => value(k),
            Interpolation::Linear if rotation => slerp(&value(k), &value(k + 1), s),
            Interpolation::Linear => value(k)
                .iter()
                .zip(value(k + 1))
                .map(|(a, b)| a * (1.0 - s) + b * s)
                .collect(),
            Interpolation::CubicSpline => {
                let (p0, m0, p1, m1) = (value(k), get(k, 2), value(k + 1), get(k + 1, 0));
                let mut r: Vec<f32> = (0..width)
                    .map(|i| {
                        (2.0 * s.powi(3) - 3.0 * s.powi(2) + 1.0) * p0[i]
                            + (s.powi(3) - 2.0 * s.powi(2) + s) * dt * m0[i]
                            + (-2.0 * s.powi(3) + 3.0 * s.powi(2)) * p1[i]
                            + (s.powi(3) - s.powi(2)) * dt * m1[i]
                    })
                    .collect();
                if rotation {
                    let len = r.iter().map(|x| x * x).sum::<f32>().sqrt();
                    r.iter_mut().for_each(|x| *x /= len);
                }
                r
            }
        }
    }

    /// An accessor's components as f32 (float or normalized integer), ignoring sparse storage
    /// (none of the test files use it).
    fn floats(&self, acc: &gltf::Accessor) -> Vec<f32> {
        assert!(
            acc.sparse().is_none(),
            "reference evaluator does not read sparse accessors"
        );
        let view = acc.view().unwrap();
        let data = &self.buffers[view.buffer().index()];
        let comps = acc.dimensions().multiplicity();
        let size = acc.data_type().size();
        let stride = view.stride().unwrap_or(comps * size);
        let start = view.offset() + acc.offset();
        let mut out = Vec::with_capacity(acc.count() * comps);
        for i in 0..acc.count() {
            for c in 0..comps {
                let o = start + i * stride + c * size;
                let b = &data[o..o + size];
                out.push(match acc.data_type() {
                    gltf::accessor::DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                    gltf::accessor::DataType::U8 => b[0] as f32 / 255.0,
                    gltf::accessor::DataType::I8 => (b[0] as i8 as f32 / 127.0).max(-1.0),
                    gltf::accessor::DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
                    gltf::accessor::DataType::I16 => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
                    gltf::accessor::DataType::U32 => panic!("u32 animation data"),
                });
            }
        }
        out
    }
}

/// Spherical linear interpolation of unit quaternions (x, y, z, w), shortest arc.
fn slerp(a: &[f32], b: &[f32], s: f32) -> Vec<f32> {
    let mut dot: f32 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let mut b = b.to_vec();
    if dot < 0.0 {
        dot = -dot;
        b.iter_mut().for_each(|x| *x = -*x);
    }
    let (wa, wb) = if dot > 0.9999 {
        (1.0 - s, s)
    } else {
        let theta = dot.acos();
        (((1.0 - s) * theta).sin() / theta.sin(), (s * theta).sin() / theta.sin())
    };
    let r: Vec<f32> = a.iter().zip(&b).map(|(x, y)| wa * x + wb * y).collect();
    let len = r.iter().map(|x| x * x).sum::<f32>().sqrt();
    r.iter().map(|x| x / len).collect()
}
