//! CMU's own ASF/AMC files against the BVH release of the same captures (`cmu_mb/`), and the
//! anatomy of the imported skeletons.
//!
//! The data is found through `INBETWEEN_DATA` (default `../shared/data` beside the project); the
//! tests skip with a message where it is absent.

#[path = "support/data_dir.rs"]
mod data_dir;

use glam::{Quat, Vec3};
use inbetween_core::anatomy::Anatomy;
use inbetween_core::kinematics::fk_clip;
use inbetween_io::{LoadOptions, Motion, load_motion};

/// The joints of CMU's ASF (a joint is where its bone starts, named by the bone) and of the
/// MotionBuilder-friendly BVH release that sit at the same place and turn with the same bone.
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

fn load(path: &std::path::Path, opts: &LoadOptions) -> Motion {
    load_motion(path, opts).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

struct Figures {
    mean: f32,
    max: f32,
}

fn stats(values: impl Iterator<Item = f32>) -> Figures {
    let (mut sum, mut n, mut max) = (0.0_f64, 0_usize, 0.0_f32);
    for v in values {
        sum += f64::from(v);
        n += 1;
        max = max.max(v);
    }
    Figures {
        mean: (sum / n.max(1) as f64) as f32,
        max,
    }
}

#[test]
fn amc_matches_the_motionbuilder_release() {
    let dir = match data_dir::existing_data_dir() {
        Ok(dir) => dir,
        Err(why) => return eprintln!("{why}"),
    };
    for trial in ["02_01", "05_06"] {
        let amc = load(
            &dir.join(format!("cmu_asfamc/{trial}.amc")),
            &LoadOptions::default(),
        );
        let bvh = load(
            &dir.join(format!("cmu_mb/{trial}.bvh")),
            &LoadOptions {
                metres_per_unit: Some(0.056_444),
                ..LoadOptions::default()
            },
        );
        let (ca, cb) = (&amc.clips[0].clip, &bvh.clips[0].clip);
        eprintln!("{trial}: frames amc {} bvh {}, fps {} {}", ca.frames(), cb.frames(), ca.fps(), cb.fps());
        let ga = fk_clip(&amc.skeleton, ca);
        let gb = fk_clip(&bvh.skeleton, cb);
        let pairs: Vec<(usize, usize)> = ASF_TO_MB
            .iter()
            .map(|(a, b)| {
                (
                    amc.skeleton.find(a).unwrap_or_else(|| panic!("no {a}")),
                    bvh.skeleton.find(b).unwrap_or_else(|| panic!("no {b}")),
                )
            })
            .collect();
        let frames = ca.frames().min(cb.frames());
        let pos = stats((0..frames).flat_map(|t| {
            let (pa, pb) = (ga.frame_pos(t), gb.frame_pos(t));
            pairs.iter().map(move |&(a, b)| (pa[a] - pb[b]).length())
        }));
        let rel = stats((0..frames).flat_map(|t| {
            let (pa, pb) = (ga.frame_pos(t), gb.frame_pos(t));
            pairs
                .iter()
                .map(move |&(a, b)| ((pa[a] - pa[0]) - (pb[b] - pb[0])).length())
        }));
        let rot = stats((0..frames).flat_map(|t| {
            let (ra, rb) = (ga.frame_rot(t), gb.frame_rot(t));
            pairs.iter().map(move |&(a, b)| {
                let d: Quat = ra[a].inverse() * rb[b];
                2.0 * d.w.abs().min(1.0).acos().to_degrees()
            })
        }));
        // Bone directions: the rotation carried by a joint turns the bone to its child.
        let dir_err = stats((0..frames).flat_map(|t| {
            let (pa, pb) = (ga.frame_pos(t), gb.frame_pos(t));
            let amc_s = &amc.skeleton;
            let bvh_s = &bvh.skeleton;
            pairs.iter().filter_map(move |&(a, b)| {
                let ca = amc_s.children(a).first()?;
                let cb = bvh_s.children(b).first()?;
                let (va, vb): (Vec3, Vec3) = (pa[*ca] - pa[a], pb[*cb] - pb[b]);
                if va.length() < 1e-3 || vb.length() < 1e-3 {
                    return None;
                }
                Some(va.normalize().dot(vb.normalize()).clamp(-1.0, 1.0).acos().to_degrees())
            })
        }));
        for &(a, b) in &pairs {
            let per = stats((0..frames).filter_map(|t| {
                let (pa, pb) = (ga.frame_pos(t), gb.frame_pos(t));
                let ca = amc.skeleton.children(a).first()?;
                let cb = bvh.skeleton.children(b).first()?;
                let (va, vb): (Vec3, Vec3) = (pa[*ca] - pa[a], pb[*cb] - pb[b]);
                if va.length() < 1e-3 || vb.length() < 1e-3 {
                    return None;
                }
                Some(va.normalize().dot(vb.normalize()).clamp(-1.0, 1.0).acos().to_degrees())
            }));
            let pe = stats((0..frames).map(|t| (ga.frame_pos(t)[a] - ga.frame_pos(t)[0] - gb.frame_pos(t)[b] + gb.frame_pos(t)[0]).length()));
            eprintln!("  {:12} dir {:.2}/{:.2} rel pos {:.3}/{:.3}", amc.skeleton.joint(a).name, per.mean, per.max, pe.mean, pe.max);
        }
        eprintln!(
            "{trial}: position {:.4}/{:.4} m, root-relative {:.4}/{:.4} m, global rotation {:.2}/{:.2}°, bone direction {:.2}/{:.2}°",
            pos.mean, pos.max, rel.mean, rel.max, rot.mean, rot.max, dir_err.mean, dir_err.max
        );
    }
}
