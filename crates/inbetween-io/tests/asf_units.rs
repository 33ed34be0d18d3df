//! Units and conventions of small hand-written ASF/AMC pairs: radians read as degrees do, the
//! root's preset position moves every joint, `--units` overrides `:units length`, dofs apply in
//! their listed order, and the frame rate is the option's or 120.

use glam::Vec3;
use inbetween_core::kinematics::fk_clip;
use inbetween_io::asf::{AmcFile, AmcImportOptions, parse_asf_amc};

fn asf(angle: &str, position: &str, dofs: &str, axis: &str) -> String {
    format!(
        ":units\n length 0.5\n angle {angle}\n:root\n order TX TY TZ RX RY RZ\n axis XYZ\n position {position}\n orientation 0 0 0\n\
:bonedata\n begin\n  name a\n  direction 0 1 0\n  length 2\n  axis {axis} XYZ\n  dof {dofs}\n end\n begin\n  name b\n  direction 1 0 0\n  length 1\n  axis 0 0 0 XYZ\n  dof rz\n end\n\
:hierarchy\n begin\n  root a\n  a b\n end\n"
    )
}

fn import(asf: &str, amc: &str, opts: &AmcImportOptions) -> AmcFile {
    parse_asf_amc(asf, "t.asf", amc, "t.amc", opts).unwrap_or_else(|e| panic!("{e}"))
}

/// Global joint positions of frame 0, and the tip of `b`.
fn positions(file: &AmcFile) -> Vec<Vec3> {
    let clip = file.clip.as_ref().expect("a clip");
    let g = fk_clip(&file.skeleton, clip);
    let mut out = g.frame_pos(0).to_vec();
    let b = file.skeleton.find("b").expect("b");
    out.push(out[b] + g.frame_rot(0)[b] * file.skeleton.joint(b).end_site.expect("tip"));
    out
}

fn close(a: &[Vec3], b: &[Vec3]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| (*p - *q).length() < 1e-5)
}

#[test]
fn radians_read_as_degrees_do() {
    let deg = import(
        &asf("deg", "0 0 0", "rx ry rz", "10 20 30"),
        ":DEGREES\n1\nroot 1 2 3 10 -20 30\na 15 -25 35\nb 45\n",
        &AmcImportOptions::default(),
    );
    let r = |d: f64| d.to_radians().to_string();
    let rad_asf = asf(
        "rad",
        "0 0 0",
        "rx ry rz",
        &format!("{} {} {}", r(10.0), r(20.0), r(30.0)),
    );
    let amc = format!(
        "1\nroot 1 2 3 {} {} {}\na {} {} {}\nb {}\n",
        r(10.0),
        r(-20.0),
        r(30.0),
        r(15.0),
        r(-25.0),
        r(35.0),
        r(45.0)
    );
    // No `:RADIANS` header: the ASF's `angle rad` decides.
    let rad = import(&rad_asf, &amc, &AmcImportOptions::default());
    assert!(close(&positions(&deg), &positions(&rad)));
    assert!(rad.info.radians && !deg.info.radians);
    // Degrees read as radians would differ: the check can fail.
    let wrong = import(
        &asf("deg", "0 0 0", "rx ry rz", "10 20 30"),
        ":RADIANS\n1\nroot 1 2 3 10 -20 30\na 15 -25 35\nb 45\n",
        &AmcImportOptions::default(),
    );
    assert!(!close(&positions(&deg), &positions(&wrong)));
}

#[test]
fn units_position_preset_and_frame_rate() {
    let amc = "1\nroot 1 2 3 0 0 0\na 0 0 0\nb 0\n";
    let plain = import(
        &asf("deg", "0 0 0", "rx ry rz", "0 0 0"),
        amc,
        &AmcImportOptions::default(),
    );
    let m = 0.0254 / 0.5;
    let p = positions(&plain);
    // Rest pose: root at the translation, `a` on it, `b` 2 units up, b's tip 1 unit along +x.
    let expected = [
        Vec3::new(1.0, 2.0, 3.0) * m as f32,
        Vec3::new(1.0, 2.0, 3.0) * m as f32,
        Vec3::new(1.0, 4.0, 3.0) * m as f32,
        Vec3::new(2.0, 4.0, 3.0) * m as f32,
    ];
    assert!(close(&p, &expected), "{p:?}");
    assert_eq!(plain.info.fps, 120.0);
    assert!(!plain.info.fps_given);
    // The preset position is added to every frame.
    let moved = import(
        &asf("deg", "10 0 -5", "rx ry rz", "0 0 0"),
        amc,
        &AmcImportOptions::default(),
    );
    let shift = Vec3::new(10.0, 0.0, -5.0) * m as f32;
    let q: Vec<Vec3> = p.iter().map(|v| *v + shift).collect();
    assert!(close(&positions(&moved), &q));
    // Units and frame rate from the options.
    let opts = AmcImportOptions {
        metres_per_unit: Some(0.01),
        fps: Some(30.0),
        ..AmcImportOptions::default()
    };
    let cm = import(&asf("deg", "0 0 0", "rx ry rz", "0 0 0"), amc, &opts);
    let scaled: Vec<Vec3> = p.iter().map(|v| *v * (0.01 / m as f32)).collect();
    assert!(close(&positions(&cm), &scaled));
    assert_eq!(cm.clip.as_ref().map(inbetween_core::Clip::fps), Some(30.0));
    assert!(cm.info.warnings.iter().all(|w| !w.contains("frame rate")));
}

#[test]
fn dofs_apply_in_their_listed_order() {
    // `rx rz`: X first, then Z (R = Rz · Rx); `rz rx` the other way round. 90° each, so the two
    // orders put b's tip in different places.
    let amc_xz = "1\nroot 0 0 0 0 0 0\na 90 90\nb 0\n";
    let xz = import(
        &asf("deg", "0 0 0", "rx rz", "0 0 0"),
        amc_xz,
        &AmcImportOptions::default(),
    );
    let zx = import(
        &asf("deg", "0 0 0", "rz rx", "0 0 0"),
        amc_xz,
        &AmcImportOptions::default(),
    );
    let (pxz, pzx) = (positions(&xz), positions(&zx));
    let m = (0.0254 / 0.5) as f32;
    // Rz(90)·Rx(90): Rx(90) takes +y to +z and keeps +x, Rz(90) takes +x to +y; so a's bone
    // (0, 2, 0) ends at (0, 0, 2), where b sits, and b's tip (1, 0, 0) adds (0, 1, 0).
    assert!(
        close(
            &pxz[2..],
            &[Vec3::new(0.0, 0.0, 2.0) * m, Vec3::new(0.0, 1.0, 2.0) * m]
        ),
        "{pxz:?}"
    );
    // Rx(90)·Rz(90): +y → Rz → −x → Rx → −x; +x → Rz → +y → Rx → +z.
    assert!(
        close(
            &pzx[2..],
            &[Vec3::new(-2.0, 0.0, 0.0) * m, Vec3::new(-2.0, 0.0, 1.0) * m]
        ),
        "{pzx:?}"
    );
}
