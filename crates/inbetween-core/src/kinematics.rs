//! Forward kinematics and local ↔ global rotations (METHOD §2, supplementary Algorithm 2).
//!
//! `g_n = g_m ⊗ l_n` and `p_n = p_m + QR(H_n, g_m)` for every joint in parent-before-child order.
//! The per-frame functions write into caller-owned slices so that hot loops (playback, sampling,
//! evaluation) do not allocate.

use glam::{Quat, Vec3};

use super::{Clip, Skeleton};

/// Global positions and rotations of a clip, `frames × joints`, flat.
#[derive(Clone, Debug, PartialEq)]
pub struct GlobalMotion {
    pub num_joints: usize,
    pub pos: Vec<Vec3>,
    pub rot: Vec<Quat>,
}

impl GlobalMotion {
    #[must_use]
    pub fn frames(&self) -> usize {
        self.pos.len() / self.num_joints.max(1)
    }

    #[must_use]
    pub fn frame_pos(&self, frame: usize) -> &[Vec3] {
        &self.pos[frame * self.num_joints..(frame + 1) * self.num_joints]
    }

    #[must_use]
    pub fn frame_rot(&self, frame: usize) -> &[Quat] {
        &self.rot[frame * self.num_joints..(frame + 1) * self.num_joints]
    }
}

/// FK of one frame from local rotations. `offsets` replaces the skeleton's offsets when given
/// (animated offsets); the root's head is `root_pos`.
pub fn fk_local(
    skeleton: &Skeleton,
    root_pos: Vec3,
    rot_local: &[Quat],
    offsets: Option<&[Vec3]>,
    pos_out: &mut [Vec3],
    rot_out: &mut [Quat],
) {
    let joints = skeleton.joints();
    pos_out[0] = root_pos;
    rot_out[0] = rot_local[0];
    for n in 1..joints.len() {
        let m = joints[n].parent.unwrap_or(0);
        let offset = offsets.map_or(joints[n].offset, |o| o[n]);
        let g_m = rot_out[m];
        rot_out[n] = g_m * rot_local[n];
        pos_out[n] = pos_out[m] + g_m * offset;
    }
}

/// FK of one frame from global rotations (Algorithm 2): only positions are computed.
pub fn fk_global(skeleton: &Skeleton, root_pos: Vec3, rot_global: &[Quat], pos_out: &mut [Vec3]) {
    let joints = skeleton.joints();
    pos_out[0] = root_pos;
    for n in 1..joints.len() {
        let m = joints[n].parent.unwrap_or(0);
        pos_out[n] = pos_out[m] + rot_global[m] * joints[n].offset;
    }
}

/// FK of every frame of a clip.
#[must_use]
pub fn fk_clip(skeleton: &Skeleton, clip: &Clip) -> GlobalMotion {
    let n = skeleton.len();
    let frames = clip.frames();
    let mut pos = vec![Vec3::ZERO; frames * n];
    let mut rot = vec![Quat::IDENTITY; frames * n];
    for t in 0..frames {
        fk_local(
            skeleton,
            clip.root_positions()[t],
            clip.frame_rotations(t),
            clip.frame_offsets(t),
            &mut pos[t * n..(t + 1) * n],
            &mut rot[t * n..(t + 1) * n],
        );
    }
    GlobalMotion {
        num_joints: n,
        pos,
        rot,
    }
}

/// Global rotations of one frame from local ones.
pub fn local_to_global(skeleton: &Skeleton, rot_local: &[Quat], rot_global: &mut [Quat]) {
    rot_global[0] = rot_local[0];
    for n in 1..skeleton.len() {
        let m = skeleton.parent(n).unwrap_or(0);
        rot_global[n] = rot_global[m] * rot_local[n];
    }
}

/// Local rotations of one frame from global ones: `l_n = g_m⁻¹ ⊗ g_n`.
pub fn global_to_local(skeleton: &Skeleton, rot_global: &[Quat], rot_local: &mut [Quat]) {
    rot_local[0] = rot_global[0];
    for n in 1..skeleton.len() {
        let m = skeleton.parent(n).unwrap_or(0);
        rot_local[n] = super::math::normalize_or_identity(rot_global[m].inverse() * rot_global[n]);
    }
}

/// Global joint positions of the rest pose (root at its skeleton offset).
#[must_use]
pub fn rest_positions(skeleton: &Skeleton) -> Vec<Vec3> {
    rest_globals(skeleton).0
}

/// Global joint positions and rotations of the rest pose (root at its skeleton offset).
#[must_use]
pub fn rest_globals(skeleton: &Skeleton) -> (Vec<Vec3>, Vec<Quat>) {
    let n = skeleton.len();
    let mut pos = vec![Vec3::ZERO; n];
    let mut rot = vec![Quat::IDENTITY; n];
    fk_local(
        skeleton,
        skeleton.joint(0).offset,
        skeleton.rest_rot_local(),
        None,
        &mut pos,
        &mut rot,
    );
    (pos, rot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::test_humanoid;

    #[test]
    fn rest_pose_adds_offsets() {
        let s = test_humanoid();
        let p = rest_positions(&s);
        assert!(
            (p[4] - Vec3::new(0.0, 1.55, 0.0)).length() < 1e-6,
            "{:?}",
            p[4]
        );
        assert!(
            (p[7] - Vec3::new(0.71, 1.4, 0.0)).length() < 1e-6,
            "{:?}",
            p[7]
        );
    }

    #[test]
    fn local_global_round_trip_and_fk_agree() {
        let s = test_humanoid();
        let n = s.len();
        let local: Vec<Quat> = (0..n)
            .map(|i| Quat::from_euler(glam::EulerRot::ZXY, 0.1 * i as f32, -0.2, 0.05 * i as f32))
            .collect();
        let mut global = vec![Quat::IDENTITY; n];
        local_to_global(&s, &local, &mut global);
        let mut back = vec![Quat::IDENTITY; n];
        global_to_local(&s, &global, &mut back);
        for (a, b) in local.iter().zip(&back) {
            assert!(a.dot(*b).abs() > 1.0 - 1e-6, "{a:?} vs {b:?}");
        }
        let (mut p1, mut r1) = (vec![Vec3::ZERO; n], vec![Quat::IDENTITY; n]);
        fk_local(&s, Vec3::ONE, &local, None, &mut p1, &mut r1);
        let mut p2 = vec![Vec3::ZERO; n];
        fk_global(&s, Vec3::ONE, &global, &mut p2);
        for (a, b) in p1.iter().zip(&p2) {
            assert!((*a - *b).length() < 1e-5);
        }
    }
}
