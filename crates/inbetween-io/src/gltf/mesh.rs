//! A glTF character's meshes, read once into the skeleton's rest pose so that any frame of any
//! clip can be skinned from the skeleton's pose alone (linear blend skinning).
//!
//! glTF skins a vertex `v` as `Σ wᵢ · world(jointᵢ) · IBMᵢ · v`. At import every vertex is put
//! through that sum with the joints in the rest pose of our [`Skeleton`] (`rest_world`), so a
//! primitive here holds world-space rest positions. A frame then needs one rigid matrix per
//! joint, `pose(j) · rest(j)⁻¹` ([`skinning_matrices`]), which is what the editor's vertex shader
//! applies. Meshes that are not skinned but hang under a joint node follow that joint rigidly;
//! other meshes (props at the scene root) and morph targets are left out with a warning.

use std::collections::HashMap;

use glam::{DMat3, DMat4, DVec3, Mat4, Quat, Vec3};
use gltf_json::accessor::Type;
use gltf_json::mesh::{Mode, Semantic};
use gltf_json::validation::Checked;

use super::GltfError;
use super::nodes::Importer;

/// Most vertices over all primitives of one file (a detailed character has ~100k).
const MAX_VERTICES: usize = 2_000_000;
/// Most joints the editor's shader takes in one draw.
pub const MAX_SKIN_JOINTS: usize = 256;

/// One triangle list with one material, in the rest pose, bound to skeleton joints.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshPrimitive {
    /// `mesh name/primitive index`, for messages.
    pub name: String,
    /// World positions at the skeleton's rest pose, metres.
    pub positions: Vec<Vec3>,
    /// Unit normals at rest (made up from the faces when the file has none).
    pub normals: Vec<Vec3>,
    /// Up to four skeleton joints per vertex …
    pub joints: Vec<[u16; 4]>,
    /// … and their weights, summing to 1.
    pub weights: Vec<[f32; 4]>,
    /// Triangles, three vertex indices each.
    pub indices: Vec<u32>,
    /// Base colour (linear RGBA) of the material; textures are not read.
    pub base_color: [f32; 4],
    /// The material has a base colour texture (which the editor does not draw).
    pub textured: bool,
}

/// All the meshes of a character, ready to skin on its skeleton.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CharacterMesh {
    pub primitives: Vec<MeshPrimitive>,
}

impl CharacterMesh {
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.primitives.is_empty()
    }

    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.primitives.iter().map(|p| p.positions.len()).sum()
    }

    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.primitives.iter().map(|p| p.indices.len() / 3).sum()
    }
}

/// One matrix per joint that moves rest-pose world positions to the pose given by global joint
/// positions and rotations (`pose(j) · rest(j)⁻¹`).
#[must_use]
pub fn skinning_matrices(
    rest_pos: &[Vec3],
    rest_rot: &[Quat],
    pos: &[Vec3],
    rot: &[Quat],
) -> Vec<Mat4> {
    (0..pos.len())
        .map(|j| {
            let delta = rot[j] * rest_rot[j].inverse();
            Mat4::from_rotation_translation(delta, pos[j] - delta * rest_pos[j])
        })
        .collect()
}

/// Linear blend skinning on the CPU (the shader does the same): world positions of `primitive`
/// under `matrices`.
#[must_use]
pub fn skin_positions(primitive: &MeshPrimitive, matrices: &[Mat4]) -> Vec<Vec3> {
    primitive
        .positions
        .iter()
        .zip(primitive.joints.iter().zip(&primitive.weights))
        .map(|(&p, (j, w))| {
            (0..4)
                .map(|k| w[k] * matrices[usize::from(j[k])].transform_point3(p))
                .sum()
        })
        .collect()
}

