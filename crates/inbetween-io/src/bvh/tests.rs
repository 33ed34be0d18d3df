//! Unit tests of import and export on BVH text written here.

use glam::{DMat3, DVec3, Quat, Vec3};

use super::*;
use inbetween_core::kinematics::fk_clip;

/// Metres and Y up: the toy skeletons here are too small and odd for detection.
fn opts_metres() -> BvhImportOptions {
    BvhImportOptions {
        units: Some(1.0),
        up: Some(Axis::Y),
        ..BvhImportOptions::default()
    }
}

fn parse(text: &str, opts: &BvhImportOptions) -> BvhFile {
    parse_bvh(text, "test.bvh", opts).unwrap_or_else(|e| panic!("{e}"))
}

/// Global positions of frame `t`.
fn positions(bvh: &BvhFile, t: usize) -> Vec<Vec3> {
    let clip = bvh.clip.as_ref().expect("a clip");
    fk_clip(&bvh.skeleton, clip).frame_pos(t).to_vec()
}

fn assert_close(a: Vec3, b: Vec3, tol: f32, what: &str) {
    assert!((a - b).length() <= tol, "{what}: {a:?} vs {b:?}");
}

/// An elementary rotation matrix, f64, written out independently of glam's Euler code.
fn axis_matrix(axis: char, degrees: f64) -> DMat3 {
    let (s, c) = degrees.to_radians().sin_cos();
    match axis {
        'X' => DMat3::from_cols(
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, c, s),
            DVec3::new(0.0, -s, c),
        ),
        'Y' => DMat3::from_cols(
            DVec3::new(c, 0.0, -s),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(s, 0.0, c),
        ),
        _ => DMat3::from_cols(
            DVec3::new(c, s, 0.0),
            DVec3::new(-s, c, 0.0),
            DVec3::new(0.0, 0.0, 1.0),
        ),
    }
}

/// A root with one child at `(1, 2, 3)`; the root rotates in `order` by `angles`.
fn two_joint_chain(order: &str, angles: [f64; 3]) -> String {
    let names: Vec<String> = order.chars().map(|c| format!("{c}rotation")).collect();
    format!(
        "HIERARCHY\nROOT A\n{{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition {}\n\
         \tJOINT B\n\t{{\n\t\tOFFSET 1 2 3\n\t\tEnd Site\n\t\t{{\n\t\t\tOFFSET 0 0.5 0\n\t\t}}\n\t}}\n}}\n\
         MOTION\nFrames: 1\nFrame Time: 0.033333\n0.5 1 -2 {} {} {}\n",
        names.join(" "),
        angles[0],
        angles[1],
        angles[2]
    )
}

#[test]
fn rotation_channels_multiply_in_listed_order() {
    let angles = [30.0, 45.0, -60.0];
    let mut results = Vec::new();
    for order in ["ZXY", "ZYX", "XYZ", "YZX"] {
        let bvh = parse(&two_joint_chain(order, angles), &opts_metres());
        let axes: Vec<char> = order.chars().collect();
        let r = axis_matrix(axes[0], angles[0])
            * axis_matrix(axes[1], angles[1])
            * axis_matrix(axes[2], angles[2]);
        let expected = DVec3::new(0.5, 1.0, -2.0) + r * DVec3::new(1.0, 2.0, 3.0);
        let p = positions(&bvh, 0);
        assert_close(p[0], Vec3::new(0.5, 1.0, -2.0), 1e-6, "root");
        assert_close(p[1], expected.as_vec3(), 1e-5, order);
        results.push(p[1]);
    }
    for (i, a) in results.iter().enumerate() {
        for b in &results[i + 1..] {
            assert!((*a - *b).length() > 0.1, "orders must differ: {a:?} {b:?}");
        }
    }
}

