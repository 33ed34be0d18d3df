//! A corpus of broken ASF/AMC pairs, each made here from one small valid pair by one mistake and
//! written to a temporary folder: importing each must return a typed error (never panic) whose
//! message names the file, the line, and what went wrong.

use std::path::{Path, PathBuf};

use inbetween_io::asf::{AmcImportOptions, AsfError, load_amc};
use inbetween_io::{LoadError, LoadOptions, load_motion};

const ASF: &str = "\
:version 1.10
:name VICON
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name lhipjoint
     direction 0.6 -0.7 0.2
     length 2.5
     axis 0 0 0  XYZ
  end
  begin
     id 2
     name lfemur
     direction 0.34202 -0.939693 0
     length 7.5
     axis 0 0 20  XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 3
     name lowerback
     direction 0 1 0
     length 2
     axis 0 0 0  XYZ
    dof rx ry rz
  end
:hierarchy
  begin
    root lhipjoint lowerback
    lhipjoint lfemur
  end
";

const AMC: &str = "\
#!OML:ASF 07.asf
:FULLY-SPECIFIED
:DEGREES
1
root 10.4 16.7 -30.1 -2.4 -9.8 -3.0
lfemur -28 -1 -20
lowerback 7.8 1.5 6.3
2
root 10.5 16.6 -29.9 -2.6 -10 -2.8
lfemur -27 -1.1 -19
lowerback 7.4 1.6 6.0
";

/// A fresh folder for one case.
fn folder(case: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "inbetween-asf-broken-{}-{case}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp folder");
    dir
}

/// Writes `07.asf` (unless `None`) and `07_01.amc` into a fresh folder; returns the AMC's path.
fn write_pair(case: &str, asf: Option<&str>, amc: &str) -> PathBuf {
    let dir = folder(case);
    if let Some(asf) = asf {
        std::fs::write(dir.join("07.asf"), asf).expect("write asf");
    }
    let path = dir.join("07_01.amc");
    std::fs::write(&path, amc).expect("write amc");
    path
}

fn import(path: &Path) -> AsfError {
    match load_amc(path, &AmcImportOptions::default()) {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => e,
    }
}

/// The error names `file` (its name), `line`, and says `text`.
fn check(e: &AsfError, file: &str, line: usize, text: &str) {
    let msg = e.to_string();
    assert!(
        Path::new(e.file()).ends_with(file),
        "{msg}: file should be {file}"
    );
    assert_eq!(e.line(), Some(line), "{msg}");
    assert!(msg.contains(&format!("{file}:{line}: ")), "{msg}");
    assert!(msg.contains(text), "{msg}\nshould contain: {text}");
}

#[test]
fn the_valid_pair_imports() {
    let path = write_pair("valid", Some(ASF), AMC);
    let file = load_amc(&path, &AmcImportOptions::default()).expect("valid pair");
    assert_eq!(file.skeleton.len(), 4);
    assert_eq!(
        file.clip.as_ref().map(inbetween_core::Clip::frames),
        Some(2)
    );
    assert!(file.info.asf.ends_with("07.asf"));
    assert!((file.info.metres_per_unit - 0.0254 / 0.45).abs() < 1e-7);
    assert_eq!(file.info.fps, 120.0);
    assert!(
        file.info
            .warnings
            .iter()
            .any(|w| w.contains("AMC stores no frame rate"))
    );
}

#[test]
fn a_bone_missing_from_the_asf() {
    let amc = AMC.replace("lowerback 7.4 1.6 6.0", "rfemur 7.4 1.6 6.0");
    let e = import(&write_pair("missing_bone", Some(ASF), &amc));
    assert!(
        matches!(&e, AsfError::UnknownBone { bone, .. } if bone == "rfemur"),
        "{e:?}"
    );
    check(&e, "07_01.amc", 11, "bone `rfemur` is not in the skeleton");
    assert!(e.to_string().contains("07.asf"), "{e}");
    // The hierarchy naming a bone that `:bonedata` lacks points into the ASF.
    let asf = ASF.replace("lhipjoint lfemur", "lhipjoint lfemur ltibia");
    let e = import(&write_pair("missing_bone_asf", Some(&asf), AMC));
    check(&e, "07.asf", 42, "bone `ltibia` is not in the skeleton");
}

