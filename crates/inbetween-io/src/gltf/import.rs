//! From a parsed glTF to our skeleton and clips: skin joints plus connecting nodes, in hierarchy
//! order; node transforms evaluated per frame in `f64` world space, with local rotations and offsets
//! read back off the world matrices, so FK reproduces what a viewer shows whatever the scales.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::{DMat4, DQuat, DVec3, Quat, Vec3};
use gltf_json::accessor::Type;
use gltf_json::animation::{Interpolation, Property};
use gltf_json::validation::Checked;

use super::container::Container;
use super::nodes::{Decomposed, Importer, Trs, decompose};
use super::{
    AnimationInfo, GltfClip, GltfError, GltfFile, GltfImportOptions, GltfInfo, NodeBinding,
    SkinInfo,
};
use inbetween_core::limits;
use inbetween_core::math::slerp_shortest;
use inbetween_core::{Clip, Joint, Skeleton};

/// Most frames one animation may be sampled into ([`inbetween_core::limits`]).
const MAX_FRAMES: u64 = limits::MAX_FRAMES as u64;
/// Most `frames × joints` of one sampled animation.
const MAX_JOINT_FRAMES: u64 = limits::MAX_SAMPLED_ANIMATION as u64;
/// Animated offsets closer than this to the rest offset count as not animated, metres.
const OFFSET_TOLERANCE_M: f32 = 1e-5;
/// One animated property of one node.
struct Track {
    times: Vec<f32>,
    values: Vec<f32>,
    components: usize,
    interpolation: Interpolation,
}

impl Track {
    /// The value at time `t` (seconds), written into `out[..components]`.
    fn sample(&self, t: f32, out: &mut [f64; 4]) {
        let c = self.components;
        let n = self.times.len();
        let cubic = self.interpolation == Interpolation::CubicSpline;
        // Cubic keys are (in-tangent, value, out-tangent) triples.
        let value_at = |k: usize, j: usize| {
            f64::from(
                self.values[if cubic {
                    (3 * k + 1) * c + j
                } else {
                    k * c + j
                }],
            )
        };
        let after = self.times.partition_point(|&x| x <= t);
        if after == 0 || after >= n {
            let k = if after == 0 { 0 } else { n - 1 };
            for (j, o) in out.iter_mut().enumerate().take(c) {
                *o = value_at(k, j);
            }
            return;
        }
        let k = after - 1;
        let dt = f64::from(self.times[k + 1]) - f64::from(self.times[k]);
        if dt <= 0.0 || dt.is_nan() || self.interpolation == Interpolation::Step {
            for (j, o) in out.iter_mut().enumerate().take(c) {
                *o = value_at(k, j);
            }
            return;
        }
        let s = ((f64::from(t) - f64::from(self.times[k])) / dt).clamp(0.0, 1.0);
        match self.interpolation {
            Interpolation::Linear if c == 4 => {
                let q = |k: usize| {
                    Quat::from_xyzw(
                        self.values[k * 4],
                        self.values[k * 4 + 1],
                        self.values[k * 4 + 2],
                        self.values[k * 4 + 3],
                    )
                };
                let r = slerp_shortest(q(k), q(k + 1), s as f32);
                *out = [
                    f64::from(r.x),
                    f64::from(r.y),
                    f64::from(r.z),
                    f64::from(r.w),
                ];
            }
            Interpolation::Linear => {
                for (j, o) in out.iter_mut().enumerate().take(c) {
                    *o = value_at(k, j) + (value_at(k + 1, j) - value_at(k, j)) * s;
                }
            }
            _ => {
                // Hermite spline of the glTF specification (Appendix C): tangents scale by dt.
                let (s2, s3) = (s * s, s * s * s);
                let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
                let h10 = s3 - 2.0 * s2 + s;
                let h01 = -2.0 * s3 + 3.0 * s2;
                let h11 = s3 - s2;
                for (j, o) in out.iter_mut().enumerate().take(c) {
                    let v0 = value_at(k, j);
                    let b0 = f64::from(self.values[(3 * k + 2) * c + j]);
                    let v1 = value_at(k + 1, j);
                    let a1 = f64::from(self.values[(3 * (k + 1)) * c + j]);
                    *o = h00 * v0 + h10 * dt * b0 + h01 * v1 + h11 * dt * a1;
                }
            }
        }
    }

    fn first_time(&self) -> f32 {
        self.times.first().copied().unwrap_or(0.0)
    }

    fn last_time(&self) -> f32 {
        self.times.last().copied().unwrap_or(0.0)
    }
}

/// Tracks of one node.
#[derive(Default)]
struct NodeTracks {
    translation: Option<Track>,
    rotation: Option<Track>,
}

impl Importer<'_> {
    /// The nodes whose motion makes the skeleton: a skin's joints, or (without skins) the nodes
    /// that animations move.
    fn joint_candidates(
        &mut self,
        opts: &GltfImportOptions,
    ) -> Result<(Vec<usize>, Option<usize>), GltfError> {
        let root = &self.c.root;
        let nodes = root.nodes.len();
        if root.skins.is_empty() {
            let mut animated = Vec::new();
            for anim in &root.animations {
                for ch in &anim.channels {
                    let node = ch.target.node.value();
                    let moves = matches!(
                        ch.target.path,
                        Checked::Valid(Property::Translation | Property::Rotation)
                    );
                    if moves && node < nodes && !animated.contains(&node) {
                        animated.push(node);
                    }
                }
            }
            if animated.is_empty() {
                return Err(GltfError::NoSkin {
                    file: self.file.to_string(),
                });
            }
            animated.sort_unstable();
            self.warn("the file has no skin: the skeleton is made of the animated nodes".into());
            return Ok((animated, None));
        }
        let skin_index = opts.skin.unwrap_or(0);
        let skin = root
            .skins
            .get(skin_index)
            .ok_or_else(|| self.bad_index("skin", skin_index, root.skins.len()))?;
        if skin.joints.is_empty() {
            return Err(GltfError::EmptySkin {
                file: self.file.to_string(),
                skin: skin_index,
            });
        }
        let mut joints = Vec::with_capacity(skin.joints.len());
        for j in &skin.joints {
            let j = j.value();
            if j >= nodes {
                return Err(self.bad_index("node", j, nodes));
            }
            if joints.contains(&j) {
                self.warn(format!("skin {skin_index} lists node {j} twice"));
            } else {
                joints.push(j);
            }
        }
        Ok((joints, Some(skin_index)))
    }
}