#[test]
fn one_and_two_rotation_channels_mix() {
    let text = "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 4 Xposition Yposition Zposition Yrotation\n\
        JOINT B\n {\n  OFFSET 0 1 0\n  CHANNELS 2 Xrotation Zrotation\n  JOINT C\n  {\n   OFFSET 0 1 0\n  }\n }\n}\n\
        MOTION\nFrames: 1\nFrame Time: 0.5\n0 0 0 90 90 90\n";
    let bvh = parse(text, &opts_metres());
    let p = positions(&bvh, 0);
    // C: B's frame is Ry(90)·Rx(90)·Rz(90) applied to (0, 1, 0).
    let r = axis_matrix('Y', 90.0) * axis_matrix('X', 90.0) * axis_matrix('Z', 90.0);
    let expected = DVec3::new(0.0, 1.0, 0.0) + r * DVec3::new(0.0, 1.0, 0.0);
    assert_close(p[2], expected.as_vec3(), 1e-5, "C");
    assert_eq!(
        bvh.info.channels.joints[1],
        [Channel::Rotation(Axis::X), Channel::Rotation(Axis::Z)]
    );
    assert_eq!(bvh.info.frame_time_secs, 0.5);
    assert!((bvh.clip.as_ref().map(Clip::fps).unwrap_or_default() - 2.0).abs() < 1e-6);
}

#[test]
fn position_channels_below_the_root_replace_the_offset() {
    // B's OFFSET is bogus (like Bandai's Hips); its channels hold the truth.
    let text = "HIERARCHY\nROOT R\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xposition Yposition Zposition\n\
        \tJOINT B\n\t{\n\t\tOFFSET 100 100 -452\n\t\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
        \t\tJOINT C\n\t\t{\n\t\t\tOFFSET 0 1 0\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n\
        0 0 0 1 2 3 0 0 0\n0 0 0 4 5 6 0 0 90\n";
    let bvh = parse(text, &opts_metres());
    assert_eq!(
        bvh.skeleton.joint(1).offset,
        Vec3::new(1.0, 2.0, 3.0),
        "skeleton offset is frame 0"
    );
    let clip = bvh.clip.as_ref().unwrap();
    assert!(clip.has_local_offsets());
    assert_eq!(clip.frame_offsets(1).unwrap()[1], Vec3::new(4.0, 5.0, 6.0));
    assert_eq!(
        clip.frame_offsets(1).unwrap()[2],
        Vec3::new(0.0, 1.0, 0.0),
        "no channels: skeleton offset"
    );
    let p = positions(&bvh, 1);
    assert_close(p[1], Vec3::new(4.0, 5.0, 6.0), 1e-6, "B");
    // Yrotation 90 turns C's (0, 1, 0) offset onto itself.
    assert_close(p[2], Vec3::new(4.0, 6.0, 6.0), 1e-6, "C");
}

#[test]
fn partial_position_channels_keep_the_other_offset_components() {
    let text = "HIERARCHY\nROOT R\n{\n OFFSET 7 8 9\n CHANNELS 2 Yposition Zrotation\n}\n\
        MOTION\nFrames: 1\nFrame Time: 0.1\n-1 0\n";
    let bvh = parse(text, &opts_metres());
    assert_eq!(
        bvh.clip.as_ref().unwrap().root_positions()[0],
        Vec3::new(7.0, -1.0, 9.0)
    );
}

#[test]
fn end_sites_belong_to_their_joint() {
    let bvh = parse(&two_joint_chain("ZXY", [0.0; 3]), &opts_metres());
    assert_eq!(
        bvh.skeleton.joint(1).end_site,
        Some(Vec3::new(0.0, 0.5, 0.0))
    );
    assert_eq!(bvh.skeleton.joint(0).end_site, None);
    assert_eq!(bvh.skeleton.len(), 2, "an End Site is not a joint");
}

/// A 170-unit person standing on the origin, Y up, facing +Z: left is +x.
fn person(scale: f64) -> String {
    let v = |x: f64, y: f64, z: f64| format!("{} {} {}", x * scale, y * scale, z * scale);
    format!(
        "HIERARCHY\nROOT Hips\n{{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
         JOINT Spine\n {{\n  OFFSET {}\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT Head\n  {{\n   OFFSET {}\n   \
         End Site\n   {{\n    OFFSET {}\n   }}\n  }}\n  JOINT LeftArm\n  {{\n   OFFSET {}\n  }}\n  JOINT RightArm\n  {{\n   \
         OFFSET {}\n  }}\n }}\n JOINT LeftUpLeg\n {{\n  OFFSET {}\n  JOINT LeftFoot\n  {{\n   OFFSET {}\n  }}\n }}\n \
         JOINT RightUpLeg\n {{\n  OFFSET {}\n  JOINT RightFoot\n  {{\n   OFFSET {}\n  }}\n }}\n}}\n\
         MOTION\nFrames: 1\nFrame Time: 0.0333333\n{} 0 0 0 0 0 0\n",
        v(0.0, 30.0, 0.0),
        v(0.0, 30.0, 0.0),
        v(0.0, 20.0, 0.0),
        v(20.0, 25.0, 0.0),
        v(-20.0, 25.0, 0.0),
        v(10.0, -5.0, 0.0),
        v(0.0, -85.0, 0.0),
        v(-10.0, -5.0, 0.0),
        v(0.0, -85.0, 0.0),
        v(0.0, 90.0, 0.0),
    )
}