/// Reads every triangle mesh that a skin or a joint node moves. `rest_world` is the world matrix
/// of each skeleton joint in the rest pose the skeleton was built from.
pub(super) fn read_meshes(
    imp: &mut Importer<'_>,
    joint_nodes: &[usize],
    rest_world: &[DMat4],
) -> Result<CharacterMesh, GltfError> {
    let c = imp.c;
    let node_to_joint: HashMap<usize, usize> = joint_nodes
        .iter()
        .enumerate()
        .map(|(j, &n)| (n, j))
        .collect();
    let mut mesh = CharacterMesh::default();
    let (mut vertices, mut left_out, mut morphs) = (0usize, 0usize, 0usize);
    for (node_index, node) in c.root.nodes.iter().enumerate() {
        let Some(mesh_index) = node.mesh else {
            continue;
        };
        let Some(gltf_mesh) = c.root.meshes.get(mesh_index.value()) else {
            return Err(imp.bad_index("mesh", mesh_index.value(), c.root.meshes.len()));
        };
        // Per skin joint: our joint and the matrix from mesh space to world at rest.
        let binding = match node.skin {
            Some(skin) => skin_binding(imp, skin.value(), &node_to_joint, rest_world)?,
            None => match rigid_binding(imp, node_index, &node_to_joint, rest_world)? {
                Some(b) => b,
                None => {
                    left_out += 1;
                    continue;
                }
            },
        };
        for (p_index, primitive) in gltf_mesh.primitives.iter().enumerate() {
            let name = format!(
                "{}/{p_index}",
                gltf_mesh
                    .name
                    .as_deref()
                    .unwrap_or(&format!("mesh {}", mesh_index.value()))
            );
            if !matches!(primitive.mode, Checked::Valid(Mode::Triangles)) {
                imp.warn(format!("{name}: not a triangle list; not drawn"));
                continue;
            }
            if primitive.targets.as_ref().is_some_and(|t| !t.is_empty()) {
                morphs += 1;
            }
            match read_primitive(imp, primitive, &name, &binding, node.skin.is_some()) {
                Ok(Some(p)) => {
                    vertices += p.positions.len();
                    if vertices > MAX_VERTICES {
                        imp.warn(format!(
                            "meshes have more than {MAX_VERTICES} vertices; the rest are not drawn"
                        ));
                        return Ok(mesh);
                    }
                    mesh.primitives.push(p);
                }
                Ok(None) => {}
                Err(e) => imp.warn(format!("{name}: not drawn: {e}")),
            }
        }
    }
    if left_out > 0 {
        imp.warn(format!(
            "{left_out} mesh node(s) neither skinned nor under a joint are not drawn"
        ));
    }
    if morphs > 0 {
        imp.warn(format!(
            "{morphs} primitive(s) have morph targets; they are drawn without them"
        ));
    }
    Ok(mesh)
}

/// For each joint a primitive's `JOINTS_0` can name: (skeleton joint, world-from-mesh at rest).
struct Binding {
    joints: Vec<(u16, DMat4)>,
}

fn skin_binding(
    imp: &mut Importer<'_>,
    skin_index: usize,
    node_to_joint: &HashMap<usize, usize>,
    rest_world: &[DMat4],
) -> Result<Binding, GltfError> {
    let c = imp.c;
    let Some(skin) = c.root.skins.get(skin_index) else {
        return Err(imp.bad_index("skin", skin_index, c.root.skins.len()));
    };
    let ibms = match skin.inverse_bind_matrices {
        Some(a) => Some(c.read_floats(
            imp.file,
            a.value(),
            &[Type::Mat4],
            true,
            "inverse bind matrices",
        )?),
        None => None,
    };
    let mut joints = Vec::with_capacity(skin.joints.len());
    for (k, node) in skin.joints.iter().enumerate() {
        // A skin joint outside our skeleton follows its nearest ancestor that is in it.
        let joint = imp
            .path_to_top(node.value())?
            .iter()
            .find_map(|n| node_to_joint.get(n).copied())
            .unwrap_or(0);
        let ibm = ibms
            .as_ref()
            .filter(|f| f.count > k)
            .map_or(DMat4::IDENTITY, |f| {
                DMat4::from_cols_array(&std::array::from_fn(|i| f64::from(f.values[k * 16 + i])))
            });
        let world = if node_to_joint.contains_key(&node.value()) {
            rest_world[joint]
        } else {
            // Rest world of that node: its joint ancestor's, then the node chain below it.
            let mut m = DMat4::IDENTITY;
            let mut cur = node.value();
            while !node_to_joint.contains_key(&cur) {
                m = imp.node_trs(cur)?.matrix() * m;
                match imp.parent[cur] {
                    Some(p) => cur = p,
                    None => break,
                }
            }
            rest_world[joint] * m
        };
        joints.push((joint as u16, world * ibm));
    }
    Ok(Binding { joints })
}

