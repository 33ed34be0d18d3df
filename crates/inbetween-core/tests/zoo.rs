//! The skeleton zoo: every rig convention of `fixtures::zoo` is read as a human body the way a
//! person would read it: the spine chain, both arms and legs (the joints a two-bone IK solver
//! rotates, twist bones skipped), hands, feet, left/right pairs and the joints left out.

use glam::{Quat, Vec3};
use inbetween_core::anatomy::{Anatomy, Limb, is_helper_name};
use inbetween_core::body_map::BodyMap;
use inbetween_core::fixtures::zoo;
use inbetween_core::kinematics::rest_positions;
use inbetween_core::{BodyGroup, Clip, Joint, Pose, Skeleton};

struct Expected {
    rig: fn() -> Skeleton,
    joints: usize,
    valid: usize,
    /// Root to head.
    spine: &'static [&'static str],
    hips: &'static str,
    neck: Option<&'static str>,
    /// Clavicle, upper arm, forearm, hand of the left arm.
    left_arm: [Option<&'static str>; 4],
    /// Thigh, shin, foot (ankle), toe of the left leg.
    left_leg: [Option<&'static str>; 4],
    pairs: usize,
    /// How many joints are left out (outside the body's chains: helpers, face, fingers, toes).
    outside: usize,
    /// Some of them, by name.
    left_out: &'static [&'static str],
}

fn cc_with_root() -> Skeleton {
    zoo::cc_base(true)
}
fn cc_without_root() -> Skeleton {
    zoo::cc_base(false)
}

