//! Posing IK: analytic two-bone IK for arms and legs, a short FABRIK chain solve for the spine
//! and head, and moving the hips while pinned hands or feet stay put.
//!
//! Not METHOD's single-bone IK (that is [`crate::ik`], which turns bone directions back into
//! rotations for rest pose augmentation). Everything here works on world positions from
//! [`fk_local`] and writes back local rotations only: the pose's root position is changed only by
//! [`move_root_keep`], and no joint outside the solved chain changes its local rotation except the
//! end joint, whose local rotation is corrected so that its *world* orientation stays as it was
//! (a foot dragged by its handle keeps pointing where it pointed).

use glam::{Mat3, Quat, Vec3};
use thiserror::Error;

use crate::kinematics::fk_local;
use crate::math::{EPS_LEN, normalize_or_identity};
use crate::{Pose, Skeleton};

/// A target within this distance (metres) of where the solve put the end counts as reached.
pub const REACH_TOLERANCE_M: f32 = 1e-4;

/// Below this sine of the angle between two bones a limb counts as straight (no bend plane).
const STRAIGHT_SIN: f32 = 1e-4;

/// Three joints of an arm or leg: the bone `upper → lower` (thigh, upper arm) and the bone
/// `lower → end` (shin, forearm). Zero-length helper joints between them are skipped, so `lower`
/// is the first ancestor of `end` at another place, and `upper` the first such ancestor of `lower`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct LimbChain {
    pub upper: usize,
    pub lower: usize,
    pub end: usize,
}

impl LimbChain {
    /// The limb that ends at `end` (an ankle or a wrist), or `None` when `end` has fewer than two
    /// ancestors at other places or is not a joint of `skeleton`.
    #[must_use]
    pub fn find(skeleton: &Skeleton, end: usize) -> Option<Self> {
        if end >= skeleton.len() {
            return None;
        }
        let lower = real_parent(skeleton, end)?;
        let upper = real_parent(skeleton, lower)?;
        Some(Self { upper, lower, end })
    }
}

/// The first ancestor of `joint` whose head is not at `joint`'s head in the rest skeleton; of
/// several joints at that place (a knee and its zero-length twist helper), the topmost.
fn real_parent(skeleton: &Skeleton, joint: usize) -> Option<usize> {
    let has_offset = |j: usize| skeleton.joint(j).offset.length() > EPS_LEN;
    let mut x = joint;
    let mut p = loop {
        let p = skeleton.parent(x)?;
        if has_offset(x) {
            break p;
        }
        x = p;
    };
    while !has_offset(p) {
        match skeleton.parent(p) {
            Some(up) => p = up,
            None => break,
        }
    }
    Some(p)
}

/// Where the analytic solve puts the middle joint and the end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBone {
    pub knee: Vec3,
    pub end: Vec3,
    /// Whether `end` is within [`REACH_TOLERANCE_M`] of the target.
    pub reached: bool,
}

