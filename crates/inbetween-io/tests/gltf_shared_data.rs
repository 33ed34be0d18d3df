//! glTF import/export on the shared sample characters (RobotExpressive, CesiumMan).
//!
//! The data lives outside the repository: `$INBETWEEN_DATA` or `../shared/data` next to the
//! project. Each test prints why and returns when it is absent.

mod gltf_common;

use std::time::Instant;

use glam::Vec3;
use gltf_common::{data_file, edited, max_position_error};
use inbetween_core::kinematics::{fk_clip, rest_positions};
use inbetween_core::{Clip, Skeleton};
use inbetween_io::gltf::{GltfExportOptions, GltfImportOptions, load_gltf, parse_gltf, write_glb};

/// (vertical extent, horizontal extent) of a set of points, metres.
fn extents(points: &[Vec3]) -> (f32, f32) {
    let min = points
        .iter()
        .fold(Vec3::splat(f32::INFINITY), |a, &b| a.min(b));
    let max = points
        .iter()
        .fold(Vec3::splat(f32::NEG_INFINITY), |a, &b| a.max(b));
    let size = max - min;
    (size.y, size.x.max(size.z))
}

/// Asserts that the body stands along +Y: from the lowest joint (a foot) to the highest (the
/// head) is a nearly vertical line going up, and the figure is taller than `min_height`.
fn assert_stands(what: &str, points: &[Vec3], min_height: f32) {
    let by_y = |a: &&Vec3, b: &&Vec3| a.y.total_cmp(&b.y);
    let top = *points.iter().max_by(by_y).unwrap();
    let bottom = *points.iter().min_by(by_y).unwrap();
    let up = top - bottom;
    println!("{what}: lowest joint {bottom:?}, highest {top:?}");
    assert!(up.y > min_height, "{what}: only {} m tall", up.y);
    assert!(
        up.y > 0.9 * up.length(),
        "{what}: feet-to-head {up:?} is not along +Y"
    );
}

fn frame_positions(skeleton: &Skeleton, clip: &Clip, frame: usize) -> Vec<Vec3> {
    fk_clip(skeleton, &clip.window(frame, 1).unwrap()).pos
}

#[test]
fn robot_expressive_loads_with_its_14_animations_standing_up() {
    let Some(path) = data_file("RobotExpressive.glb") else {
        return;
    };
    let started = Instant::now();
    let file = load_gltf(&path, &GltfImportOptions::default()).unwrap();
    println!(
        "RobotExpressive: loaded and sampled in {:.1} ms",
        started.elapsed().as_secs_f64() * 1e3
    );
    for w in &file.info.warnings {
        println!("warning: {w}");
    }
    assert_eq!(file.skeleton.len(), 43);
    let expected = [
        "Dance", "Death", "Idle", "Jump", "No", "Punch", "Running", "Sitting", "Standing",
        "ThumbsUp", "Walking", "WalkJump", "Wave", "Yes",
    ];
    assert_eq!(file.animation_names, expected);
    assert_eq!(file.clips.len(), 14);
    assert_eq!(file.info.skins.len(), 4);
    assert!(
        file.info.skins[1..]
            .iter()
            .all(|s| s.same_joints_as == Some(0)),
        "{:?}",
        file.info.skins
    );
    let rest = rest_positions(&file.skeleton);
    let (height, width) = extents(&rest);
    println!("RobotExpressive rest: height {height:.3} m, width {width:.3} m (arms spread)");
    assert_stands("RobotExpressive rest", &rest, 2.0);
    let idle = file.clip("Idle").unwrap();
    let (h, w) = extents(&frame_positions(&file.skeleton, &idle.clip, 0));
    println!(
        "RobotExpressive Idle frame 0: height {h:.3} m, width {w:.3} m, {} frames",
        idle.clip.frames()
    );
    for c in &file.clips {
        assert_stands(
            &format!("RobotExpressive {} frame 0", c.name),
            &frame_positions(&file.skeleton, &c.clip, 0),
            1.0,
        );
    }
}

#[test]
fn cesium_man_loads_standing_along_y() {
    let Some(path) = data_file("CesiumMan.glb") else {
        return;
    };
    let started = Instant::now();
    let file = load_gltf(&path, &GltfImportOptions::default()).unwrap();
    println!(
        "CesiumMan: loaded and sampled in {:.1} ms",
        started.elapsed().as_secs_f64() * 1e3
    );
    for w in &file.info.warnings {
        println!("warning: {w}");
    }
    assert_eq!(file.skeleton.len(), 19);
    assert_eq!(file.clips.len(), 1);
    let walk = &file.clips[0];
    let pos = frame_positions(&file.skeleton, &walk.clip, 0);
    let (height, width) = extents(&pos);
    println!(
        "CesiumMan walk frame 0: height {height:.3} m, width {width:.3} m, {} frames",
        walk.clip.frames()
    );
    let (rest_h, rest_w) = extents(&rest_positions(&file.skeleton));
    println!("CesiumMan rest: height {rest_h:.3} m, width {rest_w:.3} m");
    // Its joints run from the toes to the base of the head (1.19 m at rest); the mesh is 1.51 m.
    assert!((1.0..=1.9).contains(&rest_h), "rest height {rest_h}");
    assert_stands("CesiumMan rest", &rest_positions(&file.skeleton), 1.0);
    for f in 0..walk.clip.frames() {
        assert_stands(
            "CesiumMan walk",
            &frame_positions(&file.skeleton, &walk.clip, f),
            1.0,
        );
    }
}

