//! Source motion copied onto the target by body roles, for stage I's copied-pose term (beyond the
//! paper; see [`crate::model::DecoderConfig::copied_pose_weight`]).
//!
//! The decoder is trained on source clouds only, so it never sees its own skeleton's cloud, and
//! on its own skeleton's clips it comes back centimetres off (tens of centimetres with the arms
//! overhead: `docs/EXPERIMENTS.md`, "Stage I on its own skeleton"). The copied-pose term gives it
//! target poses whose answer is known: each source window is copied onto the target joint by joint
//! through the two anatomies' roles (pelvis, spine, neck, head, the four limbs), sampled into a
//! cloud on the target, and the decoder must give the copied pose back. No motion of the target is
//! used (METHOD §4's rule holds): the poses are the source's.
//!
//! The copy is not a retargeting (that is what stage I learns; it keeps no contact, and bone
//! lengths differ): a mapped joint takes the source joint's rotation away from its rest pose,
//! aimed so that its bone points where the source's bone points,
//! `g_t = F·g_s·r_s⁻¹·F⁻¹·c·r_t` (`r` the rest globals, `F` the turn about the vertical from the
//! source's rest facing to the target's, `c` the turn from the target bone's rest direction to the
//! source's, so that rest poses that differ, an A-pose against a T-pose, do not matter); joints
//! without a role (fingers, twist bones, a ground-level root) keep their rest rotation relative to
//! their parent. The pelvis follows the source's, scaled by the ratio of the legs, and raised or
//! lowered by one height per skeleton pair, so that the source's rest pose, copied, has its lowest
//! foot joint where the source's is (scaled): feet on the source's ground are on the target's.

use glam::{Quat, Vec3};

use inbetween_core::kinematics::{GlobalMotion, fk_clip, fk_global, global_to_local, rest_globals};
use inbetween_core::{Anatomy, Clip, Skeleton};

/// How one source skeleton's global motion is copied onto the target.
#[derive(Clone, Debug)]
pub struct PoseCopy {
    /// For each target joint, the source joint whose rotation it takes.
    source_of: Vec<Option<usize>>,
    /// The factor right of the source's rotation, `r_s⁻¹·F⁻¹·c·r_t`, per mapped target joint
    /// (`g_t = F·g_s·right`).
    right: Vec<Quat>,
    facing: Quat,
    /// Rest local rotations of the target (for joints without a role).
    rest_local: Vec<Quat>,
    target: Skeleton,
    source_pelvis: usize,
    target_pelvis: usize,
    scale: f32,
    /// Added to the pelvis height, so that the source's rest pose copied has its lowest foot
    /// joint at the source's, scaled.
    lift: f32,
}

/// Joints of a chain matched by their place along it (first to first, last to last).
fn match_chain(target: &[usize], source: &[usize], out: &mut [Option<usize>]) {
    if target.is_empty() || source.is_empty() {
        return;
    }
    let (n, m) = (target.len(), source.len());
    for (k, &t) in target.iter().enumerate() {
        let s = if n == 1 {
            0
        } else {
            (k * (m - 1) + (n - 1) / 2) / (n - 1)
        };
        out[t] = Some(source[s]);
    }
}

/// The spine from the pelvis to the head (the part of the chain a copy maps).
fn spine(anatomy: &Anatomy) -> Vec<usize> {
    let chain = &anatomy.spine_chain;
    let from = chain.iter().position(|&j| j == anatomy.pelvis).unwrap_or(0);
    let to = chain
        .iter()
        .position(|&j| j == anatomy.head)
        .map_or(chain.len(), |i| i + 1);
    chain[from..to.max(from)].to_vec()
}

/// The horizontal direction from the right thigh to the left one in the rest pose.
fn rest_lateral(rest: &[Vec3], anatomy: &Anatomy) -> Vec3 {
    let d = rest[anatomy.limbs.left_leg.upper] - rest[anatomy.limbs.right_leg.upper];
    Vec3::new(d.x, 0.0, d.z).normalize_or(Vec3::X)
}

