//! Left/right mirroring of motion: the reflection `x → −x` (the core's +X is the character's
//! left) with every sided joint swapped for its partner. Used to double the training motion of
//! stage II (mirroring is an improvement beyond the paper).
//!
//! On a symmetric skeleton the mirrored motion is exact: the reflection `S = diag(−1, 1, 1)`
//! turns a global rotation `R` into `S R S`, which for a quaternion `(x, y, z, w)` is
//! `(x, −y, −z, w)`, and the partner's offset is `S` times the joint's own.

use glam::{Quat, Vec3};
use thiserror::Error;

use super::anatomy::{Side, name_words, side_of};
use super::kinematics::{GlobalMotion, local_to_global, rest_globals};
use super::{Pose, Skeleton};

#[derive(Debug, Error, PartialEq)]
pub enum MirrorError {
    #[error("joint {0} has a side but no joint of the other side has its name")]
    NoPartner(String),
    #[error(
        "joints {a} and {b} are not mirror images at rest (their {what} {distance_m:.3} m apart after reflection)"
    )]
    NotSymmetric {
        a: String,
        b: String,
        /// `offsets` (from the parent) or `bones` (the tails, where points are sampled).
        what: &'static str,
        distance_m: f32,
    },
}

/// How far (metres, or this share of the bone when larger) a joint's offset may sit from its
/// partner's reflected offset. Real rigs are symmetric to a few millimetres, not exactly
/// (CC_Base's two forearms differ by 0.8 mm, its shins by 0.4 mm); a mirrored clip with a
/// centimetre of asymmetry still moves the joints within a centimetre of a true mirror image,
/// well under what a fill gets wrong between keys.
pub const SYMMETRY_TOLERANCE_M: f32 = 0.01;
const SYMMETRY_TOLERANCE_SHARE: f32 = 0.1;
/// Bones up to this long are not compared for direction: every point on them is within
/// [`SYMMETRY_TOLERANCE_M`] twice over of their joint, whose offset is compared.
const SHORT_BONE_M: f32 = 2.0 * SYMMETRY_TOLERANCE_M;

/// The name of `name` on the other side (`LeftArm` → `RightArm`, `lShldr` → `rShldr`,
/// `lhipjoint` → `rhipjoint`), as lowercase words.
fn other_side_words(name: &str) -> Option<Vec<String>> {
    let mut words = name_words(name);
    let swap = |w: &str| -> Option<String> {
        match w {
            "l" => Some("r".into()),
            "r" => Some("l".into()),
            _ if w.starts_with("left") => Some(format!("right{}", &w[4..])),
            _ if w.starts_with("right") => Some(format!("left{}", &w[5..])),
            _ => None,
        }
    };
    if let Some(i) = words.iter().position(|w| swap(w).is_some()) {
        words[i] = swap(&words[i])?;
        return Some(words);
    }
    // Glued lowercase names: the side is the first letter of the first word.
    let first = words.first_mut()?;
    let side = side_of(name)?;
    let rest = first[1..].to_string();
    *first = match side {
        Side::Left => format!("r{rest}"),
        Side::Right => format!("l{rest}"),
    };
    Some(words)
}

/// For every joint, its mirror partner (itself when it has no side). Fails when a sided joint
/// has no partner or the rest pose is not left/right symmetric.
pub fn mirror_partners(skeleton: &Skeleton) -> Result<Vec<usize>, MirrorError> {
    partners_checked(skeleton, None)
}

/// [`mirror_partners`] for learning on a body: only the sampled joints (`sampled`, the
/// anatomy's valid joints) must mirror, their offsets and their tails (`tails`, in each joint's
/// frame). Joints that are never sampled (face, eyes, fingers, twist bones) keep any frame: a
/// production rig such as CC_Base gives its head a frame whose left/right axis is z, so its
/// eyes do not mirror in x, and they do not need to. Those joints pair by name where they can,
/// else with themselves.
pub fn body_mirror_partners(
    skeleton: &Skeleton,
    sampled: &[bool],
    tails: &[Vec3],
) -> Result<Vec<usize>, MirrorError> {
    partners_checked(skeleton, Some((sampled, tails)))
}

