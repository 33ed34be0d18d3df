//! glTF round trips and hostile input, on data the tests make themselves.
//!
//! A generated skeleton and clip go out through `write_glb` and back through `parse_gltf`; small
//! hand-written glTF documents check ancestor folding, scale baking, the three samplers, external
//! buffers and writing back into a source file; broken files must give errors, never panics.

mod gltf_common;

use glam::{DMat4, DQuat, DVec3, Quat, Vec3};
use gltf_common::{
    centimetre_rig, centimetre_rig_bind_worlds, centimetre_rig_bound_with_leg, generated_clip,
    generated_skeleton, glb_json, max_position_error, small_glb, temp_dir, with_json,
};
use inbetween_core::kinematics::fk_clip;
use inbetween_core::{Clip, Joint, Skeleton};
use inbetween_io::gltf::{
    GltfError, GltfExportOptions, GltfFile, GltfImportOptions, load_gltf, parse_gltf, save_glb,
    skin_positions, skinning_matrices, write_glb,
};
use serde_json::json;

const TOLERANCE_M: f32 = 1e-4;

#[test]
fn generated_clip_survives_a_glb_round_trip() {
    let skeleton = generated_skeleton();
    for animated_offsets in [false, true] {
        let clip = generated_clip(&skeleton, animated_offsets);
        let bytes = write_glb(
            &skeleton,
            &clip,
            "walk",
            None,
            &GltfExportOptions::default(),
        )
        .unwrap();
        let file = parse_gltf(&bytes, "walk.glb", None, &GltfImportOptions::default()).unwrap();
        assert!(file.info.warnings.is_empty(), "{:?}", file.info.warnings);
        assert_eq!(file.skeleton.len(), skeleton.len());
        assert_eq!(file.animation_names, ["walk"]);
        let back = &file.clips[0].clip;
        assert_eq!(back.has_local_offsets(), animated_offsets);
        let err = max_position_error(&skeleton, &clip, &file.skeleton, back);
        println!(
            "round trip (animated offsets: {animated_offsets}): max joint position error {err:.2e} m"
        );
        assert!(err <= TOLERANCE_M, "error {err} m");
        for (a, b) in skeleton.joints().iter().zip(file.skeleton.joints()) {
            assert_eq!(a.name, b.name);
            assert!(
                (a.offset - b.offset).length() < 1e-6,
                "{} offset {:?} vs {:?}",
                a.name,
                a.offset,
                b.offset
            );
        }
    }
}

#[test]
fn save_glb_writes_atomically() {
    let skeleton = generated_skeleton();
    let clip = generated_clip(&skeleton, false);
    let dir = temp_dir("save");
    let path = dir.join("out.glb");
    save_glb(
        &path,
        &skeleton,
        &clip,
        "walk",
        None,
        &GltfExportOptions::default(),
    )
    .unwrap();
    let file = load_gltf(&path, &GltfImportOptions::default()).unwrap();
    assert_eq!(file.clips[0].clip.frames(), clip.frames());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.file_name())
        .collect();
    assert_eq!(leftovers, [std::ffi::OsString::from("out.glb")]);
    assert!(matches!(
        save_glb(
            dir.join("missing/dir/out.glb"),
            &skeleton,
            &clip,
            "walk",
            None,
            &GltfExportOptions::default()
        ),
        Err(GltfError::Io { .. })
    ));
}

/// What a viewer shows: world positions of `nodes` at time `t`, straight from the glTF rules
/// (`world = parent × T × R × S`), with the samplers written out independently of the importer.
fn reference_positions(t: f32, nodes: &[usize]) -> Vec<Vec3> {
    let world = reference_worlds(t);
    nodes
        .iter()
        .map(|&n| world[n].w_axis.truncate().as_vec3())
        .collect()
}