/// The height of the lowest foot joint (ankle or toe) in one frame of positions.
fn lowest_foot(pos: &[Vec3], anatomy: &Anatomy) -> f32 {
    [anatomy.limbs.left_leg, anatomy.limbs.right_leg]
        .iter()
        .flat_map(|leg| std::iter::once(leg.end).chain(leg.tip))
        .map(|j| pos[j].y)
        .fold(f32::INFINITY, f32::min)
}

fn leg_length(rest: &[Vec3], anatomy: &Anatomy) -> f32 {
    let leg = anatomy.limbs.left_leg;
    rest[leg.upper].distance(rest[leg.lower]) + rest[leg.lower].distance(rest[leg.end])
}

impl PoseCopy {
    /// The copy from `source` onto `target`.
    #[must_use]
    pub fn new(
        source: &Skeleton,
        source_anatomy: &Anatomy,
        target: &Skeleton,
        target_anatomy: &Anatomy,
    ) -> Self {
        let mut source_of = vec![None; target.len()];
        match_chain(
            &spine(target_anatomy),
            &spine(source_anatomy),
            &mut source_of,
        );
        if let (Some(t), Some(s)) = (target_anatomy.neck, source_anatomy.neck) {
            source_of[t] = Some(s);
        }
        source_of[target_anatomy.pelvis] = Some(source_anatomy.pelvis);
        source_of[target_anatomy.head] = Some(source_anatomy.head);
        for ((_, t), (_, s)) in target_anatomy
            .limbs
            .all()
            .into_iter()
            .zip(source_anatomy.limbs.all())
        {
            for (tj, sj) in [
                (t.root, s.root),
                (Some(t.upper), Some(s.upper)),
                (Some(t.lower), Some(s.lower)),
                (Some(t.end), Some(s.end)),
                (t.tip, s.tip),
            ] {
                if let (Some(tj), Some(sj)) = (tj, sj) {
                    source_of[tj] = Some(sj);
                }
            }
        }
        let (source_rest, source_rot) = rest_globals(source);
        let (target_rest, target_rot) = rest_globals(target);
        let facing = Quat::from_rotation_arc(
            rest_lateral(&source_rest, source_anatomy),
            rest_lateral(&target_rest, target_anatomy),
        );
        // With `c` the turn that aims the target bone's rest tail where the source bone's rest
        // tail points, every mapped bone points where the source's does in every frame:
        // `g_t·T_t = F·g_s·r_s⁻¹·F⁻¹·c·r_t·T_t = F·g_s·T_s` (directions).
        let right = source_of
            .iter()
            .enumerate()
            .map(|(t, s)| {
                s.map_or(Quat::IDENTITY, |s| {
                    let target_tail = target_rot[t] * target_anatomy.tails[t];
                    let source_tail = facing * (source_rot[s] * source_anatomy.tails[s]);
                    let aim = if target_tail.length() > 1e-6 && source_tail.length() > 1e-6 {
                        Quat::from_rotation_arc(target_tail.normalize(), source_tail.normalize())
                    } else {
                        Quat::IDENTITY
                    };
                    source_rot[s].inverse() * facing.inverse() * aim * target_rot[t]
                })
            })
            .collect();
        let rest_local = (0..target.len())
            .map(|j| match target.parent(j) {
                Some(p) => target_rot[p].inverse() * target_rot[j],
                None => target_rot[j],
            })
            .collect();
        let source_leg = leg_length(&source_rest, source_anatomy);
        let scale = if source_leg > 1e-6 {
            leg_length(&target_rest, target_anatomy) / source_leg
        } else {
            1.0
        };
        let mut copy = Self {
            source_of,
            right,
            facing,
            rest_local,
            target: target.clone(),
            source_pelvis: source_anatomy.pelvis,
            target_pelvis: target_anatomy.pelvis,
            scale,
            lift: 0.0,
        };
        // Feet where the source's are: the source's rest pose, copied, has its lowest foot joint
        // at the source's height, scaled.
        let rest = GlobalMotion {
            num_joints: source.len(),
            pos: source_rest.clone(),
            rot: source_rot,
        };
        let copied = copy.copy(&rest);
        let lift = scale * lowest_foot(&source_rest, source_anatomy)
            - lowest_foot(&copied.pos, target_anatomy);
        copy.lift = if lift.is_finite() { lift } else { 0.0 };
        copy
    }