#[test]
fn units_are_guessed_or_overridden() {
    let bvh = parse(&person(1.0), &BvhImportOptions::default());
    assert_eq!((bvh.info.units_name, bvh.info.units_guessed), ("cm", true));
    assert!(
        (bvh.info.standing_height_m - 1.7).abs() < 1e-4,
        "{}",
        bvh.info.standing_height_m
    );
    assert_close(
        positions(&bvh, 0)[2],
        Vec3::new(0.0, 1.5, 0.0),
        1e-5,
        "head in metres",
    );

    let bvh = parse(
        &person(1.0),
        &BvhImportOptions {
            units: Some(0.001),
            ..Default::default()
        },
    );
    assert_eq!((bvh.info.units_name, bvh.info.units_guessed), ("mm", false));
    assert_close(
        positions(&bvh, 0)[2],
        Vec3::new(0.0, 0.15, 0.0),
        1e-6,
        "head in mm",
    );
    let bvh = parse(
        &person(1.0),
        &BvhImportOptions {
            units: Some(0.02),
            ..Default::default()
        },
    );
    assert_eq!(bvh.info.units_name, "custom");

    let bvh = parse(&person(1.0 / 5.6444), &BvhImportOptions::default());
    assert_eq!(bvh.info.units_name, "cmu");
    assert!(bvh.info.warnings.is_empty(), "{:?}", bvh.info.warnings);
}

#[test]
fn z_up_files_are_converted_once() {
    // The person with (x, y, z) → (x, −z, y): Z up, facing −Y.
    let y_up = parse(&person(1.0), &BvhImportOptions::default());
    let mut z_up = String::new();
    for line in person(1.0).lines() {
        let t = line.trim_start();
        if let Some(rest) = t.strip_prefix("OFFSET ") {
            let v: Vec<f64> = rest
                .split_whitespace()
                .map(|s| s.parse().unwrap())
                .collect();
            z_up.push_str(&format!("OFFSET {} {} {}\n", v[0], -v[2], v[1]));
        } else if t.starts_with("0 90 0") {
            z_up.push_str("0 0 90 0 0 0 0 0 0\n");
        } else {
            z_up.push_str(line);
            z_up.push('\n');
        }
    }
    let bvh = parse(&z_up, &BvhImportOptions::default());
    assert_eq!((bvh.info.up_detected, bvh.info.up_used), (Axis::Z, Axis::Z));
    assert_eq!(bvh.info.units_name, "cm");
    for (a, b) in positions(&bvh, 0).iter().zip(positions(&y_up, 0)) {
        assert_close(*a, b, 1e-5, "converted positions");
    }
    // The override wins over detection.
    let forced = parse(
        &z_up,
        &BvhImportOptions {
            up: Some(Axis::Y),
            ..Default::default()
        },
    );
    assert_eq!(
        (forced.info.up_detected, forced.info.up_used),
        (Axis::Z, Axis::Y)
    );
}

#[test]
fn facing_minus_z_warns_and_can_be_fixed() {
    // Swap the sides: the left arm and leg at −x means the character faces −Z.
    let mirrored = person(1.0)
        .replace("Left", "Tmp")
        .replace("Right", "Left")
        .replace("Tmp", "Right");
    let bvh = parse(&mirrored, &BvhImportOptions::default());
    assert_eq!(bvh.info.warnings.len(), 1, "{:?}", bvh.info.warnings);
    assert!(bvh.info.warnings[0].contains("faces −Z"));
    let fixed = parse(
        &mirrored,
        &BvhImportOptions {
            facing_fix: true,
            ..Default::default()
        },
    );
    assert!(fixed.info.warnings.is_empty() && fixed.info.facing_fixed);
    let left_arm = fixed.skeleton.find("LeftArm").unwrap();
    assert!(positions(&fixed, 0)[left_arm].x > 0.0);
}

