//! A clip: root positions and local joint rotations per frame, at a frame rate (METHOD §0).
//!
//! Storage is flat (`frames × joints`) so that clips of thousands of frames stay one allocation
//! and slices of a frame can be handed to kinematics without copying.

use crate::limits::{self, LimitError};
use glam::{Quat, Vec3};
use thiserror::Error;

use super::math::{
    is_finite_quat, is_finite_vec, make_sign_continuous, normalize_or_identity, slerp_shortest,
    unit_or_normalized,
};

/// One full pose: what a keyframe holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    /// World position of the root joint's head, metres.
    pub root_pos: Vec3,
    /// Local rotation of every joint (relative to its parent).
    pub rot_local: Vec<Quat>,
}

/// Why data is not a clip.
#[derive(Debug, Error, PartialEq)]
pub enum ClipError {
    #[error("frame rate must be finite and positive, got {fps}")]
    BadFps { fps: f32 },
    #[error("{what}: expected {expected} values, got {got}")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("frame {frame} holds a non-finite value")]
    NonFinite { frame: usize },
    #[error("frames {start}..{end} are outside a clip of {frames} frames")]
    OutOfRange {
        start: usize,
        end: usize,
        frames: usize,
    },
    /// Boxed: errors travel inside others, and the limit's words are long.
    #[error(transparent)]
    Limit(Box<LimitError>),
}

impl From<LimitError> for ClipError {
    fn from(e: LimitError) -> Self {
        Self::Limit(Box::new(e))
    }
}

/// Motion of one skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    fps: f32,
    num_joints: usize,
    root_pos: Vec<Vec3>,
    rot_local: Vec<Quat>,
    /// Animated joint offsets (BVH translation channels below the root), `frames × joints`;
    /// `None` when every joint keeps its skeleton offset.
    local_offsets: Option<Vec<Vec3>>,
}

