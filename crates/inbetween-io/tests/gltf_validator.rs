//! Exported GLBs must pass the Khronos glTF validator with no errors.
//!
//! The validator is the npm package `gltf-validator`, installed next to its runner script with
//! `npm ci --prefix tests/node`; without `node` or the package the test prints why and returns.

mod gltf_common;

use std::path::{Path, PathBuf};
use std::process::Command;

use gltf_common::{
    centimetre_rig, data_file, edited, generated_clip, generated_skeleton, temp_dir,
};
use inbetween_io::gltf::{GltfExportOptions, GltfImportOptions, load_gltf, parse_gltf, write_glb};

fn node_tools() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/node");
    if Command::new("node").arg("--version").output().is_err() {
        println!("skipped: `node` is not installed");
        return None;
    }
    if !dir.join("node_modules/gltf-validator").is_dir() {
        println!("skipped: run `npm ci --prefix tests/node` to install the glTF validator");
        return None;
    }
    Some(dir.join("validate_gltf.mjs"))
}

#[test]
fn exported_files_pass_the_khronos_validator() {
    let Some(script) = node_tools() else { return };
    let dir = temp_dir("validator");
    let mut files = Vec::new();
    let mut write = |name: &str, bytes: Vec<u8>| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        files.push(path);
    };
    let opts = GltfExportOptions::default();

    let skeleton = generated_skeleton();
    write(
        "bare.glb",
        write_glb(
            &skeleton,
            &generated_clip(&skeleton, false),
            "walk",
            None,
            &opts,
        )
        .unwrap(),
    );
    write(
        "bare_offsets.glb",
        write_glb(
            &skeleton,
            &generated_clip(&skeleton, true),
            "walk",
            None,
            &opts,
        )
        .unwrap(),
    );

    let (rig, bin) = centimetre_rig();
    let rig_bytes = serde_json::to_vec(&rig).unwrap();
    let rig = parse_gltf(&rig_bytes, "rig.gltf", None, &GltfImportOptions::default()).unwrap();
    let clip = edited(&rig.skeleton, &rig.clips[0].clip);
    write(
        "onto_rig.glb",
        write_glb(&rig.skeleton, &clip, "edited", Some(&rig), &opts).unwrap(),
    );
    // A joint given as a matrix (animated nodes may not have one).
    let mut matrix = serde_json::from_slice::<serde_json::Value>(&rig_bytes).unwrap();
    matrix["nodes"][3]
        .as_object_mut()
        .unwrap()
        .remove("translation");
    matrix["nodes"][3]["matrix"] =
        serde_json::json!([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 30, 1]);
    let matrix_bytes = serde_json::to_vec(&matrix).unwrap();
    let matrix_rig =
        parse_gltf(&matrix_bytes, "m.gltf", None, &GltfImportOptions::default()).unwrap();
    write(
        "onto_matrix_rig.glb",
        write_glb(
            &matrix_rig.skeleton,
            &clip,
            "edited",
            Some(&matrix_rig),
            &opts,
        )
        .unwrap(),
    );
    // The same rig with an external buffer: everything must end up inside the GLB.
    let mut external = serde_json::from_slice::<serde_json::Value>(&rig_bytes).unwrap();
    external["buffers"][0]["uri"] = serde_json::json!("rig.bin");
    std::fs::write(dir.join("rig.bin"), bin).unwrap();
    std::fs::write(dir.join("rig.gltf"), serde_json::to_vec(&external).unwrap()).unwrap();
    let rig = load_gltf(dir.join("rig.gltf"), &GltfImportOptions::default()).unwrap();
    write(
        "onto_external_rig.glb",
        write_glb(&rig.skeleton, &clip, "edited", Some(&rig), &opts).unwrap(),
    );

    for (file, clip_name) in [
        ("RobotExpressive.glb", "Wave"),
        ("CesiumMan.glb", "Animation 0"),
    ] {
        let Some(path) = data_file(file) else {
            continue;
        };
        let source = load_gltf(&path, &GltfImportOptions::default()).unwrap();
        let clip = edited(&source.skeleton, &source.clip(clip_name).unwrap().clip);
        write(
            &format!("onto_{file}"),
            write_glb(&source.skeleton, &clip, "Edited", Some(&source), &opts).unwrap(),
        );
        let bare = write_glb(&source.skeleton, &clip, "Edited", None, &opts).unwrap();
        write(&format!("bare_{file}"), bare);
    }

    let output = Command::new("node")
        .arg(&script)
        .args(&files)
        .output()
        .expect("node runs");
    assert!(
        output.status.success(),
        "validator script failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();
    let mut failures = Vec::new();
    for line in stdout.lines() {
        let report: serde_json::Value = serde_json::from_str(line).unwrap();
        let name = Path::new(report["file"].as_str().unwrap())
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        println!(
            "{name}: {} errors, {} warnings, {} infos {}",
            report["numErrors"], report["numWarnings"], report["numInfos"], report["warnings"]
        );
        if report["numErrors"] != 0 {
            failures.push(format!("{name}: {}", report["errors"]));
        }
    }
    assert_eq!(stdout.lines().count(), files.len(), "one report per file");
    assert!(
        failures.is_empty(),
        "validator errors:\n{}",
        failures.join("\n")
    );
}