const EXPECTED: &[Expected] = &[
    Expected {
        rig: zoo::ue5_manny,
        joints: 79,
        valid: 25,
        spine: &[
            "root", "pelvis", "spine_01", "spine_02", "spine_03", "spine_04", "spine_05",
            "neck_01", "neck_02", "head",
        ],
        hips: "pelvis",
        neck: Some("neck_01"),
        left_arm: [
            Some("clavicle_l"),
            Some("upperarm_l"),
            Some("lowerarm_l"),
            Some("hand_l"),
        ],
        left_leg: [
            Some("thigh_l"),
            Some("calf_l"),
            Some("foot_l"),
            Some("ball_l"),
        ],
        pairs: 8,
        outside: 54,
        left_out: &[
            "root",
            "upperarm_twist_01_l",
            "lowerarm_twist_02_r",
            "thigh_twist_01_l",
            "calf_twist_02_r",
            "ik_foot_root",
            "ik_foot_l",
            "ik_hand_gun",
            "ik_hand_r",
            "interaction",
            "center_of_mass",
            "index_01_l",
        ],
    },
    Expected {
        rig: cc_with_root,
        joints: 100,
        valid: 24,
        spine: &[
            "RL_BoneRoot",
            "CC_Base_Hip",
            "CC_Base_Waist",
            "CC_Base_Spine01",
            "CC_Base_Spine02",
            "CC_Base_NeckTwist01",
            "CC_Base_NeckTwist02",
            "CC_Base_Head",
        ],
        hips: "CC_Base_Hip",
        neck: Some("CC_Base_NeckTwist01"),
        left_arm: [
            Some("CC_Base_L_Clavicle"),
            Some("CC_Base_L_Upperarm"),
            Some("CC_Base_L_Forearm"),
            Some("CC_Base_L_Hand"),
        ],
        left_leg: [
            Some("CC_Base_L_Thigh"),
            Some("CC_Base_L_Calf"),
            Some("CC_Base_L_Foot"),
            Some("CC_Base_L_ToeBase"),
        ],
        pairs: 8,
        outside: 76,
        left_out: &[
            "RL_BoneRoot",
            "CC_Base_L_ThighTwist01",
            "CC_Base_R_ThighTwist02",
            "CC_Base_L_CalfTwist01",
            "CC_Base_L_KneeShareBone",
            "CC_Base_R_ToeBaseShareBone",
            "CC_Base_L_BigToe1",
            "CC_Base_R_PinkyToe1",
            "CC_Base_L_UpperarmTwist01",
            "CC_Base_R_ForearmTwist02",
            "CC_Base_L_ElbowShareBone",
            "CC_Base_L_RibsTwist",
            "CC_Base_R_Breast",
            "CC_Base_FacialBone",
            "CC_Base_JawRoot",
            "CC_Base_Tongue03",
            "CC_Base_Teeth01",
            "CC_Base_L_Eye",
        ],
    },
    Expected {
        rig: cc_without_root,
        joints: 99,
        valid: 24,
        spine: &[
            "CC_Base_Hip",
            "CC_Base_Waist",
            "CC_Base_Spine01",
            "CC_Base_Spine02",
            "CC_Base_NeckTwist01",
            "CC_Base_NeckTwist02",
            "CC_Base_Head",
        ],
        hips: "CC_Base_Hip",
        neck: Some("CC_Base_NeckTwist01"),
        left_arm: [
            Some("CC_Base_L_Clavicle"),
            Some("CC_Base_L_Upperarm"),
            Some("CC_Base_L_Forearm"),
            Some("CC_Base_L_Hand"),
        ],
        left_leg: [
            Some("CC_Base_L_Thigh"),
            Some("CC_Base_L_Calf"),
            Some("CC_Base_L_Foot"),
            Some("CC_Base_L_ToeBase"),
        ],
        pairs: 8,
        outside: 75,
        left_out: &[
            "CC_Base_L_ThighTwist01",
            "CC_Base_FacialBone",
            "CC_Base_R_Eye",
        ],
    },
    Expected {
        rig: zoo::mixamo,
        joints: 65,
        valid: 22,
        spine: &[
            "mixamorig:Hips",
            "mixamorig:Spine",
            "mixamorig:Spine1",
            "mixamorig:Spine2",
            "mixamorig:Neck",
            "mixamorig:Head",
        ],
        hips: "mixamorig:Hips",
        neck: Some("mixamorig:Neck"),
        left_arm: [
            Some("mixamorig:LeftShoulder"),
            Some("mixamorig:LeftArm"),
            Some("mixamorig:LeftForeArm"),
            Some("mixamorig:LeftHand"),
        ],
        left_leg: [
            Some("mixamorig:LeftUpLeg"),
            Some("mixamorig:LeftLeg"),
            Some("mixamorig:LeftFoot"),
            Some("mixamorig:LeftToeBase"),
        ],
        pairs: 8,
        outside: 43,
        left_out: &[
            "mixamorig:HeadTop_End",
            "mixamorig:LeftToe_End",
            "mixamorig:RightHandPinky4",
        ],
    },
    Expected {
        rig: zoo::rigify,
        joints: 78,
        valid: 23,
        spine: &[
            "root",
            "DEF-spine",
            "DEF-spine.001",
            "DEF-spine.002",
            "DEF-spine.003",
            "DEF-spine.004",
            "DEF-spine.005",
            "DEF-spine.006",
        ],
        hips: "DEF-spine",
        neck: Some("DEF-spine.004"),
        left_arm: [
            Some("DEF-shoulder.L"),
            Some("DEF-upper_arm.L"),
            Some("DEF-forearm.L"),
            Some("DEF-hand.L"),
        ],
        left_leg: [
            Some("DEF-thigh.L"),
            Some("DEF-shin.L"),
            Some("DEF-foot.L"),
            Some("DEF-toe.L"),
        ],
        pairs: 8,
        outside: 55,
        left_out: &[
            "root",
            "DEF-pelvis.L",
            "DEF-thigh.L.001",
            "DEF-forearm.R.001",
            "ORG-spine",
            "ORG-shin.R",
            "MCH-torso.parent",
            "MCH-ROT-head",
            "MCH-thigh_ik.L",
        ],
    },
    Expected {
        rig: zoo::vrm,
        joints: 57,
        valid: 22,
        spine: &[
            "Root",
            "J_Bip_C_Hips",
            "J_Bip_C_Spine",
            "J_Bip_C_Chest",
            "J_Bip_C_UpperChest",
            "J_Bip_C_Neck",
            "J_Bip_C_Head",
        ],
        hips: "J_Bip_C_Hips",
        neck: Some("J_Bip_C_Neck"),
        left_arm: [
            Some("J_Bip_L_Shoulder"),
            Some("J_Bip_L_UpperArm"),
            Some("J_Bip_L_LowerArm"),
            Some("J_Bip_L_Hand"),
        ],
        left_leg: [
            Some("J_Bip_L_UpperLeg"),
            Some("J_Bip_L_LowerLeg"),
            Some("J_Bip_L_Foot"),
            Some("J_Bip_L_ToeBase"),
        ],
        pairs: 8,
        outside: 35,
        left_out: &[
            "Root",
            "J_Adj_L_FaceEye",
            "J_Sec_Hair2_01",
            "J_Bip_R_Little3",
        ],
    },
    Expected {
        rig: zoo::smpl,
        joints: 24,
        valid: 22,
        spine: &["pelvis", "spine1", "spine2", "spine3", "neck", "head"],
        hips: "pelvis",
        neck: Some("neck"),
        left_arm: [
            Some("left_collar"),
            Some("left_shoulder"),
            Some("left_elbow"),
            Some("left_wrist"),
        ],
        left_leg: [
            Some("left_hip"),
            Some("left_knee"),
            Some("left_ankle"),
            Some("left_foot"),
        ],
        pairs: 8,
        outside: 2,
        left_out: &["left_hand", "right_hand"],
    },
    Expected {
        rig: zoo::smpl_x,
        joints: 55,
        valid: 22,
        spine: &["pelvis", "spine1", "spine2", "spine3", "neck", "head"],
        hips: "pelvis",
        neck: Some("neck"),
        left_arm: [
            Some("left_collar"),
            Some("left_shoulder"),
            Some("left_elbow"),
            Some("left_wrist"),
        ],
        left_leg: [
            Some("left_hip"),
            Some("left_knee"),
            Some("left_ankle"),
            Some("left_foot"),
        ],
        pairs: 8,
        outside: 33,
        left_out: &["jaw", "left_eye_smplhf", "right_thumb3"],
    },
    Expected {
        rig: zoo::daz_genesis8,
        joints: 70,
        valid: 27,
        spine: &[
            "Genesis8Female",
            "hip",
            "abdomenLower",
            "abdomenUpper",
            "chestLower",
            "chestUpper",
            "neckLower",
            "neckUpper",
            "head",
        ],
        hips: "hip",
        neck: Some("neckLower"),
        left_arm: [
            Some("lCollar"),
            Some("lShldrBend"),
            Some("lForearmBend"),
            Some("lHand"),
        ],
        left_leg: [
            Some("lThighBend"),
            Some("lShin"),
            Some("lFoot"),
            Some("lToe"),
        ],
        pairs: 9,
        outside: 43,
        left_out: &[
            "Genesis8Female",
            "lThighTwist",
            "rShldrTwist",
            "lForearmTwist",
            "lPectoral",
            "lEye",
            "lowerJaw",
            "tongue01",
        ],
    },
    Expected {
        rig: zoo::makehuman,
        joints: 101,
        valid: 30,
        spine: &[
            "root", "spine05", "spine04", "spine03", "spine02", "spine01", "neck01", "neck02",
            "neck03", "head",
        ],
        hips: "root",
        neck: Some("neck01"),
        left_arm: [
            Some("clavicle.L"),
            Some("upperarm01.L"),
            Some("lowerarm01.L"),
            Some("wrist.L"),
        ],
        left_leg: [
            Some("upperleg01.L"),
            Some("lowerleg01.L"),
            Some("foot.L"),
            Some("toe1-1.L"),
        ],
        pairs: 10,
        outside: 71,
        left_out: &[
            "upperarm02.L",
            "lowerleg02.R",
            "breast.L",
            "special04",
            "finger3-2.L",
        ],
    },
    Expected {
        rig: zoo::rokoko,
        joints: 46,
        valid: 23,
        spine: &[
            "Hips", "Spine1", "Spine2", "Spine3", "Spine4", "Neck", "Head",
        ],
        hips: "Hips",
        neck: Some("Neck"),
        left_arm: [
            Some("LeftShoulder"),
            Some("LeftArm"),
            Some("LeftForeArm"),
            Some("LeftHand"),
        ],
        left_leg: [
            Some("LeftThigh"),
            Some("LeftShin"),
            Some("LeftFoot"),
            Some("LeftToe"),
        ],
        pairs: 8,
        outside: 23,
        left_out: &["HeadTop", "LeftToeEnd", "RightFinger5Metacarpal2"],
    },
    Expected {
        rig: zoo::xsens_mvn,
        joints: 23,
        valid: 23,
        spine: &["Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head"],
        hips: "Pelvis",
        neck: Some("Neck"),
        left_arm: [
            Some("LeftShoulder"),
            Some("LeftUpperArm"),
            Some("LeftForeArm"),
            Some("LeftHand"),
        ],
        left_leg: [
            Some("LeftUpperLeg"),
            Some("LeftLowerLeg"),
            Some("LeftFoot"),
            Some("LeftToe"),
        ],
        pairs: 8,
        outside: 0,
        left_out: &[],
    },
    Expected {
        rig: zoo::optitrack_motive,
        joints: 21,
        valid: 21,
        spine: &["Hip", "Ab", "Chest", "Neck", "Head"],
        hips: "Hip",
        neck: Some("Neck"),
        left_arm: [
            Some("LShoulder"),
            Some("LUArm"),
            Some("LFArm"),
            Some("LHand"),
        ],
        left_leg: [Some("LThigh"), Some("LShin"), Some("LFoot"), Some("LToe")],
        pairs: 8,
        outside: 0,
        left_out: &[],
    },
    Expected {
        rig: zoo::vicon,
        joints: 58,
        valid: 24,
        spine: &[
            "Hips", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head",
        ],
        hips: "Hips",
        neck: Some("Neck"),
        left_arm: [
            Some("LeftShoulder"),
            Some("LeftArm"),
            Some("LeftForeArm"),
            Some("LeftHand"),
        ],
        left_leg: [
            Some("LeftUpLeg"),
            Some("LeftLeg"),
            Some("LeftFoot"),
            Some("LeftToeBase"),
        ],
        pairs: 8,
        outside: 34,
        left_out: &["LeftArmRoll", "RightForeArmRoll", "LeftHandThumb1"],
    },
    Expected {
        rig: zoo::humanik,
        joints: 41,
        valid: 22,
        spine: &[
            "Reference",
            "Hips",
            "Spine",
            "Spine1",
            "Spine2",
            "Neck",
            "Head",
        ],
        hips: "Hips",
        neck: Some("Neck"),
        left_arm: [
            Some("LeftShoulder"),
            Some("LeftArm"),
            Some("LeftForeArm"),
            Some("LeftHand"),
        ],
        left_leg: [
            Some("LeftUpLeg"),
            Some("LeftLeg"),
            Some("LeftFoot"),
            Some("LeftToeBase"),
        ],
        pairs: 8,
        outside: 19,
        left_out: &[
            "Reference",
            "LeftArmRoll",
            "RightForeArmRoll",
            "LeftUpLegRoll",
            "RightLegRoll",
            "LeftInHandIndex",
        ],
    },
    Expected {
        rig: zoo::max_biped,
        joints: 57,
        valid: 22,
        spine: &[
            "Bip01",
            "Bip01 Pelvis",
            "Bip01 Spine",
            "Bip01 Spine1",
            "Bip01 Spine2",
            "Bip01 Neck",
            "Bip01 Head",
        ],
        hips: "Bip01 Pelvis",
        neck: Some("Bip01 Neck"),
        left_arm: [
            Some("Bip01 L Clavicle"),
            Some("Bip01 L UpperArm"),
            Some("Bip01 L Forearm"),
            Some("Bip01 L Hand"),
        ],
        left_leg: [
            Some("Bip01 L Thigh"),
            Some("Bip01 L Calf"),
            Some("Bip01 L Foot"),
            Some("Bip01 L Toe0"),
        ],
        pairs: 8,
        outside: 35,
        left_out: &[
            "Bip01",
            "Bip01 Footsteps",
            "Bip01 HeadNub",
            "Bip01 L Finger0Nub",
            "Bip01 R Toe0Nub",
        ],
    },
    Expected {
        rig: zoo::azure_kinect,
        joints: 32,
        valid: 21,
        spine: &["PELVIS", "SPINE_NAVEL", "SPINE_CHEST", "NECK", "HEAD"],
        hips: "PELVIS",
        neck: Some("NECK"),
        left_arm: [
            Some("CLAVICLE_LEFT"),
            Some("SHOULDER_LEFT"),
            Some("ELBOW_LEFT"),
            Some("WRIST_LEFT"),
        ],
        left_leg: [
            Some("HIP_LEFT"),
            Some("KNEE_LEFT"),
            Some("ANKLE_LEFT"),
            Some("FOOT_LEFT"),
        ],
        pairs: 8,
        outside: 11,
        left_out: &[
            "HAND_LEFT",
            "HANDTIP_RIGHT",
            "THUMB_LEFT",
            "NOSE",
            "EYE_LEFT",
            "EAR_RIGHT",
        ],
    },
];