#[test]
fn a_dof_count_that_does_not_match() {
    let amc = AMC.replace("lfemur -27 -1.1 -19", "lfemur -27 -1.1");
    let e = import(&write_pair("dof_count", Some(ASF), &amc));
    assert!(
        matches!(
            e,
            AsfError::WrongValueCount {
                expected: 3,
                found: 2,
                ..
            }
        ),
        "{e:?}"
    );
    check(
        &e,
        "07_01.amc",
        10,
        "bone `lfemur` needs 3 value(s) (rx ry rz), found 2",
    );
    let amc = AMC.replace(
        "root 10.4 16.7 -30.1 -2.4 -9.8 -3.0",
        "root 10.4 16.7 -30.1 -2.4 -9.8 -3.0 7",
    );
    let e = import(&write_pair("dof_count_root", Some(ASF), &amc));
    check(
        &e,
        "07_01.amc",
        5,
        "bone `root` needs 6 value(s) (TX TY TZ RX RY RZ), found 7",
    );
}

#[test]
fn a_truncated_frame() {
    // The file ends after frame 2's first bone line.
    let cut = AMC.find("lfemur -27").expect("in the text");
    let e = import(&write_pair("truncated", Some(ASF), &AMC[..cut]));
    assert!(
        matches!(&e, AsfError::TruncatedFrame { frame, .. } if frame == "2"),
        "{e:?}"
    );
    check(
        &e,
        "07_01.amc",
        8,
        "frame 2 is truncated: no values for `lfemur`, `lowerback`",
    );
    // A frame that loses a line in the middle is truncated too.
    let amc = AMC.replacen("lfemur -28 -1 -20\n", "", 1);
    let e = import(&write_pair("lost_line", Some(ASF), &amc));
    check(
        &e,
        "07_01.amc",
        4,
        "frame 1 is truncated: no values for `lfemur`",
    );
}

#[test]
fn an_amc_without_its_asf() {
    let path = write_pair("no_asf", None, AMC);
    let e = import(&path);
    assert!(matches!(e, AsfError::MissingAsf { .. }), "{e:?}");
    // The line is the AMC's own note of its skeleton.
    check(&e, "07_01.amc", 1, "no skeleton for this motion");
    assert!(e.to_string().contains("07.asf does not exist"), "{e}");
    assert!(e.to_string().contains("--asf FILE"), "{e}");
    // Through load_motion too, and with an explicit ASF that is not there.
    let opts = LoadOptions {
        asf: Some(path.with_file_name("elsewhere.asf")),
        ..LoadOptions::default()
    };
    match load_motion(&path, &opts) {
        Err(LoadError::Asf(e)) => match *e {
            AsfError::MissingAsf { looked_for, .. } => {
                assert!(looked_for.ends_with("elsewhere.asf"));
            }
            other => panic!("{other:?}"),
        },
        other => panic!("{other:?}"),
    }
}

#[test]
fn units_missing() {
    let asf = ASF.replace(":units\n  mass 1.0\n  length 0.45\n  angle deg\n", "");
    let e = import(&write_pair("no_units", Some(&asf), AMC));
    assert!(matches!(e, AsfError::MissingUnits { .. }), "{e:?}");
    check(&e, "07.asf", 8, "no `length` in `:units`");
    // `:units` without its length.
    let asf = ASF.replace("  length 0.45\n", "");
    let e = import(&write_pair("no_length", Some(&asf), AMC));
    check(&e, "07.asf", 11, "no `length` in `:units`");
    // A length that is no length.
    let asf = ASF.replace("length 0.45", "length 0");
    let e = import(&write_pair("zero_length", Some(&asf), AMC));
    check(&e, "07.asf", 5, "expected a positive `length`");
}