fn json_counts(glb: &[u8]) -> [usize; 6] {
    let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let json: serde_json::Value = serde_json::from_slice(&glb[20..20 + len]).unwrap();
    let n = |k: &str| json[k].as_array().map_or(0, Vec::len);
    [
        n("meshes"),
        n("skins"),
        n("materials"),
        n("textures"),
        n("images"),
        n("animations"),
    ]
}

fn export_onto_source_and_back(file_name: &str, clip_name: &str) {
    let Some(path) = data_file(file_name) else {
        return;
    };
    let source = load_gltf(&path, &GltfImportOptions::default()).unwrap();
    let original = std::fs::read(&path).unwrap();
    let clip = edited(&source.skeleton, &source.clip(clip_name).unwrap().clip);
    let started = Instant::now();
    let out = write_glb(
        &source.skeleton,
        &clip,
        "Edited",
        Some(&source),
        &GltfExportOptions::default(),
    )
    .unwrap();
    println!(
        "{file_name}: exported onto the source in {:.1} ms ({} bytes)",
        started.elapsed().as_secs_f64() * 1e3,
        out.len()
    );
    let before = json_counts(&original);
    let after = json_counts(&out);
    assert_eq!(
        before[..5],
        after[..5],
        "meshes, skins, materials, textures, images"
    );
    assert_eq!(after[5], before[5] + 1, "one animation more");
    let back = parse_gltf(&out, "edited.glb", None, &GltfImportOptions::default()).unwrap();
    assert_eq!(back.skeleton.len(), source.skeleton.len());
    assert_eq!(
        back.animation_names.last().map(String::as_str),
        Some("Edited")
    );
    let err = max_position_error(
        &source.skeleton,
        &clip,
        &back.skeleton,
        &back.clip("Edited").unwrap().clip,
    );
    println!(
        "{file_name}: `{clip_name}` edited, exported onto the source and re-imported: max joint error {err:.2e} m"
    );
    assert!(err <= 1e-4, "{err} m");
    // The file's own animations still play as before.
    for (a, b) in source.clips.iter().zip(&back.clips) {
        let e = max_position_error(&source.skeleton, &a.clip, &back.skeleton, &b.clip);
        assert!(e <= 1e-5, "{}: {e}", a.name);
    }
}

#[test]
fn robot_expressive_export_onto_source_keeps_the_character() {
    export_onto_source_and_back("RobotExpressive.glb", "Walking");
}

#[test]
fn cesium_man_export_onto_source_keeps_the_character() {
    export_onto_source_and_back("CesiumMan.glb", "Animation 0");
}

/// The character's mesh comes with it: at rest it wraps the skeleton, and over a whole clip
/// every skinned vertex keeps near its main joint's bone (no vertex flies off).
fn mesh_wraps_the_skeleton(file_name: &str, clip_name: &str, min_vertices: usize) {
    let Some(path) = data_file(file_name) else {
        return;
    };
    let file = load_gltf(&path, &GltfImportOptions::default()).unwrap();
    let mesh = &file.mesh;
    println!(
        "{file_name}: {} primitives, {} vertices, {} triangles",
        mesh.primitives.len(),
        mesh.vertex_count(),
        mesh.triangle_count()
    );
    assert!(mesh.vertex_count() >= min_vertices);
    let (rest_pos, rest_rot) = inbetween_core::kinematics::rest_globals(&file.skeleton);
    let all: Vec<Vec3> = mesh
        .primitives
        .iter()
        .flat_map(|p| p.positions.clone())
        .collect();
    let (mesh_h, _) = extents(&all);
    let (skel_h, _) = extents(&rest_pos);
    println!("{file_name}: mesh height {mesh_h:.3} m, skeleton {skel_h:.3} m");
    assert!(
        mesh_h >= skel_h * 0.9 && mesh_h <= skel_h * 1.6,
        "{mesh_h} vs {skel_h}"
    );
    let clip = &file.clip(clip_name).unwrap().clip;
    let motion = fk_clip(&file.skeleton, clip);
    let mut worst = 0.0f32;
    for f in (0..clip.frames()).step_by(5) {
        let m = inbetween_io::gltf::skinning_matrices(
            &rest_pos,
            &rest_rot,
            motion.frame_pos(f),
            motion.frame_rot(f),
        );
        for p in &mesh.primitives {
            let skinned = inbetween_io::gltf::skin_positions(p, &m);
            for (v, q) in skinned.iter().enumerate() {
                let j = usize::from(p.joints[v][0]);
                let rest_d = p.positions[v].distance(rest_pos[j]);
                worst = worst.max((q.distance(motion.frame_pos(f)[j]) - rest_d).abs());
            }
        }
    }
    println!(
        "{file_name} {clip_name}: worst change of a vertex's distance to its main joint {worst:.3} m"
    );
    assert!(worst < 0.5 * skel_h, "{worst}");
}

#[test]
fn robot_expressive_mesh_wraps_its_skeleton() {
    mesh_wraps_the_skeleton("RobotExpressive.glb", "Dance", 1000);
}

#[test]
fn cesium_man_mesh_wraps_its_skeleton() {
    mesh_wraps_the_skeleton("CesiumMan.glb", "Animation 0", 1000);
}
