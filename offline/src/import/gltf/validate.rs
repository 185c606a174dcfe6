//! Checks of a glTF document's structure before anything reads through it: every index in range,
//! accessor and buffer-view byte ranges inside their buffers, component types as the spec fixes
//! them per attribute, the node hierarchy a forest, animation key counts matching their samplers,
//! morph weights matching their targets, and sizes within the import limits.
//!
//! The `gltf` crate's own validation indexes some arrays before checking them (it panics on an
//! out-of-range POSITION accessor), and its iterators unwrap references, so the importer runs
//! this first on the unvalidated JSON and hands the crate only documents that pass.

use crate::error::{Error, Result};
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::animation::{Interpolation, Property};
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use gltf::json::Root;

/// Largest count of any accessor, and of key frames in one animation sampler. Far above any real
/// capture (a 34k-vertex model has 34k elements); a count beyond it is a corrupt or hostile file.
pub const MAX_ELEMENTS: u64 = 1 << 26;

/// Checks `root` (see the module docs). The error names the JSON path and the value.
///
/// With `KHR_mesh_quantization` in `extensionsUsed`, vertex attributes may also be the integer
/// types that extension allows.
pub(super) fn check_document(root: &Root) -> Result<()> {
    let quantized = root.extensions_used.iter().any(|e| e == "KHR_mesh_quantization");
    check_buffers(root)?;
    check_accessors(root)?;
    check_meshes(root, quantized)?;
    check_nodes(root)?;
    check_skins(root)?;
    check_animations(root)?;
    for (s, scene) in root.scenes.iter().enumerate() {
        for (k, n) in scene.nodes.iter().enumerate() {
            in_range(
                n.value(),
                root.nodes.len(),
                || format!("scenes[{s}].nodes[{k}]"),
                "node",
            )?;
        }
    }
    if let Some(s) = root.scene {
        in_range(s.value(), root.scenes.len(), || "scene".into(), "scene")?;
    }
    Ok(())
}

/// Checks the index values of every sparse accessor in `buffers` (the document passed
/// [`check_document`], so every range is inside its buffer): each below the accessor's count and
/// strictly increasing, as the spec requires. The error names the accessor, entry and value.
pub(super) fn check_sparse_indices(root: &Root, buffers: &[Vec<u8>]) -> Result<()> {
    for (a, acc) in root.accessors.iter().enumerate() {
        let Some(sparse) = &acc.sparse else { continue };
        let Checked::Valid(ic) = sparse.indices.component_type else {
            unreachable!("checked by check_accessors");
        };
        let view = &root.buffer_views[sparse.indices.buffer_view.value()];
        let Some(data) = buffers.get(view.buffer.value()) else {
            return Err(Error::malformed(format!(
                "accessors[{a}].sparse.indices: buffer {} was not loaded",
                view.buffer.value()
            )));
        };
        let size = component_size(ic.0) as usize;
        let start = (view.byte_offset.map_or(0, |o| o.0) + sparse.indices.byte_offset.0) as usize;
        let mut previous = None;
        for k in 0..sparse.count.0 as usize {
            let at = start + k * size;
            let Some(bytes) = data.get(at..at + size) else {
                return Err(Error::malformed(format!(
                    "accessors[{a}].sparse.indices[{k}] is past the end of buffer {}",
                    view.buffer.value()
                )));
            };
            let index = match size {
                1 => bytes[0] as u64,
                2 => u16::from_le_bytes([bytes[0], bytes[1]]) as u64,
                _ => u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as u64,
            };
            if index >= acc.count.0 {
                return Err(Error::malformed(format!(
                    "accessors[{a}].sparse.indices[{k}] = {index}, but the accessor has {} elements",
                    acc.count.0
                )));
            }
            if previous.is_some_and(|p| index <= p) {
                return Err(Error::malformed(format!(
                    "accessors[{a}].sparse.indices[{k}] = {index} does not increase (the spec requires strictly increasing indices)"
                )));
            }
            previous = Some(index);
        }
    }
    Ok(())
}

fn in_range(index: usize, len: usize, path: impl FnOnce() -> String, what: &str) -> Result<()> {
    if index >= len {
        return Err(Error::malformed(format!(
            "{} = {index} names {what} {index}, but the file has {len}",
            path()
        )));
    }
    Ok(())
}

