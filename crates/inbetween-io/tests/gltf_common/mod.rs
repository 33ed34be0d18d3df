//! Test data shared by the glTF tests, all generated here: a skeleton and clip, a hand-written
//! Z-up centimetre rig, and helpers to rebuild GLBs around edited JSON.

#![allow(dead_code)]

#[path = "../support/data_dir.rs"]
mod data_dir;

use std::path::PathBuf;

use base64::Engine as _;
use glam::{DMat4, DQuat, DVec3, EulerRot, Quat, Vec3};
use inbetween_core::kinematics::fk_clip;
use inbetween_core::{Clip, Joint, Skeleton};
use inbetween_io::gltf::{GltfExportOptions, write_glb};
use serde_json::{Value, json};

/// A 12-joint figure with rest rotations that are not identity (like a glTF rig's).
pub fn generated_skeleton() -> Skeleton {
    let j = |name: &str, parent: Option<usize>, offset: [f32; 3]| Joint {
        name: name.into(),
        parent,
        offset: Vec3::from_array(offset),
        end_site: None,
    };
    let joints = vec![
        j("pelvis", None, [0.0, 0.95, 0.0]),
        j("spine", Some(0), [0.0, 0.12, 0.01]),
        j("chest", Some(1), [0.0, 0.25, -0.01]),
        j("head", Some(2), [0.0, 0.3, 0.02]),
        j("arm.L", Some(2), [0.17, 0.2, 0.0]),
        j("forearm.L", Some(4), [0.0, 0.28, 0.0]),
        j("arm.R", Some(2), [-0.17, 0.2, 0.0]),
        j("forearm.R", Some(6), [0.0, 0.28, 0.0]),
        j("thigh.L", Some(0), [0.1, -0.05, 0.0]),
        j("shin.L", Some(8), [0.0, 0.43, 0.0]),
        j("thigh.R", Some(0), [-0.1, -0.05, 0.0]),
        j("shin.R", Some(10), [0.0, 0.43, 0.0]),
    ];
    let rest = (0..joints.len())
        .map(|i| match i {
            4 => Quat::from_rotation_z(-1.5),
            6 => Quat::from_rotation_z(1.5),
            8 | 10 => Quat::from_rotation_x(std::f32::consts::PI),
            _ => Quat::from_euler(EulerRot::YXZ, 0.01 * i as f32, 0.0, 0.0),
        })
        .collect();
    Skeleton::with_rest_pose(joints, rest).unwrap()
}

/// Two seconds at 30 fps of smooth made-up motion: walking root, swinging limbs.
pub fn generated_clip(skeleton: &Skeleton, animated_offsets: bool) -> Clip {
    let n = skeleton.len();
    let frames = 61;
    let mut root = Vec::new();
    let mut rot = Vec::new();
    let mut offsets = Vec::new();
    for t in 0..frames {
        let s = t as f32 / 30.0;
        root.push(Vec3::new(
            0.1 * (s * 2.0).sin(),
            0.95 + 0.03 * (s * 6.0).sin(),
            0.8 * s,
        ));
        for j in 0..n {
            let phase = j as f32 * 0.7;
            let wiggle = Quat::from_euler(
                EulerRot::ZXY,
                0.4 * (s * 3.0 + phase).sin(),
                0.3 * (s * 2.0 + phase).cos(),
                0.2 * s,
            );
            rot.push(skeleton.rest_rot_local()[j] * wiggle);
            let mut o = skeleton.joint(j).offset;
            if animated_offsets && j == 3 {
                o.y += 0.05 * (s * 4.0).sin();
            }
            offsets.push(o);
        }
    }
    let clip = Clip::new(n, 30.0, root, rot).unwrap();
    if animated_offsets {
        clip.with_local_offsets(offsets).unwrap()
    } else {
        clip
    }
}