/// Analytic two-bone IK on world positions: the upper joint `a` stays, the middle joint `b` and the
/// end `c` move so that the end reaches `target` with both bone lengths kept, the middle joint in
/// the plane through `a`, `target` and `pole`, on the pole's side.
///
/// A target out of reach straightens the limb toward it (or folds it, when too close for two
/// bones of unequal length). Degenerate inputs stay finite: a target at `a` keeps the current
/// limb direction, a pole on the line from `a` to the target keeps the current bend side, and
/// zero-length bones give a limb of one bone.
#[must_use]
pub fn two_bone(a: Vec3, b: Vec3, c: Vec3, target: Vec3, pole: Vec3) -> TwoBone {
    let l1 = (b - a).length();
    let l2 = (c - b).length();
    let to_t = target - a;
    let d = to_t.length();
    let dir = if d > EPS_LEN {
        to_t / d
    } else {
        first_direction(&[c - a, b - a])
    };
    let dc = d.clamp((l1 - l2).abs(), l1 + l2);
    // The side to bend to: the pole, else the current knee, else the current end, else any.
    let bend = [pole - a, b - a, c - b]
        .into_iter()
        .map(|v| v - dir * v.dot(dir))
        .find(|v| v.length() > EPS_LEN.max(1e-4 * (l1 + l2)))
        .map_or_else(|| dir.any_orthonormal_vector(), Vec3::normalize);
    let (cos_a, sin_a) = if l1 > EPS_LEN && dc > EPS_LEN {
        let cos = ((l1 * l1 + dc * dc - l2 * l2) / (2.0 * l1 * dc)).clamp(-1.0, 1.0);
        (cos, (1.0 - cos * cos).max(0.0).sqrt())
    } else {
        (1.0, 0.0)
    };
    let knee = if l1 > EPS_LEN && dc <= EPS_LEN {
        // Folded flat onto the hip (equal bones, target at the hip): the knee goes to the bend side.
        a + bend * l1
    } else {
        a + (dir * cos_a + bend * sin_a) * l1
    };
    let end = a + dir * dc;
    TwoBone {
        knee,
        end,
        reached: (end - target).length() <= REACH_TOLERANCE_M,
    }
}

/// The first of `candidates` with a direction, normalised; `Y` when none has one.
fn first_direction(candidates: &[Vec3]) -> Vec3 {
    candidates
        .iter()
        .find(|v| v.length() > EPS_LEN)
        .map_or(Vec3::Y, |v| v.normalize())
}

/// What a limb solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimbSolve {
    /// Whether the end is within [`REACH_TOLERANCE_M`] of the target.
    pub reached: bool,
    /// The end's world position after the solve.
    pub end: Vec3,
}

/// World positions and rotations of a pose (rest offsets).
fn globals(skeleton: &Skeleton, pose: &Pose, pos: &mut [Vec3], rot: &mut [Quat]) {
    fk_local(skeleton, pose.root_pos, &pose.rot_local, None, pos, rot);
}

/// Turns joint `j` (and so everything below it) by the world rotation `r` about its head.
fn rotate_world(skeleton: &Skeleton, pose: &mut Pose, rot: &[Quat], j: usize, r: Quat) {
    let new_global = r * rot[j];
    pose.rot_local[j] = match skeleton.parent(j) {
        Some(p) => normalize_or_identity(rot[p].inverse() * new_global),
        None => normalize_or_identity(new_global),
    };
}

/// The shortest rotation taking the direction of `from` to that of `to` (identity for a zero vector).
fn arc(from: Vec3, to: Vec3) -> Quat {
    if from.length() <= EPS_LEN || to.length() <= EPS_LEN {
        return Quat::IDENTITY;
    }
    normalize_or_identity(Quat::from_rotation_arc(from.normalize(), to.normalize()))
}

/// The rotation taking the bone `u_old` to `u_new` and the bend plane of (`u_old`, `v_old`) to that
/// of (`u_new`, `v_new`), so that a hinge stays a hinge (no twist about the bone); the shortest arc
/// of the bone when either limb is straight.
fn frame_rotation(u_old: Vec3, v_old: Vec3, u_new: Vec3, v_new: Vec3) -> Quat {
    let basis = |u: Vec3, v: Vec3| -> Option<Mat3> {
        let (lu, lv) = (u.length(), v.length());
        if lu <= EPS_LEN || lv <= EPS_LEN {
            return None;
        }
        let n = u.cross(v);
        if n.length() <= STRAIGHT_SIN * lu * lv {
            return None;
        }
        let e1 = u / lu;
        let e2 = n.normalize();
        Some(Mat3::from_cols(e1, e2, e1.cross(e2)))
    };
    match (basis(u_old, v_old), basis(u_new, v_new)) {
        (Some(m_old), Some(m_new)) => {
            normalize_or_identity(Quat::from_mat3(&(m_new * m_old.transpose())))
        }
        _ => arc(u_old, u_new),
    }
}