/// A mesh node without a skin under a joint node: every vertex on that joint.
fn rigid_binding(
    imp: &mut Importer<'_>,
    node: usize,
    node_to_joint: &HashMap<usize, usize>,
    rest_world: &[DMat4],
) -> Result<Option<Binding>, GltfError> {
    let mut m = DMat4::IDENTITY;
    let mut cur = node;
    loop {
        if let Some(&joint) = node_to_joint.get(&cur) {
            return Ok(Some(Binding {
                joints: vec![(joint as u16, rest_world[joint] * m)],
            }));
        }
        m = imp.node_trs(cur)?.matrix() * m;
        match imp.parent[cur] {
            Some(p) => cur = p,
            None => return Ok(None),
        }
    }
}

/// Refuses a vertex attribute with fewer elements than the primitive has vertices (reading
/// vertex `v` of it would be out of bounds).
fn check_vertex_count(
    file: &str,
    accessor: usize,
    purpose: &str,
    count: usize,
    vertices: usize,
) -> Result<(), GltfError> {
    if count >= vertices {
        return Ok(());
    }
    Err(GltfError::BadAccessor {
        file: file.to_string(),
        accessor,
        purpose: purpose.into(),
        detail: format!("{count} elements for the {vertices} vertices of POSITION"),
    })
}

fn read_primitive(
    imp: &mut Importer<'_>,
    primitive: &gltf_json::mesh::Primitive,
    name: &str,
    binding: &Binding,
    skinned: bool,
) -> Result<Option<MeshPrimitive>, GltfError> {
    let c = imp.c;
    let file = imp.file;
    let attribute = |s: Semantic| {
        primitive
            .attributes
            .get(&Checked::Valid(s))
            .map(|a| a.value())
    };
    let Some(position) = attribute(Semantic::Positions) else {
        imp.warn(format!("{name}: no POSITION; not drawn"));
        return Ok(None);
    };
    let positions = c.read_floats(file, position, &[Type::Vec3], true, "mesh positions")?;
    let n = positions.count;
    let normals = match attribute(Semantic::Normals) {
        Some(a) => Some(c.read_floats(file, a, &[Type::Vec3], true, "mesh normals")?),
        None => None,
    };
    let (joints, weights) = match (
        skinned,
        attribute(Semantic::Joints(0)),
        attribute(Semantic::Weights(0)),
    ) {
        (true, Some(j), Some(w)) => (
            Some(c.read_floats(file, j, &[Type::Vec4], false, "mesh joints")?),
            Some(c.read_floats(file, w, &[Type::Vec4], false, "mesh weights")?),
        ),
        (true, _, _) => {
            imp.warn(format!(
                "{name}: skinned but without JOINTS_0/WEIGHTS_0; not drawn"
            ));
            return Ok(None);
        }
        _ => (None, None),
    };
    for (accessor, floats, purpose) in [
        (attribute(Semantic::Normals), &normals, "mesh normals"),
        (attribute(Semantic::Joints(0)), &joints, "mesh joints"),
        (attribute(Semantic::Weights(0)), &weights, "mesh weights"),
    ] {
        if let (Some(accessor), Some(floats)) = (accessor, floats) {
            check_vertex_count(file, accessor, purpose, floats.count, n)?;
        }
    }
    let indices = read_triangle_indices(c, file, primitive, n)?;

    let mut out = MeshPrimitive {
        name: name.to_string(),
        indices,
        ..MeshPrimitive::default()
    };
    for v in 0..n {
        let influences = vertex_influences(joints.as_ref(), weights.as_ref(), binding, v);
        let p = vec3_at(&positions, v);
        let nrm = normals.as_ref().map(|f| vec3_at(f, v));
        skin_vertex(&mut out, binding, &influences, p, nrm);
    }
    if normals.is_none() {
        out.normals = face_normals(&out.positions, &out.indices);
    }
    apply_material(c, primitive, &mut out);
    Ok(Some(out))
}

