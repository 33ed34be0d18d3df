//! Left/right mirroring of motion: the reflection `x → −x` (the core's +X is the character's
//! left) with every sided joint swapped for its partner. Used to double the training motion of
//! stage II (issue 5 names mirroring as an improvement beyond the paper).
//!
//! On a symmetric skeleton the mirrored motion is exact: the reflection `S = diag(−1, 1, 1)`
//! turns a global rotation `R` into `S R S`, which for a quaternion `(x, y, z, w)` is
//! `(x, −y, −z, w)`, and the partner's offset is `S` times the joint's own.

use glam::{Quat, Vec3};
use thiserror::Error;

use super::Skeleton;
use super::anatomy::{Side, name_words, side_of};
use super::kinematics::GlobalMotion;

#[derive(Debug, Error, PartialEq)]
pub enum MirrorError {
    #[error("joint {0} has a side but no joint of the other side has its name")]
    NoPartner(String),
    #[error(
        "joints {a} and {b} are not mirror images at rest (offsets {distance_m:.3} m apart after reflection)"
    )]
    NotSymmetric {
        a: String,
        b: String,
        distance_m: f32,
    },
}

/// How far (metres, or this share of the bone when larger) a joint's offset may sit from its
/// partner's reflected offset.
const SYMMETRY_TOLERANCE_M: f32 = 0.01;
const SYMMETRY_TOLERANCE_SHARE: f32 = 0.1;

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
    let words: Vec<Vec<String>> = skeleton
        .joints()
        .iter()
        .map(|j| name_words(&j.name))
        .collect();
    let reflect = |p: Vec3| Vec3::new(-p.x, p.y, p.z);
    let mut partners = Vec::with_capacity(skeleton.len());
    for (j, joint) in skeleton.joints().iter().enumerate() {
        let partner = if side_of(&joint.name).is_some() {
            let other = other_side_words(&joint.name)
                .ok_or_else(|| MirrorError::NoPartner(joint.name.clone()))?;
            words
                .iter()
                .position(|w| *w == other)
                .ok_or_else(|| MirrorError::NoPartner(joint.name.clone()))?
        } else {
            j
        };
        // FK of mirrored rotations is the mirrored motion only if the offsets mirror too.
        let offset = joint.offset;
        let distance_m = reflect(skeleton.joint(partner).offset).distance(offset);
        if j > 0
            && distance_m > SYMMETRY_TOLERANCE_M.max(SYMMETRY_TOLERANCE_SHARE * offset.length())
        {
            return Err(MirrorError::NotSymmetric {
                a: joint.name.clone(),
                b: skeleton.joint(partner).name.clone(),
                distance_m,
            });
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
}