/// The skeleton's nodes in joint order, and the nodes above its root (top down).
struct Layout {
    joint_nodes: Vec<usize>,
    ancestors: Vec<usize>,
}

fn layout(imp: &mut Importer<'_>, candidates: &[usize]) -> Result<Layout, GltfError> {
    let mut paths = Vec::with_capacity(candidates.len());
    for &j in candidates {
        paths.push(imp.path_to_top(j)?);
    }
    // Joints under different top nodes cannot form one skeleton: keep the largest tree.
    let mut by_top: Vec<(usize, usize)> = Vec::new();
    for p in &paths {
        let top = *p.last().unwrap_or(&0);
        match by_top.iter_mut().find(|(t, _)| *t == top) {
            Some(entry) => entry.1 += 1,
            None => by_top.push((top, 1)),
        }
    }
    let best_top = by_top
        .iter()
        .fold(
            (usize::MAX, 0),
            |best, &(t, n)| if n > best.1 { (t, n) } else { best },
        )
        .0;
    let kept: Vec<&Vec<usize>> = paths
        .iter()
        .filter(|p| p.last() == Some(&best_top))
        .collect();
    if kept.len() < paths.len() {
        let dropped = paths.len() - kept.len();
        imp.warn(format!("{dropped} joint(s) are not connected to the others through the node tree and were left out"));
    }
    // The lowest common ancestor: the deepest node shared by every path (read top down).
    let mut common: Vec<usize> = kept[0].iter().rev().copied().collect();
    for p in &kept[1..] {
        let len = common
            .iter()
            .zip(p.iter().rev())
            .take_while(|(a, b)| a == b)
            .count();
        common.truncate(len);
    }
    let Some(&root) = common.last() else {
        return Err(GltfError::NoSkin {
            file: imp.file.to_string(),
        });
    };
    let ancestors = common[..common.len() - 1].to_vec();
    // Keep the file's joint order where it is parent-before-child: place each joint right after
    // whatever of its path to the root is not placed yet.
    let mut placed: HashSet<usize> = HashSet::new();
    let mut joint_nodes = Vec::new();
    for p in &kept {
        let mut missing = Vec::new();
        for &n in p.iter() {
            if placed.contains(&n) {
                break;
            }
            missing.push(n);
            if n == root {
                break;
            }
        }
        for &n in missing.iter().rev() {
            placed.insert(n);
            joint_nodes.push(n);
        }
    }
    Ok(Layout {
        joint_nodes,
        ancestors,
    })
}

/// Unique, non-empty joint names.
fn joint_names(imp: &mut Importer<'_>, nodes: &[usize]) -> Vec<String> {
    let mut used: HashSet<String> = HashSet::new();
    // Next suffix to try per repeated name, so that many repeats stay linear.
    let mut next_suffix: HashMap<String, usize> = HashMap::new();
    let mut names = Vec::with_capacity(nodes.len());
    let mut renamed = 0;
    for &n in nodes {
        let base = imp.c.root.nodes[n]
            .name
            .clone()
            .filter(|s| !s.trim().is_empty())
            .unwrap_or_else(|| format!("node{n}"));
        let mut name = base.clone();
        if used.contains(&name) {
            renamed += 1;
            let k = next_suffix.entry(base.clone()).or_insert(2);
            loop {
                name = format!("{base}_{k}");
                *k += 1;
                if !used.contains(&name) {
                    break;
                }
            }
        }
        used.insert(name.clone());
        names.push(name);
    }
    if renamed > 0 {
        imp.warn(format!(
            "{renamed} joint name(s) were repeated and got a numeric suffix"
        ));
    }
    names
}

/// World matrices down a chain of local matrices: `world[i] = world[parent[i]] × local[i]`.
fn worlds(root_parent: &DMat4, parents: &[Option<usize>], locals: &[DMat4], out: &mut Vec<DMat4>) {
    out.clear();
    for (i, local) in locals.iter().enumerate() {
        let parent_world = parents[i].map_or(*root_parent, |p| out[p]);
        out.push(parent_world * *local);
    }
}

/// Offsets (metres, parent frame), local rotations and the root position read off world matrices.
fn pose_from_worlds(
    parents: &[Option<usize>],
    world: &[DMat4],
    d: &mut Vec<Decomposed>,
    offsets: &mut [Vec3],
    rot: &mut [Quat],
) {
    d.clear();
    d.extend(world.iter().map(decompose));
    for i in 0..world.len() {
        let (offset, local) = match parents[i] {
            None => (d[i].translation, d[i].rotation),
            Some(p) => {
                let inv = d[p].rotation.inverse();
                (
                    inv * (d[i].translation - d[p].translation),
                    inv * d[i].rotation,
                )
            }
        };
        offsets[i] = offset.as_vec3();
        rot[i] = local.normalize().as_quat();
    }
}