fn names(s: &Skeleton, joints: impl IntoIterator<Item = usize>) -> Vec<String> {
    joints
        .into_iter()
        .map(|j| s.joint(j).name.clone())
        .collect()
}

fn arm_roles(s: &Skeleton, l: Limb) -> [Option<String>; 4] {
    let n = |j: usize| Some(s.joint(j).name.clone());
    [l.root.and_then(n), n(l.upper), n(l.lower), n(l.end)]
}

fn leg_roles(s: &Skeleton, l: Limb) -> [Option<String>; 4] {
    let n = |j: usize| Some(s.joint(j).name.clone());
    [n(l.upper), n(l.lower), n(l.end), l.tip.and_then(n)]
}

fn owned(x: [Option<&str>; 4]) -> [Option<String>; 4] {
    x.map(|o| o.map(str::to_string))
}

/// The right limb sits where the left one's mirror image is.
fn mirrored(rest: &[Vec3], left: Limb, right: Limb) -> bool {
    let m = |v: Vec3| Vec3::new(-v.x, v.y, v.z);
    let pairs = [
        (left.upper, right.upper),
        (left.lower, right.lower),
        (left.end, right.end),
    ];
    pairs
        .iter()
        .all(|&(l, r)| (m(rest[l]) - rest[r]).length() < 1e-4)
        && left.root.is_some() == right.root.is_some()
        && left.tip.is_some() == right.tip.is_some()
}