#[test]
fn more_mistakes_each_get_their_own_error() {
    type Edit = fn(&str) -> String;
    // (case, edit of the ASF, edit of the AMC, file, line, text)
    let cases: &[(&str, Edit, Edit, &str, usize, &str)] = &[
        (
            "bad_dof",
            |a| a.replace("dof rx ry rz\n    limits", "dof rx rw rz\n    limits"),
            str::to_string,
            "07.asf",
            26,
            "bone `lfemur` has the degree of freedom `rw`",
        ),
        (
            "translation_dof",
            |a| a.replace("dof rx ry rz\n  end", "dof tx ry rz\n  end"),
            str::to_string,
            "07.asf",
            37,
            "translation and length degrees of freedom are not supported",
        ),
        (
            "duplicate_bone",
            |a| a.replace("name lowerback", "name lfemur"),
            str::to_string,
            "07.asf",
            31,
            "bone `lfemur` is defined twice (first on line 20)",
        ),
        (
            "orphan",
            |a| a.replace("root lhipjoint lowerback", "root lhipjoint"),
            str::to_string,
            "07.asf",
            31,
            "bone `lowerback` is not attached to anything",
        ),
        (
            "two_parents",
            |a| a.replace("lhipjoint lfemur", "lhipjoint lfemur lowerback"),
            str::to_string,
            "07.asf",
            42,
            "bone `lowerback` has a second parent here",
        ),
        (
            "bad_axis_order",
            |a| a.replace("axis 0 0 20  XYZ", "axis 0 0 20  XXZ"),
            str::to_string,
            "07.asf",
            25,
            "expected an axis order (e.g. XYZ), found `XXZ`",
        ),
        (
            "bad_angle_unit",
            |a| a.replace("angle deg", "angle grad"),
            str::to_string,
            "07.asf",
            6,
            "expected `angle deg` or `angle rad`, found `grad`",
        ),
        (
            "nan_value",
            str::to_string,
            |m| m.replace("lowerback 7.8 1.5 6.3", "lowerback 7.8 nan 6.3"),
            "07_01.amc",
            7,
            "value 2 of bone `lowerback` (`nan`) is not a finite number",
        ),
        (
            "word_value",
            str::to_string,
            |m| m.replace("lowerback 7.8 1.5 6.3", "lowerback 7.8 x 6.3"),
            "07_01.amc",
            7,
            "expected a number for value 2 of bone `lowerback`, found `x`",
        ),
        (
            "repeated_bone",
            str::to_string,
            |m| m.replace("lowerback 7.8 1.5 6.3", "lfemur 7.8 1.5 6.3"),
            "07_01.amc",
            7,
            "bone `lfemur` appears twice in frame 1 (first on line 6)",
        ),
        (
            "values_on_a_bone_without_dofs",
            str::to_string,
            |m| {
                m.replace(
                    "lowerback 7.8 1.5 6.3",
                    "lowerback 7.8 1.5 6.3\nlhipjoint 1",
                )
            },
            "07_01.amc",
            8,
            "bone `lhipjoint` needs 0 value(s) (it has no dof), found 1",
        ),
        (
            "bone_before_frame",
            str::to_string,
            |m| m.replace(":DEGREES\n1\n", ":DEGREES\n"),
            "07_01.amc",
            4,
            "expected a frame number before the first bone line, found `root`",
        ),
    ];
    for &(case, edit_asf, edit_amc, file, line, text) in cases {
        let e = import(&write_pair(case, Some(&edit_asf(ASF)), &edit_amc(AMC)));
        check(&e, file, line, text);
    }
}

#[test]
fn binary_files_are_not_text() {
    let path = write_pair("binary", Some(ASF), "1\nroot \u{0} 1 2\n");
    let e = import(&path);
    assert!(matches!(e, AsfError::NotText { line: 2, .. }), "{e:?}");
    let dir = folder("binary_asf");
    std::fs::write(dir.join("07.asf"), [0x3a_u8, 0xff, 0xfe, b'\n']).expect("write");
    std::fs::write(dir.join("07_01.amc"), AMC).expect("write");
    let e = import(&dir.join("07_01.amc"));
    assert!(matches!(e, AsfError::NotText { .. }), "{e:?}");
    assert!(e.file().ends_with("07.asf"), "{e}");
}

/// Frame numbers that jump or repeat still read in file order, with a warning that says where
/// the numbering first breaks.
#[test]
fn jumping_and_repeated_frame_numbers_are_warned_of() {
    for (case, second, said) in [
        ("jump", "2000000000", "(2000000000 after 1)"),
        ("repeat", "1", "(1 after 1)"),
    ] {
        let amc = AMC.replacen("\n2\n", &format!("\n{second}\n"), 1);
        let path = write_pair(case, Some(ASF), &amc);
        let file = load_amc(&path, &AmcImportOptions::default()).expect("still readable");
        assert_eq!(
            file.clip.as_ref().map(inbetween_core::Clip::frames),
            Some(2)
        );
        let warning = file
            .info
            .warnings
            .iter()
            .find(|w| w.contains("skip or repeat"))
            .unwrap_or_else(|| panic!("{case}: no warning in {:?}", file.info.warnings));
        assert!(
            warning.contains("first at line 8") && warning.contains(said),
            "{warning}"
        );
    }
}