pub(super) fn import(
    c: Container,
    file: &str,
    base_dir: Option<&Path>,
    opts: &GltfImportOptions,
    warnings: Vec<String>,
) -> Result<GltfFile, GltfError> {
    let mut imp = Importer::new(&c, file, warnings)?;
    let (candidates, skin_used) = imp.joint_candidates(opts)?;
    let Layout {
        joint_nodes,
        ancestors,
    } = layout(&mut imp, &candidates)?;
    let parents = joint_parents(&imp, &joint_nodes);
    let ancestor_trs = nodes_trs(&imp, &ancestors)?;
    let joint_trs = nodes_trs(&imp, &joint_nodes)?;
    let rig = Rig {
        ancestors: &ancestors,
        ancestor_trs: &ancestor_trs,
        joint_nodes: &joint_nodes,
        joint_trs: &joint_trs,
        parents: &parents,
    };
    let rest = rest_pose(&mut imp, &rig, skin_used, opts)?;
    let mesh = super::mesh::read_meshes(&mut imp, &joint_nodes, &rest.world).unwrap_or_else(|e| {
        imp.warn(format!("meshes not drawn: {e}"));
        super::mesh::CharacterMesh::default()
    });
    let skeleton = rest_skeleton(&mut imp, &rig, &rest.world)?;
    let binding = node_binding(&rig, &rest);

    let animation_names = animation_names(&c);
    let selected = select_animations(file, &animation_names, opts.animations.as_deref())?;
    let (clips, animations) =
        sample_animations(&mut imp, &rig, &skeleton, &animation_names, &selected, opts)?;
    let warnings = std::mem::take(&mut imp.warnings);
    let info = file_info(&c, warnings, joint_nodes.len(), skin_used, animations);
    Ok(GltfFile {
        source_name: file.to_string(),
        skeleton,
        animation_names,
        clips,
        info,
        mesh,
        binding,
        json: c.json,
        buffers: c.buffers,
        base_dir: base_dir.map(Path::to_path_buf),
    })
}

/// Each joint's parent joint. `layout` puts every path up to the root in the set, so only
/// joint 0 lacks one; `Skeleton::with_rest_pose` checks that again.
fn joint_parents(imp: &Importer<'_>, joint_nodes: &[usize]) -> Vec<Option<usize>> {
    let node_to_joint: HashMap<usize, usize> = joint_nodes
        .iter()
        .enumerate()
        .map(|(j, &node)| (node, j))
        .collect();
    joint_nodes
        .iter()
        .map(|&node| imp.parent[node].and_then(|p| node_to_joint.get(&p).copied()))
        .collect()
}

/// The rest transforms of `nodes`.
fn nodes_trs(imp: &Importer<'_>, nodes: &[usize]) -> Result<Vec<Trs>, GltfError> {
    nodes.iter().map(|&node| imp.node_trs(node)).collect()
}

/// The skeleton at rest in world space.
struct RestPose {
    /// The world transform of the nodes above the root, at rest.
    world_from_root_parent: DMat4,
    /// Joint world matrices from the node transforms.
    node_world: Vec<DMat4>,
    /// Joint world matrices of the rest pose: `node_world`, or the bind pose where it differs.
    world: Vec<DMat4>,
}

/// Rest pose: node transforms, or the inverse bind matrices where they disagree.
fn rest_pose(
    imp: &mut Importer<'_>,
    rig: &Rig<'_>,
    skin_used: Option<usize>,
    opts: &GltfImportOptions,
) -> Result<RestPose, GltfError> {
    let world_from_root_parent = rig.rest_world_from_root_parent();
    let rest_locals: Vec<DMat4> = rig.joint_trs.iter().map(Trs::matrix).collect();
    let mut node_world = Vec::with_capacity(rig.joint_nodes.len());
    worlds(
        &world_from_root_parent,
        rig.parents,
        &rest_locals,
        &mut node_world,
    );
    let world = match skin_used {
        Some(skin) if opts.prefer_inverse_bind_matrices => {
            let bind = bind_locals(imp, skin, rig.joint_nodes, rig.parents, &rest_locals)?;
            bind.and_then(|locals| {
                bind_world_if_different(
                    imp,
                    &world_from_root_parent,
                    rig.parents,
                    &locals,
                    &node_world,
                )
            })
            .unwrap_or_else(|| node_world.clone())
        }
        _ => node_world.clone(),
    };
    Ok(RestPose {
        world_from_root_parent,
        node_world,
        world,
    })
}

/// The skeleton whose rest pose is `rest_world`, warning about scales it cannot hold.
fn rest_skeleton(
    imp: &mut Importer<'_>,
    rig: &Rig<'_>,
    rest_world: &[DMat4],
) -> Result<Skeleton, GltfError> {
    let n = rig.joint_nodes.len();
    let mut decomposed = Vec::with_capacity(n);
    let mut rest_offsets = vec![Vec3::ZERO; n];
    let mut rest_rot = vec![Quat::IDENTITY; n];
    pose_from_worlds(
        rig.parents,
        rest_world,
        &mut decomposed,
        &mut rest_offsets,
        &mut rest_rot,
    );
    check_scales(imp, rig.joint_nodes, &decomposed);
    let names = joint_names(imp, rig.joint_nodes);
    let joints: Vec<Joint> = (0..n)
        .map(|i| Joint {
            name: names[i].clone(),
            parent: rig.parents[i],
            offset: rest_offsets[i],
            end_site: None,
        })
        .collect();
    Skeleton::with_rest_pose(joints, rest_rot).map_err(|source| GltfError::Skeleton {
        file: imp.file.to_string(),
        source,
    })
}