#[test]
fn the_zoo_has_the_conventions() {
    let all = zoo::all();
    assert!(all.len() >= 12, "at least 12 conventions");
    assert_eq!(all.len(), EXPECTED.len(), "every rig has its expectations");
    for ((name, s), e) in all.iter().zip(EXPECTED) {
        assert_eq!(s, &(e.rig)(), "{name}: all() and its builder agree");
    }
}

#[test]
fn every_zoo_rig_is_read_as_its_convention_means() {
    for ((rig, s), e) in zoo::all().iter().zip(EXPECTED) {
        let a = Anatomy::analyse(s).unwrap_or_else(|err| panic!("{rig}: {err}"));
        let rest = rest_positions(s);
        assert_eq!(s.len(), e.joints, "{rig}: joints");
        assert_eq!(
            names(s, a.spine_chain.iter().copied()),
            e.spine,
            "{rig}: spine"
        );
        assert_eq!(s.joint(a.pelvis).name, e.hips, "{rig}: hips");
        assert_eq!(
            a.neck.map(|j| s.joint(j).name.as_str()),
            e.neck,
            "{rig}: neck"
        );
        assert_eq!(
            arm_roles(s, a.limbs.left_arm),
            owned(e.left_arm),
            "{rig}: left arm"
        );
        assert_eq!(
            leg_roles(s, a.limbs.left_leg),
            owned(e.left_leg),
            "{rig}: left leg"
        );
        for (side, l, r) in [
            ("arms", a.limbs.left_arm, a.limbs.right_arm),
            ("legs", a.limbs.left_leg, a.limbs.right_leg),
        ] {
            assert!(
                mirrored(&rest, l, r),
                "{rig}: the right {side} mirror the left"
            );
            assert!(
                rest[l.end].x > 0.0 && rest[r.end].x < 0.0,
                "{rig}: left is +x"
            );
        }
        // Hands and feet: the arm's end and the leg's toe (else its ankle).
        let ee = a.end_effectors;
        assert_eq!(ee.left_hand, a.limbs.left_arm.end, "{rig}: left hand");
        assert_eq!(ee.right_hand, a.limbs.right_arm.end, "{rig}: right hand");
        let foot = |l: Limb| l.tip.unwrap_or(l.end);
        assert_eq!(ee.left_foot, foot(a.limbs.left_leg), "{rig}: left foot");
        assert_eq!(ee.right_foot, foot(a.limbs.right_leg), "{rig}: right foot");
        assert_eq!(
            [ee.left_ankle, ee.right_ankle],
            [a.limbs.left_leg.end, a.limbs.right_leg.end],
            "{rig}: ankles"
        );
        assert_eq!(a.valid_joints().len(), e.valid, "{rig}: valid joints");
        assert_eq!(a.pairs.len(), e.pairs, "{rig}: pairs");
        for &(l, r) in &a.pairs {
            let (pl, pr) = (rest[l], rest[r]);
            assert!(
                (Vec3::new(-pl.x, pl.y, pl.z) - pr).length() < 1e-4,
                "{rig}: pair {}/{} mirrors",
                s.joint(l).name,
                s.joint(r).name
            );
        }
        // Limbs' groups: every limb joint in its group, valid, and sampled.
        for (g, l) in a.limbs.all() {
            for j in [l.upper, l.lower, l.end] {
                assert_eq!(a.group[j], Some(g), "{rig}: {} in {g:?}", s.joint(j).name);
                assert!(a.valid[j], "{rig}: {} is sampled", s.joint(j).name);
            }
        }
        assert!(
            a.group_counts().iter().all(|&c| c >= 2),
            "{rig}: groups {:?}",
            a.group_counts()
        );
        // Left out: the expected ones, every helper by name, and nothing left out is sampled.
        let outside = names(s, a.outside.iter().copied());
        assert_eq!(a.outside.len(), e.outside, "{rig}: left out {outside:?}");
        for n in e.left_out {
            assert!(outside.iter().any(|o| o == n), "{rig}: `{n}` is left out");
        }
        for j in 0..s.len() {
            let on_chain = a.spine_chain.contains(&j);
            if is_helper_name(&s.joint(j).name) && !on_chain {
                assert!(
                    a.outside.contains(&j),
                    "{rig}: helper `{}` left out",
                    s.joint(j).name
                );
                assert!(!a.valid[j]);
            }
            if a.outside.contains(&j) {
                assert!(
                    !a.valid[j],
                    "{rig}: `{}` left out but sampled",
                    s.joint(j).name
                );
            }
        }
        // Everything not left out is sampled and in a group.
        for j in 0..s.len() {
            if !a.outside.contains(&j) {
                assert!(
                    a.group[j].is_some(),
                    "{rig}: `{}` has a group",
                    s.joint(j).name
                );
            }
        }
    }
}