fn check_buffers(root: &Root) -> Result<()> {
    for (v, view) in root.buffer_views.iter().enumerate() {
        let b = view.buffer.value();
        in_range(b, root.buffers.len(), || format!("bufferViews[{v}].buffer"), "buffer")?;
        let end = view.byte_offset.map_or(0, |o| o.0).checked_add(view.byte_length.0);
        let len = root.buffers[b].byte_length.0;
        if end.is_none_or(|e| e > len) {
            return Err(Error::malformed(format!(
                "bufferViews[{v}] (offset {}, length {}) runs past the end of buffer {b} ({len} bytes)",
                view.byte_offset.map_or(0, |o| o.0),
                view.byte_length.0
            )));
        }
    }
    Ok(())
}

fn component_size(c: ComponentType) -> u64 {
    match c {
        ComponentType::I8 | ComponentType::U8 => 1,
        ComponentType::I16 | ComponentType::U16 => 2,
        ComponentType::U32 | ComponentType::F32 => 4,
    }
}

fn components(t: Type) -> u64 {
    match t {
        Type::Scalar => 1,
        Type::Vec2 => 2,
        Type::Vec3 => 3,
        Type::Vec4 | Type::Mat2 => 4,
        Type::Mat3 => 9,
        Type::Mat4 => 16,
    }
}

/// `[start, end)` of `count` elements of `elem` bytes at `offset` in view `v` with its stride.
fn check_range(root: &Root, v: usize, offset: u64, count: u64, elem: u64, path: &dyn Fn() -> String) -> Result<()> {
    in_range(
        v,
        root.buffer_views.len(),
        || format!("{}.bufferView", path()),
        "buffer view",
    )?;
    let view = &root.buffer_views[v];
    let stride = view.byte_stride.map_or(elem, |s| s.0 as u64);
    if stride < elem {
        return Err(Error::malformed(format!(
            "{}: byteStride {stride} of bufferViews[{v}] is smaller than the element ({elem} bytes)",
            path()
        )));
    }
    let end = match count {
        0 => Some(offset),
        n => (n - 1)
            .checked_mul(stride)
            .and_then(|s| s.checked_add(offset))
            .and_then(|s| s.checked_add(elem)),
    };
    if end.is_none_or(|e| e > view.byte_length.0) {
        return Err(Error::malformed(format!(
            "{}: {count} elements of {elem} bytes at offset {offset} run past the end of bufferViews[{v}] ({} bytes)",
            path(),
            view.byte_length.0
        )));
    }
    Ok(())
}

fn check_accessors(root: &Root) -> Result<()> {
    for (a, acc) in root.accessors.iter().enumerate() {
        let path = || format!("accessors[{a}]");
        let (Checked::Valid(c), Checked::Valid(t)) = (acc.component_type, acc.type_) else {
            return Err(Error::malformed(format!("{}: unknown componentType or type", path())));
        };
        let count = acc.count.0;
        // The spec's minimum; the gltf crate computes `count - 1` when it reads one.
        if count == 0 {
            return Err(Error::malformed(format!("{}: count = 0 (at least 1)", path())));
        }
        if count > MAX_ELEMENTS {
            return Err(Error::malformed(format!(
                "{}: count = {count} is above the import limit of {MAX_ELEMENTS} elements",
                path()
            )));
        }
        let elem = component_size(c.0) * components(t);
        if let Some(v) = acc.buffer_view {
            check_range(root, v.value(), acc.byte_offset.map_or(0, |o| o.0), count, elem, &path)?;
        }
        if let Some(sparse) = &acc.sparse {
            let n = sparse.count.0;
            if n > count {
                return Err(Error::malformed(format!(
                    "{}.sparse.count = {n} is more than the accessor's {count} elements",
                    path()
                )));
            }
            let Checked::Valid(ic) = sparse.indices.component_type else {
                return Err(Error::malformed(format!(
                    "{}.sparse.indices: unknown componentType",
                    path()
                )));
            };
            if !matches!(ic.0, ComponentType::U8 | ComponentType::U16 | ComponentType::U32) {
                return Err(Error::malformed(format!(
                    "{}.sparse.indices.componentType is {:?}; sparse indices are unsigned integers",
                    path(),
                    ic.0
                )));
            }
            let ipath = || format!("{}.sparse.indices", path());
            check_range(
                root,
                sparse.indices.buffer_view.value(),
                sparse.indices.byte_offset.0,
                n,
                component_size(ic.0),
                &ipath,
            )?;
            let vpath = || format!("{}.sparse.values", path());
            check_range(
                root,
                sparse.values.buffer_view.value(),
                sparse.values.byte_offset.0,
                n,
                elem,
                &vpath,
            )?;
        }
    }
    Ok(())
}