/// A point in front of the knee or elbow in the limb's current bend plane, one limb length away
/// from it: the pole that keeps the bend as it is. A straight limb has no bend plane; then the
/// point is in front of the body (the root's +Z), or to its side when the limb points forward.
#[must_use]
pub fn current_pole(skeleton: &Skeleton, pose: &Pose, chain: LimbChain) -> Vec3 {
    let n = skeleton.len();
    let mut pos = vec![Vec3::ZERO; n];
    let mut rot = vec![Quat::IDENTITY; n];
    globals(skeleton, pose, &mut pos, &mut rot);
    pole_of(pos[chain.upper], pos[chain.lower], pos[chain.end], rot[0])
}

fn pole_of(a: Vec3, b: Vec3, c: Vec3, root_rot: Quat) -> Vec3 {
    let len = ((b - a).length() + (c - b).length()).max(EPS_LEN);
    let axis = first_direction(&[c - a, b - a]);
    let perp = |v: Vec3| v - axis * v.dot(axis);
    let knee_side = perp(b - a);
    let side = if knee_side.length() > STRAIGHT_SIN * len {
        knee_side
    } else {
        let forward = perp(root_rot * Vec3::Z);
        if forward.length() > 0.1 {
            forward
        } else {
            perp(root_rot * Vec3::X)
        }
    };
    b + side.normalize_or(axis.any_orthonormal_vector()) * len
}

/// Two-bone IK of one limb: turns `upper` and `lower` so that `end` reaches `target` with the
/// knee or elbow in the plane of (upper, target, `pole`), `pole` `None` keeping the current bend
/// plane ([`current_pole`]). Only the local rotations of `upper`, `lower` and `end` change; the
/// end's world orientation is kept. Never produces a non-finite rotation.
pub fn solve_limb(
    skeleton: &Skeleton,
    pose: &mut Pose,
    chain: LimbChain,
    target: Vec3,
    pole: Option<Vec3>,
) -> LimbSolve {
    let n = skeleton.len();
    let mut pos = vec![Vec3::ZERO; n];
    let mut rot = vec![Quat::IDENTITY; n];
    solve_limb_with(skeleton, pose, chain, target, pole, &mut pos, &mut rot)
}

/// [`solve_limb`] with caller-owned FK buffers (`skeleton.len()` long), for loops over frames.
pub fn solve_limb_with(
    skeleton: &Skeleton,
    pose: &mut Pose,
    chain: LimbChain,
    target: Vec3,
    pole: Option<Vec3>,
    pos: &mut [Vec3],
    rot: &mut [Quat],
) -> LimbSolve {
    let LimbChain { upper, lower, end } = chain;
    globals(skeleton, pose, pos, rot);
    let end_rot = rot[end];
    let (a, b, c) = (pos[upper], pos[lower], pos[end]);
    let target = if target.is_finite() { target } else { c };
    let pole = pole
        .filter(|p| p.is_finite())
        .unwrap_or_else(|| pole_of(a, b, c, rot[0]));
    let sol = two_bone(a, b, c, target, pole);

    let r1 = frame_rotation(b - a, c - b, sol.knee - a, sol.end - sol.knee);
    rotate_world(skeleton, pose, rot, upper, r1);
    globals(skeleton, pose, pos, rot);
    let r2 = arc(pos[end] - pos[lower], sol.end - pos[lower]);
    rotate_world(skeleton, pose, rot, lower, r2);
    globals(skeleton, pose, pos, rot);
    if let Some(p) = skeleton.parent(end) {
        pose.rot_local[end] = normalize_or_identity(rot[p].inverse() * end_rot);
    }
    LimbSolve {
        reached: (pos[end] - target).length() <= REACH_TOLERANCE_M,
        end: pos[end],
    }
}