/// The bone lengths that learning sees are the body's, not the helpers': a thigh's tail reaches
/// the knee even where a twist bone sits between them (Daz) or beside them (CC, UE5).
#[test]
fn twist_bones_do_not_shorten_the_limbs() {
    for (rig, s) in zoo::all() {
        let a = Anatomy::analyse(&s).unwrap();
        let rest = rest_positions(&s);
        for l in [a.limbs.left_leg, a.limbs.right_arm] {
            let bone = (rest[l.lower] - rest[l.upper]).length();
            assert!(
                (a.bone_length(l.upper) - bone).abs() < 1e-4,
                "{rig}: `{}` is {} m long, its tail {} m",
                s.joint(l.upper).name,
                bone,
                a.bone_length(l.upper)
            );
        }
    }
}

#[test]
fn a_body_map_of_every_zoo_rig_reads_it_the_same() {
    for (rig, s) in zoo::all() {
        let a = Anatomy::analyse(&s).unwrap();
        let map = BodyMap::from_anatomy(&s, &a);
        assert!(
            map.missing_roles().is_empty(),
            "{rig}: {:?}",
            map.missing_roles()
        );
        let json = serde_json::to_string(&map).unwrap();
        let back: BodyMap = serde_json::from_str(&json).unwrap();
        let b = Anatomy::from_body_map(&s, &back).unwrap_or_else(|e| panic!("{rig}: {e}"));
        assert_eq!(a.group, b.group, "{rig}: groups");
        assert_eq!(a.pairs, b.pairs, "{rig}: pairs");
        assert_eq!(a.end_effectors, b.end_effectors, "{rig}: end effectors");
        assert_eq!(a.limbs, b.limbs, "{rig}: limbs");
        assert_eq!(a.spine_chain, b.spine_chain, "{rig}: spine");
        assert_eq!(a.outside, b.outside, "{rig}: outside");
        assert_eq!(a.tails, b.tails, "{rig}: tails");
        assert_eq!(a.valid, b.valid, "{rig}: valid");
    }
}