/// The primitive's indices (or `0..n` without them), checked against the `n` vertices and cut to
/// whole triangles.
fn read_triangle_indices(
    c: &super::container::Container,
    file: &str,
    primitive: &gltf_json::mesh::Primitive,
    n: usize,
) -> Result<Vec<u32>, GltfError> {
    let indices: Vec<u32> = match primitive.indices {
        Some(a) => {
            let f = c.read_floats(file, a.value(), &[Type::Scalar], false, "mesh indices")?;
            f.values.iter().map(|&i| i as u32).collect()
        }
        None => (0..n as u32).collect(),
    };
    if let Some(bad) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(GltfError::BadAccessor {
            file: file.to_string(),
            accessor: primitive.indices.map_or(0, |a| a.value()),
            purpose: "mesh indices".into(),
            detail: format!("index {bad} is past the {n} vertices"),
        });
    }
    Ok(indices[..indices.len() / 3 * 3].to_vec())
}

/// Vertex `v`'s joints (binding slots) and weights, the four largest, not yet normalised; the
/// first slot alone where it has none.
fn vertex_influences(
    joints: Option<&super::container::Floats>,
    weights: Option<&super::container::Floats>,
    binding: &Binding,
    v: usize,
) -> Vec<(u16, f64)> {
    let influences: Vec<(u16, f64)> = match (joints, weights) {
        (Some(j), Some(w)) => (0..4)
            .filter_map(|k| {
                let weight = f64::from(w.values[v * 4 + k]);
                let slot = j.values[v * 4 + k] as usize;
                (weight > 0.0 && slot < binding.joints.len()).then_some((slot as u16, weight))
            })
            .collect(),
        _ => vec![(0, 1.0)],
    };
    let total: f64 = influences.iter().map(|i| i.1).sum();
    if total <= 0.0 {
        return vec![(0, 1.0)];
    }
    influences
}

/// Element `v` of a three-component accessor.
fn vec3_at(f: &super::container::Floats, v: usize) -> DVec3 {
    DVec3::new(
        f64::from(f.values[v * 3]),
        f64::from(f.values[v * 3 + 1]),
        f64::from(f.values[v * 3 + 2]),
    )
}

/// Adds a vertex to `out`: its position and normal skinned into the bind pose by the normalised
/// `influences`, with its joints and weights.
fn skin_vertex(
    out: &mut MeshPrimitive,
    binding: &Binding,
    influences: &[(u16, f64)],
    p: DVec3,
    nrm: Option<DVec3>,
) {
    let total: f64 = influences.iter().map(|i| i.1).sum();
    let (mut world_p, mut world_n) = (DVec3::ZERO, DVec3::ZERO);
    let mut slots = [0u16; 4];
    let mut ws = [0f32; 4];
    for (k, &(slot, w)) in influences.iter().enumerate() {
        let (joint, m) = binding.joints[usize::from(slot)];
        let w = w / total;
        world_p += w * m.transform_point3(p);
        if let Some(nrm) = nrm {
            let normal_matrix = DMat3::from_mat4(m).inverse().transpose();
            world_n += w * (normal_matrix * nrm);
        }
        slots[k] = joint;
        {
            ws[k] = w as f32;
        }
    }
    out.positions.push(world_p.as_vec3());
    out.normals.push(world_n.normalize_or_zero().as_vec3());
    out.joints.push(slots);
    out.weights.push(ws);
}

/// The base colour and texturing of the primitive's material, where it has one.
fn apply_material(
    c: &super::container::Container,
    primitive: &gltf_json::mesh::Primitive,
    out: &mut MeshPrimitive,
) {
    if let Some(material) = primitive
        .material
        .and_then(|m| c.root.materials.get(m.value()))
    {
        let pbr = &material.pbr_metallic_roughness;
        out.base_color = pbr.base_color_factor.0;
        out.textured = pbr.base_color_texture.is_some();
    } else {
        out.base_color = [1.0; 4];
    }
}

/// Vertex normals as the area-weighted sum of the faces around each vertex.
fn face_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        let n = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        for i in [a, b, c] {
            normals[i] += n;
        }
    }
    normals.iter().map(|n| n.normalize_or(Vec3::Y)).collect()
}