/// Why a chain could not be solved.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum IkError {
    #[error("a chain needs at least two joints, got {len}")]
    ChainTooShort { len: usize },
    #[error("joint {joint} is not in a skeleton of {joints} joints")]
    NoSuchJoint { joint: usize, joints: usize },
    #[error(
        "joint {child} does not hang below joint {parent}: a chain runs from a joint down to its descendants"
    )]
    NotAChain { parent: usize, child: usize },
}

/// What a chain solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainSolve {
    /// Whether the last joint is within [`REACH_TOLERANCE_M`] of the target.
    pub reached: bool,
    /// The last joint's world position after the solve.
    pub end: Vec3,
    /// FABRIK iterations run.
    pub iterations: usize,
}

/// FABRIK on a chain of joints (`chain[0]` stays, each joint a descendant of the one before, e.g.
/// hips → spine → chest → neck → head), at most `iterations` forward-backward passes; then each
/// chain joint is turned by the shortest arc onto its new segment. The last joint keeps its world
/// orientation. A target out of reach straightens the chain toward it.
pub fn solve_chain(
    skeleton: &Skeleton,
    pose: &mut Pose,
    chain: &[usize],
    target: Vec3,
    iterations: usize,
) -> Result<ChainSolve, IkError> {
    if chain.len() < 2 {
        return Err(IkError::ChainTooShort { len: chain.len() });
    }
    let n = skeleton.len();
    if let Some(&joint) = chain.iter().find(|&&j| j >= n) {
        return Err(IkError::NoSuchJoint { joint, joints: n });
    }
    if let Some(w) = chain
        .windows(2)
        .find(|w| w[0] == w[1] || !skeleton.is_ancestor_or_self(w[0], w[1]))
    {
        return Err(IkError::NotAChain {
            parent: w[0],
            child: w[1],
        });
    }
    let mut pos = vec![Vec3::ZERO; n];
    let mut rot = vec![Quat::IDENTITY; n];
    globals(skeleton, pose, &mut pos, &mut rot);
    let last = chain[chain.len() - 1];
    let last_rot = rot[last];
    let target = if target.is_finite() {
        target
    } else {
        pos[last]
    };
    let mut p: Vec<Vec3> = chain.iter().map(|&j| pos[j]).collect();
    let lengths: Vec<f32> = p.windows(2).map(|w| (w[1] - w[0]).length()).collect();
    let total: f32 = lengths.iter().sum();
    let root = p[0];
    let k = p.len() - 1;
    let mut used = 0;
    if (target - root).length() >= total {
        let dir = first_direction(&[target - root, p[k] - root]);
        for i in 0..k {
            p[i + 1] = p[i] + dir * lengths[i];
        }
    } else {
        while used < iterations && (p[k] - target).length() > REACH_TOLERANCE_M * 0.1 {
            used += 1;
            p[k] = target;
            for i in (0..k).rev() {
                let d = (p[i] - p[i + 1]).normalize_or(Vec3::Y);
                p[i] = p[i + 1] + d * lengths[i];
            }
            p[0] = root;
            for i in 0..k {
                let d = (p[i + 1] - p[i]).normalize_or(Vec3::Y);
                p[i + 1] = p[i] + d * lengths[i];
            }
        }
    }
    for i in 0..k {
        globals(skeleton, pose, &mut pos, &mut rot);
        let r = arc(pos[chain[i + 1]] - pos[chain[i]], p[i + 1] - pos[chain[i]]);
        rotate_world(skeleton, pose, &rot, chain[i], r);
    }
    globals(skeleton, pose, &mut pos, &mut rot);
    if let Some(parent) = skeleton.parent(last) {
        pose.rot_local[last] = normalize_or_identity(rot[parent].inverse() * last_rot);
    }
    Ok(ChainSolve {
        reached: (pos[last] - target).length() <= REACH_TOLERANCE_M,
        end: pos[last],
        iterations: used,
    })
}