/// A map for one rig does not read another: both fingerprints are named.
#[test]
fn a_map_for_another_rig_is_refused() {
    let ue = zoo::ue5_manny();
    let cc = zoo::cc_base(true);
    let map = BodyMap::from_anatomy(&ue, &Anatomy::analyse(&ue).unwrap());
    let err = Anatomy::from_body_map(&cc, &map).unwrap_err().to_string();
    assert!(
        err.contains(&ue.fingerprint()) && err.contains(&cc.fingerprint()),
        "{err}"
    );
}

/// Without the side-less pelvis step CC_Base failed with "could not find the arms"; the error
/// of a rig that really lacks arms names the role a map would give.
#[test]
fn a_rig_without_arms_names_the_missing_role() {
    let s = zoo::cc_base(false);
    let keep: Vec<usize> = (0..s.len())
        .filter(|&j| {
            let n = &s.joint(j).name;
            !(n.contains("Clavicle")
                || n.contains("arm")
                || n.contains("Hand")
                || ["Thumb", "Index", "Mid", "Ring", "Pinky"]
                    .iter()
                    .any(|f| n.contains(f) && !n.contains("Toe"))
                || n.contains("ElbowShare"))
        })
        .collect();
    let joints: Vec<Joint> = keep
        .iter()
        .map(|&j| {
            let joint = s.joint(j);
            Joint {
                parent: joint
                    .parent
                    .map(|p| keep.iter().position(|&k| k == p).unwrap()),
                ..joint.clone()
            }
        })
        .collect();
    let armless = Skeleton::new(joints).unwrap();
    let err = Anatomy::analyse(&armless).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("left.upper_arm") && text.contains("the arms"),
        "{text}"
    );
}