#[test]
fn side_names() {
    let names = [
        "lfemur",
        "rfemur",
        "lowerback",
        "LHipJoint",
        "lShldr",
        "Shoulder_L",
        "LeftArm",
        "rButtock",
    ];
    let lower = names.iter().map(|n| n.to_ascii_lowercase()).collect();
    let sides: Vec<i32> = names
        .iter()
        .map(|n| import::side_from_name(n, &lower))
        .collect();
    assert_eq!(sides, [1, -1, 0, 1, 1, 1, 1, -1]);
}

#[test]
fn header_spacing_tabs_and_crlf() {
    let text = "\u{feff}HIERARCHY\r\nROOT  Hips {\r\n\tOFFSET\t0 0 0\r\n\tCHANNELS 3 Xposition Yposition Zposition\r\n\
        }\r\nMOTION\r\nFrames:3\r\n  frame   time :\t0.25\r\n1 2 3\r\n\r\n4 5 6 \r\n7\t8 9\r\n\r\n\r\n";
    let bvh = parse(text, &opts_metres());
    let clip = bvh.clip.as_ref().unwrap();
    assert_eq!(clip.frames(), 3);
    assert_eq!(clip.root_positions()[2], Vec3::new(7.0, 8.0, 9.0));
    assert!(bvh.info.warnings.is_empty());
}

#[test]
fn extra_motion_lines_are_ignored_with_a_warning() {
    let text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 1\n1\n2\n";
    let bvh = parse(text, &opts_metres());
    assert_eq!(bvh.clip.as_ref().unwrap().frames(), 1);
    assert!(
        bvh.info.warnings[0].contains("1 motion line"),
        "{:?}",
        bvh.info.warnings
    );
}

#[test]
fn zero_frames_give_no_clip_and_export_back() {
    let text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nJOINT B\n{\nOFFSET 0 170 0\n}\n}\n\
        MOTION\nFrames: 0\nFrame Time: 0.01\n";
    let bvh = parse(text, &BvhImportOptions::default());
    assert!(bvh.clip.is_none());
    assert_eq!(bvh.info.units_name, "cm", "rest pose decides the units");
    let again = parse(
        &write_bvh(&bvh.skeleton, None, &BvhExportOptions::default()),
        &opts_metres(),
    );
    assert!(again.clip.is_none());
    assert_close(
        again.skeleton.joint(1).offset,
        Vec3::new(0.0, 1.7, 0.0),
        1e-6,
        "offset in metres",
    );
}

#[test]
fn huge_frame_counts_fail_without_allocating() {
    let text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\n\
        Frames: 18446744073709551615\nFrame Time: 1\n1\n";
    let err = parse_bvh(text, "huge.bvh", &opts_metres()).unwrap_err();
    assert!(matches!(err, BvhError::Limit { line: 9, .. }), "{err}");
    assert!(
        err.to_string()
            .contains("frames: 18446744073709551615 asked for, the limit is 1728000"),
        "{err}"
    );
    // Within the limit, a count the data does not back is still a clear error, not a reservation.
    let text = text.replace("18446744073709551615", "1000000");
    let err = parse_bvh(&text, "huge.bvh", &opts_metres()).unwrap_err();
    assert!(
        matches!(
            err,
            BvhError::MissingFrames {
                found: 1,
                line: 10,
                ..
            }
        ),
        "{err}"
    );
}

/// A clip with every kind of joint the exporter handles, for round trips.
fn varied_file() -> String {
    "HIERARCHY\nROOT Root\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n\
     JOINT Hips\n {\n  OFFSET 1 95 -400\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
      JOINT Spine\n  {\n   OFFSET 0 20 0\n   CHANNELS 2 Zrotation Yrotation\n   JOINT Head\n   {\n    OFFSET 0 50 0\n    \
      CHANNELS 1 Xrotation\n    End Site\n    {\n     OFFSET 0 15 0\n    }\n   }\n  }\n  JOINT Leg\n  {\n   OFFSET 10 -90 0\n  }\n }\n}\n\
     MOTION\nFrames: 3\nFrame Time: 0.0083333\n\
     0 0 0 0 0 0 1 95 3 10 20 30 5 -7 -12\n\
     1 0 -2 170 -89.9 12 1.5 96 4 -100 89.999 45 120 0.5 179\n\
     2 0 -4 -45 90 0 2 97 5 33 -20 -179.5 -170 60 -90\n"
        .to_string()
}