/// World matrices of the rig's nodes 0..6 at time `t`.
fn reference_worlds(t: f32) -> [DMat4; 6] {
    let lerp3 =
        |a: [f64; 3], b: [f64; 3], s: f64| DVec3::from_array(a).lerp(DVec3::from_array(b), s);
    let (k, s) = if t < 0.5 {
        (0, f64::from(t) / 0.5)
    } else {
        (1, (f64::from(t) - 0.5) / 0.5)
    };
    let s = s.min(1.0);
    let root_keys = [[0.0, 0.0, 90.0], [0.0, 40.0, 92.0], [10.0, 80.0, 90.0]];
    let hip_keys = [0.0, 0.4, -0.3];
    let step_keys = [0.0, 0.8, 0.2];
    let cubic_keys = [(0.0f64, 0.5f64), (0.6, -1.0), (0.1, 0.3)];
    let head_keys = [[0.0, 30.0, 0.0], [0.0, 33.0, 0.0], [0.0, 30.0, 0.0]];
    let (k1, s1) = if t >= 1.0 { (1, 1.0) } else { (k, s) };
    let hips_t = lerp3(root_keys[k1], root_keys[k1 + 1], s1);
    let hips_r =
        DQuat::from_rotation_z(hip_keys[k1]).slerp(DQuat::from_rotation_z(hip_keys[k1 + 1]), s1);
    let step_index = if t >= 1.0 {
        2
    } else if t >= 0.5 {
        1
    } else {
        0
    };
    // The STEP channel replaces the leg's rest rotation (180° about X) outright.
    let leg_r = DQuat::from_rotation_x(step_keys[step_index]);
    // Hermite on the quaternion components, dt = 0.5 s, then normalised.
    let dt = 0.5;
    let comp = |key: usize| {
        let (a, slope) = cubic_keys[key];
        let v = DQuat::from_rotation_y(a);
        (v, DQuat::from_xyzw(0.0, slope, 0.0, 0.0))
    };
    let (v0, b0) = comp(k1);
    let (v1, a1) = comp(k1 + 1);
    let (s2, s3) = (s1 * s1, s1 * s1 * s1);
    let chest_r = (v0 * (2.0 * s3 - 3.0 * s2 + 1.0)
        + b0 * (dt * (s3 - 2.0 * s2 + s1))
        + v1 * (-2.0 * s3 + 3.0 * s2)
        + a1 * (dt * (s3 - s2)))
        .normalize();
    let head_t = lerp3(head_keys[k1], head_keys[k1 + 1], s1);

    let trs =
        |t: DVec3, r: DQuat, s: f64| DMat4::from_scale_rotation_translation(DVec3::splat(s), r, t);
    let armature = trs(
        DVec3::ZERO,
        DQuat::from_rotation_x(-std::f64::consts::FRAC_PI_2),
        0.01,
    );
    let hips = armature * trs(hips_t, hips_r, 1.0);
    let twist = hips
        * trs(
            DVec3::ZERO,
            DQuat::from_rotation_z(std::f64::consts::FRAC_PI_4),
            1.0,
        );
    let chest = twist * trs(DVec3::new(0.0, 0.0, 30.0), chest_r, 1.0);
    let leg = hips * trs(DVec3::new(10.0, 0.0, -5.0), leg_r, 1.0);
    let head = chest * trs(head_t, DQuat::IDENTITY, 1.0);
    [DMat4::IDENTITY, hips, twist, chest, leg, head]
}

#[test]
fn skinned_vertices_follow_the_gltf_skinning_rule_at_every_frame() {
    // Bind pose equal to the node rest pose, and one where the leg was bound straight.
    for leg_bind in [DQuat::from_xyzw(1.0, 0.0, 0.0, 0.0), DQuat::IDENTITY] {
        let (doc, _) = centimetre_rig_bound_with_leg(leg_bind);
        let bytes = serde_json::to_vec(&doc).unwrap();
        let file = parse_gltf(&bytes, "rig.gltf", None, &GltfImportOptions::default()).unwrap();
        assert_eq!(file.mesh.primitives.len(), 1);
        let primitive = &file.mesh.primitives[0];
        assert_eq!(primitive.indices, [0, 1, 2]);
        let skeleton = &file.skeleton;
        let (rest_pos, rest_rot) = inbetween_core::kinematics::rest_globals(skeleton);
        let clip = &file.clips[0].clip;
        let motion = fk_clip(skeleton, clip);
        // The spec: Σ w · world(joint) · IBM · v, here one joint per vertex (hips, chest, leg).
        let bind = centimetre_rig_bind_worlds(leg_bind);
        let mesh_vertices = [
            DVec3::ZERO,
            DVec3::new(10.0, 0.0, 0.0),
            DVec3::new(0.0, 10.0, 0.0),
        ];
        let (joint_nodes, bind_slots) = ([1, 3, 4], [0, 1, 2]);
        for f in 0..clip.frames() {
            let m = skinning_matrices(
                &rest_pos,
                &rest_rot,
                motion.frame_pos(f),
                motion.frame_rot(f),
            );
            let ours = skin_positions(primitive, &m);
            let world = reference_worlds(f as f32 / 30.0);
            for v in 0..3 {
                let expected = (world[joint_nodes[v]] * bind[bind_slots[v]].inverse())
                    .transform_point3(mesh_vertices[v])
                    .as_vec3();
                assert!(
                    ours[v].distance(expected) < 1e-4,
                    "bind {leg_bind:?} frame {f} vertex {v}: {} vs {expected}",
                    ours[v]
                );
            }
        }
        // No normals in the file: made from the face, unit length.
        assert!(
            primitive
                .normals
                .iter()
                .all(|n| (n.length() - 1.0).abs() < 1e-5)
        );
    }
}