/// How the skeleton's joints sit on the file's nodes, for writing poses back.
fn node_binding(rig: &Rig<'_>, rest: &RestPose) -> NodeBinding {
    let root_parent_scale = decompose(&rest.world_from_root_parent).scale;
    NodeBinding {
        joint_nodes: rig.joint_nodes.to_vec(),
        world_from_root_parent: rest.world_from_root_parent,
        parent_world_scale: rig
            .parents
            .iter()
            .map(|p| p.map_or(root_parent_scale, |p| decompose(&rest.node_world[p]).scale))
            .collect(),
        node_translation: rig
            .joint_trs
            .iter()
            .map(|t| t.translation.as_vec3())
            .collect(),
    }
}

/// Every animation's name, `Animation {i}` where it has none.
fn animation_names(c: &Container) -> Vec<String> {
    c.root
        .animations
        .iter()
        .enumerate()
        .map(|(i, a)| {
            a.name
                .clone()
                .filter(|s| !s.is_empty())
                .unwrap_or_else(|| format!("Animation {i}"))
        })
        .collect()
}

/// Samples the `selected` animations into clips, and describes every animation (a broken one is
/// skipped with a warning where the options say so).
fn sample_animations(
    imp: &mut Importer<'_>,
    rig: &Rig<'_>,
    skeleton: &Skeleton,
    names: &[String],
    selected: &HashSet<usize>,
    opts: &GltfImportOptions,
) -> Result<(Vec<GltfClip>, Vec<AnimationInfo>), GltfError> {
    let mut clips = Vec::new();
    let mut infos = Vec::new();
    for (index, name) in names.iter().enumerate() {
        let mut info = AnimationInfo {
            index,
            name: name.clone(),
            channels: imp.c.root.animations[index].channels.len(),
            skeleton_channels: 0,
            start_secs: 0.0,
            duration_secs: 0.0,
            frames: None,
        };
        let result = sample_animation(
            imp,
            rig,
            skeleton,
            index,
            name,
            opts,
            &mut info,
            selected.contains(&index),
        );
        match result {
            Ok(Some(clip)) => {
                info.frames = Some(clip.clip.frames());
                clips.push(clip);
            }
            Ok(None) => {}
            Err(e) if opts.skip_broken_animations => {
                imp.warn(format!("animation `{name}` skipped: {e}"))
            }
            Err(e) => return Err(e),
        }
        infos.push(info);
    }
    Ok((clips, infos))
}

/// The summary of the file: what it holds, and the import's `warnings` followed by one for
/// each buffer that could not be loaded.
fn file_info(
    c: &Container,
    mut warnings: Vec<String>,
    joint_count: usize,
    skin_used: Option<usize>,
    animations: Vec<AnimationInfo>,
) -> GltfInfo {
    for (buffer, reason) in &c.missing {
        warnings.push(format!(
            "buffer {buffer} could not be loaded ({reason}); the file cannot be written back"
        ));
    }
    GltfInfo {
        joint_count,
        skin_used,
        skins: skin_infos(c),
        nodes: c.root.nodes.len(),
        meshes: c.root.meshes.len(),
        materials: c.root.materials.len(),
        animations,
        warnings,
    }
}

/// Local rest matrices from the skin's inverse bind matrices (`None` when the skin has none or
/// they cannot be used). A joint keeps its node transform where the matrices say nothing about it
/// relative to its parent (the root, and joints under nodes that are not in the skin).
fn bind_locals(
    imp: &mut Importer<'_>,
    skin_index: usize,
    joint_nodes: &[usize],
    parents: &[Option<usize>],
    node_locals: &[DMat4],
) -> Result<Option<Vec<DMat4>>, GltfError> {
    let skin = &imp.c.root.skins[skin_index];
    let Some(accessor) = skin.inverse_bind_matrices else {
        return Ok(None);
    };
    let floats = match imp.c.read_floats(
        imp.file,
        accessor.value(),
        &[Type::Mat4],
        true,
        "inverse bind matrices",
    ) {
        Ok(f) => f,
        Err(e) => {
            imp.warn(format!("inverse bind matrices ignored: {e}"));
            return Ok(None);
        }
    };
    if floats.count < skin.joints.len() {
        imp.warn(format!(
            "skin {skin_index} has {} inverse bind matrices for {} joints; they are ignored",
            floats.count,
            skin.joints.len()
        ));
        return Ok(None);
    }
    let mut bind_world_by_node: HashMap<usize, DMat4> = HashMap::new();
    for (k, node) in skin.joints.iter().enumerate() {
        let cols: [f64; 16] = std::array::from_fn(|i| f64::from(floats.values[k * 16 + i]));
        let ibm = DMat4::from_cols_array(&cols);
        let det = ibm.determinant();
        let world = ibm.inverse();
        if !(det.abs() > 1e-30 && world.is_finite()) {
            imp.warn(format!(
                "skin {skin_index}: inverse bind matrix {k} cannot be inverted; all are ignored"
            ));
            return Ok(None);
        }
        bind_world_by_node.entry(node.value()).or_insert(world);
    }
    let n = joint_nodes.len();
    let mut bind_world: Vec<Option<DMat4>> = vec![None; n];
    let mut locals = node_locals.to_vec();
    for i in 0..n {
        bind_world[i] = match (bind_world_by_node.get(&joint_nodes[i]), parents[i]) {
            (Some(w), _) => Some(*w),
            (None, Some(p)) => bind_world[p].map(|pw| pw * node_locals[i]),
            (None, None) => None,
        };
        if let (Some(p), Some(w)) = (parents[i], bind_world[i])
            && let Some(pw) = bind_world[p]
        {
            let local = pw.inverse() * w;
            if local.is_finite() {
                locals[i] = local;
            }
        }
    }
    Ok(Some(locals))
}

