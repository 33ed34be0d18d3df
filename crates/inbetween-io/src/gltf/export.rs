//! Writing a clip as a GLB animation, onto a bare joint hierarchy or back into its source file:
//! each frame becomes the target nodes' own TRS (ancestors and parent scale undone); a source's
//! JSON is only appended to, and all its buffers are packed into the one BIN chunk.

use std::borrow::Cow;
use std::path::Path;

use glam::{DMat4, DQuat, DVec3, Quat, Vec3};
use serde_json::{Value, json};

use super::container::read_beside;
use super::nodes::decompose;
use super::{GltfError, GltfExportOptions, GltfFile, NodeBinding};
use inbetween_core::math::align_sign;
use inbetween_core::{Clip, Skeleton};

const FLOAT: u32 = 5126;
/// Offsets differing from the node's own translation by more than this get a translation channel.
const OFFSET_TOLERANCE_M: f32 = 1e-5;

fn export_err(detail: impl Into<String>) -> GltfError {
    GltfError::Export {
        detail: detail.into(),
    }
}

/// The GLB bytes of `clip` on `skeleton` as an animation called `name`. With `source`, the
/// skeleton must be the one imported from it (same joints, same order); the result is the source
/// character with the new animation added.
pub fn write_glb(
    skeleton: &Skeleton,
    clip: &Clip,
    name: &str,
    source: Option<&GltfFile>,
    opts: &GltfExportOptions,
) -> Result<Vec<u8>, GltfError> {
    let n = skeleton.len();
    if clip.num_joints() != n {
        return Err(export_err(format!(
            "the clip has {} joints, the skeleton {n}",
            clip.num_joints()
        )));
    }
    if clip.frames() == 0 {
        return Err(export_err("the clip has no frames"));
    }
    let name = if name.trim().is_empty() {
        "Animation"
    } else {
        name
    };
    let mut out = Output {
        bin: Vec::new(),
        accessors: Vec::new(),
        views: Vec::new(),
        first_accessor: 0,
        first_view: 0,
    };
    let (mut doc, binding) = match source {
        Some(src) => {
            check_same_skeleton(src, skeleton)?;
            let doc = source_document(src, opts, name, &mut out)?;
            (doc, src.binding.clone())
        }
        None => bare_document(skeleton, &mut out),
    };
    let animation = animation_json(skeleton, clip, name, &binding, &mut out)?;
    for (key, items) in [
        ("animations", vec![animation]),
        ("accessors", out.accessors),
        ("bufferViews", out.views),
    ] {
        match doc[key].as_array_mut() {
            Some(list) => list.extend(items),
            None => doc[key] = Value::Array(items),
        }
    }
    let byte_length = out.bin.len();
    if u32::try_from(byte_length + (1 << 20)).is_err() {
        return Err(export_err(format!(
            "{byte_length} bytes of buffer data do not fit in a GLB"
        )));
    }
    doc["buffers"] = json!([{ "byteLength": byte_length }]);
    let json_bytes = serde_json::to_vec(&doc)
        .map_err(|e| export_err(format!("cannot serialise the JSON: {e}")))?;
    let glb = ::gltf::binary::Glb {
        header: ::gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: 0,
        },
        json: Cow::Owned(json_bytes),
        bin: Some(Cow::Owned(out.bin)),
    };
    glb.to_vec()
        .map_err(|e| export_err(format!("cannot write the GLB container: {e}")))
}