/// The accessor `index` as `path` names it, checked in range and of an allowed shape.
fn accessor_of<'r>(
    root: &'r Root,
    index: usize,
    path: &dyn Fn() -> String,
    types: &[Type],
    components: &[(ComponentType, bool)],
) -> Result<&'r gltf::json::Accessor> {
    in_range(index, root.accessors.len(), path, "accessor")?;
    let acc = &root.accessors[index];
    let (Checked::Valid(c), Checked::Valid(t)) = (acc.component_type, acc.type_) else {
        unreachable!("checked by check_accessors");
    };
    if !types.contains(&t) {
        return Err(Error::malformed(format!(
            "{} is accessor {index} of type {t:?}; expected one of {types:?}",
            path()
        )));
    }
    // `(component, normalized)`: a float accessor must not be normalized; an integer attribute
    // that stands for a fraction must be.
    if !components.iter().any(|&(ct, norm)| ct == c.0 && norm == acc.normalized) {
        return Err(Error::malformed(format!(
            "{} is accessor {index} of componentType {:?}{}; expected one of {components:?} ((type, normalized))",
            path(),
            c.0,
            if acc.normalized { " (normalized)" } else { "" }
        )));
    }
    Ok(acc)
}

const FLOAT: &[(ComponentType, bool)] = &[(ComponentType::F32, false)];
const INDEX: &[(ComponentType, bool)] = &[
    (ComponentType::U8, false),
    (ComponentType::U16, false),
    (ComponentType::U32, false),
];
const UNIT: &[(ComponentType, bool)] = &[
    (ComponentType::F32, false),
    (ComponentType::U8, true),
    (ComponentType::U16, true),
];
const JOINTS: &[(ComponentType, bool)] = &[(ComponentType::U8, false), (ComponentType::U16, false)];
/// Rotations and morph weights may also be signed normalized integers.
const SIGNED_UNIT: &[(ComponentType, bool)] = &[
    (ComponentType::F32, false),
    (ComponentType::I8, true),
    (ComponentType::U8, true),
    (ComponentType::I16, true),
    (ComponentType::U16, true),
];

/// What `KHR_mesh_quantization` adds: positions and morph deltas as (normalized) 8/16-bit
/// integers, normals as signed normalized ones, texture coordinates as integers too.
const QUANTIZED_POSITION: &[(ComponentType, bool)] = &[
    (ComponentType::F32, false),
    (ComponentType::I8, false),
    (ComponentType::I8, true),
    (ComponentType::U8, false),
    (ComponentType::U8, true),
    (ComponentType::I16, false),
    (ComponentType::I16, true),
    (ComponentType::U16, false),
    (ComponentType::U16, true),
];
const QUANTIZED_NORMAL: &[(ComponentType, bool)] = &[
    (ComponentType::F32, false),
    (ComponentType::I8, true),
    (ComponentType::I16, true),
];
const QUANTIZED_DELTA: &[(ComponentType, bool)] = &[
    (ComponentType::F32, false),
    (ComponentType::I8, false),
    (ComponentType::I8, true),
    (ComponentType::I16, false),
    (ComponentType::I16, true),
];

