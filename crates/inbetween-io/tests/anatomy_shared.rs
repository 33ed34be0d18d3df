//! Every skeleton of the shared data is read as a human body the way a person would read it:
//! the joints, valid joints, group counts, pairs and end effectors that docs/SKELETONS.md lists.
//!
//! The data is found through `INBETWEEN_DATA` (default `../shared/data` beside the project); the
//! test skips with a message where it is absent.

#[path = "support/data_dir.rs"]
mod data_dir;

use inbetween_core::anatomy::Anatomy;
use inbetween_core::body_map::BodyMap;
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
    neck: &'static str,
    /// Left arm: clavicle (or `-`), upper arm, forearm, hand.
    left_arm: [&'static str; 4],
    /// Left leg: hip helper (or `-`), thigh, shin, foot; toe (or `-`).
    left_leg: [&'static str; 5],
    /// Joints left out (outside the body's chains: helpers above the hips, fingers, IK targets).
    outside: usize,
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
        neck: "neck",
        left_arm: ["lCollar", "lShldr", "lForeArm", "lHand"],
        left_leg: ["lButtock", "lThigh", "lShin", "lFoot", "-"],
        outside: 20,
    },
    Expected {
        file: "cmu_mb/02_01.bvh",
        joints: 31,
        valid: 22,
        groups: [4, 4, 4, 5, 5],
        pairs: 9,
        effectors: ["LeftHand", "RightHand", "LeftToeBase", "RightToeBase"],
        ankles: ["LeftFoot", "RightFoot"],
        neck: "Neck",
        left_arm: ["LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"],
        left_leg: [
            "LHipJoint",
            "LeftUpLeg",
            "LeftLeg",
            "LeftFoot",
            "LeftToeBase",
        ],
        outside: 6,
    },
    Expected {
        file: "cmu_asfnames/16_01.bvh",
        joints: 31,
        valid: 23,
        groups: [5, 4, 4, 5, 5],
        pairs: 9,
        effectors: ["lwrist", "rwrist", "ltoes", "rtoes"],
        ankles: ["lfoot", "rfoot"],
        neck: "lowerneck",
        left_arm: ["lclavicle", "lhumerus", "lradius", "lwrist"],
        left_leg: ["lhipjoint", "lfemur", "ltibia", "lfoot", "ltoes"],
        outside: 6,
    },
    Expected {
        file: "bandai/dataset1/dataset-1_bow_active_001.bvh",
        joints: 22,
        valid: 20,
        groups: [4, 4, 4, 4, 4],
        pairs: 8,
        effectors: ["Hand_L", "Hand_R", "Toes_L", "Toes_R"],
        ankles: ["Foot_L", "Foot_R"],
        neck: "Neck",
        left_arm: ["Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L"],
        left_leg: ["-", "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L"],
        outside: 1,
    },
    Expected {
        file: "gltf/RobotExpressive.glb",
        joints: 43,
        valid: 18,
        groups: [6, 4, 4, 2, 2],
        pairs: 6,
        effectors: ["Palm1L", "Palm1R", "LowerLegL", "LowerLegR"],
        ankles: ["LowerLegL", "LowerLegR"],
        neck: "Neck",
        left_arm: ["ShoulderL", "UpperArmL", "LowerArmL", "Palm1L"],
        left_leg: ["-", "UpperLegL", "LowerLegL", "LowerLegL", "-"],
        outside: 25,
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
        neck: "Skeleton_neck_joint_1",
        left_arm: [
            "-",
            "Skeleton_arm_joint_L__4_",
            "Skeleton_arm_joint_L__3_",
            "Skeleton_arm_joint_L__2_",
        ],
        left_leg: [
            "leg_joint_L_1",
            "leg_joint_L_2",
            "leg_joint_L_3",
            "leg_joint_L_5",
            "-",
        ],
        outside: 0,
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
        let or_dash = |j: Option<usize>| j.map_or("-", name);
        assert_eq!(a.neck.map(name), Some(e.neck), "{}: neck", e.file);
        let arm = a.limbs.left_arm;
        assert_eq!(
            [
                or_dash(arm.root),
                name(arm.upper),
                name(arm.lower),
                name(arm.end)
            ],
            e.left_arm,
            "{}: left arm",
            e.file
        );
        let leg = a.limbs.left_leg;
        assert_eq!(
            [
                or_dash(leg.root),
                name(leg.upper),
                name(leg.lower),
                name(leg.end),
                or_dash(leg.tip)
            ],
            e.left_leg,
            "{}: left leg",
            e.file
        );
        assert_eq!(a.outside.len(), e.outside, "{}: joints left out", e.file);
        // A body map of the guess reads the skeleton the same.
        let map = BodyMap::from_anatomy(s, &a);
        let b = Anatomy::from_body_map(s, &map).unwrap_or_else(|err| panic!("{}: {err}", e.file));
        assert_eq!(
            (
                &b.group,
                &b.pairs,
                &b.end_effectors,
                &b.tails,
                &b.valid,
                &b.limbs,
                &b.outside
            ),
            (
                &a.group,
                &a.pairs,
                &a.end_effectors,
                &a.tails,
                &a.valid,
                &a.limbs,
                &a.outside
            ),
            "{}: the body map reads it the same",
            e.file
        );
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
            // Read with its motion: the same body (Bandai's zero pose lies along x, so it is
            // read from frame 0, and says so).
            let with_clip = Anatomy::analyse_clip(s, &c.clip).unwrap();
            assert_eq!(
                (&with_clip.group, &with_clip.limbs, &with_clip.tails),
                (&a.group, &a.limbs, &a.tails),
                "{}: read with its clip",
                e.file
            );
            if e.file.starts_with("bandai") {
                assert!(
                    with_clip
                        .warnings
                        .iter()
                        .any(|w| w.contains("read from frame 0")),
                    "{:?}",
                    with_clip.warnings
                );
            }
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