/// [`write_glb`] into a file, atomically: a temporary file next to it is renamed over it.
pub fn save_glb(
    path: impl AsRef<Path>,
    skeleton: &Skeleton,
    clip: &Clip,
    name: &str,
    source: Option<&GltfFile>,
    opts: &GltfExportOptions,
) -> Result<(), GltfError> {
    let path = path.as_ref();
    let bytes = write_glb(skeleton, clip, name, source, opts)?;
    super::super::write_atomic(path, &bytes).map_err(|source| GltfError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The BIN chunk being written and the accessors and buffer views that describe what was added.
struct Output {
    bin: Vec<u8>,
    accessors: Vec<Value>,
    views: Vec<Value>,
    /// How many accessors and buffer views the document had before: ours are numbered after them.
    first_accessor: usize,
    first_view: usize,
}

impl Output {
    fn align(&mut self, to: usize) {
        while !self.bin.len().is_multiple_of(to) {
            self.bin.push(0);
        }
    }

    /// Appends raw bytes as a buffer view; returns the view's index in the final document.
    fn push_view(&mut self, bytes: &[u8]) -> usize {
        self.align(4);
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views
            .push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() }));
        self.first_view + self.views.len() - 1
    }

    /// Appends floats as a FLOAT accessor of `ty` (`components` per element) with min/max;
    /// returns the accessor's index in the final document.
    fn push_floats(&mut self, data: &[f32], components: usize, ty: &str) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.push_view(&bytes);
        let mut min = vec![f32::INFINITY; components];
        let mut max = vec![f32::NEG_INFINITY; components];
        for e in data.chunks_exact(components) {
            for c in 0..components {
                min[c] = min[c].min(e[c]);
                max[c] = max[c].max(e[c]);
            }
        }
        let nums = |v: &[f32]| v.iter().map(|&x| json!(f64::from(x))).collect::<Vec<_>>();
        self.accessors.push(json!({
            "bufferView": view,
            "componentType": FLOAT,
            "count": data.len() / components,
            "type": ty,
            "min": nums(&min),
            "max": nums(&max),
        }));
        self.first_accessor + self.accessors.len() - 1
    }
}

fn len_of(doc: &Value, key: &str) -> usize {
    doc[key].as_array().map_or(0, Vec::len)
}

fn check_same_skeleton(src: &GltfFile, skeleton: &Skeleton) -> Result<(), GltfError> {
    let mismatch = |detail: String| GltfError::SkeletonMismatch {
        file: src.source_name.clone(),
        detail,
    };
    if src.skeleton.len() != skeleton.len() {
        return Err(mismatch(format!(
            "it has {} joints, the skeleton {}",
            src.skeleton.len(),
            skeleton.len()
        )));
    }
    for (i, (a, b)) in src
        .skeleton
        .joints()
        .iter()
        .zip(skeleton.joints())
        .enumerate()
    {
        if a.name != b.name || a.parent != b.parent {
            return Err(mismatch(format!(
                "joint {i} is `{}` there and `{}` here (or has another parent)",
                a.name, b.name
            )));
        }
    }
    Ok(())
}

/// The source JSON with its buffers packed into our BIN chunk and external images embedded.
fn source_document(
    src: &GltfFile,
    opts: &GltfExportOptions,
    name: &str,
    out: &mut Output,
) -> Result<Value, GltfError> {
    let mut doc = src.json.clone();
    if !doc.is_object() {
        return Err(export_err("the source JSON is not an object"));
    }
    out.first_accessor = len_of(&doc, "accessors");
    out.first_view = len_of(&doc, "bufferViews");
    // Pack every buffer, each at an 16-byte boundary so that any accessor alignment survives.
    let mut bases = Vec::with_capacity(src.buffers.len());
    for (index, buffer) in src.buffers.iter().enumerate() {
        let Some(data) = buffer else {
            return Err(GltfError::MissingBuffer {
                file: src.source_name.clone(),
                buffer: index,
                detail: "it was not loaded, so the file cannot be written back".into(),
            });
        };
        out.align(16);
        bases.push(out.bin.len());
        out.bin.extend_from_slice(data);
    }
    if let Some(views) = doc.get_mut("bufferViews").and_then(Value::as_array_mut) {
        for (i, view) in views.iter_mut().enumerate() {
            let buffer = view["buffer"]
                .as_u64()
                .and_then(|b| usize::try_from(b).ok());
            let Some(base) = buffer.and_then(|b| bases.get(b)) else {
                return Err(export_err(format!(
                    "buffer view {i} names a buffer that does not exist"
                )));
            };
            let offset = view["byteOffset"].as_u64().unwrap_or(0);
            view["buffer"] = json!(0);
            view["byteOffset"] = json!(offset + *base as u64);
        }
    }
    embed_images(src, &mut doc, out);
    untie_matrices(&src.binding, &mut doc);
    if !opts.keep_source_animations {
        if let Some(obj) = doc.as_object_mut() {
            obj.remove("animations");
        }
    } else if opts.replace_same_name
        && let Some(anims) = doc.get_mut("animations").and_then(Value::as_array_mut)
    {
        anims.retain(|a| a["name"].as_str() != Some(name));
    }
    Ok(doc)
}