#[test]
fn ancestors_scale_and_all_samplers_are_folded_into_world_metres() {
    let (doc, _) = centimetre_rig();
    let bytes = serde_json::to_vec(&doc).unwrap();
    let opts = GltfImportOptions {
        fps: 20.0,
        ..GltfImportOptions::default()
    };
    let file = parse_gltf(&bytes, "rig.gltf", None, &opts).unwrap();
    let names: Vec<&str> = file
        .skeleton
        .joints()
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(
        names,
        ["hips", "twist", "chest", "leg", "head"],
        "skin order kept, connecting node added"
    );
    assert_eq!(file.joint_nodes(), [1, 2, 3, 4, 5]);
    let clip = &file.clips[0].clip;
    assert_eq!(clip.frames(), 21);
    assert!(
        clip.has_local_offsets(),
        "the head bob is an animated offset"
    );
    let motion = fk_clip(&file.skeleton, clip);
    let mut worst = 0.0f32;
    for f in 0..clip.frames() {
        let t = f as f32 / 20.0;
        let expected = reference_positions(t, file.joint_nodes());
        for (a, b) in motion.frame_pos(f).iter().zip(&expected) {
            worst = worst.max((*a - *b).length());
        }
    }
    println!("centimetre rig: max error against the reference evaluation {worst:.2e} m");
    assert!(worst < 1e-5, "worst {worst} m");
    // Z-up armature turned to Y-up: the chest is above the hips, 0.3 m up.
    let rest = inbetween_core::kinematics::rest_positions(&file.skeleton);
    assert!(
        (rest[2] - rest[0] - Vec3::new(0.0, 0.3, 0.0)).length() < 1e-5,
        "{:?}",
        rest[2] - rest[0]
    );
    assert!((file.skeleton.joint(0).offset - Vec3::new(0.0, 0.9, 0.0)).length() < 1e-5);
}

#[test]
fn a_bind_pose_other_than_the_node_rest_pose_becomes_the_rest_pose() {
    // Bound with the leg straight (identity) while the node rests turned 180° about X.
    let (doc, _) = centimetre_rig_bound_with_leg(DQuat::IDENTITY);
    let bytes = serde_json::to_vec(&doc).unwrap();
    let file = parse_gltf(&bytes, "bound.gltf", None, &GltfImportOptions::default()).unwrap();
    assert!(
        file.info.warnings.iter().any(|w| w.contains("bind pose")),
        "{:?}",
        file.info.warnings
    );
    let leg = file.skeleton.find("leg").unwrap();
    let rest = file.skeleton.rest_rot_local()[leg];
    assert!(
        rest.angle_between(Quat::IDENTITY) < 1e-5,
        "leg rests at {rest:?}"
    );
    // The animation still shows what the nodes say.
    let clip = &file.clips[0].clip;
    let motion = fk_clip(&file.skeleton, clip);
    for f in 0..clip.frames() {
        let expected = reference_positions(f as f32 / 30.0, file.joint_nodes());
        for (a, b) in motion.frame_pos(f).iter().zip(&expected) {
            assert!((*a - *b).length() < 1e-5, "frame {f}: {a:?} vs {b:?}");
        }
    }
    // Agreeing matrices change nothing and say nothing.
    let (doc, _) = centimetre_rig();
    let file = parse_gltf(
        &serde_json::to_vec(&doc).unwrap(),
        "rig.gltf",
        None,
        &GltfImportOptions::default(),
    )
    .unwrap();
    assert!(file.info.warnings.is_empty(), "{:?}", file.info.warnings);
    let off = GltfImportOptions {
        prefer_inverse_bind_matrices: false,
        ..GltfImportOptions::default()
    };
    let (doc, _) = centimetre_rig_bound_with_leg(DQuat::IDENTITY);
    let file = parse_gltf(&serde_json::to_vec(&doc).unwrap(), "b.gltf", None, &off).unwrap();
    assert!(file.info.warnings.is_empty(), "{:?}", file.info.warnings);
}

