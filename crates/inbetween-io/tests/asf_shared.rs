//! CMU's own ASF/AMC files (`cmu_asfamc/`) against CMU's viewer algorithm, against the BVH
//! release of the same captures (`cmu_mb/`), and through the anatomy.
//!
//! The MotionBuilder-friendly release is not a plain conversion: both of its files carry one
//! fixed skeleton (the same offsets in `02_01.bvh` and `05_06.bvh`, a thorax and wrists of zero
//! length), and its root translation is the AMC's times a per-subject factor. So the test measures
//! the global position difference (printed) and checks what the two releases share: the frame
//! alignment, the units and the root channels (the root's path, up to that factor, within 1 cm),
//! and the bone directions of the bones whose rest direction both skeletons share.
//!
//! The data is found through `INBETWEEN_DATA` (default `../shared/data` beside the project); the
//! tests skip with a message where it is absent.

#[path = "support/data_dir.rs"]
mod data_dir;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3, Vec3};
use inbetween_core::anatomy::Anatomy;
use inbetween_core::kinematics::{GlobalMotion, fk_clip};
use inbetween_io::asf::{AsfSkeleton, RootChannel, load_asf};
use inbetween_io::bvh::Axis;
use inbetween_io::{LoadOptions, Motion, load_motion};

/// CMU's ASF bone names and the MotionBuilder-friendly BVH release's joint names. A core joint
/// of the ASF import is where its bone starts, named by the bone; each pair sits at the same
/// place and turns with the same bone (`upperback` is the BVH's `Spine`: both start at the end of
/// the lower back).
const ASF_TO_MB: &[(&str, &str)] = &[
    ("root", "Hips"),
    ("lhipjoint", "LHipJoint"),
    ("lfemur", "LeftUpLeg"),
    ("ltibia", "LeftLeg"),
    ("lfoot", "LeftFoot"),
    ("ltoes", "LeftToeBase"),
    ("rhipjoint", "RHipJoint"),
    ("rfemur", "RightUpLeg"),
    ("rtibia", "RightLeg"),
    ("rfoot", "RightFoot"),
    ("rtoes", "RightToeBase"),
    ("lowerback", "LowerBack"),
    ("upperback", "Spine"),
    ("thorax", "Spine1"),
    ("lowerneck", "Neck"),
    ("upperneck", "Neck1"),
    ("head", "Head"),
    ("lclavicle", "LeftShoulder"),
    ("lhumerus", "LeftArm"),
    ("lradius", "LeftForeArm"),
    ("lwrist", "LeftHand"),
    ("lhand", "LeftFingerBase"),
    ("lfingers", "LeftHandIndex1"),
    ("lthumb", "LThumb"),
    ("rclavicle", "RightShoulder"),
    ("rhumerus", "RightArm"),
    ("rradius", "RightForeArm"),
    ("rwrist", "RightHand"),
    ("rhand", "RightFingerBase"),
    ("rfingers", "RightHandIndex1"),
    ("rthumb", "RThumb"),
];

const TRIALS: [&str; 2] = ["02_01", "05_06"];

/// Metres per unit of the MotionBuilder release (CMU's unit: 1/0.45 inch).
const CMU_UNIT: f32 = 0.056_444;