/// Animated nodes may not carry a `matrix` (glTF 2.0, 5.25): joints that do get the same
/// transform as translation, rotation and scale.
fn untie_matrices(binding: &NodeBinding, doc: &mut Value) {
    let Some(nodes) = doc.get_mut("nodes").and_then(Value::as_array_mut) else {
        return;
    };
    for &j in &binding.joint_nodes {
        let Some(node) = nodes.get_mut(j).and_then(Value::as_object_mut) else {
            continue;
        };
        let Some(matrix) = node.remove("matrix") else {
            continue;
        };
        let cols: Vec<f64> = matrix
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(Value::as_f64)
            .collect();
        let Ok(cols) = <[f64; 16]>::try_from(cols) else {
            continue;
        };
        let d = decompose(&DMat4::from_cols_array(&cols));
        let f = |v: f64| json!(f64::from(v as f32));
        node.insert(
            "translation".into(),
            json!([f(d.translation.x), f(d.translation.y), f(d.translation.z)]),
        );
        let r = d.rotation;
        node.insert("rotation".into(), json!([f(r.x), f(r.y), f(r.z), f(r.w)]));
        node.insert(
            "scale".into(),
            json!([f(d.scale.x), f(d.scale.y), f(d.scale.z)]),
        );
    }
}

/// Images that were files next to the source go into the BIN chunk: a GLB written elsewhere
/// would lose them otherwise. Images that cannot be read keep their URI.
fn embed_images(src: &GltfFile, doc: &mut Value, out: &mut Output) {
    let Some(base_dir) = &src.base_dir else {
        return;
    };
    let Some(images) = doc.get_mut("images").and_then(Value::as_array_mut) else {
        return;
    };
    for image in images {
        let Some(uri) = image["uri"].as_str() else {
            continue;
        };
        if uri.starts_with("data:") || uri.contains("://") {
            continue;
        }
        let lower = uri.to_ascii_lowercase();
        let mime = if lower.ends_with(".png") {
            "image/png"
        } else if lower.ends_with(".jpg") || lower.ends_with(".jpeg") {
            "image/jpeg"
        } else if lower.ends_with(".webp") {
            "image/webp"
        } else if lower.ends_with(".ktx2") {
            "image/ktx2"
        } else {
            continue;
        };
        let Ok(bytes) = read_beside(base_dir, uri, inbetween_core::limits::MAX_BUFFER_BYTES) else {
            continue;
        };
        let view = out.push_view(&bytes);
        if let Some(obj) = image.as_object_mut() {
            obj.remove("uri");
            obj.insert("bufferView".into(), json!(view));
            obj.insert("mimeType".into(), json!(mime));
        }
    }
}

fn vec3_json(v: Vec3) -> Value {
    json!([f64::from(v.x), f64::from(v.y), f64::from(v.z)])
}

fn quat_json(q: Quat) -> Value {
    json!([
        f64::from(q.x),
        f64::from(q.y),
        f64::from(q.z),
        f64::from(q.w)
    ])
}