impl Clip {
    /// A clip from per-frame root positions and `frames × joints` local rotations.
    /// Rotations are normalised (already-unit ones kept bit for bit); non-finite values are refused.
    pub fn new(
        num_joints: usize,
        fps: f32,
        root_pos: Vec<Vec3>,
        rot_local: Vec<Quat>,
    ) -> Result<Self, ClipError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(ClipError::BadFps { fps });
        }
        let frames = root_pos.len();
        if rot_local.len() != frames * num_joints {
            return Err(ClipError::WrongLength {
                what: "local rotations",
                expected: frames * num_joints,
                got: rot_local.len(),
            });
        }
        if let Some(frame) = root_pos.iter().position(|&p| !is_finite_vec(p)) {
            return Err(ClipError::NonFinite { frame });
        }
        if let Some(i) = rot_local.iter().position(|&q| !is_finite_quat(q)) {
            return Err(ClipError::NonFinite {
                frame: i / num_joints.max(1),
            });
        }
        let rot_local = rot_local.into_iter().map(unit_or_normalized).collect();
        Ok(Self {
            fps,
            num_joints,
            root_pos,
            rot_local,
            local_offsets: None,
        })
    }

    /// Adds animated joint offsets (`frames × joints`, in each parent's frame, metres).
    pub fn with_local_offsets(mut self, offsets: Vec<Vec3>) -> Result<Self, ClipError> {
        if offsets.len() != self.rot_local.len() {
            return Err(ClipError::WrongLength {
                what: "local offsets",
                expected: self.rot_local.len(),
                got: offsets.len(),
            });
        }
        if let Some(i) = offsets.iter().position(|&p| !is_finite_vec(p)) {
            return Err(ClipError::NonFinite {
                frame: i / self.num_joints.max(1),
            });
        }
        self.local_offsets = Some(offsets);
        Ok(self)
    }

    /// A clip holding `frames` copies of one pose.
    pub fn from_pose(pose: &Pose, frames: usize, fps: f32) -> Result<Self, ClipError> {
        let rot = (0..frames)
            .flat_map(|_| pose.rot_local.iter().copied())
            .collect();
        Self::new(pose.rot_local.len(), fps, vec![pose.root_pos; frames], rot)
    }

    /// A clip from a list of poses.
    pub fn from_poses(poses: &[Pose], num_joints: usize, fps: f32) -> Result<Self, ClipError> {
        let mut rot = Vec::with_capacity(poses.len() * num_joints);
        for p in poses {
            if p.rot_local.len() != num_joints {
                return Err(ClipError::WrongLength {
                    what: "pose rotations",
                    expected: num_joints,
                    got: p.rot_local.len(),
                });
            }
            rot.extend_from_slice(&p.rot_local);
        }
        Self::new(
            num_joints,
            fps,
            poses.iter().map(|p| p.root_pos).collect(),
            rot,
        )
    }

    #[must_use]
    pub fn fps(&self) -> f32 {
        self.fps
    }

    /// Seconds per frame.
    #[must_use]
    pub fn frame_time_secs(&self) -> f32 {
        1.0 / self.fps
    }

    #[must_use]
    pub fn frames(&self) -> usize {
        self.root_pos.len()
    }

    #[must_use]
    pub fn num_joints(&self) -> usize {
        self.num_joints
    }

    #[must_use]
    pub fn root_positions(&self) -> &[Vec3] {
        &self.root_pos
    }

    /// All local rotations, `frames × joints`.
    #[must_use]
    pub fn rotations(&self) -> &[Quat] {
        &self.rot_local
    }

    /// Local rotations of one frame.
    #[must_use]
    pub fn frame_rotations(&self, frame: usize) -> &[Quat] {
        &self.rot_local[frame * self.num_joints..(frame + 1) * self.num_joints]
    }

    /// Animated offsets of one frame, if the clip has them.
    #[must_use]
    pub fn frame_offsets(&self, frame: usize) -> Option<&[Vec3]> {
        self.local_offsets
            .as_ref()
            .map(|o| &o[frame * self.num_joints..(frame + 1) * self.num_joints])
    }

    /// Whether some joint below the root has animated offsets.
    #[must_use]
    pub fn has_local_offsets(&self) -> bool {
        self.local_offsets.is_some()
    }

    /// The pose at a frame.
    #[must_use]
    pub fn pose(&self, frame: usize) -> Pose {
        Pose {
            root_pos: self.root_pos[frame],
            rot_local: self.frame_rotations(frame).to_vec(),
        }
    }

    /// Overwrites one frame with a pose (rotations normalised, already-unit ones kept bit for bit).
    pub fn set_pose(&mut self, frame: usize, pose: &Pose) -> Result<(), ClipError> {
        if frame >= self.frames() {
            return Err(ClipError::OutOfRange {
                start: frame,
                end: frame + 1,
                frames: self.frames(),
            });
        }
        if pose.rot_local.len() != self.num_joints {
            return Err(ClipError::WrongLength {
                what: "pose rotations",
                expected: self.num_joints,
                got: pose.rot_local.len(),
            });
        }
        if !is_finite_vec(pose.root_pos) || !pose.rot_local.iter().all(|&q| is_finite_quat(q)) {
            return Err(ClipError::NonFinite { frame });
        }
        self.root_pos[frame] = pose.root_pos;
        let n = self.num_joints;
        for (dst, &src) in self.rot_local[frame * n..(frame + 1) * n]
            .iter_mut()
            .zip(&pose.rot_local)
        {
            *dst = unit_or_normalized(src);
        }
        Ok(())
    }

    /// Frames `start..start + len` as a new clip.
    pub fn window(&self, start: usize, len: usize) -> Result<Self, ClipError> {
        let end = start + len;
        if end > self.frames() {
            return Err(ClipError::OutOfRange {
                start,
                end,
                frames: self.frames(),
            });
        }
        let n = self.num_joints;
        Ok(Self {
            fps: self.fps,
            num_joints: n,
            root_pos: self.root_pos[start..end].to_vec(),
            rot_local: self.rot_local[start * n..end * n].to_vec(),
            local_offsets: self
                .local_offsets
                .as_ref()
                .map(|o| o[start * n..end * n].to_vec()),
        })
    }

    /// Keeps every `step`-th frame (120 fps → 30 fps is `step = 4`).
    #[must_use]
    pub fn every_nth(&self, step: usize) -> Self {
        let step = step.max(1);
        let n = self.num_joints;
        let keep: Vec<usize> = (0..self.frames()).step_by(step).collect();
        let gather_q = |src: &[Quat]| {
            keep.iter()
                .flat_map(|&t| src[t * n..(t + 1) * n].iter().copied())
                .collect()
        };
        Self {
            fps: self.fps / step as f32,
            num_joints: n,
            root_pos: keep.iter().map(|&t| self.root_pos[t]).collect(),
            rot_local: gather_q(&self.rot_local),
            local_offsets: self.local_offsets.as_ref().map(|o| {
                keep.iter()
                    .flat_map(|&t| o[t * n..(t + 1) * n].iter().copied())
                    .collect()
            }),
        }
    }

    /// Resamples to `fps`: an integer ratio keeps every n-th frame exactly; any other ratio
    /// interpolates (root and offsets linearly, rotations by shortest-arc SLERP).
    ///
    /// Fails where the result would pass a limit ([`crate::limits`]): a frame rate out of range,
    /// or many times more frames than the clip has (a 2-frame file a day apart at 30 fps).
    pub fn resampled(&self, fps: f32) -> Result<Self, LimitError> {
        if self.frames() == 0 {
            return Ok(self.clone());
        }
        let frames = limits::resampled_frames(self.frames(), self.num_joints, self.fps, fps)?;
        let ratio = self.fps / fps;
        let rounded = ratio.round();
        if (ratio - rounded).abs() < 1e-3 && rounded >= 1.0 {
            return Ok(self.every_nth(rounded as usize));
        }
        let n = self.num_joints;
        let mut root_pos = Vec::with_capacity(frames);
        let mut rot = Vec::with_capacity(frames * n);
        let mut offsets = self
            .local_offsets
            .as_ref()
            .map(|_| Vec::with_capacity(frames * n));
        for t in 0..frames {
            let src = t as f32 * ratio;
            let a = (src.floor() as usize).min(self.frames() - 1);
            let b = (a + 1).min(self.frames() - 1);
            let s = src - a as f32;
            root_pos.push(self.root_pos[a].lerp(self.root_pos[b], s));
            for j in 0..n {
                rot.push(slerp_shortest(
                    self.rot_local[a * n + j],
                    self.rot_local[b * n + j],
                    s,
                ));
            }
            if let (Some(out), Some(src)) = (offsets.as_mut(), self.local_offsets.as_ref()) {
                for j in 0..n {
                    out.push(src[a * n + j].lerp(src[b * n + j], s));
                }
            }
        }
        Ok(Self {
            fps,
            num_joints: n,
            root_pos,
            rot_local: rot,
            local_offsets: offsets,
        })
    }

    /// Flips rotation signs so that each joint's quaternions are continuous over time.
    pub fn make_sign_continuous(&mut self) {
        let n = self.num_joints;
        let frames = self.frames();
        let mut seq = Vec::with_capacity(frames);
        for j in 0..n {
            seq.clear();
            seq.extend((0..frames).map(|t| self.rot_local[t * n + j]));
            make_sign_continuous(&mut seq);
            for (t, q) in seq.iter().enumerate() {
                self.rot_local[t * n + j] = *q;
            }
        }
    }

    /// The same motion in a world rotated by `world_from_file` (pairs with
    /// [`super::Skeleton::rotated`]): local rotations are conjugated, positions rotated.
    #[must_use]
    pub fn rotated(&self, world_from_file: Quat) -> Self {
        let inv = world_from_file.inverse();
        Self {
            fps: self.fps,
            num_joints: self.num_joints,
            root_pos: self.root_pos.iter().map(|&p| world_from_file * p).collect(),
            rot_local: self
                .rot_local
                .iter()
                .map(|&q| normalize_or_identity(world_from_file * q * inv))
                .collect(),
            local_offsets: self
                .local_offsets
                .as_ref()
                .map(|o| o.iter().map(|&p| world_from_file * p).collect()),
        }
    }

    /// The same motion moved by `by` in the world (the root's path shifted; the floor found
    /// from the feet is put at y = 0 this way).
    #[must_use]
    pub fn translated(&self, by: Vec3) -> Self {
        let mut out = self.clone();
        for p in &mut out.root_pos {
            *p += by;
        }
        out
    }

    /// The same motion with every length multiplied by `scale`.
    #[must_use]
    pub fn scaled(&self, scale: f32) -> Self {
        let mut out = self.clone();
        for p in &mut out.root_pos {
            *p *= scale;
        }
        if let Some(o) = out.local_offsets.as_mut() {
            for p in o {
                *p *= scale;
            }
        }
        out
    }
}