/// The bind pose's world transforms when it differs from the pose the nodes rest in (with a
/// warning saying by how much), `None` when they agree.
fn bind_world_if_different(
    imp: &mut Importer<'_>,
    world_from_root_parent: &DMat4,
    parents: &[Option<usize>],
    bind_locals: &[DMat4],
    node_world: &[DMat4],
) -> Option<Vec<DMat4>> {
    let mut bind_world = Vec::with_capacity(node_world.len());
    worlds(
        world_from_root_parent,
        parents,
        bind_locals,
        &mut bind_world,
    );
    let root_pos = node_world[0].w_axis.truncate();
    let extent = node_world
        .iter()
        .map(|w| (w.w_axis.truncate() - root_pos).length())
        .fold(0.0, f64::max);
    let (mut worst_pos, mut worst_angle, mut differing) = (0.0f64, 0.0f64, 0usize);
    for (a, b) in node_world.iter().zip(&bind_world) {
        let (da, db) = (decompose(a), decompose(b));
        let dp = (da.translation - db.translation).length();
        let angle = da.rotation.angle_between(db.rotation);
        worst_pos = worst_pos.max(dp);
        worst_angle = worst_angle.max(angle);
        // Float noise in inverted f32 matrices stays far below these.
        if dp > (1e-3 * extent).max(1e-4) || angle > 1e-2 {
            differing += 1;
        }
    }
    if differing == 0 {
        return None;
    }
    imp.warn(format!(
        "{differing} joint(s) rest in a pose other than the bind pose (up to {worst_pos:.4} m and {:.1}°): \
         the rest pose is taken from the inverse bind matrices",
        worst_angle.to_degrees()
    ));
    Some(bind_world)
}

/// Warns about world scales our skeleton cannot hold as they are.
fn check_scales(imp: &mut Importer<'_>, joint_nodes: &[usize], d: &[Decomposed]) {
    let name = |imp: &Importer<'_>, j: usize| {
        imp.c.root.nodes[joint_nodes[j]]
            .name
            .clone()
            .unwrap_or_else(|| format!("node{}", joint_nodes[j]))
    };
    let mut non_uniform = Vec::new();
    let mut mirrored = Vec::new();
    let mut degenerate = Vec::new();
    for (j, dj) in d.iter().enumerate() {
        let s = dj.scale.abs();
        if dj.degenerate {
            degenerate.push(name(imp, j));
        } else if s.max_element() > s.min_element() * (1.0 + 1e-3) {
            non_uniform.push(name(imp, j));
        }
        if dj.scale.min_element() < 0.0 {
            mirrored.push(name(imp, j));
        }
    }
    let list = |v: &[String]| {
        let shown: Vec<&str> = v.iter().take(4).map(String::as_str).collect();
        if v.len() > 4 {
            format!("{}, … ({} in all)", shown.join(", "), v.len())
        } else {
            shown.join(", ")
        }
    };
    if !non_uniform.is_empty() {
        imp.warn(format!(
            "non-uniform scale at {}: offsets keep joint positions exactly, rotations are approximate",
            list(&non_uniform)
        ));
    }
    if !mirrored.is_empty() {
        imp.warn(format!(
            "mirroring (negative scale) at {}: rotations are read as unmirrored",
            list(&mirrored)
        ));
    }
    if !degenerate.is_empty() {
        imp.warn(format!(
            "zero or invalid scale at {}: their rotations are taken as identity",
            list(&degenerate)
        ));
    }
}

/// The nodes an animation is evaluated on: those above the root (top down), then the joints.
struct Rig<'a> {
    ancestors: &'a [usize],
    ancestor_trs: &'a [Trs],
    joint_nodes: &'a [usize],
    joint_trs: &'a [Trs],
    parents: &'a [Option<usize>],
}

impl Rig<'_> {
    /// The slot of each node: ancestors first, then joints.
    fn slots_by_node(&self) -> HashMap<usize, usize> {
        self.ancestors
            .iter()
            .chain(self.joint_nodes)
            .enumerate()
            .map(|(slot, &node)| (node, slot))
            .collect()
    }

    /// The rest transform of the node in `slot`.
    fn rest_trs(&self, slot: usize) -> Trs {
        let a = self.ancestors.len();
        if slot < a {
            self.ancestor_trs[slot]
        } else {
            self.joint_trs[slot - a]
        }
    }

    /// The world transform of the nodes above the root, at rest.
    fn rest_world_from_root_parent(&self) -> DMat4 {
        self.ancestor_trs
            .iter()
            .fold(DMat4::IDENTITY, |w, t| w * t.matrix())
    }
}

fn select_animations(
    file: &str,
    names: &[String],
    filter: Option<&[String]>,
) -> Result<HashSet<usize>, GltfError> {
    let Some(filter) = filter else {
        return Ok((0..names.len()).collect());
    };
    let mut selected = HashSet::new();
    for wanted in filter {
        let by_name: Vec<usize> = names
            .iter()
            .enumerate()
            .filter(|(_, n)| *n == wanted)
            .map(|(i, _)| i)
            .collect();
        if !by_name.is_empty() {
            selected.extend(by_name);
        } else if let Some(i) = wanted.parse::<usize>().ok().filter(|&i| i < names.len()) {
            selected.insert(i);
        } else {
            return Err(GltfError::AnimationNotFound {
                file: file.to_string(),
                name: wanted.clone(),
                available: if names.is_empty() {
                    "none".into()
                } else {
                    names.join(", ")
                },
            });
        }
    }
    Ok(selected)
}

fn skin_infos(c: &Container) -> Vec<SkinInfo> {
    let lists: Vec<Vec<usize>> = c
        .root
        .skins
        .iter()
        .map(|s| s.joints.iter().map(|j| j.value()).collect())
        .collect();
    c.root
        .skins
        .iter()
        .enumerate()
        .map(|(index, s)| SkinInfo {
            index,
            name: s.name.clone(),
            joint_count: s.joints.len(),
            same_joints_as: (0..index).find(|&k| lists[k] == lists[index]),
        })
        .collect()
}

