//! Every file in `tests/bvh_broken/` is a small BVH file with one mistake. Importing each must
//! return an error (never panic) whose message names the file, the line where there is one, and
//! what went wrong.

use std::path::PathBuf;

use inbetween_io::bvh::{BvhImportOptions, load_bvh};

/// (file, line the message must point at, text the message must contain).
const CASES: &[(&str, Option<usize>, &str)] = &[
    (
        "missing_brace.bvh",
        Some(14),
        "missing `}` closing joint `Spine` opened on line 6",
    ),
    (
        "truncated.bvh",
        Some(10),
        "missing `}` closing joint `Spine`",
    ),
    (
        "truncated_offset.bvh",
        Some(8),
        "expected a number (OFFSET of joint `Spine`), found the end of the file",
    ),
    (
        "wrong_value_count.bvh",
        Some(20),
        "expected 9 values on this motion line (one per channel), found 8",
    ),
    ("too_many_values.bvh", Some(19), "found 11"),
    (
        "unknown_channel.bvh",
        Some(9),
        "joint `Spine` has an unknown channel `Wrotation`",
    ),
    (
        "channel_count_mismatch.bvh",
        Some(10),
        "expected 4 channel names after `CHANNELS 4` (got 3), found `End`",
    ),
    (
        "non_numeric_value.bvh",
        Some(20),
        "expected a number for Xrotation of joint `Hips`, found `ten`",
    ),
    ("non_numeric_offset.bvh", Some(8), "found `1O`"),
    (
        "nan_value.bvh",
        Some(20),
        "Xrotation of joint `Hips` (`NaN`) is not a finite number",
    ),
    (
        "inf_value.bvh",
        Some(19),
        "Xposition of joint `Hips` (`inf`) is not a finite number",
    ),
    (
        "inf_offset.bvh",
        Some(8),
        "OFFSET of joint `Spine` is not a finite number",
    ),
    (
        "too_large_for_f32.bvh",
        Some(19),
        "position of joint `Hips` in metres is not a finite number",
    ),
    (
        "zero_frame_time.bvh",
        Some(18),
        "expected a finite, positive `Frame Time:` in seconds, found `0`",
    ),
    ("negative_frame_time.bvh", Some(18), "found `-0.0333333`"),
    ("nan_frame_time.bvh", Some(18), "found `nan`"),
    (
        "missing_frame_time.bvh",
        Some(18),
        "`Frame Time:` in seconds, found the end of the file",
    ),
    ("text_frame_time.bvh", Some(18), "found `fast`"),
    (
        "duplicate_joint.bvh",
        Some(6),
        "joint name `Hips` is used twice (first on line 2)",
    ),
    ("empty.bvh", None, "the file is empty"),
    ("whitespace_only.bvh", None, "the file is empty"),
    (
        "frames_mismatch.bvh",
        Some(20),
        "the file ends after 2 of the 5 frames announced by `Frames:`",
    ),
    (
        "bad_frame_count.bvh",
        Some(17),
        "expected `Frames:` and a frame count, found `Frames: -2`",
    ),
    (
        "no_hierarchy_keyword.bvh",
        Some(1),
        "expected `HIERARCHY`, found `ROOT`",
    ),
    ("two_roots.bvh", Some(16), "only one `ROOT` is supported"),
    (
        "missing_motion.bvh",
        Some(16),
        "expected `MOTION`, found the end of the file",
    ),
    (
        "missing_offset.bvh",
        Some(13),
        "expected `OFFSET` in joint `Spine`",
    ),
    (
        "missing_joint_name.bvh",
        Some(6),
        "expected a joint name after `JOINT`",
    ),
    ("stray_token.bvh", Some(6), "found `BONE`"),
    (
        "not_bvh.bvh",
        Some(1),
        "expected `HIERARCHY`, found `name,x,y,z`",
    ),
    (
        "binary_garbage.bvh",
        Some(1),
        "not a text file (invalid UTF-8 at byte 0)",
    ),
    ("latin1_name.bvh", Some(6), "not a text file"),
    (
        "nul_byte.bvh",
        Some(19),
        "not a text file (a NUL byte at byte 268)",
    ),
];

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/bvh_broken")
}

#[test]
fn every_broken_file_gives_a_readable_error() {
    for &(name, line, expected) in CASES {
        let path = corpus_dir().join(name);
        let result = load_bvh(&path, &BvhImportOptions::default());
        let Err(err) = result else {
            panic!("{name}: imported, but it is broken");
        };
        let message = err.to_string();
        assert!(
            message.contains(name),
            "{name}: message does not name the file: {message}"
        );
        if let Some(line) = line {
            assert!(
                message.contains(&format!("{name}:{line}: ")),
                "{name}: expected line {line}: {message}"
            );
            assert_eq!(err.line(), Some(line), "{message}");
        } else {
            assert_eq!(err.line(), None, "{message}");
        }
        assert!(
            message.contains(expected),
            "{name}: expected `{expected}` in: {message}"
        );
    }
}

#[test]
fn every_corpus_file_has_a_case() {
    let mut files: Vec<String> = std::fs::read_dir(corpus_dir())
        .expect("tests/bvh_broken exists")
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .collect();
    files.sort();
    for file in &files {
        assert!(
            CASES.iter().any(|c| c.0 == file),
            "{file} has no entry in CASES"
        );
    }
    assert_eq!(files.len(), CASES.len());
}

#[test]
fn a_missing_file_is_an_io_error() {
    let path = corpus_dir().join("does_not_exist.bvh");
    let err = load_bvh(&path, &BvhImportOptions::default()).unwrap_err();
    assert!(err.to_string().contains("does_not_exist.bvh"), "{err}");
    assert!(matches!(err, inbetween_io::bvh::BvhError::Io { .. }));
}