/// Loads with the file's own heights: these tests compare readers, not where they put the floor.
fn load(path: &Path, opts: &LoadOptions) -> Motion {
    let opts = LoadOptions {
        floor: inbetween_io::FloorPlacement::AsInFile,
        ..opts.clone()
    };
    load_motion(path, &opts).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

struct Figures {
    mean: f64,
    max: f64,
}

fn stats(values: impl Iterator<Item = f64>) -> Figures {
    let (mut sum, mut n, mut max) = (0.0_f64, 0_usize, 0.0_f64);
    for v in values {
        sum += v;
        n += 1;
        max = max.max(v);
    }
    assert!(n > 0, "nothing to compare");
    Figures {
        mean: sum / n as f64,
        max,
    }
}

fn angle_deg(a: Vec3, b: Vec3) -> f64 {
    f64::from(a.normalize().dot(b.normalize()).clamp(-1.0, 1.0))
        .acos()
        .to_degrees()
}

/// Pairs of joints (ASF import, BVH) by [`ASF_TO_MB`].
fn pairs(amc: &Motion, bvh: &Motion) -> Vec<(usize, usize)> {
    ASF_TO_MB
        .iter()
        .map(|(a, b)| {
            (
                amc.skeleton.find(a).unwrap_or_else(|| panic!("no {a}")),
                bvh.skeleton.find(b).unwrap_or_else(|| panic!("no {b}")),
            )
        })
        .collect()
}

/// Bones (joint → its first child) whose rest directions agree within 1° in both skeletons.
fn shared_bones(amc: &Motion, bvh: &Motion) -> Vec<(usize, usize, usize, usize)> {
    let (ra, rb) = (
        inbetween_core::kinematics::rest_positions(&amc.skeleton),
        inbetween_core::kinematics::rest_positions(&bvh.skeleton),
    );
    let index: HashMap<usize, usize> = pairs(amc, bvh).into_iter().collect();
    pairs(amc, bvh)
        .into_iter()
        .filter_map(|(a, b)| {
            let ca = *amc.skeleton.children(a).first()?;
            let cb = *index.get(&ca)?;
            let (va, vb) = (ra[ca] - ra[a], rb[cb] - rb[b]);
            (va.length() > 1e-3 && vb.length() > 1e-3 && angle_deg(va, vb) < 1.0)
                .then_some((a, ca, b, cb))
        })
        .collect()
}

/// Mean and max angle between the global directions of the shared bones, every frame.
fn bone_direction_error(
    bones: &[(usize, usize, usize, usize)],
    ga: &GlobalMotion,
    gb: &GlobalMotion,
    frames: usize,
) -> Figures {
    stats((0..frames).flat_map(|t| {
        let (pa, pb) = (ga.frame_pos(t), gb.frame_pos(t));
        bones
            .iter()
            .map(move |&(a, ca, b, cb)| angle_deg(pa[ca] - pa[a], pb[cb] - pb[b]))
    }))
}

/// The ASF with every bone's `axis` frame inverted (`a b c XYZ` → `-a -b -c ZYX`): the reading
/// `C⁻¹ · M · C` instead of `C · M · C⁻¹`, written to a temporary file.
fn inverted_axes(asf: &Path, trial: &str) -> PathBuf {
    let text = std::fs::read_to_string(asf).expect("read asf");
    let mut out = String::new();
    for line in text.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.len() == 5 && words[0] == "axis" && words[4] == "XYZ" {
            let neg = |w: &str| -w.parse::<f64>().expect("angle");
            out.push_str(&format!(
                "axis {} {} {} ZYX\n",
                neg(words[1]),
                neg(words[2]),
                neg(words[3])
            ));
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    let path = std::env::temp_dir().join(format!(
        "inbetween-asf-inverted-{}-{trial}.asf",
        std::process::id()
    ));
    std::fs::write(&path, out).expect("write asf");
    path
}

#[test]
fn amc_matches_the_motionbuilder_release() {
    let dir = match data_dir::existing_data_dir() {
        Ok(dir) => dir,
        Err(why) => return eprintln!("{why}"),
    };
    for trial in TRIALS {
        let amc_path = dir.join(format!("cmu_asfamc/{trial}.amc"));
        let amc = load(&amc_path, &LoadOptions::default());
        let bvh = load(
            &dir.join(format!("cmu_mb/{trial}.bvh")),
            &LoadOptions {
                metres_per_unit: Some(CMU_UNIT),
                ..LoadOptions::default()
            },
        );
        let (ca, cb) = (&amc.clips[0].clip, &bvh.clips[0].clip);
        // The same frames (AMC frame 1 is BVH frame 0), at CMU's 120 fps.
        assert_eq!(ca.frames(), cb.frames(), "{trial}: frames");
        assert_eq!(ca.fps(), 120.0);
        assert!((cb.fps() - 120.0).abs() < 0.01, "{trial}: {}", cb.fps());
        let frames = ca.frames();
        let (ga, gb) = (fk_clip(&amc.skeleton, ca), fk_clip(&bvh.skeleton, cb));

        // The root's path: the BVH's is the AMC's times one factor (least squares), within 1 cm.
        let (ra, rb) = (ca.root_positions(), cb.root_positions());
        let k = ra
            .iter()
            .zip(rb)
            .map(|(a, b)| f64::from(a.dot(*b)))
            .sum::<f64>()
            / ra.iter()
                .map(|a| f64::from(a.length_squared()))
                .sum::<f64>();
        let root = stats(
            ra.iter()
                .zip(rb)
                .map(|(a, b)| f64::from((*a * k as f32 - *b).length())),
        );
        assert!(root.max < 0.01, "{trial}: root path off by {} m", root.max);
        assert!((1.0..1.1).contains(&k), "{trial}: root factor {k}");

        // Global joint positions, as they are: the figure the skeletons' difference allows.
        let joint_pairs = pairs(&amc, &bvh);
        let pos = stats((0..frames).flat_map(|t| {
            let (pa, pb) = (ga.frame_pos(t), gb.frame_pos(t));
            joint_pairs
                .iter()
                .map(move |&(a, b)| f64::from((pa[a] - pb[b]).length()))
        }));

        // Bone directions of the bones both skeletons share: the axis frames and dof orders.
        let bones = shared_bones(&amc, &bvh);
        assert!(bones.len() >= 10, "{trial}: {} shared bones", bones.len());
        let dirs = bone_direction_error(&bones, &ga, &gb, frames);
        // The wrong reading of the axis frames, for contrast: the check can tell them apart.
        let wrong = load(
            &amc_path,
            &LoadOptions {
                asf: Some(inverted_axes(
                    &dir.join(format!("cmu_asfamc/{}.asf", &trial[..2])),
                    trial,
                )),
                ..LoadOptions::default()
            },
        );
        let gw = fk_clip(&wrong.skeleton, &wrong.clips[0].clip);
        let wrong_dirs = bone_direction_error(&bones, &gw, &gb, frames);
        let names: Vec<&str> = bones
            .iter()
            .map(|&(a, ..)| amc.skeleton.joint(a).name.as_str())
            .collect();
        eprintln!(
            "{trial}: {frames} frames; root path ×{k:.4} within {:.4} m; global joint positions \
             differ by {:.3} m mean, {:.3} m max; directions of {} shared bones ({}) differ by \
             {:.2}° mean, {:.2}° max (inverted axis frames: {:.2}° mean)",
            root.max,
            pos.mean,
            pos.max,
            bones.len(),
            names.join(" "),
            dirs.mean,
            dirs.max,
            wrong_dirs.mean
        );
        assert!(
            dirs.mean < 6.0,
            "{trial}: bone directions {:.2}° mean",
            dirs.mean
        );
        assert!(
            dirs.max < 25.0,
            "{trial}: bone directions {:.2}° max",
            dirs.max
        );
        assert!(
            wrong_dirs.mean > 3.0 * dirs.mean,
            "{trial}: inverted axes {:.2}° vs {:.2}°",
            wrong_dirs.mean,
            dirs.mean
        );
    }
}

/// Rotation about a fixed axis, degrees, as a matrix.
fn rot(axis: Axis, deg: f64) -> DMat3 {
    let r = deg.to_radians();
    match axis {
        Axis::X => DMat3::from_rotation_x(r),
        Axis::Y => DMat3::from_rotation_y(r),
        Axis::Z => DMat3::from_rotation_z(r),
    }
}

/// CMU's viewer, written out with matrices: for every frame of the AMC text, the global end of
/// each bone, `end = start + L · G · d` with `G = G_parent · C · M · C⁻¹`, in metres.
fn viewer_bone_ends(asf: &AsfSkeleton, amc: &str) -> Vec<Vec<DVec3>> {
    let scale = asf.metres_per_unit();
    let c: Vec<DMat3> = asf
        .bones
        .iter()
        .map(|b| {
            b.axis_order
                .iter()
                .fold(DMat3::IDENTITY, |m, &a| rot(a, b.axis[a.index()]) * m)
        })
        .collect();
    let mut frames: Vec<HashMap<String, Vec<f64>>> = Vec::new();
    for line in amc.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] => {}
            [w, ..] if w.starts_with('#') || w.starts_with(':') => {}
            [n] if n.parse::<u64>().is_ok() => frames.push(HashMap::new()),
            [name, values @ ..] => {
                let v = values.iter().map(|x| x.parse().expect("number")).collect();
                frames
                    .last_mut()
                    .expect("a frame")
                    .insert((*name).to_string(), v);
            }
        }
    }
    frames
        .iter()
        .map(|f| {
            let rv = &f["root"];
            let (mut t, mut m) = (DVec3::ZERO, DMat3::IDENTITY);
            for (ch, &v) in asf.root.order.iter().zip(rv) {
                match *ch {
                    RootChannel::Translation(a) => t[a.index()] = v,
                    RootChannel::Rotation(a) => m = rot(a, v) * m,
                }
            }
            let mut g = vec![DMat3::IDENTITY; asf.bones.len()];
            let mut end = vec![DVec3::ZERO; asf.bones.len()];
            for (i, b) in asf.bones.iter().enumerate() {
                let mut mb = DMat3::IDENTITY;
                for (axis, v) in b.dofs.iter().zip(f.get(&b.name).map_or(&[][..], |v| v)) {
                    mb = rot(*axis, *v) * mb;
                }
                let local = c[i] * mb * c[i].inverse();
                let (g_parent, start) = match b.parent {
                    None => (m, t * scale),
                    Some(p) => (g[p], end[p]),
                };
                g[i] = g_parent * local;
                end[i] = start + g[i] * (DVec3::from_array(b.direction) * b.length * scale);
            }
            end
        })
        .collect()
}