#[test]
fn external_buffers_load_and_export_onto_the_source_gives_the_motion_back() {
    let (doc, bytes) = centimetre_rig();
    let dir = temp_dir("external");
    let mut doc = doc;
    doc["buffers"][0]["uri"] = json!("rig%20data.bin");
    std::fs::write(dir.join("rig data.bin"), &bytes).unwrap();
    std::fs::write(dir.join("rig.gltf"), serde_json::to_vec(&doc).unwrap()).unwrap();
    let source = load_gltf(dir.join("rig.gltf"), &GltfImportOptions::default()).unwrap();
    // Without the folder the external buffer cannot be found.
    let err = parse_gltf(
        &serde_json::to_vec(&doc).unwrap(),
        "rig.gltf",
        None,
        &GltfImportOptions::default(),
    );
    assert!(
        matches!(err, Err(GltfError::MissingBuffer { buffer: 0, .. })),
        "{err:?}"
    );

    let skeleton = &source.skeleton;
    let clip = edited_clip(&source);
    let out = write_glb(
        skeleton,
        &clip,
        "edited",
        Some(&source),
        &GltfExportOptions::default(),
    )
    .unwrap();
    let back = parse_gltf(&out, "edited.glb", None, &GltfImportOptions::default()).unwrap();
    assert_eq!(back.animation_names, ["mixed", "edited"]);
    assert_eq!(back.joint_nodes(), source.joint_nodes());
    let new = back.clip("edited").unwrap();
    let err = max_position_error(skeleton, &clip, &back.skeleton, &new.clip);
    println!("export onto a Z-up centimetre source and back: max error {err:.2e} m");
    assert!(err <= TOLERANCE_M, "error {err}");
    // The original animation is untouched.
    let old = max_position_error(
        skeleton,
        &source.clips[0].clip,
        &back.skeleton,
        &back.clips[0].clip,
    );
    assert!(old < 1e-6, "{old}");
    // The node tree above the skin, the mesh and the skin are still there.
    let json = glb_json(&out);
    assert_eq!(json["nodes"][0]["name"], "Armature");
    assert_eq!(json["meshes"].as_array().unwrap().len(), 1);
    assert_eq!(json["skins"].as_array().unwrap().len(), 1);
    assert_eq!(json["buffers"].as_array().unwrap().len(), 1);
    assert!(json["buffers"][0].get("uri").is_none());

    let replaced = write_glb(
        skeleton,
        &clip,
        "mixed",
        Some(&source),
        &GltfExportOptions {
            replace_same_name: true,
            ..GltfExportOptions::default()
        },
    )
    .unwrap();
    let back = parse_gltf(&replaced, "r.glb", None, &GltfImportOptions::default()).unwrap();
    assert_eq!(back.animation_names, ["mixed"]);
    let alone = GltfExportOptions {
        keep_source_animations: false,
        ..GltfExportOptions::default()
    };
    let back = parse_gltf(
        &write_glb(skeleton, &clip, "only", Some(&source), &alone).unwrap(),
        "o.glb",
        None,
        &GltfImportOptions::default(),
    )
    .unwrap();
    assert_eq!(back.animation_names, ["only"]);
}

