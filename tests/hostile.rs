//! Hostile and broken files, written by this test, through `inspect`, `convert` and
//! `interpolate` of the real binary: each ends in a clear error (or loads, where the file is
//! fine) within a bound on time and memory. The binary runs under `ulimit -v` in a child process
//! and is killed past its time bound, so a file that makes it allocate without end or loop fails
//! the test instead of the machine.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Address space the binary may take (it maps more than it touches: the limit is generous).
const MEMORY_LIMIT_KIB: u64 = 4 * 1024 * 1024;
/// Wall-clock time one run may take (debug builds on a loaded 2-core machine).
const TIME_LIMIT: Duration = Duration::from_secs(60);

struct Run {
    success: bool,
    stderr: String,
    stdout: String,
}

/// Runs the binary with `args` under the memory and time bounds.
fn bounded(args: &[&str]) -> Run {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_LIMIT_KIB}; exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_inbetween"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh starts");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("the child can be waited for") {
            break status;
        }
        if start.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?} ran past {TIME_LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let read = |r: Option<&mut dyn std::io::Read>| {
        let mut s = String::new();
        if let Some(r) = r {
            let _ = r.read_to_string(&mut s);
        }
        s
    };
    let stdout = read(child.stdout.as_mut().map(|s| s as &mut dyn std::io::Read));
    let stderr = read(child.stderr.as_mut().map(|s| s as &mut dyn std::io::Read));
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    assert!(
        !stderr.contains("memory allocation"),
        "{args:?} ran out of memory: {stderr}"
    );
    Run {
        success: status.success(),
        stderr,
        stdout,
    }
}

/// A run that must fail with an error that says `expected`.
fn refused(args: &[&str], expected: &[&str]) {
    let run = bounded(args);
    assert!(!run.success, "{args:?} should have failed: {}", run.stdout);
    for e in expected {
        assert!(
            run.stderr.contains(e),
            "{args:?}: expected `{e}` in: {}",
            run.stderr
        );
    }
}

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("hostile")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A small humanoid BVH in centimetres: `frames` frames `frame_time` seconds apart.
fn humanoid_bvh(frames: usize, frame_time: &str) -> String {
    let mut t = String::from(
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 90 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
    );
    let mut joints = 1;
    let mut open = |t: &mut String, name: &str, o: [f32; 3]| {
        t.push_str(&format!(
            "JOINT {name}\n{{\nOFFSET {} {} {}\nCHANNELS 3 Zrotation Xrotation Yrotation\n",
            o[0], o[1], o[2]
        ));
        joints += 1;
    };
    let tip = "End Site\n{\nOFFSET 0 5 5\n}\n";
    open(&mut t, "Spine", [0.0, 10.0, 0.0]);
    open(&mut t, "Chest", [0.0, 25.0, 0.0]);
    open(&mut t, "Neck", [0.0, 20.0, 0.0]);
    open(&mut t, "Head", [0.0, 10.0, 0.0]);
    t.push_str(tip);
    t.push_str("}\n}\n");
    for (side, x) in [("Left", 1.0), ("Right", -1.0)] {
        open(&mut t, &format!("{side}Arm"), [18.0 * x, 15.0, 0.0]);
        open(&mut t, &format!("{side}ForeArm"), [28.0 * x, 0.0, 0.0]);
        open(&mut t, &format!("{side}Hand"), [25.0 * x, 0.0, 0.0]);
        t.push_str(tip);
        t.push_str("}\n}\n}\n");
    }
    t.push_str("}\n}\n");
    for (side, x) in [("Left", 1.0), ("Right", -1.0)] {
        open(&mut t, &format!("{side}UpLeg"), [10.0 * x, -5.0, 0.0]);
        open(&mut t, &format!("{side}Leg"), [0.0, -42.0, 0.0]);
        open(&mut t, &format!("{side}Foot"), [0.0, -40.0, 0.0]);
        t.push_str(tip);
        t.push_str("}\n}\n}\n");
    }
    t.push_str("}\n");
    let values = 6 + 3 * (joints - 1);
    t.push_str(&format!(
        "MOTION\nFrames: {frames}\nFrame Time: {frame_time}\n"
    ));
    for f in 0..frames {
        let mut line = vec![format!("{}", f as f32 * 0.5), "90".into(), "0".into()];
        line.extend((3..values).map(|_| "0".to_string()));
        t.push_str(&line.join(" "));
        t.push('\n');
    }
    t
}