/// Builds the binary part of a hand-written glTF.
#[derive(Default)]
pub struct Bin {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    pub fn floats(&mut self, data: &[f32], ty: &str) -> usize {
        let offset = self.bytes.len();
        self.bytes.extend(data.iter().flat_map(|v| v.to_le_bytes()));
        self.views
            .push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4 }));
        let components = match ty {
            "SCALAR" => 1,
            "VEC3" => 3,
            "VEC4" => 4,
            _ => 16,
        };
        let mut acc = json!({ "bufferView": self.views.len() - 1, "componentType": 5126,
                              "count": data.len() / components, "type": ty });
        if components <= 4 {
            let column = |c: usize| data.iter().skip(c).step_by(components).copied();
            let min: Vec<f32> = (0..components)
                .map(|c| column(c).fold(f32::INFINITY, f32::min))
                .collect();
            let max: Vec<f32> = (0..components)
                .map(|c| column(c).fold(f32::NEG_INFINITY, f32::max))
                .collect();
            acc["min"] = json!(min);
            acc["max"] = json!(max);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    /// Unsigned bytes as a VEC4 accessor (skin joint indices).
    pub fn joints(&mut self, data: &[u8]) -> usize {
        let offset = self.bytes.len();
        self.bytes.extend_from_slice(data);
        self.views
            .push(json!({ "buffer": 0, "byteOffset": offset, "byteLength": data.len() }));
        self.accessors.push(
            json!({ "bufferView": self.views.len() - 1, "componentType": 5121,
                                    "count": data.len() / 4, "type": "VEC4" }),
        );
        self.accessors.len() - 1
    }

    pub fn into_doc(self, mut doc: Value, uri: Option<&str>) -> Value {
        let mut buffer = json!({ "byteLength": self.bytes.len() });
        buffer["uri"] = match uri {
            Some(u) => json!(u),
            None => json!(format!(
                "data:application/octet-stream;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(&self.bytes)
            )),
        };
        doc["buffers"] = json!([buffer]);
        doc["bufferViews"] = Value::Array(self.views);
        doc["accessors"] = Value::Array(self.accessors);
        doc
    }
}

/// A Z-up centimetre rig: `Armature` (rotation −90° about X, scale 0.01) above the skin, an
/// unskinned `twist` node between two joints, inverse bind matrices that agree with the nodes,
/// and one animation with LINEAR, STEP and CUBICSPLINE channels. Returns the document (buffer
/// as a `data:` URI) and the buffer's bytes.
pub fn centimetre_rig() -> (Value, Vec<u8>) {
    centimetre_rig_bound_with_leg(DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0))
}

/// Bind worlds of the skin joints [hips, chest, leg, head] of [`centimetre_rig_bound_with_leg`],
/// from the node rules.
pub fn centimetre_rig_bind_worlds(leg_bind: DQuat) -> [DMat4; 4] {
    let trs = |t: [f64; 3], r: DQuat, s: f64| {
        DMat4::from_scale_rotation_translation(DVec3::splat(s), r, DVec3::from_array(t))
    };
    let armature = trs(
        [0.0; 3],
        DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
        0.01,
    );
    let hips = armature * trs([0.0, 0.0, 90.0], DQuat::IDENTITY, 1.0);
    let twist = hips
        * trs(
            [0.0; 3],
            DQuat::from_rotation_z(std::f64::consts::FRAC_PI_4),
            1.0,
        );
    let chest = twist * trs([0.0, 0.0, 30.0], DQuat::IDENTITY, 1.0);
    let leg = hips * trs([10.0, 0.0, -5.0], leg_bind, 1.0);
    let head = chest * trs([0.0, 0.0, 30.0], DQuat::IDENTITY, 1.0);
    [hips, chest, leg, head]
}