    /// How many target joints take a source joint's rotation.
    #[must_use]
    pub fn mapped_joints(&self) -> usize {
        self.source_of.iter().flatten().count()
    }

    /// The source window `global` (of the source skeleton) as a pose of the target.
    #[must_use]
    pub fn copy(&self, global: &GlobalMotion) -> GlobalMotion {
        let n = self.target.len();
        let frames = global.frames();
        let mut pos = vec![Vec3::ZERO; frames * n];
        let mut rot = vec![Quat::IDENTITY; frames * n];
        for t in 0..frames {
            let source_rot = global.frame_rot(t);
            let rot_t = &mut rot[t * n..(t + 1) * n];
            for j in 0..n {
                rot_t[j] = match (self.source_of[j], self.target.parent(j)) {
                    (Some(s), _) => (self.facing * source_rot[s] * self.right[j]).normalize(),
                    (None, Some(p)) => (rot_t[p] * self.rest_local[j]).normalize(),
                    (None, None) => self.rest_local[j],
                };
            }
            let pos_t = &mut pos[t * n..(t + 1) * n];
            fk_global(&self.target, Vec3::ZERO, rot_t, pos_t);
            let want = self.facing * global.frame_pos(t)[self.source_pelvis] * self.scale
                + Vec3::Y * self.lift;
            let shift = want - pos_t[self.target_pelvis];
            for p in pos_t.iter_mut() {
                *p += shift;
            }
        }
        GlobalMotion {
            num_joints: n,
            pos,
            rot,
        }
    }
}

/// A clip of `source` copied onto `target` at 30 fps, as global motion (what `train stage2
/// --moved-by copy` trains on). Fails where resampling to 30 fps passes a limit.
pub fn copy_motion(
    source: &Skeleton,
    source_anatomy: &Anatomy,
    clip: &Clip,
    target: &Skeleton,
    target_anatomy: &Anatomy,
) -> Result<GlobalMotion, inbetween_core::limits::LimitError> {
    let clip = clip.resampled(30.0)?;
    Ok(PoseCopy::new(source, source_anatomy, target, target_anatomy).copy(&fk_clip(source, &clip)))
}