/// Reads one channel's sampler into a track.
fn read_track(
    imp: &Importer<'_>,
    anim: &gltf_json::Animation,
    anim_name: &str,
    channel: usize,
    property: Property,
) -> Result<Track, GltfError> {
    let file = imp.file;
    let unsupported = |detail: String| GltfError::UnsupportedSampler {
        file: file.to_string(),
        animation: anim_name.to_string(),
        channel,
        detail,
    };
    let sampler_index = anim.channels[channel].sampler.value();
    let sampler = anim.samplers.get(sampler_index).ok_or_else(|| {
        unsupported(format!(
            "sampler {sampler_index} does not exist ({} in the animation)",
            anim.samplers.len()
        ))
    })?;
    let Checked::Valid(interpolation) = sampler.interpolation else {
        return Err(unsupported("unknown interpolation".into()));
    };
    let input = imp.c.read_floats(
        file,
        sampler.input.value(),
        &[Type::Scalar],
        true,
        "animation input",
    )?;
    let (ty, components) = if property == Property::Rotation {
        (Type::Vec4, 4)
    } else {
        (Type::Vec3, 3)
    };
    let output = imp.c.read_floats(
        file,
        sampler.output.value(),
        &[ty],
        false,
        "animation output",
    )?;
    let keys = input.count;
    if keys == 0 {
        return Err(unsupported("the sampler has no keys".into()));
    }
    let per_key = if interpolation == Interpolation::CubicSpline {
        3
    } else {
        1
    };
    if output.count != keys * per_key {
        return Err(unsupported(format!(
            "{keys} key times need {} output values for {interpolation:?}, the output has {}",
            keys * per_key,
            output.count
        )));
    }
    if let Some(k) = input.values.windows(2).position(|w| w[1] < w[0]) {
        return Err(unsupported(format!(
            "key times go backwards at key {}",
            k + 1
        )));
    }
    if input.values[0] < 0.0 {
        return Err(unsupported(format!(
            "negative key time {}",
            input.values[0]
        )));
    }
    Ok(Track {
        times: input.values,
        values: output.values,
        components,
        interpolation,
    })
}

#[allow(clippy::too_many_arguments)]
fn sample_animation(
    imp: &mut Importer<'_>,
    rig: &Rig<'_>,
    skeleton: &Skeleton,
    index: usize,
    name: &str,
    opts: &GltfImportOptions,
    info: &mut AnimationInfo,
    selected: bool,
) -> Result<Option<GltfClip>, GltfError> {
    let tracks = read_tracks(imp, rig, index, name, info, selected)?;
    let (start, end) = tracks.time_range.unwrap_or((0.0, 0.0));
    info.start_secs = start;
    info.duration_secs = end - start;
    if !selected {
        return Ok(None);
    }
    if info.skeleton_channels == 0 {
        imp.warn(format!(
            "animation `{name}` does not move the skeleton: it is sampled as the rest pose"
        ));
    }
    let fps = opts.fps;
    let n = rig.joint_nodes.len();
    let frames = frame_count(imp, name, n, (start, end), fps)?;
    let sampler = PoseSampler::new(rig, &tracks.tracks);
    let sampled = sampler.sample(imp, skeleton, name, start, fps, frames)?;
    let clip = sampled.into_clip(imp, name, n, fps)?;
    Ok(Some(GltfClip {
        animation: index,
        name: name.to_string(),
        clip,
        start_secs: start,
        duration_secs: end - start,
    }))
}

/// The tracks of one animation by rig slot, and the span of all its key times.
struct AnimationTracks {
    tracks: Vec<NodeTracks>,
    time_range: Option<(f32, f32)>,
}

impl AnimationTracks {
    fn widen(&mut self, lo: f32, hi: f32) {
        self.time_range = Some(
            self.time_range
                .map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))),
        );
    }
}

/// Reads the translation and rotation tracks of animation `index` that move the rig (only their
/// key times where it is not `selected`), counting them in `info`.
fn read_tracks(
    imp: &mut Importer<'_>,
    rig: &Rig<'_>,
    index: usize,
    name: &str,
    info: &mut AnimationInfo,
    selected: bool,
) -> Result<AnimationTracks, GltfError> {
    let c = imp.c;
    let anim = &c.root.animations[index];
    let slot_of = rig.slots_by_node();
    let slots = rig.ancestors.len() + rig.joint_nodes.len();
    let mut out = AnimationTracks {
        tracks: (0..slots).map(|_| NodeTracks::default()).collect(),
        time_range: None,
    };
    let mut seen: HashSet<(usize, u8)> = HashSet::new();
    for (ch_index, ch) in anim.channels.iter().enumerate() {
        let node = ch.target.node.value();
        let Checked::Valid(property) = ch.target.path else {
            imp.warn(format!(
                "animation `{name}`: channel {ch_index} has an unknown target path and is ignored"
            ));
            continue;
        };
        let slot = slot_of.get(&node).copied();
        if property == Property::MorphTargetWeights || slot.is_none() || !selected {
            // Not sampled: only its key times count, for the duration shown in the summary.
            if let Some((lo, hi)) = key_time_span(imp, anim, ch) {
                out.widen(lo, hi);
            }
            if slot.is_some() && property != Property::MorphTargetWeights {
                info.skeleton_channels += 1;
            }
            continue;
        }
        let slot = slot.unwrap_or(0);
        info.skeleton_channels += 1;
        let track = read_track(imp, anim, name, ch_index, property)?;
        out.widen(track.first_time(), track.last_time());
        if !seen.insert((slot, property as u8)) {
            imp.warn(format!("animation `{name}`: node {node} has two {property:?} channels; the last one is used"));
        }
        match property {
            Property::Translation => out.tracks[slot].translation = Some(track),
            Property::Rotation => out.tracks[slot].rotation = Some(track),
            Property::Scale => warn_if_scale_animated(imp, name, node, &track, rig.rest_trs(slot)),
            Property::MorphTargetWeights => {}
        }
    }
    Ok(out)
}