fn check_meshes(root: &Root, quantized: bool) -> Result<()> {
    let (position, normal, texcoord, delta) = if quantized {
        (
            QUANTIZED_POSITION,
            QUANTIZED_NORMAL,
            QUANTIZED_POSITION,
            QUANTIZED_DELTA,
        )
    } else {
        (FLOAT, FLOAT, UNIT, FLOAT)
    };
    for (m, mesh) in root.meshes.iter().enumerate() {
        let mut target_count = None;
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let at = |what: String| format!("meshes[{m}].primitives[{p}].{what}");
            let mut vertices = None;
            for (semantic, index) in &prim.attributes {
                let name = match semantic {
                    Checked::Valid(s) => format!("{s:?}"),
                    Checked::Invalid => continue,
                };
                let path = || at(format!("attributes.{name}"));
                let (types, comps): (&[Type], _) = match semantic {
                    Checked::Valid(Semantic::Positions) => (&[Type::Vec3], position),
                    Checked::Valid(Semantic::Normals) => (&[Type::Vec3], normal),
                    Checked::Valid(Semantic::Tangents) => (&[Type::Vec4], normal),
                    Checked::Valid(Semantic::TexCoords(_)) => (&[Type::Vec2], texcoord),
                    Checked::Valid(Semantic::Colors(_)) => (&[Type::Vec3, Type::Vec4], UNIT),
                    Checked::Valid(Semantic::Joints(_)) => (&[Type::Vec4], JOINTS),
                    Checked::Valid(Semantic::Weights(_)) => (&[Type::Vec4], UNIT),
                    _ => continue,
                };
                let acc = accessor_of(root, index.value(), &path, types, comps)?;
                match vertices {
                    None => vertices = Some(acc.count.0),
                    Some(n) if n != acc.count.0 => {
                        return Err(Error::malformed(format!(
                            "{} has {} elements; the primitive's other attributes have {n}",
                            path(),
                            acc.count.0
                        )))
                    }
                    _ => {}
                }
            }
            if let Some(i) = prim.indices {
                let path = || at("indices".into());
                let acc = accessor_of(root, i.value(), &path, &[Type::Scalar], INDEX)?;
                if prim.mode == Checked::Valid(Mode::Triangles) && acc.count.0 % 3 != 0 {
                    return Err(Error::malformed(format!(
                        "{} has {} indices, not a multiple of 3 for a triangle list",
                        path(),
                        acc.count.0
                    )));
                }
            }
            let targets = prim.targets.as_deref().unwrap_or_default();
            for (t, target) in targets.iter().enumerate() {
                for (name, index) in [
                    ("POSITION", target.positions),
                    ("NORMAL", target.normals),
                    ("TANGENT", target.tangents),
                ] {
                    if let Some(index) = index {
                        let path = || at(format!("targets[{t}].{name}"));
                        let comps = if name == "POSITION" { delta } else { normal };
                        let acc = accessor_of(root, index.value(), &path, &[Type::Vec3], comps)?;
                        if vertices.is_some_and(|n| n != acc.count.0) {
                            return Err(Error::malformed(format!(
                                "{} has {} elements; the primitive has {} vertices",
                                path(),
                                acc.count.0,
                                vertices.unwrap_or(0)
                            )));
                        }
                    }
                }
            }
            match target_count {
                None => target_count = Some(targets.len()),
                Some(n) if n != targets.len() => {
                    return Err(Error::malformed(format!(
                        "meshes[{m}]: primitive {p} has {} morph targets, primitive 0 has {n} (the spec requires the same count)",
                        targets.len()
                    )))
                }
                _ => {}
            }
        }
        if let (Some(w), Some(n)) = (&mesh.weights, target_count) {
            if w.len() != n {
                return Err(Error::malformed(format!(
                    "meshes[{m}].weights has {} entries for {n} morph targets",
                    w.len()
                )));
            }
        }
    }
    Ok(())
}