#[test]
fn export_round_trips_positions_in_every_order_and_unit() {
    let bvh = parse(&varied_file(), &BvhImportOptions::default());
    let reference = fk_clip(&bvh.skeleton, bvh.clip.as_ref().unwrap());
    let orders = [
        RotationOrder::ZXY,
        RotationOrder::ZYX,
        RotationOrder::XYZ,
        RotationOrder::XZY,
        RotationOrder::YXZ,
        RotationOrder::YZX,
    ];
    for order in orders {
        for metres_per_unit in [1.0, 0.01] {
            let opts = BvhExportOptions {
                rotation_order: order,
                metres_per_unit,
                ..BvhExportOptions::default()
            };
            let text = write_bvh(&bvh.skeleton, bvh.clip.as_ref(), &opts);
            let units = BvhImportOptions {
                units: Some(metres_per_unit as f32),
                ..Default::default()
            };
            let again = parse(&text, &units);
            let motion = fk_clip(&again.skeleton, again.clip.as_ref().unwrap());
            for (a, b) in reference.pos.iter().zip(&motion.pos) {
                assert_close(
                    *a,
                    *b,
                    1e-5,
                    &format!("{order:?} at {metres_per_unit} m/unit"),
                );
            }
        }
    }
}

#[test]
fn export_keeps_the_imported_layout() {
    let bvh = parse(&varied_file(), &BvhImportOptions::default());
    let text = write_bvh(&bvh.skeleton, bvh.clip.as_ref(), &bvh.export_options());
    assert!(text.contains("CHANNELS 2 Zrotation Yrotation"), "{text}");
    assert!(text.contains("CHANNELS 1 Xrotation"));
    assert!(
        text.contains("CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation")
    );
    assert!(text.contains("Frame Time: 0.0083333\n"));
    let again = parse(&text, &BvhImportOptions::default());
    assert_eq!(again.info.channels, bvh.info.channels);
    assert_eq!(again.info.units_name, "cm");
    assert_eq!(again.skeleton.joint(2).name, "Spine");
    let (a, b) = (positions(&bvh, 2), positions(&again, 2));
    for (p, q) in a.iter().zip(&b) {
        assert_close(*p, *q, 1e-5, "layout round trip");
    }
    // A leaf without End Site gets a short default tip along its bone.
    let leg = again.skeleton.find("Leg").unwrap();
    let tip = again.skeleton.joint(leg).end_site.unwrap();
    assert!(
        tip.length() > 0.0
            && tip
                .normalize()
                .dot(again.skeleton.joint(leg).offset.normalize())
                > 0.999
    );
}

#[test]
fn layout_grows_where_the_motion_needs_it() {
    let bvh = parse(&varied_file(), &BvhImportOptions::default());
    // Give the one-axis Head a rotation about Z too, and the static Leg a moving offset.
    let mut clip = bvh.clip.clone().unwrap();
    let head = bvh.skeleton.find("Head").unwrap();
    let mut pose = clip.pose(1);
    pose.rot_local[head] = Quat::from_rotation_z(0.3) * pose.rot_local[head];
    clip.set_pose(1, &pose).unwrap();
    let text = write_bvh(&bvh.skeleton, Some(&clip), &bvh.export_options());
    let again = parse(&text, &BvhImportOptions::default());
    assert_eq!(
        again.info.channels.joints[head].len(),
        3,
        "{:?}",
        again.info.channels.joints[head]
    );
    let a = fk_clip(&bvh.skeleton, &clip);
    let b = fk_clip(&again.skeleton, again.clip.as_ref().unwrap());
    for (p, q) in a.pos.iter().zip(&b.pos) {
        assert_close(*p, *q, 1e-5, "grown layout");
    }
}