#[test]
fn joints_given_as_matrices_are_written_back_as_trs() {
    let (mut doc, _) = centimetre_rig();
    doc["nodes"][3]
        .as_object_mut()
        .unwrap()
        .remove("translation");
    doc["nodes"][3]["matrix"] = json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 30, 1]);
    let bytes = serde_json::to_vec(&doc).unwrap();
    let source = parse_gltf(&bytes, "m.gltf", None, &GltfImportOptions::default()).unwrap();
    let clip = edited_clip(&source);
    let out = write_glb(
        &source.skeleton,
        &clip,
        "e",
        Some(&source),
        &GltfExportOptions::default(),
    )
    .unwrap();
    let json = glb_json(&out);
    assert!(json["nodes"][3].get("matrix").is_none());
    assert_eq!(json["nodes"][3]["translation"], json!([0.0, 0.0, 30.0]));
    let back = parse_gltf(&out, "e.glb", None, &GltfImportOptions::default()).unwrap();
    let err = max_position_error(
        &source.skeleton,
        &clip,
        &back.skeleton,
        &back.clip("e").unwrap().clip,
    );
    assert!(err <= TOLERANCE_M, "{err}");
}

/// The source's first clip, changed the way an editor would: every rotation turned a little,
/// the root moved, one offset animated.
fn edited_clip(source: &GltfFile) -> Clip {
    let skeleton = &source.skeleton;
    let base = &source.clips[0].clip;
    let n = skeleton.len();
    let mut root = Vec::new();
    let mut rot = Vec::new();
    let mut offsets = Vec::new();
    for t in 0..base.frames() {
        let s = t as f32 * 0.1;
        root.push(base.root_positions()[t] + Vec3::new(0.2 * s, 0.0, -0.1));
        for j in 0..n {
            rot.push(base.frame_rotations(t)[j] * Quat::from_rotation_x(0.2 * s.sin()));
            let mut o = base
                .frame_offsets(t)
                .map_or(skeleton.joint(j).offset, |o| o[j]);
            if j == 3 {
                o.x += 0.02 * s;
            }
            offsets.push(o);
        }
    }
    Clip::new(n, base.fps(), root, rot)
        .unwrap()
        .with_local_offsets(offsets)
        .unwrap()
}

fn import(bytes: &[u8]) -> Result<GltfFile, GltfError> {
    parse_gltf(bytes, "test.glb", None, &GltfImportOptions::default())
}

#[test]
fn broken_documents_give_typed_errors() {
    let glb = small_glb();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        (
            "cycle",
            with_json(&glb, |j| j["nodes"][3]["children"] = json!([0])),
        ),
        (
            "child out of range",
            with_json(&glb, |j| j["nodes"][1]["children"] = json!([99])),
        ),
        (
            "skin joint out of range",
            with_json(&glb, |j| j["skins"][0]["joints"][2] = json!(500)),
        ),
        ("skin index", Vec::new()),
        (
            "empty skin",
            with_json(&glb, |j| j["skins"][0]["joints"] = json!([])),
        ),
        (
            "accessor past buffer",
            with_json(&glb, |j| j["accessors"][1]["count"] = json!(100_000)),
        ),
        (
            "missing buffer view",
            with_json(&glb, |j| j["accessors"][1]["bufferView"] = json!(999)),
        ),
        (
            "buffer with uri",
            with_json(&glb, |j| j["buffers"][0]["uri"] = json!("elsewhere.bin")),
        ),
        (
            "cubic count",
            with_json(&glb, |j| {
                j["animations"][0]["samplers"][0]["interpolation"] = json!("CUBICSPLINE")
            }),
        ),
        (
            "bad sampler",
            with_json(&glb, |j| {
                j["animations"][0]["channels"][0]["sampler"] = json!(4000)
            }),
        ),
        (
            "infinite node",
            with_json(&glb, |j| j["nodes"][2]["translation"] = json!([1e39, 0, 0])),
        ),
        (
            "input of the wrong type",
            with_json(&glb, |j| {
                j["animations"][0]["samplers"][0]["input"] = json!(0)
            }),
        ),
        ("not json", b"{ nope".to_vec()),
        ("not gltf", b"hello".to_vec()),
        (
            "no skin, no animation",
            with_json(&glb, |j| {
                j.as_object_mut().unwrap().remove("skins");
                j.as_object_mut().unwrap().remove("animations");
            }),
        ),
    ];
    for (what, bytes) in cases {
        let result = if what == "skin index" {
            parse_gltf(
                &glb,
                "test.glb",
                None,
                &GltfImportOptions {
                    skin: Some(3),
                    ..GltfImportOptions::default()
                },
            )
        } else {
            import(&bytes)
        };
        match result {
            Err(e) => println!("{what}: {e}"),
            Ok(f) => panic!(
                "{what}: loaded ({} joints, warnings {:?})",
                f.skeleton.len(),
                f.info.warnings
            ),
        }
    }
    let err = parse_gltf(
        &glb,
        "t.glb",
        None,
        &GltfImportOptions {
            animations: Some(vec!["nope".into()]),
            ..Default::default()
        },
    );
    assert!(matches!(err, Err(GltfError::AnimationNotFound { .. })));
    let ok = parse_gltf(
        &glb,
        "t.glb",
        None,
        &GltfImportOptions {
            animations: Some(vec!["0".into()]),
            ..Default::default()
        },
    );
    assert_eq!(ok.unwrap().clips.len(), 1);
}