/// A frame rate for people: `120` rather than `120.000046`, `29.97` kept.
#[must_use]
pub fn fmt_fps(fps: f32) -> String {
    let text = format!("{fps:.3}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(frames: usize, joints: usize, fps: f32) -> Clip {
        let root = (0..frames).map(|t| Vec3::new(t as f32, 0.0, 0.0)).collect();
        let rot = (0..frames * joints)
            .map(|i| Quat::from_rotation_y((i / joints) as f32 * 0.01))
            .collect();
        Clip::new(joints, fps, root, rot).unwrap()
    }

    #[test]
    fn refuses_bad_input() {
        assert_eq!(
            Clip::new(2, 0.0, vec![], vec![]),
            Err(ClipError::BadFps { fps: 0.0 })
        );
        assert!(matches!(
            Clip::new(2, 30.0, vec![Vec3::ZERO], vec![Quat::IDENTITY]),
            Err(ClipError::WrongLength { .. })
        ));
        assert_eq!(
            Clip::new(
                1,
                30.0,
                vec![Vec3::ZERO, Vec3::NAN],
                vec![Quat::IDENTITY; 2]
            ),
            Err(ClipError::NonFinite { frame: 1 })
        );
    }

    #[test]
    fn integer_resampling_keeps_every_nth_frame() {
        let c = ramp(9, 3, 120.0).resampled(30.0).unwrap();
        assert_eq!(c.frames(), 3);
        assert_eq!(c.fps(), 30.0);
        assert_eq!(c.root_positions()[2].x, 8.0);
    }

    #[test]
    fn fractional_resampling_interpolates() {
        let c = ramp(11, 2, 25.0).resampled(30.0).unwrap();
        assert_eq!(c.frames(), 13);
        assert!((c.root_positions()[6].x - 5.0).abs() < 1e-5);
    }

    #[test]
    fn window_and_set_pose_check_ranges() {
        let mut c = ramp(10, 2, 30.0);
        assert!(c.window(5, 6).is_err());
        let w = c.window(2, 3).unwrap();
        assert_eq!(w.root_positions()[0].x, 2.0);
        let p = c.pose(0);
        assert!(c.set_pose(10, &p).is_err());
        c.set_pose(9, &p).unwrap();
        assert_eq!(c.root_positions()[9], Vec3::ZERO);
    }
}