/// The first and last key time of a channel's sampler, if they can be read.
fn key_time_span(
    imp: &Importer<'_>,
    anim: &gltf_json::Animation,
    ch: &gltf_json::animation::Channel,
) -> Option<(f32, f32)> {
    let sampler = anim.samplers.get(ch.sampler.value())?;
    let input = imp
        .c
        .read_floats(
            imp.file,
            sampler.input.value(),
            &[Type::Scalar],
            true,
            "animation input",
        )
        .ok()?;
    Some((*input.values.first()?, *input.values.last()?))
}

/// Scale tracks are not sampled: warns where one moves `node` noticeably off its `rest` scale.
fn warn_if_scale_animated(
    imp: &mut Importer<'_>,
    name: &str,
    node: usize,
    track: &Track,
    rest: Trs,
) {
    let worst = track
        .values
        .chunks_exact(3)
        .map(|v| {
            (DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])) - rest.scale)
                .abs()
                .max_element()
        })
        .fold(0.0, f64::max);
    if worst > 1e-3 * rest.scale.abs().max_element().max(1.0) {
        imp.warn(format!(
            "animation `{name}`: scale of node {node} is animated (up to {worst:.3} off its rest scale) and is ignored"
        ));
    }
}

/// How many frames `(start, end)` (seconds) takes at `fps` for `joints` joints, within the limits
/// on one animation and what is left of the file's; takes them off what is left.
fn frame_count(
    imp: &mut Importer<'_>,
    name: &str,
    joints: usize,
    (start, end): (f32, f32),
    fps: f32,
) -> Result<usize, GltfError> {
    let n = joints as u64;
    let span = (f64::from(end) - f64::from(start)) * f64::from(fps);
    let joint_frames_allowed = MAX_JOINT_FRAMES.min(imp.joint_frames_left);
    let too_long = |frames: u64| GltfError::AnimationTooLong {
        file: imp.file.to_string(),
        animation: name.to_string(),
        frames,
        fps,
        limit: MAX_FRAMES.min(joint_frames_allowed / n.max(1)),
    };
    if !(span.is_finite() && span >= 0.0 && span < MAX_FRAMES as f64) {
        return Err(too_long(if span.is_finite() {
            span as u64
        } else {
            u64::MAX
        }));
    }
    // The 1e-3 frame of slack keeps a last key that lands on a frame from being lost to rounding.
    let frames = (span + 1e-3).floor() as u64 + 1;
    if frames > MAX_FRAMES || frames.saturating_mul(n) > joint_frames_allowed {
        return Err(too_long(frames));
    }
    imp.joint_frames_left -= frames * n;
    Ok(frames as usize)
}

/// Local transforms of the rig's nodes at a time: their tracks where they have some, else rest.
struct PoseSampler<'a> {
    rig: &'a Rig<'a>,
    tracks: &'a [NodeTracks],
    /// Whether a node above the root moves; if not, `constant_root_parent` is its world.
    ancestors_animated: bool,
    constant_root_parent: DMat4,
}

/// What the frames of an animation hold: root positions, and every joint's rotation and offset.
struct SampledFrames {
    root_pos: Vec<Vec3>,
    rot: Vec<Quat>,
    offsets: Vec<Vec3>,
    /// Whether an offset other than the root's leaves the rest offset.
    animated_offsets: bool,
}

impl<'a> PoseSampler<'a> {
    fn new(rig: &'a Rig<'a>, tracks: &'a [NodeTracks]) -> Self {
        let a = rig.ancestors.len();
        Self {
            rig,
            tracks,
            ancestors_animated: tracks[..a]
                .iter()
                .any(|t| t.translation.is_some() || t.rotation.is_some()),
            constant_root_parent: rig.rest_world_from_root_parent(),
        }
    }

    /// The local matrix of the node in `slot` at `t` seconds (`value` is scratch space).
    fn local_at(&self, slot: usize, t: f32, value: &mut [f64; 4]) -> DMat4 {
        let rest = self.rig.rest_trs(slot);
        let tr = &self.tracks[slot];
        if tr.translation.is_none() && tr.rotation.is_none() {
            return rest.matrix();
        }
        let translation = tr.translation.as_ref().map_or(rest.translation, |track| {
            track.sample(t, value);
            DVec3::new(value[0], value[1], value[2])
        });
        let rotation = tr.rotation.as_ref().map_or(rest.rotation, |track| {
            track.sample(t, value);
            let q = DQuat::from_xyzw(value[0], value[1], value[2], value[3]);
            let len = q.length();
            if len.is_finite() && len > 1e-9 {
                q / len
            } else {
                DQuat::IDENTITY
            }
        });
        DMat4::from_scale_rotation_translation(rest.scale, rotation, translation)
    }

    /// The world transform of the nodes above the root at `t` seconds.
    fn root_parent_at(&self, t: f32, value: &mut [f64; 4]) -> DMat4 {
        if self.ancestors_animated {
            (0..self.rig.ancestors.len())
                .fold(DMat4::IDENTITY, |w, slot| w * self.local_at(slot, t, value))
        } else {
            self.constant_root_parent
        }
    }