/// A root with `joints − 1` children, each a leaf.
fn star_bvh(joints: usize) -> String {
    let mut t = String::with_capacity(joints * 40);
    t.push_str("HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n");
    for j in 1..joints {
        t.push_str(&format!(
            "JOINT j{j}\n{{\nOFFSET 0 1 0\nEnd Site\n{{\nOFFSET 0 1 0\n}}\n}}\n"
        ));
    }
    t.push_str("}\nMOTION\nFrames: 1\nFrame Time: 0.0333\n0 0 0\n");
    t
}

/// `walk.bvh` in `d`: the humanoid, 10 frames at 30 fps.
fn walk_bvh(d: &Path) -> PathBuf {
    let path = d.join("walk.bvh");
    std::fs::write(&path, humanoid_bvh(10, "0.0333333")).unwrap();
    path
}

/// A chain of `joints` joints, one inside the other.
fn chain_bvh(joints: usize) -> String {
    let mut t = String::with_capacity(joints * 40);
    t.push_str("HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n");
    for j in 1..joints {
        t.push_str(&format!("JOINT j{j}\n{{\nOFFSET 0 1 0\n"));
    }
    t.push_str("End Site\n{\nOFFSET 0 1 0\n}\n");
    t.push_str(&"}\n".repeat(joints));
    t.push_str("MOTION\nFrames: 1\nFrame Time: 0.0333\n0 0 0\n");
    t
}

#[test]
fn a_gltf_buffer_outside_its_folder_is_refused_up_front() {
    let d = dir("gltf");
    let bvh = walk_bvh(&d);
    let glb = d.join("walk.glb");
    let out = bounded(&["convert", s(&bvh), s(&glb)]);
    assert!(out.success, "{}", out.stderr);
    // The GLB as a .gltf with its BIN chunk beside it: it loads.
    let bytes = std::fs::read(&glb).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    let bin_len = u32::from_le_bytes(bytes[bin_at..bin_at + 4].try_into().unwrap()) as usize;
    std::fs::write(d.join("walk.bin"), &bytes[bin_at + 8..bin_at + 8 + bin_len]).unwrap();
    let byte_length = doc["buffers"][0]["byteLength"].clone();
    let write_with =
        |name: &str, uri: &str, byte_length: serde_json::Value, doc: &mut serde_json::Value| {
            doc["buffers"][0] = serde_json::json!({ "uri": uri, "byteLength": byte_length });
            let path = d.join(name);
            std::fs::write(&path, serde_json::to_vec(doc).unwrap()).unwrap();
            path
        };
    let write = |name: &str, uri: &str, doc: &mut serde_json::Value| {
        write_with(name, uri, byte_length.clone(), doc)
    };
    let fine = write("fine.gltf", "walk.bin", &mut doc);
    let run = bounded(&["inspect", s(&fine)]);
    assert!(run.success, "{}", run.stderr);

    let up = write(
        "up.gltf",
        "../../../../../../../../../../dev/zero",
        &mut doc,
    );
    refused(&["inspect", s(&up)], &["leaves the glTF's folder"]);
    let absolute = write("absolute.gltf", "/dev/zero", &mut doc);
    refused(&["inspect", s(&absolute)], &["not a relative file path"]);
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink("/dev/zero", d.join("zero.bin")).unwrap();
        let linked = write("linked.gltf", "zero.bin", &mut doc);
        refused(
            &["convert", s(&linked), s(&d.join("out.bvh"))],
            &["outside the glTF's folder"],
        );
    }
    let huge = write_with("huge.gltf", "walk.bin", (1u64 << 40).into(), &mut doc);
    refused(&["inspect", s(&huge)], &["byteLength", "the limit is"]);
}