fn check_nodes(root: &Root) -> Result<()> {
    let n = root.nodes.len();
    let mut parent = vec![None; n];
    for (i, node) in root.nodes.iter().enumerate() {
        if let Some(m) = node.mesh {
            in_range(m.value(), root.meshes.len(), || format!("nodes[{i}].mesh"), "mesh")?;
            let targets = root.meshes[m.value()]
                .primitives
                .first()
                .and_then(|p| p.targets.as_ref())
                .map_or(0, Vec::len);
            if let Some(w) = &node.weights {
                if w.len() != targets {
                    return Err(Error::malformed(format!(
                        "nodes[{i}].weights has {} entries for the {targets} morph targets of its mesh",
                        w.len()
                    )));
                }
            }
        }
        if let Some(s) = node.skin {
            in_range(s.value(), root.skins.len(), || format!("nodes[{i}].skin"), "skin")?;
        }
        for (k, c) in node.children.iter().flatten().enumerate() {
            let c = c.value();
            in_range(c, n, || format!("nodes[{i}].children[{k}]"), "node")?;
            if c == i {
                return Err(Error::malformed(format!("nodes[{i}] is its own child")));
            }
            if let Some(p) = parent[c].replace(i) {
                return Err(Error::malformed(format!(
                    "nodes[{c}] is a child of both nodes[{p}] and nodes[{i}] (the node hierarchy must be a forest)"
                )));
            }
        }
    }
    // With one parent per node, a cycle is a walk up the parents that never ends.
    for start in 0..n {
        let mut at = start;
        for _ in 0..=n {
            match parent[at] {
                Some(p) => at = p,
                None => break,
            }
            if at == start {
                return Err(Error::malformed(format!(
                    "nodes[{start}] is its own ancestor (a cycle in the node hierarchy)"
                )));
            }
        }
    }
    Ok(())
}

fn check_skins(root: &Root) -> Result<()> {
    for (s, skin) in root.skins.iter().enumerate() {
        for (k, j) in skin.joints.iter().enumerate() {
            in_range(
                j.value(),
                root.nodes.len(),
                || format!("skins[{s}].joints[{k}]"),
                "node",
            )?;
        }
        if let Some(k) = skin.skeleton {
            in_range(k.value(), root.nodes.len(), || format!("skins[{s}].skeleton"), "node")?;
        }
        if let Some(ibm) = skin.inverse_bind_matrices {
            let path = || format!("skins[{s}].inverseBindMatrices");
            let acc = accessor_of(root, ibm.value(), &path, &[Type::Mat4], FLOAT)?;
            if acc.count.0 < skin.joints.len() as u64 {
                return Err(Error::malformed(format!(
                    "{} has {} matrices for {} joints",
                    path(),
                    acc.count.0,
                    skin.joints.len()
                )));
            }
        }
    }
    Ok(())
}

fn check_animations(root: &Root) -> Result<()> {
    for (a, anim) in root.animations.iter().enumerate() {
        for (c, ch) in anim.channels.iter().enumerate() {
            let path = |what: &str| format!("animations[{a}].channels[{c}].{what}");
            in_range(ch.sampler.value(), anim.samplers.len(), || path("sampler"), "sampler")?;
            let node = ch.target.node.value();
            in_range(node, root.nodes.len(), || path("target.node"), "node")?;
            let sampler = &anim.samplers[ch.sampler.value()];
            let spath = |what: &str| format!("animations[{a}].samplers[{}].{what}", ch.sampler.value());
            let input = accessor_of(root, sampler.input.value(), &|| spath("input"), &[Type::Scalar], FLOAT)?;
            let Checked::Valid(property) = ch.target.path else {
                return Err(Error::malformed(format!("{}: unknown target path", path("target"))));
            };
            let (types, comps, width): (&[Type], _, u64) = match property {
                Property::Translation | Property::Scale => (&[Type::Vec3], FLOAT, 1),
                Property::Rotation => (&[Type::Vec4], SIGNED_UNIT, 1),
                Property::MorphTargetWeights => {
                    let targets = root.nodes[node]
                        .mesh
                        .and_then(|m| root.meshes[m.value()].primitives.first())
                        .and_then(|p| p.targets.as_ref())
                        .map_or(0, Vec::len);
                    if targets == 0 {
                        return Err(Error::malformed(format!(
                            "{} animates morph weights of nodes[{node}], which has no morph targets",
                            path("target")
                        )));
                    }
                    (&[Type::Scalar], SIGNED_UNIT, targets as u64)
                }
            };
            let output = accessor_of(root, sampler.output.value(), &|| spath("output"), types, comps)?;
            let per_key = match sampler.interpolation {
                Checked::Valid(Interpolation::CubicSpline) => 3 * width,
                _ => width,
            };
            let keys = input.count.0;
            if keys == 0 || output.count.0 != keys * per_key {
                return Err(Error::malformed(format!(
                    "{}: {keys} key times but {} output values (expected {} = keys x {per_key})",
                    spath("output"),
                    output.count.0,
                    keys * per_key
                )));
            }
        }
    }
    Ok(())
}