    /// Samples `frames` frames from `start` seconds on at `fps`, reading each pose off the
    /// world matrices.
    fn sample(
        &self,
        imp: &Importer<'_>,
        skeleton: &Skeleton,
        name: &str,
        start: f32,
        fps: f32,
        frames: usize,
    ) -> Result<SampledFrames, GltfError> {
        let (a, n) = (self.rig.ancestors.len(), self.rig.joint_nodes.len());
        let parents = self.rig.parents;
        let mut out = SampledFrames {
            root_pos: Vec::with_capacity(frames),
            rot: Vec::with_capacity(frames * n),
            offsets: Vec::with_capacity(frames * n),
            animated_offsets: false,
        };
        let mut locals = vec![DMat4::IDENTITY; n];
        let mut world = Vec::with_capacity(n);
        let mut decomposed = Vec::with_capacity(n);
        let mut offsets = vec![Vec3::ZERO; n];
        let mut rot = vec![Quat::IDENTITY; n];
        let mut value = [0.0f64; 4];
        for f in 0..frames {
            let t = (f64::from(start) + f as f64 / f64::from(fps)) as f32;
            let root_parent = self.root_parent_at(t, &mut value);
            for (j, local) in locals.iter_mut().enumerate() {
                *local = self.local_at(a + j, t, &mut value);
            }
            worlds(&root_parent, parents, &locals, &mut world);
            pose_from_worlds(parents, &world, &mut decomposed, &mut offsets, &mut rot);
            if !offsets.iter().chain(&[offsets[0]]).all(|o| o.is_finite())
                || !rot.iter().all(|q| q.is_finite())
            {
                return Err(GltfError::NonFinite {
                    file: imp.file.to_string(),
                    what: format!("animation `{name}` at {t} s"),
                });
            }
            out.push(skeleton, &mut offsets, &rot);
        }
        Ok(out)
    }
}

impl SampledFrames {
    /// Adds one frame; its root offset becomes its root position, the rest offset in `offsets`.
    fn push(&mut self, skeleton: &Skeleton, offsets: &mut [Vec3], rot: &[Quat]) {
        self.root_pos.push(offsets[0]);
        self.animated_offsets |= skeleton
            .joints()
            .iter()
            .zip(offsets.iter())
            .skip(1)
            .any(|(joint, o)| (*o - joint.offset).abs().max_element() > OFFSET_TOLERANCE_M);
        offsets[0] = skeleton.joint(0).offset;
        self.rot.extend_from_slice(rot);
        self.offsets.extend_from_slice(offsets);
    }

    /// The clip of `n` joints at `fps`, with per-frame offsets only where they move.
    fn into_clip(
        self,
        imp: &Importer<'_>,
        name: &str,
        n: usize,
        fps: f32,
    ) -> Result<Clip, GltfError> {
        let clip_err = |source| GltfError::Clip {
            file: imp.file.to_string(),
            animation: name.to_string(),
            source,
        };
        let mut clip = Clip::new(n, fps, self.root_pos, self.rot).map_err(clip_err)?;
        if self.animated_offsets {
            clip = clip.with_local_offsets(self.offsets).map_err(clip_err)?;
        }
        clip.make_sign_continuous();
        Ok(clip)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(
        times: &[f32],
        values: &[f32],
        components: usize,
        interpolation: Interpolation,
    ) -> Track {
        Track {
            times: times.to_vec(),
            values: values.to_vec(),
            components,
            interpolation,
        }
    }

    #[test]
    fn samplers_follow_the_specification() {
        let mut out = [0.0; 4];
        let lin = track(
            &[0.0, 1.0],
            &[0.0, 0.0, 0.0, 2.0, 4.0, 6.0],
            3,
            Interpolation::Linear,
        );
        lin.sample(0.25, &mut out);
        assert!((out[0] - 0.5).abs() < 1e-9 && (out[2] - 1.5).abs() < 1e-9);
        lin.sample(-1.0, &mut out);
        assert_eq!(out[1], 0.0);
        lin.sample(9.0, &mut out);
        assert_eq!(out[1], 4.0);
        let step = track(
            &[0.0, 1.0],
            &[0.0, 0.0, 0.0, 2.0, 4.0, 6.0],
            3,
            Interpolation::Step,
        );
        step.sample(0.99, &mut out);
        assert_eq!(out[0], 0.0);
        step.sample(1.0, &mut out);
        assert_eq!(out[0], 2.0);
        // Cubic, one component: v0 = 0, b0 = 1 (slope 1/s), v1 = 1, a1 = 1, over dt = 2 s.
        // The Hermite curve with these tangents is p(s) = 2s³ − 3s² + 2s... checked at s = 0.5.
        let cubic = track(
            &[0.0, 2.0],
            &[0.0, 0.0, 1.0, 1.0, 1.0, 0.0],
            1,
            Interpolation::CubicSpline,
        );
        cubic.sample(1.0, &mut out);
        let s: f64 = 0.5;
        let expected = (-2.0 * s.powi(3) + 3.0 * s * s)
            + 2.0 * (s.powi(3) - 2.0 * s * s + s)
            + 2.0 * (s.powi(3) - s * s);
        assert!((out[0] - expected).abs() < 1e-9, "{} vs {expected}", out[0]);
        cubic.sample(2.0, &mut out);
        assert!((out[0] - 1.0).abs() < 1e-9);
        let q0 = Quat::IDENTITY;
        let q1 = Quat::from_rotation_y(1.0);
        let rot = track(
            &[0.0, 1.0],
            &[q0.x, q0.y, q0.z, q0.w, q1.x, q1.y, q1.z, q1.w],
            4,
            Interpolation::Linear,
        );
        rot.sample(0.5, &mut out);
        let mid = Quat::from_xyzw(out[0] as f32, out[1] as f32, out[2] as f32, out[3] as f32);
        assert!(mid.angle_between(Quat::from_rotation_y(0.5)) < 1e-5);
    }
}