fn partners_checked(
    skeleton: &Skeleton,
    body: Option<(&[bool], &[Vec3])>,
) -> Result<Vec<usize>, MirrorError> {
    let checked =
        |j: usize| body.is_none_or(|(sampled, _)| sampled.get(j).copied().unwrap_or(false));
    let mut by_words: std::collections::HashMap<Vec<String>, usize> =
        std::collections::HashMap::with_capacity(skeleton.len());
    let words: Vec<Vec<String>> = skeleton
        .joints()
        .iter()
        .map(|j| name_words(&j.name))
        .collect();
    for (j, w) in words.iter().enumerate().rev() {
        by_words.insert(w.clone(), j);
    }
    let reflect = |p: Vec3| Vec3::new(-p.x, p.y, p.z);
    let too_far = |a: Vec3, b: Vec3| {
        let distance_m = reflect(b).distance(a);
        (distance_m > SYMMETRY_TOLERANCE_M.max(SYMMETRY_TOLERANCE_SHARE * a.length()))
            .then_some(distance_m)
    };
    let mut partners = Vec::with_capacity(skeleton.len());
    for (j, joint) in skeleton.joints().iter().enumerate() {
        let named = || {
            side_of(&joint.name)?;
            by_words.get(&other_side_words(&joint.name)?).copied()
        };
        let partner = match named() {
            Some(p) => p,
            None if side_of(&joint.name).is_none() || !checked(j) => j,
            None => return Err(MirrorError::NoPartner(joint.name.clone())),
        };
        if partner != j && checked(j) != checked(partner) {
            return Err(MirrorError::NoPartner(joint.name.clone()));
        }
        // FK of mirrored rotations is the mirrored motion only if the offsets mirror too, and
        // sampled points only if the tails do.
        let not_symmetric = |what, distance_m| MirrorError::NotSymmetric {
            a: joint.name.clone(),
            b: skeleton.joint(partner).name.clone(),
            what,
            distance_m,
        };
        if j > 0
            && checked(j)
            && let Some(d) = too_far(joint.offset, skeleton.joint(partner).offset)
        {
            return Err(not_symmetric("offsets", d));
        }
        // A point sampled on a bone shorter than twice the tolerance lies within that of its
        // joint however the bone points (the Daz skeleton's 1 cm eyes point 2 cm apart).
        if let Some((_, tails)) = body
            && checked(j)
            && let (Some(&a), Some(&b)) = (tails.get(j), tails.get(partner))
            && a.length().max(b.length()) > SHORT_BONE_M
            && let Some(d) = too_far(a, b)
        {
            return Err(not_symmetric("bones", d));
        }
        partners.push(partner);
    }
    Ok(partners)
}

/// The mirror image of `motion` about the plane `x = 0`, partners swapped.
#[must_use]
pub fn mirror_motion(motion: &GlobalMotion, partners: &[usize]) -> GlobalMotion {
    let n = motion.num_joints;
    debug_assert_eq!(partners.len(), n);
    let mut pos = Vec::with_capacity(motion.pos.len());
    let mut rot = Vec::with_capacity(motion.rot.len());
    for f in 0..motion.frames() {
        let (p, r) = (motion.frame_pos(f), motion.frame_rot(f));
        for &partner in partners {
            let (q, x) = (r[partner], p[partner]);
            pos.push(Vec3::new(-x.x, x.y, x.z));
            rot.push(Quat::from_xyzw(q.x, -q.y, -q.z, q.w));
        }
    }
    GlobalMotion {
        num_joints: n,
        pos,
        rot,
    }
}

/// What [`mirror_pose`] does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseMirror {
    /// The left side's pose, mirrored, onto the right side.
    LeftToRight,
    RightToLeft,
    /// The whole pose mirrored: left and right swap, the middle turns to its mirror image.
    Flip,
}