#[test]
fn odd_but_valid_documents_load_with_warnings() {
    let glb = small_glb();
    // Two top-level trees: the skin's joints under node 0, and one stray joint elsewhere.
    let stray = with_json(&glb, |j| {
        j["nodes"]
            .as_array_mut()
            .unwrap()
            .push(json!({ "name": "stray" }));
        let stray = j["nodes"].as_array().unwrap().len() - 1;
        j["skins"][0]["joints"]
            .as_array_mut()
            .unwrap()
            .push(json!(stray));
        j["scenes"][0]["nodes"]
            .as_array_mut()
            .unwrap()
            .push(json!(stray));
    });
    let f = import(&stray).unwrap();
    assert_eq!(f.skeleton.len(), 12);
    assert!(
        f.info.warnings.iter().any(|w| w.contains("not connected")),
        "{:?}",
        f.info.warnings
    );
    // No skin: the animated nodes make the skeleton.
    let skinless = with_json(&glb, |j| {
        j.as_object_mut().unwrap().remove("skins");
    });
    let f = import(&skinless).unwrap();
    assert_eq!(f.skeleton.len(), 12);
    // Non-uniform scale on the root.
    let squashed = with_json(&glb, |j| j["nodes"][0]["scale"] = json!([1.0, 0.5, 1.0]));
    let f = import(&squashed).unwrap();
    assert!(
        f.info.warnings.iter().any(|w| w.contains("non-uniform")),
        "{:?}",
        f.info.warnings
    );
    // A broken animation can be skipped on request.
    let broken = with_json(&glb, |j| {
        j["animations"][0]["samplers"][0]["output"] = json!(0)
    });
    assert!(import(&broken).is_err());
    let f = parse_gltf(
        &broken,
        "b.glb",
        None,
        &GltfImportOptions {
            skip_broken_animations: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(f.clips.is_empty() && f.info.warnings.iter().any(|w| w.contains("skipped")));
}

#[test]
fn mangled_bytes_never_panic() {
    let glb = small_glb();
    // Every truncation, and a deterministic sweep of byte changes over the whole file.
    for cut in (0..glb.len()).step_by(7) {
        let _ = import(&glb[..cut]);
    }
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for _ in 0..3000 {
        let mut bytes = glb.clone();
        for _ in 0..1 + next() % 4 {
            let at = (next() % bytes.len() as u64) as usize;
            let value = next() as u8;
            bytes[at] = value;
        }
        let _ = import(&bytes);
    }
}

#[test]
fn write_refuses_mismatched_input() {
    let skeleton = generated_skeleton();
    let clip = generated_clip(&skeleton, false);
    let other = Skeleton::new(vec![Joint {
        name: "a".into(),
        parent: None,
        offset: Vec3::ZERO,
        end_site: None,
    }])
    .unwrap();
    assert!(matches!(
        write_glb(&other, &clip, "x", None, &GltfExportOptions::default()),
        Err(GltfError::Export { .. })
    ));
    let empty = clip.window(0, 0).unwrap();
    assert!(write_glb(&skeleton, &empty, "x", None, &GltfExportOptions::default()).is_err());
    let source = import(&small_glb()).unwrap();
    let one = Clip::new(1, 30.0, vec![Vec3::ZERO], vec![Quat::IDENTITY]).unwrap();
    assert!(matches!(
        write_glb(
            &other,
            &one,
            "x",
            Some(&source),
            &GltfExportOptions::default()
        ),
        Err(GltfError::SkeletonMismatch { .. })
    ));
}

/// Writes fuzzing seeds (made here, from generated data only) when `INBETWEEN_FUZZ_SEEDS` names
/// a folder: `INBETWEEN_FUZZ_SEEDS=fuzz/corpus/gltf_import cargo test --test gltf_roundtrip seeds`.
/// The fuzz target reads byte 0 as its mode: even = the rest is a file.
#[test]
fn seeds_for_the_fuzzer() {
    let Some(dir) = std::env::var_os("INBETWEEN_FUZZ_SEEDS") else {
        println!("skipped: set INBETWEEN_FUZZ_SEEDS to a folder to write fuzzing seeds");
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (rig, _) = centimetre_rig();
    let rig_json = serde_json::to_vec(&rig).unwrap();
    let rig_file = parse_gltf(&rig_json, "rig.gltf", None, &GltfImportOptions::default()).unwrap();
    let onto_rig = write_glb(
        &rig_file.skeleton,
        &rig_file.clips[0].clip,
        "again",
        Some(&rig_file),
        &GltfExportOptions::default(),
    )
    .unwrap();
    let skinless = with_json(&small_glb(), |j| {
        j.as_object_mut().unwrap().remove("skins");
    });
    let seeds: [(&str, Vec<u8>); 4] = [
        ("small.glb", small_glb()),
        ("rig.gltf", rig_json),
        ("onto_rig.glb", onto_rig),
        ("skinless.glb", skinless),
    ];
    for (name, bytes) in seeds {
        let mut seed = vec![0u8];
        seed.extend_from_slice(&bytes);
        std::fs::write(dir.join(name), seed).unwrap();
    }
    // Structured-mode seeds: a few edits of the fuzz target's own template.
    for (i, edits) in [
        [1u8, 0, 4, 0, 9, 6],
        [1, 2, 3, 0xF0, 5, 0xFF],
        [1, 0, 40, 1, 1, 12],
    ]
    .iter()
    .enumerate()
    {
        std::fs::write(dir.join(format!("edits{i}")), edits).unwrap();
    }
}

#[test]
fn absurdly_long_animations_are_refused_before_sampling() {
    let mut bin = gltf_common::Bin::default();
    // 100,000 s: three million frames at 30 fps, past the four hours at 120 fps of the limits.
    let times = bin.floats(&[0.0, 100_000.0], "SCALAR");
    let moves = bin.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0], "VEC3");
    let doc = json!({
        "asset": { "version": "2.0" },
        "nodes": [{ "name": "a" }],
        "animations": [{
            "samplers": [{ "input": times, "output": moves }],
            "channels": [{ "sampler": 0, "target": { "node": 0, "path": "translation" } }]
        }]
    });
    let bytes = serde_json::to_vec(&bin.into_doc(doc, None)).unwrap();
    let err = parse_gltf(&bytes, "long.gltf", None, &GltfImportOptions::default());
    assert!(
        matches!(err, Err(GltfError::AnimationTooLong { .. })),
        "{:?}",
        err.map(|f| f.clips.iter().map(|c| c.clip.frames()).collect::<Vec<_>>())
    );
    // At 1 fps it is 100 001 frames: fine.
    let slow = GltfImportOptions {
        fps: 1.0,
        ..GltfImportOptions::default()
    };
    let file = parse_gltf(&bytes, "long.gltf", None, &slow).unwrap();
    assert_eq!(file.clips[0].clip.frames(), 100_001);
    assert_eq!(file.clips[0].name, "Animation 0");
}

#[test]
fn mesh_attributes_shorter_than_positions_leave_the_mesh_out_without_a_panic() {
    let (doc, _) = centimetre_rig_bound_with_leg(DQuat::IDENTITY);
    for attribute in ["JOINTS_0", "WEIGHTS_0"] {
        let mut doc = doc.clone();
        let accessor = doc["meshes"][0]["primitives"][0]["attributes"][attribute]
            .as_u64()
            .unwrap() as usize;
        doc["accessors"][accessor]["count"] = json!(1);
        let bytes = serde_json::to_vec(&doc).unwrap();
        let file = parse_gltf(&bytes, "rig.gltf", None, &GltfImportOptions::default()).unwrap();
        assert!(file.mesh.primitives.is_empty(), "{attribute}");
        assert!(
            file.info
                .warnings
                .iter()
                .any(|w| w.contains("not drawn") && w.contains("1 elements for the 3 vertices")),
            "{attribute}: {:?}",
            file.info.warnings
        );
    }
}