/// A document holding only the joint hierarchy (node i = joint i) and a skin over it, so that
/// tools that know armatures (Blender) import it as one.
fn bare_document(skeleton: &Skeleton, out: &mut Output) -> (Value, NodeBinding) {
    let n = skeleton.len();
    let rest = skeleton.rest_rot_local();
    let nodes: Vec<Value> = (0..n)
        .map(|j| {
            let mut node = json!({
                "name": skeleton.joint(j).name,
                "translation": vec3_json(skeleton.joint(j).offset),
                "rotation": quat_json(rest[j].normalize()),
            });
            if !skeleton.children(j).is_empty() {
                node["children"] = json!(skeleton.children(j));
            }
            node
        })
        .collect();
    // Inverse bind matrices: the inverse of each joint's rest world transform.
    let mut world_rot = vec![DQuat::IDENTITY; n];
    let mut world_pos = vec![DVec3::ZERO; n];
    let mut ibm = Vec::with_capacity(16 * n);
    for j in 0..n {
        let offset = skeleton.joint(j).offset.as_dvec3();
        let local = rest[j].as_dquat().normalize();
        (world_pos[j], world_rot[j]) = match skeleton.parent(j) {
            None => (offset, local),
            Some(p) => (
                world_pos[p] + world_rot[p] * offset,
                (world_rot[p] * local).normalize(),
            ),
        };
        let inv = world_rot[j].inverse();
        let m = DMat4::from_rotation_translation(inv, -(inv * world_pos[j]));
        ibm.extend(m.to_cols_array().iter().map(|&v| v as f32));
    }
    let ibm_accessor = out.push_floats(&ibm, 16, "MAT4");
    let doc = json!({
        "asset": { "version": "2.0", "generator": concat!("Inbetween ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": nodes,
        "skins": [{ "joints": (0..n).collect::<Vec<_>>(), "skeleton": 0, "inverseBindMatrices": ibm_accessor }],
    });
    let binding = NodeBinding {
        joint_nodes: (0..n).collect(),
        world_from_root_parent: DMat4::IDENTITY,
        parent_world_scale: vec![DVec3::ONE; n],
        node_translation: skeleton.offsets().collect(),
    };
    (doc, binding)
}

/// One animation: a shared time accessor, root translation, every joint's rotation, and the
/// translation of joints whose offsets move.
fn animation_json(
    skeleton: &Skeleton,
    clip: &Clip,
    name: &str,
    binding: &NodeBinding,
    out: &mut Output,
) -> Result<Value, GltfError> {
    let n = skeleton.len();
    let frames = clip.frames();
    let world_from_root_parent = binding.world_from_root_parent;
    let parent_from_world = world_from_root_parent.inverse();
    let root_parent_rot_inv = decompose(&world_from_root_parent).rotation.inverse();
    if !parent_from_world.is_finite() {
        return Err(export_err(
            "the nodes above the root cannot be inverted (zero scale?)",
        ));
    }
    let offset_at = |t: usize, j: usize| {
        clip.frame_offsets(t)
            .map_or(skeleton.joint(j).offset, |o| o[j])
    };
    let node_offset_m = |j: usize| {
        (binding.node_translation[j].as_dvec3() * binding.parent_world_scale[j]).as_vec3()
    };
    let moves: Vec<bool> = (0..n)
        .map(|j| {
            j == 0
                || (0..frames).any(|t| {
                    (offset_at(t, j) - node_offset_m(j)).abs().max_element() > OFFSET_TOLERANCE_M
                })
        })
        .collect();

    let times: Vec<f32> = (0..frames)
        .map(|t| (t as f64 / f64::from(clip.fps())) as f32)
        .collect();
    let mut rotations: Vec<Vec<f32>> = vec![Vec::with_capacity(frames * 4); n];
    let mut translations: Vec<Vec<f32>> = vec![Vec::new(); n];
    let mut previous: Vec<Quat> = vec![Quat::IDENTITY; n];
    for t in 0..frames {
        let rot = clip.frame_rotations(t);
        for j in 0..n {
            let local = if j == 0 {
                (root_parent_rot_inv * rot[0].as_dquat())
                    .normalize()
                    .as_quat()
            } else {
                rot[j].normalize()
            };
            // One sign throughout, so that players that interpolate components do not flip.
            let q = if t == 0 {
                local
            } else {
                align_sign(local, previous[j])
            };
            previous[j] = q;
            rotations[j].extend_from_slice(&[q.x, q.y, q.z, q.w]);
            if moves[j] {
                let v = if j == 0 {
                    parent_from_world
                        .transform_point3(clip.root_positions()[t].as_dvec3())
                        .as_vec3()
                } else {
                    let scale = binding.parent_world_scale[j];
                    let o = offset_at(t, j).as_dvec3();
                    let safe = |s: f64, v: f64| if s.abs() > 1e-12 { v / s } else { 0.0 };
                    DVec3::new(safe(scale.x, o.x), safe(scale.y, o.y), safe(scale.z, o.z)).as_vec3()
                };
                translations[j].extend_from_slice(&v.to_array());
            }
        }
    }
    if !translations
        .iter()
        .chain(&rotations)
        .flatten()
        .all(|v| v.is_finite())
    {
        return Err(export_err(
            "the motion does not convert to finite node transforms",
        ));
    }

    let time_accessor = out.push_floats(&times, 1, "SCALAR");
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for j in 0..n {
        let node = binding.joint_nodes[j];
        if moves[j] {
            let acc = out.push_floats(&translations[j], 3, "VEC3");
            channels.push(json!({ "sampler": samplers.len(), "target": { "node": node, "path": "translation" } }));
            samplers
                .push(json!({ "input": time_accessor, "output": acc, "interpolation": "LINEAR" }));
        }
        let acc = out.push_floats(&rotations[j], 4, "VEC4");
        channels.push(
            json!({ "sampler": samplers.len(), "target": { "node": node, "path": "rotation" } }),
        );
        samplers.push(json!({ "input": time_accessor, "output": acc, "interpolation": "LINEAR" }));
    }
    Ok(json!({ "name": name, "channels": channels, "samplers": samplers }))
}