impl PoseMirror {
    pub const ALL: [Self; 3] = [Self::LeftToRight, Self::RightToLeft, Self::Flip];

    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::LeftToRight => "Copy left to right",
            Self::RightToLeft => "Copy right to left",
            Self::Flip => "Flip pose",
        }
    }
}

/// For every joint its partner from (left, right) pairs (itself when unpaired).
#[must_use]
pub fn partners_from_pairs(num_joints: usize, pairs: &[(usize, usize)]) -> Vec<usize> {
    let mut partners: Vec<usize> = (0..num_joints).collect();
    for &(l, r) in pairs {
        if l < num_joints && r < num_joints {
            partners[l] = r;
            partners[r] = l;
        }
    }
    partners
}

/// `q` reflected in the plane through the origin with unit normal `n` (`S R S` for the
/// reflection `S`): the rotation of a mirror image.
fn reflect_rotation(q: Quat, n: Vec3) -> Quat {
    let v = Vec3::new(q.x, q.y, q.z);
    let r = 2.0 * v.dot(n) * n - v;
    Quat::from_xyzw(r.x, r.y, r.z, q.w)
}

/// The mirror image of a pose in the character's own left/right plane (through the root,
/// containing up and the root's heading), joint by joint through `partners`
/// ([`partners_from_pairs`] of the anatomy's pairs).
///
/// Each joint's world turn away from its rest orientation is reflected and given to its
/// partner, so rigs whose left and right bones have different local axes mirror correctly.
/// With `only`, just those joints take a new pose (the selected limb); the rest keep their
/// local rotations. `LeftToRight` changes the right side (and `only` names the left joints
/// to copy or their partners); `Flip` changes every joint and keeps the root where it is.
#[must_use]
pub fn mirror_pose(
    skeleton: &Skeleton,
    pairs: &[(usize, usize)],
    pose: &Pose,
    mode: PoseMirror,
    only: Option<&[usize]>,
) -> Pose {
    let n = skeleton.len();
    if pose.rot_local.len() != n {
        return pose.clone();
    }
    let partners = partners_from_pairs(n, pairs);
    let rest = rest_globals(skeleton).1;
    let mut global = vec![Quat::IDENTITY; n];
    local_to_global(skeleton, &pose.rot_local, &mut global);
    // The turn from rest, in the world.
    let delta: Vec<Quat> = (0..n).map(|j| global[j] * rest[j].inverse()).collect();
    // The character's own frame: the root's heading about up. A turn `D` in the world is
    // `H⁻¹ D` in that frame, reflected there in the plane x = 0 and turned back.
    let forward = delta[0] * Vec3::Z;
    let heading = Quat::from_rotation_y(forward.x.atan2(forward.z));
    let mirrored = |turn: Quat| heading * reflect_rotation(heading.inverse() * turn, Vec3::X);

    let left: Vec<bool> = {
        let mut left = vec![false; n];
        for &(l, _) in pairs {
            if l < n {
                left[l] = true;
            }
        }
        left
    };
    let chosen = |j: usize| only.is_none_or(|o| o.contains(&j) || o.contains(&partners[j]));
    let changes = |j: usize| {
        chosen(j)
            && match mode {
                PoseMirror::Flip => true,
                PoseMirror::LeftToRight => partners[j] != j && !left[j],
                PoseMirror::RightToLeft => partners[j] != j && left[j],
            }
    };
    let mut new_global = vec![Quat::IDENTITY; n];
    let mut out = pose.clone();
    for j in 0..n {
        let parent = skeleton.parent(j).map_or(Quat::IDENTITY, |p| new_global[p]);
        if changes(j) {
            let turn = mirrored(delta[partners[j]]);
            new_global[j] = (turn * rest[j]).normalize();
            out.rot_local[j] = (parent.inverse() * new_global[j]).normalize();
        } else {
            new_global[j] = parent * pose.rot_local[j];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::test_humanoid;
    use crate::kinematics::fk_clip;
    use crate::{Clip, Pose};

    #[test]
    fn partners_by_name_in_every_naming_style() {
        let s = test_humanoid();
        let p = mirror_partners(&s).expect("symmetric");
        let name = |j: usize| s.joint(j).name.as_str();
        let idx = |n: &str| s.joints().iter().position(|j| j.name == n).unwrap();
        assert_eq!(name(p[idx("LeftForeArm")]), "RightForeArm");
        assert_eq!(name(p[idx("RightFoot")]), "LeftFoot");
        assert_eq!(p[idx("Head")], idx("Head"));
        assert_eq!(
            other_side_words("lShldr"),
            Some(vec!["r".to_string(), "shldr".to_string()])
        );
        assert_eq!(
            other_side_words("lhipjoint"),
            Some(vec!["rhipjoint".to_string()])
        );
    }

    #[test]
    fn asymmetric_or_unpaired_skeletons_are_refused() {
        let mut joints = test_humanoid().joints().to_vec();
        joints[5].offset.x = 0.4;
        let s = Skeleton::new(joints.clone()).unwrap();
        assert!(matches!(
            mirror_partners(&s),
            Err(MirrorError::NotSymmetric { .. })
        ));
        joints[5].offset.x = 0.18;
        joints[8].name = "Elsewhere".into();
        let s = Skeleton::new(joints).unwrap();
        assert!(matches!(
            mirror_partners(&s),
            Err(MirrorError::NoPartner(_))
        ));
    }

    /// Bones shorter than 2 cm may point anywhere (the Daz skeleton's 1 cm eyes point 2 cm
    /// apart after reflection); a longer bone must point within the tolerance, and the error
    /// says it is the bones, not the offsets.
    #[test]
    fn short_bones_need_not_point_alike_and_long_ones_must() {
        let s = test_humanoid();
        let sampled = vec![true; s.len()];
        let idx = |n: &str| s.joints().iter().position(|j| j.name == n).unwrap();
        let (l, r) = (idx("LeftHand"), idx("RightHand"));
        let mut tails = vec![Vec3::new(0.0, 0.1, 0.0); s.len()];
        tails[l] = Vec3::new(0.0, 0.0, 0.01);
        tails[r] = Vec3::new(0.0, 0.0, -0.01);
        assert!(body_mirror_partners(&s, &sampled, &tails).is_ok());
        tails[l] = Vec3::new(0.0, 0.0, 0.1);
        tails[r] = Vec3::new(0.0, 0.0, 0.07);
        let err = body_mirror_partners(&s, &sampled, &tails).expect_err("3 cm apart");
        assert!(
            matches!(err, MirrorError::NotSymmetric { what: "bones", .. }),
            "{err}"
        );
        assert!(err.to_string().contains("bones 0.030 m apart"), "{err}");
    }

    /// Eyes in a head frame whose left/right axis is z (CC_Base's) do not mirror in x: the
    /// exact check refuses the rig, the body's check (sampled joints only) takes it, and still
    /// names a sampled joint that does not mirror.
    #[test]
    fn joints_outside_the_body_need_not_mirror() {
        let mut joints = test_humanoid().joints().to_vec();
        let head = joints.iter().position(|j| j.name == "Head").unwrap();
        for (name, z) in [("LeftEye", 0.033), ("RightEye", -0.033), ("Jaw", 0.0)] {
            joints.push(crate::Joint {
                name: name.into(),
                parent: Some(head),
                offset: Vec3::new(0.08, 0.08, z),
                end_site: None,
            });
        }
        let s = Skeleton::new(joints.clone()).unwrap();
        assert!(matches!(
            mirror_partners(&s),
            Err(MirrorError::NotSymmetric { .. })
        ));
        let a = crate::anatomy::Anatomy::analyse(&s).unwrap();
        let partners = body_mirror_partners(&s, &a.valid, &a.tails).unwrap();
        let l = s.find("LeftForeArm").unwrap();
        assert_eq!(partners[l], s.find("RightForeArm").unwrap());

        joints[s.find("RightForeArm").unwrap()].offset.y = 0.05;
        let s = Skeleton::new(joints).unwrap();
        let a = crate::anatomy::Anatomy::analyse(&s).unwrap();
        let err = body_mirror_partners(&s, &a.valid, &a.tails).unwrap_err();
        assert!(err.to_string().contains("RightArm"), "{err}");
    }

    #[test]
    fn mirrored_motion_is_the_fk_of_mirrored_rotations_and_twice_is_identity() {
        let s = test_humanoid();
        let partners = mirror_partners(&s).unwrap();
        let poses: Vec<Pose> = (0..3)
            .map(|f| {
                let mut rot_local = vec![Quat::IDENTITY; s.len()];
                rot_local[0] = Quat::from_rotation_y(0.4);
                rot_local[5] = Quat::from_rotation_z(0.7 + 0.1 * f as f32);
                rot_local[12] = Quat::from_rotation_x(-0.5);
                Pose {
                    root_pos: Vec3::new(0.3 + 0.1 * f as f32, 0.9, -0.2),
                    rot_local,
                }
            })
            .collect();
        let clip = Clip::from_poses(&poses, s.len(), 30.0).unwrap();
        let g = fk_clip(&s, &clip);
        let m = mirror_motion(&g, &partners);
        // The mirror's positions are the FK of its root and global rotations.
        for f in 0..3 {
            let mut pos = vec![Vec3::ZERO; s.len()];
            crate::kinematics::fk_global(&s, m.frame_pos(f)[0], m.frame_rot(f), &mut pos);
            for (a, b) in pos.iter().zip(m.frame_pos(f)) {
                assert!(a.distance(*b) < 1e-5, "{a} vs {b}");
            }
        }
        let back = mirror_motion(&m, &partners);
        for (a, b) in back.pos.iter().zip(&g.pos) {
            assert!(a.distance(*b) < 1e-6);
        }
        // The raised left arm is now the right one.
        let right_hand = s
            .joints()
            .iter()
            .position(|j| j.name == "RightHand")
            .unwrap();
        let left_hand = s
            .joints()
            .iter()
            .position(|j| j.name == "LeftHand")
            .unwrap();
        let (a, b) = (m.frame_pos(0)[right_hand], g.frame_pos(0)[left_hand]);
        assert!((a.x + b.x).abs() < 1e-5 && (a.y - b.y).abs() < 1e-5);
    }

    fn raised_left_arm(s: &Skeleton) -> Pose {
        let mut pose = Pose {
            root_pos: Vec3::new(0.3, 1.0, -0.2),
            rot_local: vec![Quat::IDENTITY; s.len()],
        };
        let idx = |n: &str| s.joints().iter().position(|j| j.name == n).unwrap();
        pose.rot_local[0] = Quat::from_rotation_y(0.7);
        pose.rot_local[idx("LeftArm")] = Quat::from_euler(glam::EulerRot::ZYX, 1.1, 0.3, 0.2);
        pose.rot_local[idx("LeftForeArm")] = Quat::from_rotation_y(0.8);
        pose.rot_local[idx("Spine")] = Quat::from_rotation_x(0.15);
        pose
    }

    /// Positions of `pose` in the root's own frame (heading removed), for comparing mirrors.
    fn positions(s: &Skeleton, pose: &Pose) -> Vec<Vec3> {
        let clip = Clip::from_pose(pose, 1, 30.0).unwrap();
        let g = fk_clip(s, &clip);
        let yaw = Quat::from_rotation_y(0.7).inverse();
        g.frame_pos(0)
            .iter()
            .map(|p| yaw * (*p - pose.root_pos))
            .collect()
    }

    fn pairs_of(s: &Skeleton) -> Vec<(usize, usize)> {
        let p = mirror_partners(s).unwrap();
        (0..s.len())
            .filter(|&j| p[j] != j && side_of(&s.joint(j).name) == Some(Side::Left))
            .map(|j| (j, p[j]))
            .collect()
    }

    #[test]
    fn copying_left_to_right_mirrors_the_arm_in_the_characters_own_plane() {
        let s = test_humanoid();
        let pairs = pairs_of(&s);
        let pose = raised_left_arm(&s);
        let out = mirror_pose(&s, &pairs, &pose, PoseMirror::LeftToRight, None);
        let before = positions(&s, &pose);
        let after = positions(&s, &out);
        let idx = |n: &str| s.joints().iter().position(|j| j.name == n).unwrap();
        for (l, r) in [("LeftHand", "RightHand"), ("LeftForeArm", "RightForeArm")] {
            let (pl, pr) = (after[idx(l)], after[idx(r)]);
            // The root is turned; in its own frame the right hand is the left one reflected
            // (relative to the shoulders' middle, which the spine tilt moves).
            let mid = 0.5 * (after[idx("LeftArm")] + after[idx("RightArm")]);
            let (a, b) = (pl - mid, pr - mid);
            assert!(
                Vec3::new(-a.x, a.y, a.z).distance(b) < 1e-4,
                "{l}/{r}: {a} vs {b}"
            );
            assert!(before[idx(l)].distance(pl) < 1e-5, "the left side stays");
        }
        assert_eq!(out.rot_local[idx("Spine")], pose.rot_local[idx("Spine")]);
        assert_eq!(out.root_pos, pose.root_pos);
        // And back: right to left of that gives every joint the turn it had in `out`, which
        // is the left arm it started with.
        let back = mirror_pose(&s, &pairs, &out, PoseMirror::RightToLeft, None);
        for j in 0..s.len() {
            assert!(back.rot_local[j].angle_between(out.rot_local[j]) < 1e-4);
            let on_the_right = pairs.iter().any(|&(_, r)| r == j);
            if !on_the_right {
                assert!(back.rot_local[j].angle_between(pose.rot_local[j]) < 1e-4);
            }
        }
    }

    #[test]
    fn flipping_twice_is_the_pose_itself_and_once_swaps_the_sides() {
        let s = test_humanoid();
        let pairs = pairs_of(&s);
        let pose = raised_left_arm(&s);
        let once = mirror_pose(&s, &pairs, &pose, PoseMirror::Flip, None);
        let twice = mirror_pose(&s, &pairs, &once, PoseMirror::Flip, None);
        for j in 0..s.len() {
            assert!(
                twice.rot_local[j].angle_between(pose.rot_local[j]) < 1e-4,
                "{}",
                s.joint(j).name
            );
        }
        let idx = |n: &str| s.joints().iter().position(|j| j.name == n).unwrap();
        let (a, b) = (positions(&s, &pose), positions(&s, &once));
        let m = |p: Vec3| Vec3::new(-p.x, p.y, p.z);
        assert!(m(a[idx("LeftHand")]).distance(b[idx("RightHand")]) < 1e-4);
        assert!(m(a[idx("Head")]).distance(b[idx("Head")]) < 1e-4);
    }

    #[test]
    fn only_the_chosen_limb_changes() {
        let s = test_humanoid();
        let pairs = pairs_of(&s);
        let mut pose = raised_left_arm(&s);
        let idx = |n: &str| s.joints().iter().position(|j| j.name == n).unwrap();
        pose.rot_local[idx("LeftUpLeg")] = Quat::from_rotation_x(-0.6);
        let arm = [idx("LeftArm"), idx("LeftForeArm"), idx("LeftHand")];
        let out = mirror_pose(&s, &pairs, &pose, PoseMirror::LeftToRight, Some(&arm));
        assert_ne!(
            out.rot_local[idx("RightArm")],
            pose.rot_local[idx("RightArm")]
        );
        assert_eq!(
            out.rot_local[idx("RightUpLeg")],
            pose.rot_local[idx("RightUpLeg")]
        );
        // Bad input: a pose for another skeleton comes back unchanged.
        let short = Pose {
            root_pos: Vec3::ZERO,
            rot_local: vec![Quat::IDENTITY; 2],
        };
        assert_eq!(
            mirror_pose(&s, &pairs, &short, PoseMirror::Flip, None),
            short
        );
    }
}