/// A rig lying down in its zero pose (bones along the wrong axis, like Bandai's) stands in its
/// first frame: `analyse_clip` reads it from that frame and says so; `analyse` warns.
#[test]
fn a_rig_that_stands_only_in_its_frames_is_read_from_a_standing_frame() {
    // Names stripped: sides must come from positions.
    let standing: Vec<Joint> = zoo::optitrack_motive()
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| Joint {
            name: format!("bone{i}"),
            ..j.clone()
        })
        .collect();
    let standing = Skeleton::new(standing).unwrap();
    let truth = Anatomy::analyse(&standing).unwrap();
    // Lying on its back: the rest pose rotated by -90° about X; frame 0 turns the root back.
    let lie = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
    let lying = standing.rotated(lie);
    let mut rot = vec![Quat::IDENTITY; lying.len()];
    rot[0] = lie.inverse();
    let pose = Pose {
        root_pos: lying.joint(0).offset,
        rot_local: rot,
    };
    let clip = Clip::from_pose(&pose, 3, 30.0).unwrap();
    if let Ok(a) = Anatomy::analyse(&lying) {
        assert!(
            a.warnings.iter().any(|w| w.contains("does not stand")),
            "{:?}",
            a.warnings
        );
    }
    let a = Anatomy::analyse_clip(&lying, &clip).unwrap();
    assert!(
        a.warnings.iter().any(|w| w.contains("read from frame 0")),
        "{:?}",
        a.warnings
    );
    assert_eq!(a.group, truth.group);
    assert_eq!(a.limbs, truth.limbs);
    assert_eq!(a.group[truth.limbs.left_arm.end], Some(BodyGroup::LeftArm));
    // A rig that stands at rest is read from the rest pose, frames or not.
    let b = Anatomy::analyse_clip(&standing, &clip).unwrap();
    assert_eq!(b.warnings, truth.warnings);
}

#[test]
fn the_order_of_children_in_the_file_does_not_change_the_reading() {
    for e in EXPECTED {
        let s = (e.rig)();
        let reversed = inbetween_core::fixtures::children_reversed(&s);
        let (a, b) = (
            Anatomy::analyse(&s).unwrap(),
            Anatomy::analyse(&reversed).unwrap(),
        );
        assert_eq!(
            inbetween_core::fixtures::reading_by_name(&s, &a),
            inbetween_core::fixtures::reading_by_name(&reversed, &b),
            "{}",
            s.joint(0).name
        );
    }
}