/// Moves the root to `new_root_pos` while each pinned limb's end stays at its given world
/// position: every pinned limb is solved after the move, bending in its current plane. Returns
/// one [`LimbSolve`] per pin (a pin out of reach after the move is straightened toward it).
pub fn move_root_keep(
    skeleton: &Skeleton,
    pose: &mut Pose,
    new_root_pos: Vec3,
    pinned: &[(LimbChain, Vec3)],
) -> Vec<LimbSolve> {
    if new_root_pos.is_finite() {
        pose.root_pos = new_root_pos;
    }
    pinned
        .iter()
        .map(|&(chain, target)| solve_limb(skeleton, pose, chain, target, None))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::test_humanoid;
    use crate::{Joint, math::is_finite_quat};

    const L_UP: usize = 11;
    const L_LEG: usize = 12;
    const L_FOOT: usize = 13;
    const R_FOOT: usize = 16;

    /// A standing pose with both knees a little bent forward (so there is a bend plane).
    fn bent_pose(s: &Skeleton) -> Pose {
        let mut rot = s.rest_rot_local().to_vec();
        for (up, leg) in [(11, 12), (14, 15)] {
            rot[up] = Quat::from_rotation_x(-0.3);
            rot[leg] = Quat::from_rotation_x(0.6);
        }
        rot[L_FOOT] = Quat::from_rotation_x(-0.3);
        rot[5] = Quat::from_rotation_z(-1.0);
        rot[6] = Quat::from_rotation_y(0.5);
        Pose {
            root_pos: Vec3::new(0.0, 0.88, 0.0),
            rot_local: rot,
        }
    }

    fn world(s: &Skeleton, pose: &Pose) -> (Vec<Vec3>, Vec<Quat>) {
        let mut pos = vec![Vec3::ZERO; s.len()];
        let mut rot = vec![Quat::IDENTITY; s.len()];
        globals(s, pose, &mut pos, &mut rot);
        (pos, rot)
    }

    fn leg() -> LimbChain {
        LimbChain {
            upper: L_UP,
            lower: L_LEG,
            end: L_FOOT,
        }
    }

    /// Deterministic pseudo-random numbers in [0, 1).
    fn rand(state: &mut u64) -> f32 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    #[test]
    fn limb_chain_finds_the_leg_and_skips_zero_length_joints() {
        let s = test_humanoid();
        assert_eq!(LimbChain::find(&s, L_FOOT), Some(leg()));
        assert_eq!(LimbChain::find(&s, 0), None);
        assert_eq!(LimbChain::find(&s, 1), None);
        assert_eq!(LimbChain::find(&s, 99), None);
        // A zero-length twist helper between the shin and the foot.
        let mut joints = s.joints().to_vec();
        joints.push(Joint {
            name: "LeftLegTwist".into(),
            parent: Some(L_LEG),
            offset: Vec3::ZERO,
            end_site: None,
        });
        joints.push(Joint {
            name: "LeftFoot2".into(),
            parent: Some(17),
            offset: Vec3::new(0.0, -0.4, 0.0),
            end_site: None,
        });
        let s2 = Skeleton::new(joints).unwrap();
        let chain = LimbChain::find(&s2, 18).unwrap();
        assert_eq!((chain.upper, chain.lower, chain.end), (L_UP, L_LEG, 18));
        // And the solve works through the helper, which is turned along.
        let mut pose = bent_pose(&s2);
        pose.rot_local[17] = Quat::from_rotation_y(0.4);
        let (pos, _) = world(&s2, &pose);
        let target = pos[18] + Vec3::new(0.05, 0.1, 0.08);
        let out = solve_limb(&s2, &mut pose, chain, target, None);
        assert!(out.reached, "{out:?}");
        assert!((world(&s2, &pose).0[18] - target).length() < 1e-4);
    }

    #[test]
    fn two_bone_reaches_reachable_targets_within_a_tenth_of_a_millimetre() {
        let s = test_humanoid();
        let mut state = 7;
        for _ in 0..500 {
            let mut pose = bent_pose(&s);
            let (pos, _) = world(&s, &pose);
            let hip = pos[L_UP];
            // Anywhere from 0.1 m to 0.8 m from the hip (the leg is 0.82 m, 0.02 m difference).
            let dir = Vec3::new(
                rand(&mut state) - 0.5,
                rand(&mut state) - 0.8,
                rand(&mut state) - 0.5,
            )
            .normalize();
            let target = hip + dir * (0.1 + 0.7 * rand(&mut state));
            let out = solve_limb(&s, &mut pose, leg(), target, None);
            let (after, _) = world(&s, &pose);
            assert!(out.reached, "target {target:?}: {out:?}");
            assert!(
                (after[L_FOOT] - target).length() < 1e-4,
                "{:?} vs {target:?}",
                after[L_FOOT]
            );
            assert!((after[L_FOOT] - out.end).length() < 1e-6);
        }
    }

    #[test]
    fn two_bone_keeps_bone_lengths_and_touches_only_the_limb() {
        let s = test_humanoid();
        let mut pose = bent_pose(&s);
        let before = pose.clone();
        let (pos, rot) = world(&s, &pose);
        let target = pos[L_FOOT] + Vec3::new(0.1, 0.25, 0.2);
        solve_limb(&s, &mut pose, leg(), target, None);
        let (after, rot_after) = world(&s, &pose);
        for (a, b) in [(L_UP, L_LEG), (L_LEG, L_FOOT)] {
            let l0 = (pos[b] - pos[a]).length();
            let l1 = (after[b] - after[a]).length();
            assert!((l1 - l0).abs() / l0 < 1e-6, "{l0} → {l1}");
        }
        for j in 0..s.len() {
            if ![L_UP, L_LEG, L_FOOT].contains(&j) {
                assert_eq!(pose.rot_local[j], before.rot_local[j], "joint {j}");
            }
        }
        assert_eq!(pose.root_pos, before.root_pos);
        // The foot keeps its world orientation.
        assert!(rot_after[L_FOOT].dot(rot[L_FOOT]).abs() > 1.0 - 1e-6);
        assert!((rot_after[L_FOOT] * Vec3::Z - rot[L_FOOT] * Vec3::Z).length() < 1e-3);
        // The other leg did not move.
        assert!((after[R_FOOT] - pos[R_FOOT]).length() < 1e-6);
    }

    #[test]
    fn two_bone_keeps_the_knee_in_the_pole_plane_on_the_pole_side() {
        let s = test_humanoid();
        let mut state = 3;
        for _ in 0..200 {
            let mut pose = bent_pose(&s);
            let (pos, _) = world(&s, &pose);
            let hip = pos[L_UP];
            let target = hip
                + Vec3::new(
                    0.4 * (rand(&mut state) - 0.5),
                    -0.3 - 0.4 * rand(&mut state),
                    0.4 * (rand(&mut state) - 0.5),
                );
            let pole = hip
                + Vec3::new(
                    2.0 * (rand(&mut state) - 0.5),
                    -0.4,
                    2.0 * (rand(&mut state) - 0.5),
                );
            solve_limb(&s, &mut pose, leg(), target, Some(pole));
            let (after, _) = world(&s, &pose);
            let normal = (target - hip).cross(pole - hip).normalize();
            let knee = after[L_LEG] - hip;
            assert!(
                knee.dot(normal).abs() < 1e-5,
                "off the plane by {}",
                knee.dot(normal)
            );
            let axis = (target - hip).normalize();
            let pole_side = (pole - hip) - axis * (pole - hip).dot(axis);
            assert!(
                knee.dot(pole_side) > 0.0,
                "knee on the far side of the pole"
            );
        }
    }

    #[test]
    fn two_bone_straightens_toward_unreachable_targets_without_flipping() {
        let s = test_humanoid();
        let mut pose = bent_pose(&s);
        let (pos, _) = world(&s, &pose);
        let hip = pos[L_UP];
        let pole = current_pole(&s, &pose, leg());
        let forward = pole - pos[L_LEG];
        // The foot is pulled down and forward, past the leg's reach, and back.
        for step in 0..40 {
            let far = 0.5 + 0.025 * step as f32;
            let far = if step < 20 {
                far
            } else {
                1.5 - 0.025 * step as f32
            };
            let target = hip + Vec3::new(0.0, -far, 0.1 * far);
            let out = solve_limb(&s, &mut pose, leg(), target, Some(pole));
            let (after, _) = world(&s, &pose);
            let reach = 0.82;
            if (target - hip).length() > reach + 1e-3 {
                assert!(!out.reached);
                let expected = hip + (target - hip).normalize() * reach;
                assert!((after[L_FOOT] - expected).length() < 1e-4, "step {step}");
                // Straight: the knee on the line from the hip to the target.
                let axis = (target - hip).normalize();
                let k = after[L_LEG] - hip;
                assert!((k - axis * k.dot(axis)).length() < 1e-3, "step {step}");
            } else {
                assert!(out.reached, "step {step}");
                let k = after[L_LEG] - hip;
                let axis = (target - hip).normalize();
                let side = k - axis * k.dot(axis);
                assert!(
                    side.dot(forward) >= -1e-6,
                    "the knee flipped at step {step}"
                );
            }
            assert!(pose.rot_local.iter().all(|q| is_finite_quat(*q)));
        }
    }

    #[test]
    fn two_bone_is_finite_in_degenerate_cases() {
        let s = test_humanoid();
        let pose0 = bent_pose(&s);
        let (pos, _) = world(&s, &pose0);
        let hip = pos[L_UP];
        let cases = [
            ("target at the hip", hip, None),
            ("target at the hip, pole at the hip", hip, Some(hip)),
            (
                "target on the pole line",
                hip + Vec3::new(0.0, -0.5, 0.0),
                Some(hip + Vec3::new(0.0, -1.0, 0.0)),
            ),
            (
                "pole on the limb",
                hip + Vec3::new(0.0, -0.5, 0.1),
                Some(pos[L_LEG]),
            ),
            ("non-finite target", Vec3::NAN, None),
            (
                "non-finite pole",
                hip + Vec3::new(0.0, -0.5, 0.0),
                Some(Vec3::INFINITY),
            ),
            ("very far", hip + Vec3::new(1e6, -1e6, 0.0), None),
        ];
        for (what, target, pole) in cases {
            let mut pose = pose0.clone();
            let out = solve_limb(&s, &mut pose, leg(), target, pole);
            assert!(out.end.is_finite(), "{what}: {out:?}");
            assert!(pose.rot_local.iter().all(|q| is_finite_quat(*q)), "{what}");
            let (after, _) = world(&s, &pose);
            assert!(after.iter().all(|p| p.is_finite()), "{what}");
        }
        // A straight leg (no bend plane) and a target on its line.
        let s_pose = Pose {
            root_pos: Vec3::new(0.0, 0.9, 0.0),
            rot_local: s.rest_rot_local().to_vec(),
        };
        let (pos, _) = world(&s, &s_pose);
        let mut pose = s_pose.clone();
        let out = solve_limb(&s, &mut pose, leg(), pos[L_UP] - Vec3::Y * 0.5, None);
        assert!(out.reached, "{out:?}");
        let knee = world(&s, &pose).0[L_LEG];
        assert!(
            knee.z > pos[L_LEG].z,
            "a straight leg bends its knee forward: {knee:?}"
        );
        // Zero-length bones, straight on the solver.
        let a = Vec3::ZERO;
        for (b, c) in [
            (Vec3::ZERO, Vec3::new(0.0, -0.4, 0.0)),
            (Vec3::new(0.0, -0.4, 0.0), Vec3::new(0.0, -0.4, 0.0)),
            (Vec3::ZERO, Vec3::ZERO),
        ] {
            for t in [
                Vec3::ZERO,
                Vec3::new(0.1, -0.2, 0.0),
                Vec3::new(0.0, -5.0, 0.0),
            ] {
                let r = two_bone(a, b, c, t, Vec3::Z);
                assert!(r.knee.is_finite() && r.end.is_finite(), "{b:?} {c:?} {t:?}");
                let l = (c - b).length() + (b - a).length();
                assert!((r.end - a).length() <= l + 1e-6);
            }
        }
        // Equal bones folded onto the hip.
        let r = two_bone(
            a,
            Vec3::new(0.0, -0.4, 0.0),
            Vec3::new(0.0, -0.8, 0.0),
            a,
            Vec3::Z,
        );
        assert!((r.end - a).length() < 1e-6 && r.reached);
        assert!(((r.knee - a).length() - 0.4).abs() < 1e-5, "{r:?}");
    }

    #[test]
    fn solve_chain_reaches_with_the_head_and_refuses_broken_chains() {
        let s = test_humanoid();
        let mut pose = bent_pose(&s);
        let chain = [0, 1, 2, 3, 4];
        let (pos, rot) = world(&s, &pose);
        let target = pos[4] + Vec3::new(0.1, -0.05, 0.15);
        let out = solve_chain(&s, &mut pose, &chain, target, 30).unwrap();
        let (after, rot_after) = world(&s, &pose);
        assert!(out.reached, "{out:?}");
        assert!((after[4] - target).length() < 1e-4);
        assert_eq!(after[0], pos[0]);
        for w in chain.windows(2) {
            let l0 = (pos[w[1]] - pos[w[0]]).length();
            assert!(((after[w[1]] - after[w[0]]).length() - l0).abs() < 1e-5);
        }
        assert!(
            rot_after[4].dot(rot[4]).abs() > 1.0 - 1e-5,
            "the head keeps its orientation"
        );
        // Out of reach: straight toward the target.
        let mut pose = bent_pose(&s);
        let far = pos[0] + Vec3::new(0.0, 3.0, 1.0);
        let out = solve_chain(&s, &mut pose, &chain, far, 30).unwrap();
        assert!(!out.reached);
        let dir = (far - pos[0]).normalize();
        assert!(((out.end - pos[0]).normalize() - dir).length() < 1e-4);
        // Broken chains.
        let mut pose = bent_pose(&s);
        let before = pose.clone();
        assert_eq!(
            solve_chain(&s, &mut pose, &[0], target, 10),
            Err(IkError::ChainTooShort { len: 1 })
        );
        assert_eq!(
            solve_chain(&s, &mut pose, &[2, 11], target, 10),
            Err(IkError::NotAChain {
                parent: 2,
                child: 11
            })
        );
        assert_eq!(
            solve_chain(&s, &mut pose, &[0, 40], target, 10),
            Err(IkError::NoSuchJoint {
                joint: 40,
                joints: 17
            })
        );
        assert_eq!(pose, before, "a refused chain leaves the pose alone");
    }

    #[test]
    fn move_root_keep_leaves_pinned_feet_in_place() {
        let s = test_humanoid();
        let mut pose = bent_pose(&s);
        let (pos, _) = world(&s, &pose);
        let right = LimbChain::find(&s, R_FOOT).unwrap();
        let pins = [(leg(), pos[L_FOOT]), (right, pos[R_FOOT])];
        let new_root = pose.root_pos + Vec3::new(0.03, -0.08, 0.05);
        let out = move_root_keep(&s, &mut pose, new_root, &pins);
        let (after, _) = world(&s, &pose);
        assert_eq!(pose.root_pos, new_root);
        assert!(out.iter().all(|o| o.reached), "{out:?}");
        assert!((after[L_FOOT] - pos[L_FOOT]).length() < 1e-4);
        assert!((after[R_FOOT] - pos[R_FOOT]).length() < 1e-4);
        // The hands moved with the body.
        assert!((after[7] - pos[7] - Vec3::new(0.03, -0.08, 0.05)).length() < 1e-5);
    }
}