/// [`copy_motion`] as a clip of local rotations (what `retarget --copy` writes).
pub fn copy_clip(
    source: &Skeleton,
    source_anatomy: &Anatomy,
    clip: &Clip,
    target: &Skeleton,
    target_anatomy: &Anatomy,
) -> Result<Clip, inbetween_core::limits::LimitError> {
    let global = copy_motion(source, source_anatomy, clip, target, target_anatomy)?;
    let n = target.len();
    let mut rot = vec![Quat::IDENTITY; global.rot.len()];
    for (t, out) in rot.chunks_exact_mut(n).enumerate() {
        global_to_local(target, global.frame_rot(t), out);
    }
    let root = (0..global.frames())
        .map(|t| global.frame_pos(t)[0])
        .collect();
    Ok(Clip::new(n, 30.0, root, rot).expect("one rotation per joint and frame"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_core::fixtures::{test_humanoid, zoo};

    /// The test humanoid swinging its arms and legs.
    fn swing(skeleton: &Skeleton, frames: usize) -> GlobalMotion {
        fk_clip(skeleton, &swing_clip(skeleton, frames))
    }

    fn swing_clip(skeleton: &Skeleton, frames: usize) -> Clip {
        let n = skeleton.len();
        let mut root = Vec::new();
        let mut rot = Vec::new();
        for t in 0..frames {
            let s = t as f32 / 4.0;
            root.push(Vec3::new(0.0, 0.9, 0.1 * s));
            for j in 0..n {
                let angle = if matches!(j, 5 | 8 | 11 | 14) {
                    0.6 * s.sin()
                } else {
                    0.0
                };
                rot.push(Quat::from_rotation_x(angle));
            }
        }
        Clip::new(n, 30.0, root, rot).expect("clip")
    }

    #[test]
    fn a_skeleton_copied_onto_itself_or_a_scaled_self_is_the_same_motion() {
        let skeleton = test_humanoid();
        let anatomy = Anatomy::analyse(&skeleton).expect("humanoid");
        let global = swing(&skeleton, 12);
        let copy = PoseCopy::new(&skeleton, &anatomy, &skeleton, &anatomy);
        assert_eq!(copy.mapped_joints(), skeleton.len());
        for (a, b) in copy.copy(&global).pos.iter().zip(&global.pos) {
            assert!(a.distance(*b) < 1e-5, "{a} vs {b}");
        }
        let clip = copy_clip(
            &skeleton,
            &anatomy,
            &swing_clip(&skeleton, 12),
            &skeleton,
            &anatomy,
        )
        .unwrap();
        for (a, b) in fk_clip(&skeleton, &clip).pos.iter().zip(&global.pos) {
            assert!(a.distance(*b) < 1e-5, "{a} vs {b}");
        }
        let big = skeleton.scaled(1.1);
        let big_anatomy = Anatomy::analyse(&big).expect("humanoid");
        let copy = PoseCopy::new(&skeleton, &anatomy, &big, &big_anatomy);
        for (a, b) in copy.copy(&global).pos.iter().zip(&global.pos) {
            assert!(a.distance(*b * 1.1) < 1e-5, "{a} vs {}", *b * 1.1);
        }
    }

    /// A raised arm stays raised on production rigs with other rest rotations, joint counts, a
    /// ground-level root and another facing; bone lengths are the target's.
    #[test]
    fn an_arm_raised_overhead_is_raised_on_another_rig() {
        let skeleton = test_humanoid();
        let anatomy = Anatomy::analyse(&skeleton).expect("humanoid");
        // The left arm (joints 5..=7) turned up about the forward axis, from the shoulder.
        let (mut pos, mut rot) = rest_globals(&skeleton);
        let up = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2 * 0.9);
        for q in &mut rot[5..=7] {
            *q = up * *q;
        }
        fk_global(&skeleton, pos[0], &rot, &mut pos);
        assert!(pos[7].y > pos[4].y);
        let global = GlobalMotion {
            num_joints: skeleton.len(),
            pos,
            rot,
        };
        for target in [
            zoo::cc_base(true),
            zoo::mixamo(),
            zoo::daz_genesis8(),
            zoo::ue5_manny(),
        ] {
            let target_anatomy = Anatomy::analyse(&target).expect("rig");
            let copy = PoseCopy::new(&skeleton, &anatomy, &target, &target_anatomy);
            let out = copy.copy(&global);
            assert!(out.pos.iter().all(|p| p.is_finite()));
            let arm = target_anatomy.limbs.left_arm;
            let (hand, shoulder) = (out.pos[arm.end], out.pos[arm.upper]);
            let other = out.pos[target_anatomy.limbs.right_arm.end];
            assert!(
                hand.y > shoulder.y + 0.2 && other.y < shoulder.y + 0.05,
                "{}: hand {hand}, shoulder {shoulder}, other hand {other}",
                target.joint(0).name
            );
            // The source's feet stand 3 cm up (its ankles): so do the target's, scaled.
            let lowest = [
                target_anatomy.limbs.left_leg,
                target_anatomy.limbs.right_leg,
            ]
            .iter()
            .flat_map(|leg| std::iter::once(leg.end).chain(leg.tip))
            .map(|j| out.pos[j].y)
            .fold(f32::INFINITY, f32::min);
            assert!(
                (0.01..0.05).contains(&lowest),
                "{}: lowest foot joint at {lowest} m",
                target.joint(0).name
            );
            let (rest, _) = rest_globals(&target);
            for j in 1..target.len() {
                let p = target.parent(j).expect("not the root");
                let (a, b) = (out.pos[j].distance(out.pos[p]), rest[j].distance(rest[p]));
                assert!((a - b).abs() < 1e-4, "bone {j}: {a} vs {b}");
            }
        }
    }
}