#[test]
fn names_are_made_safe_on_export() {
    let joints = vec![
        inbetween_core::Joint {
            name: "a b".into(),
            parent: None,
            offset: Vec3::ZERO,
            end_site: None,
        },
        inbetween_core::Joint {
            name: "a_b".into(),
            parent: Some(0),
            offset: Vec3::Y,
            end_site: None,
        },
        inbetween_core::Joint {
            name: "{}".into(),
            parent: Some(1),
            offset: Vec3::Y,
            end_site: None,
        },
    ];
    let skeleton = Skeleton::new(joints).unwrap();
    let again = parse(
        &write_bvh(&skeleton, None, &BvhExportOptions::default()),
        &opts_metres(),
    );
    let names: Vec<&str> = again
        .skeleton
        .joints()
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(names, ["a_b", "a_b_2", "__"]);
}

#[test]
fn orders_and_axes_parse() {
    assert_eq!("zyx".parse::<RotationOrder>(), Ok(RotationOrder::ZYX));
    assert!("ZZX".parse::<RotationOrder>().is_err());
    assert_eq!(
        Channel::parse("yROTATION"),
        Some(Channel::Rotation(Axis::Y))
    );
    assert_eq!(Channel::parse("Wposition"), None);
    assert_eq!(Channel::Position(Axis::Z).to_string(), "Zposition");
}

#[test]
fn save_writes_atomically_and_reports_io_errors() {
    let bvh = parse(&varied_file(), &BvhImportOptions::default());
    let dir = std::env::temp_dir().join(format!("inbetween-bvh-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("out.bvh");
    save_bvh(
        &path,
        &bvh.skeleton,
        bvh.clip.as_ref(),
        &bvh.export_options(),
    )
    .unwrap();
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["out.bvh"], "no temporary file is left behind");
    let again = load_bvh(&path, &BvhImportOptions::default()).unwrap();
    assert_eq!(again.info.channels, bvh.info.channels);
    std::fs::remove_dir_all(&dir).unwrap();

    let missing = dir.join("no/such/dir/out.bvh");
    let err = save_bvh(
        &missing,
        &bvh.skeleton,
        bvh.clip.as_ref(),
        &bvh.export_options(),
    )
    .unwrap_err();
    assert!(
        matches!(err, BvhError::Io { .. }) && err.to_string().contains("out.bvh"),
        "{err}"
    );
    let other = parse(&two_joint_chain("ZXY", [0.0; 3]), &opts_metres());
    let err = save_bvh(
        &path,
        &bvh.skeleton,
        other.clip.as_ref(),
        &BvhExportOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(err, BvhError::Clip { .. }), "{err}");
}

#[test]
fn repeated_rotation_channels_export_as_three_axes() {
    // Found by the fuzzer: `Xrotation` twice and no `Yposition` used to pass for a layout that
    // could hold a moving y, so the exported file lost it.
    let text = "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Xrotation Zposition Zrotation Xrotation Yrotation\n\
        JOINT B\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.1\n1 10 2 20 30 40\n3 -10 4 5 6 7\n";
    let z_up = BvhImportOptions {
        up: Some(Axis::Z),
        ..opts_metres()
    };
    let bvh = parse(text, &z_up);
    assert_eq!(bvh.info.channels.joints[0].len(), 6);
    let again = parse(
        &write_bvh(&bvh.skeleton, bvh.clip.as_ref(), &bvh.export_options()),
        &opts_metres(),
    );
    for t in 0..2 {
        for (p, q) in positions(&bvh, t).iter().zip(positions(&again, t)) {
            assert_close(*p, q, 1e-5, "repeated axes");
        }
    }
}

#[test]
fn tiny_frame_times_survive_export() {
    let text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nMOTION\nFrames: 1\n\
        Frame Time: 1.2345678e-4\n1\n";
    let bvh = parse(text, &opts_metres());
    for opts in [bvh.export_options(), BvhExportOptions::default()] {
        let again = parse(
            &write_bvh(&bvh.skeleton, bvh.clip.as_ref(), &opts),
            &opts_metres(),
        );
        let ratio = again.info.frame_time_secs / 1.2345678e-4;
        assert!((ratio - 1.0).abs() < 1e-6, "{}", again.info.frame_time_secs);
    }
    // Past the limits of a frame rate (10,000 fps) a frame time is refused, naming the limit.
    let err = parse_bvh(
        &text.replace("1.2345678e-4", "1.5e-12"),
        "t.bvh",
        &opts_metres(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("frame rate"), "{err}");
}
