//! The `inbetween` binary on CMU's ASF/AMC files: `inspect` and `convert` (to BVH and GLB) open an
//! `.amc` with the `.asf` beside it or given by `--asf`, and an `.amc` without its skeleton is an
//! error message that says how to pass one. Uses the shared data (`INBETWEEN_DATA`, default
//! `../shared/data`); skips with a message where it is absent. Nothing of the data is written
//! anywhere but a temporary folder.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use inbetween_core::kinematics::fk_clip;
use inbetween_io::{LoadOptions, load_motion};

fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("INBETWEEN_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data"),
        PathBuf::from,
    );
    if dir.join("cmu_asfamc/02.asf").is_file() {
        Some(dir)
    } else {
        eprintln!(
            "skipping: no shared data at {} (set INBETWEEN_DATA)",
            dir.display()
        );
        None
    }
}

fn run(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_inbetween"))
        .args(args)
        .output()
        .expect("the binary starts");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    out
}

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("inbetween-cli-asf-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn amc_files_open_in_inspect_and_convert() {
    let Some(data) = data_dir() else { return };
    let amc = data.join("cmu_asfamc/02_01.amc");
    let amc_s = amc.to_str().expect("utf-8 path");
    let report = ok(&["inspect", amc_s]);
    assert!(report.contains("(AMC)"), "{report}");
    assert!(report.contains("343 frames at 120 fps"), "{report}");
    assert!(report.contains("joints:      31 (24 valid)"), "{report}");
    assert!(report.contains("AMC stores no frame rate"), "{report}");
    let report = ok(&["inspect", amc_s, "--fps", "60"]);
    assert!(report.contains("343 frames at 60 fps"), "{report}");
    assert!(!report.contains("AMC stores no frame rate"), "{report}");
    // A bare ASF is its skeleton.
    let asf = data.join("cmu_asfamc/02.asf");
    let report = ok(&["inspect", asf.to_str().expect("utf-8")]);
    assert!(
        report.contains("(ASF)") && report.contains("none (skeleton only)"),
        "{report}"
    );

    let dir = temp_dir("convert");
    // The file's own heights on both sides: this compares the converter, not where each
    // reading finds the floor (a glTF has no end sites, so its made-up toe tips differ).
    let as_in_file = LoadOptions {
        floor: inbetween_io::FloorPlacement::AsInFile,
        ..LoadOptions::default()
    };
    let source = load_motion(&amc, &as_in_file).expect("amc loads");
    let g0 = fk_clip(&source.skeleton, &source.clips[0].clip);
    for out in ["out.bvh", "out.glb"] {
        let path = dir.join(out);
        ok(&[
            "convert",
            amc_s,
            path.to_str().expect("utf-8"),
            "--floor",
            "file",
        ]);
        // glTF animations are sampled at a chosen rate (30 by default): read back at the clip's.
        let at_120 = LoadOptions {
            fps: Some(120.0),
            ..as_in_file.clone()
        };
        let back = load_motion(&path, &at_120).expect("converted file loads");
        assert_eq!(back.skeleton.len(), 31, "{out}");
        let clip = &back.clips[0].clip;
        assert_eq!(clip.frames(), 343, "{out}");
        let g1 = fk_clip(&back.skeleton, clip);
        let max = g0
            .pos
            .iter()
            .zip(&g1.pos)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0_f32, f32::max);
        assert!(max < 1e-3, "{out}: joints moved by {max} m");
    }
    // The BVH keeps the ASF's unit (CMU's, 1/0.45 inch).
    let back = load_motion(&dir.join("out.bvh"), &LoadOptions::default()).expect("bvh");
    assert_eq!(back.info.units, "cmu", "{:?}", back.info);
}

#[test]
fn an_amc_elsewhere_takes_asf_and_one_without_is_an_error() {
    let Some(data) = data_dir() else { return };
    let dir = temp_dir("elsewhere");
    let amc = dir.join("walk.amc");
    std::fs::copy(data.join("cmu_asfamc/02_01.amc"), &amc).expect("copy to temp");
    let amc_s = amc.to_str().expect("utf-8");
    let out = run(&["inspect", amc_s]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("walk.amc:1: no skeleton for this motion"),
        "{stderr}"
    );
    assert!(stderr.contains("--asf FILE"), "{stderr}");
    let asf = data.join("cmu_asfamc/02.asf");
    let report = ok(&["inspect", amc_s, "--asf", asf.to_str().expect("utf-8")]);
    assert!(report.contains("343 frames at 120 fps"), "{report}");
}