/// [`centimetre_rig`] whose mesh was bound with the `leg` joint rotated by `leg_bind` (the node
/// itself rests at 180° about X).
pub fn centimetre_rig_bound_with_leg(leg_bind: DQuat) -> (Value, Vec<u8>) {
    let mut bin = Bin::default();
    let mut ibm = Vec::new();
    for world in centimetre_rig_bind_worlds(leg_bind) {
        let mut m = world.inverse();
        m.x_axis.w = 0.0;
        m.y_axis.w = 0.0;
        m.z_axis.w = 0.0;
        m.w_axis.w = 1.0;
        ibm.extend(m.to_cols_array().iter().map(|&v| v as f32));
    }
    let ibm = bin.floats(&ibm, "MAT4");
    let times = bin.floats(&[0.0, 0.5, 1.0], "SCALAR");
    let root_move = bin.floats(&[0.0, 0.0, 90.0, 0.0, 40.0, 92.0, 10.0, 80.0, 90.0], "VEC3");
    let q = |q: Quat| [q.x, q.y, q.z, q.w];
    let hip_rot: Vec<f32> = [0.0, 0.4, -0.3]
        .iter()
        .flat_map(|&a| q(Quat::from_rotation_z(a)))
        .collect();
    let hip_rot = bin.floats(&hip_rot, "VEC4");
    let step_rot: Vec<f32> = [0.0, 0.8, 0.2]
        .iter()
        .flat_map(|&a| q(Quat::from_rotation_x(a)))
        .collect();
    let step_rot = bin.floats(&step_rot, "VEC4");
    // Cubic: (in-tangent, value, out-tangent) per key.
    let mut cubic = Vec::new();
    for (a, slope) in [(0.0f32, 0.5f32), (0.6, -1.0), (0.1, 0.3)] {
        let v = q(Quat::from_rotation_y(a));
        let d = q(Quat::from_xyzw(0.0, slope, 0.0, 0.0));
        cubic.extend_from_slice(&d);
        cubic.extend_from_slice(&v);
        cubic.extend_from_slice(&d);
    }
    let cubic_rot = bin.floats(&cubic, "VEC4");
    let head_bob = bin.floats(&[0.0, 30.0, 0.0, 0.0, 33.0, 0.0, 0.0, 30.0, 0.0], "VEC3");
    // A triangle for the mesh, so that the document is a real skinned character.
    let positions = bin.floats(&[0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 10.0, 0.0], "VEC3");
    let weights = bin.floats(
        &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        "VEC4",
    );
    let joints = bin.joints(&[0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0]);
    let doc = json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [
            { "name": "Armature", "rotation": [-std::f32::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f32::consts::FRAC_1_SQRT_2],
              "scale": [0.01, 0.01, 0.01], "children": [1, 6] },
            { "name": "hips", "translation": [0.0, 0.0, 90.0], "children": [2, 4] },
            { "name": "twist", "rotation": [0.0, 0.0, 0.3826834, 0.9238795], "children": [3] },
            { "name": "chest", "translation": [0.0, 0.0, 30.0], "children": [5] },
            { "name": "leg", "translation": [10.0, 0.0, -5.0], "rotation": [1.0, 0.0, 0.0, 0.0] },
            { "name": "head", "translation": [0.0, 0.0, 30.0] },
            { "name": "body", "mesh": 0, "skin": 0 }
        ],
        "meshes": [{ "primitives": [{ "attributes": { "POSITION": positions, "JOINTS_0": joints, "WEIGHTS_0": weights } }] }],
        "skins": [{ "joints": [1, 3, 4, 5], "inverseBindMatrices": ibm }],
        "animations": [{
            "name": "mixed",
            "samplers": [
                { "input": times, "output": root_move },
                { "input": times, "output": hip_rot },
                { "input": times, "output": step_rot, "interpolation": "STEP" },
                { "input": times, "output": cubic_rot, "interpolation": "CUBICSPLINE" },
                { "input": times, "output": head_bob }
            ],
            "channels": [
                { "sampler": 0, "target": { "node": 1, "path": "translation" } },
                { "sampler": 1, "target": { "node": 1, "path": "rotation" } },
                { "sampler": 2, "target": { "node": 4, "path": "rotation" } },
                { "sampler": 3, "target": { "node": 3, "path": "rotation" } },
                { "sampler": 4, "target": { "node": 5, "path": "translation" } }
            ]
        }]
    });
    let bytes = bin.bytes.clone();
    (bin.into_doc(doc, None), bytes)
}