#[test]
fn amc_agrees_with_cmus_viewer() {
    let dir = match data_dir::existing_data_dir() {
        Ok(dir) => dir,
        Err(why) => return eprintln!("{why}"),
    };
    for trial in TRIALS {
        let asf = load_asf(&dir.join(format!("cmu_asfamc/{}.asf", &trial[..2]))).expect("asf");
        let amc_path = dir.join(format!("cmu_asfamc/{trial}.amc"));
        let text = std::fs::read_to_string(&amc_path).expect("amc");
        let reference = viewer_bone_ends(&asf, &text);
        let motion = load(&amc_path, &LoadOptions::default());
        let s = &motion.skeleton;
        let g = fk_clip(s, &motion.clips[0].clip);
        assert_eq!(g.frames(), reference.len());
        // A bone's end is where its children's joints sit, or its joint's end site.
        let diff = stats((0..g.frames()).flat_map(|t| {
            let (pos, rot) = (g.frame_pos(t), g.frame_rot(t));
            let reference = &reference[t];
            asf.bones.iter().enumerate().map(move |(i, b)| {
                let j = s.find(&b.name).expect("joint per bone");
                let end = match s.children(j).first() {
                    Some(&c) => pos[c],
                    None => pos[j] + rot[j] * s.joint(j).end_site.expect("end site"),
                };
                (end.as_dvec3() - reference[i]).length()
            })
        }));
        eprintln!(
            "{trial}: bone ends against CMU's viewer: {:.2e} m mean, {:.2e} m max",
            diff.mean, diff.max
        );
        assert!(diff.max < 1e-4, "{trial}: {} m", diff.max);
    }
}

