//! Every skeleton of the shared data is read as a human body the way a person would read it:
//! the joints, valid joints, group counts, pairs and end effectors that README's table shows.
//!
//! The data is found through `INBETWEEN_DATA` (default `../shared/data` beside the project); the
//! test skips with a message where it is absent.

#[path = "support/data_dir.rs"]
mod data_dir;

use inbetween_core::anatomy::Anatomy;
use inbetween_io::{LoadOptions, load_motion};

struct Expected {
    file: &'static str,
    joints: usize,
    valid: usize,
    /// spine+head, left arm, right arm, left leg, right leg.
    groups: [usize; 5],
    pairs: usize,
    /// left hand, right hand, left foot, right foot.
    effectors: [&'static str; 4],
    /// left and right ankle (the foot, or the joint a toe hangs from).
    ankles: [&'static str; 2],
}

const EXPECTED: &[Expected] = &[
    Expected {
        file: "cmu_daz/02_01.bvh",
        joints: 43,
        valid: 23,
        groups: [7, 4, 4, 4, 4],
        pairs: 9,
        effectors: ["lHand", "rHand", "lFoot", "rFoot"],
        ankles: ["lFoot", "rFoot"],
    },
    Expected {
        file: "cmu_mb/02_01.bvh",
        joints: 31,
        valid: 22,
        groups: [4, 4, 4, 5, 5],
        pairs: 9,
        effectors: ["LeftHand", "RightHand", "LeftToeBase", "RightToeBase"],
        ankles: ["LeftFoot", "RightFoot"],
    },
    Expected {
        file: "cmu_asfnames/16_01.bvh",
        joints: 31,
        valid: 23,
        groups: [5, 4, 4, 5, 5],
        pairs: 9,
        effectors: ["lwrist", "rwrist", "ltoes", "rtoes"],
        ankles: ["lfoot", "rfoot"],
    },
    Expected {
        file: "bandai/dataset1/dataset-1_bow_active_001.bvh",
        joints: 22,
        valid: 20,
        groups: [4, 4, 4, 4, 4],
        pairs: 8,
        effectors: ["Hand_L", "Hand_R", "Toes_L", "Toes_R"],
        ankles: ["Foot_L", "Foot_R"],
    },
    Expected {
        file: "gltf/RobotExpressive.glb",
        joints: 43,
        valid: 18,
        groups: [6, 4, 4, 2, 2],
        pairs: 6,
        effectors: ["Palm2L", "Palm2R", "LowerLegL", "LowerLegR"],
        ankles: ["LowerLegL", "LowerLegR"],
    },
    Expected {
        file: "gltf/CesiumMan.glb",
        joints: 19,
        valid: 19,
        groups: [5, 3, 3, 4, 4],
        pairs: 7,
        effectors: [
            "Skeleton_arm_joint_L__2_",
            "Skeleton_arm_joint_R__3_",
            "leg_joint_L_5",
            "leg_joint_R_5",
        ],
        ankles: ["leg_joint_L_5", "leg_joint_R_5"],
    },
];

#[test]
fn every_shared_skeleton_is_classified() {
    let dir = match data_dir::existing_data_dir() {
        Ok(dir) => dir,
        Err(why) => return eprintln!("{why}"),
    };
    for e in EXPECTED {
        let motion = load_motion(&dir.join(e.file), &LoadOptions::default())
            .unwrap_or_else(|err| panic!("{}: {err}", e.file));
        let s = &motion.skeleton;
        let a = Anatomy::analyse(s).unwrap_or_else(|err| panic!("{}: {err}", e.file));
        let name = |j: usize| s.joint(j).name.as_str();
        assert_eq!(s.len(), e.joints, "{}: joints", e.file);
        assert_eq!(a.valid_joints().len(), e.valid, "{}: valid joints", e.file);
        assert_eq!(a.group_counts(), e.groups, "{}: group counts", e.file);
        assert_eq!(a.pairs.len(), e.pairs, "{}: pairs", e.file);
        let ee = a.end_effectors;
        let found = [
            name(ee.left_hand),
            name(ee.right_hand),
            name(ee.left_foot),
            name(ee.right_foot),
        ];
        assert_eq!(found, e.effectors, "{}: end effectors", e.file);
        let ankles = [name(ee.left_ankle), name(ee.right_ankle)];
        assert_eq!(ankles, e.ankles, "{}: ankles", e.file);
        // Every pair is (left, right) and sits in mirrored groups.
        for &(l, r) in &a.pairs {
            let (gl, gr) = (a.group[l].map(|g| g.index()), a.group[r].map(|g| g.index()));
            assert!(
                gl == gr && gl == Some(0)
                    || gl.zip(gr).is_some_and(|(x, y)| y == x + 1 && x % 2 == 1),
                "{}: pair {}/{} in groups {gl:?}/{gr:?}",
                e.file,
                name(l),
                name(r)
            );
        }
        // In the first frame, left limbs are on +x of the hips more often than not (left is +X).
        if let Some(c) = motion.clips.first() {
            let g = inbetween_core::kinematics::fk_clip(s, &c.clip);
            let p = g.frame_pos(0);
            let x = |j: usize| p[j].x - p[a.pelvis].x;
            let facing_ok =
                x(ee.left_foot) > x(ee.right_foot) || x(ee.left_hand) > x(ee.right_hand);
            assert!(
                facing_ok,
                "{}: left limbs should be at +x in frame 0",
                e.file
            );
        }
    }
}