pub fn glb_json(bytes: &[u8]) -> Value {
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&bytes[20..20 + len]).unwrap()
}

/// Rebuilds a GLB around edited JSON, keeping the BIN chunk.
pub fn with_json(glb: &[u8], edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut json = glb_json(glb);
    edit(&mut json);
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let rest = &glb[20 + json_len..];
    let mut text = serde_json::to_vec(&json).unwrap();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(
        &u32::try_from(20 + text.len() + rest.len())
            .unwrap()
            .to_le_bytes(),
    );
    out.extend_from_slice(&u32::try_from(text.len()).unwrap().to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(rest);
    out
}

pub fn small_glb() -> Vec<u8> {
    let skeleton = generated_skeleton();
    let clip = generated_clip(&skeleton, true).window(0, 4).unwrap();
    write_glb(
        &skeleton,
        &clip,
        "small",
        None,
        &GltfExportOptions::default(),
    )
    .unwrap()
}

/// Largest distance between the joints of two clips, matching joints by name, metres.
pub fn max_position_error(a_skel: &Skeleton, a: &Clip, b_skel: &Skeleton, b: &Clip) -> f32 {
    assert_eq!(a.frames(), b.frames(), "frame counts differ");
    let (pa, pb) = (fk_clip(a_skel, a), fk_clip(b_skel, b));
    // Match joints by name: the importer may order them differently.
    let mut worst = 0.0f32;
    for (i, joint) in a_skel.joints().iter().enumerate() {
        let k = b_skel
            .find(&joint.name)
            .unwrap_or_else(|| panic!("joint {} lost", joint.name));
        for t in 0..a.frames() {
            worst = worst.max((pa.frame_pos(t)[i] - pb.frame_pos(t)[k]).length());
        }
    }
    worst
}

/// A fresh, empty folder for one test.
pub fn temp_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("inbetween-gltf-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A file of the shared sample data (`$INBETWEEN_DATA`, default `../shared/data`), or `None`
/// with the reason printed.
pub fn data_file(name: &str) -> Option<PathBuf> {
    let root = match data_dir::existing_data_dir() {
        Ok(dir) => dir,
        Err(why) => {
            println!("{why}");
            return None;
        }
    };
    let path = root.join("gltf").join(name);
    if path.is_file() {
        Some(path)
    } else {
        println!(
            "skipped: {} not found (set INBETWEEN_DATA to the shared data folder)",
            path.display()
        );
        None
    }
}

/// A source clip turned a little at every joint and moved, as an editor would change it.
pub fn edited(skeleton: &Skeleton, clip: &Clip) -> Clip {
    let n = skeleton.len();
    let mut rot = clip.rotations().to_vec();
    for (i, q) in rot.iter_mut().enumerate() {
        let angle = 0.15 * ((i / n) as f32 * 0.3).sin();
        *q *= glam::Quat::from_rotation_z(angle);
    }
    let root = clip
        .root_positions()
        .iter()
        .map(|p| *p + Vec3::new(0.3, 0.0, 0.1))
        .collect();
    let out = Clip::new(n, clip.fps(), root, rot).unwrap();
    let offsets: Option<Vec<Vec3>> = clip.has_local_offsets().then(|| {
        (0..clip.frames())
            .flat_map(|t| clip.frame_offsets(t).unwrap().to_vec())
            .collect()
    });
    match offsets {
        Some(o) => out.with_local_offsets(o).unwrap(),
        None => out,
    }
}