#[test]
fn the_anatomy_reads_an_amc_as_the_bvh_with_asf_names() {
    let dir = match data_dir::existing_data_dir() {
        Ok(dir) => dir,
        Err(why) => return eprintln!("{why}"),
    };
    // `cmu_asfnames/` is a BVH of another subject with the ASF's bone names (its root is `hip`).
    let named = load(&dir.join("cmu_asfnames/16_01.bvh"), &LoadOptions::default());
    let na = Anatomy::analyse(&named.skeleton).expect("asfnames anatomy");
    let names = |s: &inbetween_core::Skeleton, joints: &[usize]| -> Vec<String> {
        joints
            .iter()
            .map(|&j| match s.joint(j).name.as_str() {
                "hip" => "root".to_string(),
                other => other.to_string(),
            })
            .collect()
    };
    for trial in TRIALS {
        let m = load(
            &dir.join(format!("cmu_asfamc/{trial}.amc")),
            &LoadOptions::default(),
        );
        assert_eq!(m.skeleton.len(), 31);
        let a = Anatomy::analyse(&m.skeleton).unwrap_or_else(|e| panic!("{trial}: {e}"));
        // The one difference: that BVH gives the thorax no length (its `lowerneck` sits on the
        // thorax's joint), so the thorax is no valid joint there; the ASF's thorax is 2 units.
        let mut expected_valid = names(&named.skeleton, &na.valid_joints());
        let at = expected_valid
            .iter()
            .position(|n| n == "upperback")
            .expect("upperback")
            + 1;
        expected_valid.insert(at, "thorax".into());
        assert_eq!(
            names(&m.skeleton, &a.valid_joints()),
            expected_valid,
            "{trial}: valid joints"
        );
        let mut expected_groups = na.group_counts();
        expected_groups[0] += 1;
        assert_eq!(a.group_counts(), expected_groups, "{trial}: groups");
        assert_eq!(a.pairs.len(), na.pairs.len(), "{trial}: pairs");
        assert_eq!(
            names(&m.skeleton, &a.end_effectors.all()),
            ["lwrist", "rwrist", "ltoes", "rtoes"],
            "{trial}: end effectors"
        );
        let ankles = [a.end_effectors.left_ankle, a.end_effectors.right_ankle];
        assert_eq!(
            names(&m.skeleton, &ankles),
            ["lfoot", "rfoot"],
            "{trial}: ankles"
        );
        assert!(
            (1.5..1.9).contains(&m.info.standing_height_m),
            "{}",
            m.info.standing_height_m
        );
    }
}

#[test]
fn every_shared_amc_opens() {
    let dir = match data_dir::existing_data_dir() {
        Ok(dir) => dir,
        Err(why) => return eprintln!("{why}"),
    };
    let files = inbetween_io::motion_files(&[dir.join("cmu_asfamc")]).expect("files");
    assert!(
        files
            .iter()
            .all(|f| f.extension().is_some_and(|e| e == "amc"))
    );
    assert!(files.len() >= 40, "{} files", files.len());
    for f in &files {
        let m = load(f, &LoadOptions::default());
        assert_eq!(m.clips.len(), 1, "{}", f.display());
        assert!(m.clips[0].clip.frames() > 0, "{}", f.display());
        assert!(
            m.info.warnings.iter().any(|w| w.contains("no frame rate")),
            "{}",
            f.display()
        );
    }
}