#[test]
fn frame_counts_that_no_data_backs_are_refused() {
    let d = dir("frames");
    let bvh = walk_bvh(&d);
    let keys = d.join("keys.json");
    std::fs::write(
        &keys,
        r#"{"fps": 30, "frames": 1000000000, "keys": [{"frame": 0, "root_position": [0, 0.9, 0]}]}"#,
    )
    .unwrap();
    refused(
        &[
            "interpolate",
            s(&bvh),
            "--keys",
            s(&keys),
            "-o",
            s(&d.join("out.bvh")),
        ],
        &["frames: 1000000000 asked for, the limit is 1728000"],
    );
    // A BVH header that claims a billion frames.
    let claims = humanoid_bvh(2, "0.0333333").replace("Frames: 2", "Frames: 1000000000");
    std::fs::write(d.join("claims.bvh"), claims).unwrap();
    refused(
        &["inspect", s(&d.join("claims.bvh"))],
        &["frames", "the limit is"],
    );
}

#[test]
fn frame_times_and_resampling_out_of_range_are_refused() {
    let d = dir("resample");
    for (name, frame_time, words) in [
        ("day.bvh", "66666.7", &["frame rate", "the limit is"][..]),
        ("forever.bvh", "1e30", &["frame rate"][..]),
    ] {
        std::fs::write(d.join(name), humanoid_bvh(2, frame_time)).unwrap();
        refused(
            &[
                "convert",
                s(&d.join(name)),
                s(&d.join("out.bvh")),
                "--resample",
                "30",
            ],
            words,
        );
    }
    // Ten seconds a frame is a frame rate the reader takes, but 300 times the frames is not a
    // resample.
    std::fs::write(d.join("slow.bvh"), humanoid_bvh(2, "10")).unwrap();
    refused(
        &[
            "interpolate",
            s(&d.join("slow.bvh")),
            "--every",
            "1",
            "--resample",
            "30",
            "-o",
            s(&d.join("out.bvh")),
        ],
        &["resampling", "the limit is 64×"],
    );
    // A real resample still works.
    std::fs::write(d.join("walk.bvh"), humanoid_bvh(40, "0.0083333")).unwrap();
    let run = bounded(&[
        "convert",
        s(&d.join("walk.bvh")),
        s(&d.join("walk30.bvh")),
        "--resample",
        "30",
    ]);
    assert!(run.success, "{}", run.stderr);
    let text = std::fs::read_to_string(d.join("walk30.bvh")).unwrap();
    assert!(
        text.contains("Frames: 10"),
        "{}",
        &text[text.find("MOTION").unwrap()..][..60]
    );
}

#[test]
fn deep_and_wide_hierarchies_are_bounded() {
    let d = dir("deep");
    std::fs::write(d.join("huge.bvh"), chain_bvh(100_000)).unwrap();
    refused(
        &["inspect", s(&d.join("huge.bvh"))],
        &["nesting depth: 1001 asked for, the limit is 1000"],
    );
    std::fs::write(d.join("wide.bvh"), star_bvh(20_000)).unwrap();
    refused(
        &["inspect", s(&d.join("wide.bvh"))],
        &["joints: 10001 asked for, the limit is 10000"],
    );
    std::fs::write(d.join("deep.bvh"), chain_bvh(5_000)).unwrap();
    refused(
        &["convert", s(&d.join("deep.bvh")), s(&d.join("out.bvh"))],
        &["nesting depth", "the limit is 1000"],
    );
    // Within the limits a chain loads and is written back, its size linear in its joints.
    std::fs::write(d.join("ok.bvh"), chain_bvh(900)).unwrap();
    let run = bounded(&["convert", s(&d.join("ok.bvh")), s(&d.join("ok_out.bvh"))]);
    assert!(run.success, "{}", run.stderr);
    let written = std::fs::metadata(d.join("ok_out.bvh")).unwrap().len();
    assert!(written < 2_000_000, "{written} bytes for 900 joints");
}

#[test]
fn a_body_map_whose_sides_share_a_limb_is_refused() {
    let d = dir("body_map");
    let bvh = walk_bvh(&d);
    let map = d.join("map.json");
    let out = bounded(&["inspect", s(&bvh), "--body-map-out", s(&map)]);
    assert!(out.success, "{}", out.stderr);
    let mut m: serde_json::Value = serde_json::from_slice(&std::fs::read(&map).unwrap()).unwrap();
    m["right"] = m["left"].clone();
    std::fs::write(&map, serde_json::to_vec(&m).unwrap()).unwrap();
    refused(
        &["inspect", s(&bvh), "--body-map", s(&map)],
        &["right.", "each side needs its own joints"],
    );
}
