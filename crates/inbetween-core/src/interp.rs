//! Keyframes and the interpolators that fill the frames between them (METHOD §5–6 baselines).
//!
//! A [`Keyframes`] set (full poses at frames of a clip of known length) goes into an
//! [`Interpolator`], which returns the whole clip with every key preserved bit for bit. The
//! baselines here ([`Lerp`], [`Cubic`]) and the learned in-betweener share that one trait, so the
//! editor, the CLI and the evaluation protocol never need to know which one they run.

use glam::{Quat, Vec3, Vec4};
use thiserror::Error;

use super::clip::ClipError;
use super::math::{
    EPS_LEN, align_sign, is_finite_quat, is_finite_vec, normalize_or_identity, slerp_shortest,
    unit_or_normalized,
};
use super::{Clip, Pose, Skeleton};

/// Why a set of keys is not a valid [`Keyframes`], or why an edit was refused.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum KeyError {
    #[error("a keyframe set needs at least one key")]
    Empty,
    #[error("the first key must be at frame 0, but it is at frame {first}")]
    FirstNotAtZero { first: usize },
    #[error("key frame {frame} is outside a clip of {frames} frames")]
    OutOfRange { frame: usize, frames: usize },
    #[error("the key at frame {frame} has {got} joint rotations, expected {expected}")]
    WrongJointCount {
        frame: usize,
        expected: usize,
        got: usize,
    },
    #[error("the key at frame {frame} holds a non-finite value")]
    NonFinite { frame: usize },
    #[error("the key at frame {frame} has a zero-length rotation for joint {joint}")]
    ZeroRotation { frame: usize, joint: usize },
    #[error("frame {frame} is keyed twice")]
    Duplicate { frame: usize },
    #[error("frame {frame} already holds a key")]
    Occupied { frame: usize },
    #[error("there is no key at frame {frame}")]
    NoKeyAt { frame: usize },
    #[error("the key at frame {frame} is the only one and cannot be removed")]
    LastKey { frame: usize },
    #[error("keys must be at least 1 frame apart, got a gap of {gap}")]
    BadGap { gap: usize },
}

/// Full poses at some frames of a clip of `frames` frames: sorted by frame, no frame twice, at
/// least one key, every rotation finite and normalised.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframes {
    frames: usize,
    num_joints: usize,
    keys: Vec<(usize, Pose)>,
}

impl Keyframes {
    /// Validates and sorts keys for a clip of `frames` frames and `num_joints` joints. Rotations
    /// are normalised (already-unit ones are kept bit for bit).
    pub fn new(
        frames: usize,
        num_joints: usize,
        keys: Vec<(usize, Pose)>,
    ) -> Result<Self, KeyError> {
        if keys.is_empty() {
            return Err(KeyError::Empty);
        }
        let mut checked = Vec::with_capacity(keys.len());
        for (frame, pose) in keys {
            checked.push((frame, checked_pose(frame, pose, frames, num_joints)?));
        }
        checked.sort_by_key(|(frame, _)| *frame);
        if let Some(pair) = checked.windows(2).find(|p| p[0].0 == p[1].0) {
            return Err(KeyError::Duplicate { frame: pair[0].0 });
        }
        Ok(Self {
            frames,
            num_joints,
            keys: checked,
        })
    }

    /// The poses of `clip` at `key_frames` (any order), for a clip of the same length.
    pub fn from_clip(clip: &Clip, key_frames: &[usize]) -> Result<Self, KeyError> {
        let frames = clip.frames();
        let mut keys = Vec::with_capacity(key_frames.len());
        for &frame in key_frames {
            if frame >= frames {
                return Err(KeyError::OutOfRange { frame, frames });
            }
            keys.push((frame, clip.pose(frame)));
        }
        Self::new(frames, clip.num_joints(), keys)
    }

    /// The poses of `clip` at `0, gap, 2·gap, …` and its last frame (the evaluation protocol's
    /// keys, METHOD §6).
    pub fn from_clip_every(clip: &Clip, gap: usize) -> Result<Self, KeyError> {
        Self::from_clip(clip, &key_frames_every(gap, clip.frames())?)
    }

    /// Refuses a set whose first key is not at frame 0 (the learned model needs that key:
    /// its rotations are expressed relative to frame 0, METHOD §5).
    pub fn require_first_at_zero(&self) -> Result<(), KeyError> {
        match self.first_frame() {
            0 => Ok(()),
            first => Err(KeyError::FirstNotAtZero { first }),
        }
    }

    /// Length of the clip the keys belong to, in frames.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.frames
    }

    #[must_use]
    pub fn num_joints(&self) -> usize {
        self.num_joints
    }

    /// Number of keys (at least 1).
    #[must_use]
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Always false: a keyframe set has at least one key. Here for clippy's `len_without_is_empty`.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// Keys in frame order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = (usize, &Pose)> + '_ {
        self.keys.iter().map(|(frame, pose)| (*frame, pose))
    }

    /// Keys in frame order, as a slice.
    #[must_use]
    pub fn as_slice(&self) -> &[(usize, Pose)] {
        &self.keys
    }

    /// The keyed frames, ascending.
    #[must_use]
    pub fn key_frames(&self) -> Vec<usize> {
        self.keys.iter().map(|(frame, _)| *frame).collect()
    }

    #[must_use]
    pub fn first_frame(&self) -> usize {
        self.keys[0].0
    }

    #[must_use]
    pub fn last_frame(&self) -> usize {
        self.keys[self.keys.len() - 1].0
    }

    /// The key pose at `frame`, if that frame is keyed.
    #[must_use]
    pub fn get(&self, frame: usize) -> Option<&Pose> {
        self.position(frame).ok().map(|i| &self.keys[i].1)
    }

    #[must_use]
    pub fn contains(&self, frame: usize) -> bool {
        self.position(frame).is_ok()
    }

    /// Inserts a key, or replaces the one at that frame (returning the old pose).
    pub fn insert(&mut self, frame: usize, pose: Pose) -> Result<Option<Pose>, KeyError> {
        let pose = checked_pose(frame, pose, self.frames, self.num_joints)?;
        match self.position(frame) {
            Ok(i) => Ok(Some(std::mem::replace(&mut self.keys[i].1, pose))),
            Err(i) => {
                self.keys.insert(i, (frame, pose));
                Ok(None)
            }
        }
    }

    /// Removes the key at `frame` and returns its pose; the last remaining key cannot be removed.
    pub fn remove(&mut self, frame: usize) -> Result<Pose, KeyError> {
        let i = self
            .position(frame)
            .map_err(|_| KeyError::NoKeyAt { frame })?;
        if self.keys.len() == 1 {
            return Err(KeyError::LastKey { frame });
        }
        Ok(self.keys.remove(i).1)
    }

    /// Moves the key at `from` to the free frame `to` (moving a key onto itself does nothing).
    pub fn move_key(&mut self, from: usize, to: usize) -> Result<(), KeyError> {
        let i = self
            .position(from)
            .map_err(|_| KeyError::NoKeyAt { frame: from })?;
        if from == to {
            return Ok(());
        }
        if to >= self.frames {
            return Err(KeyError::OutOfRange {
                frame: to,
                frames: self.frames,
            });
        }
        if self.contains(to) {
            return Err(KeyError::Occupied { frame: to });
        }
        let (_, pose) = self.keys.remove(i);
        let j = self.position(to).unwrap_or_else(|j| j);
        self.keys.insert(j, (to, pose));
        Ok(())
    }

    /// Changes the clip length; refused when a key would fall outside it.
    pub fn set_frames(&mut self, frames: usize) -> Result<(), KeyError> {
        let last = self.last_frame();
        if last >= frames {
            return Err(KeyError::OutOfRange {
                frame: last,
                frames,
            });
        }
        self.frames = frames;
        Ok(())
    }

    fn position(&self, frame: usize) -> Result<usize, usize> {
        self.keys.binary_search_by_key(&frame, |(f, _)| *f)
    }
}

/// `0, gap, 2·gap, …` below the last frame, then the last frame `frames − 1` (METHOD §6).
pub fn key_frames_every(gap: usize, frames: usize) -> Result<Vec<usize>, KeyError> {
    if gap == 0 {
        return Err(KeyError::BadGap { gap });
    }
    if frames == 0 {
        return Err(KeyError::Empty);
    }
    let last = frames - 1;
    let mut out: Vec<usize> = (0..last).step_by(gap).collect();
    out.push(last);
    Ok(out)
}

fn checked_pose(
    frame: usize,
    pose: Pose,
    frames: usize,
    num_joints: usize,
) -> Result<Pose, KeyError> {
    if frame >= frames {
        return Err(KeyError::OutOfRange { frame, frames });
    }
    if pose.rot_local.len() != num_joints {
        return Err(KeyError::WrongJointCount {
            frame,
            expected: num_joints,
            got: pose.rot_local.len(),
        });
    }
    if !is_finite_vec(pose.root_pos) || !pose.rot_local.iter().all(|&q| is_finite_quat(q)) {
        return Err(KeyError::NonFinite { frame });
    }
    if let Some(joint) = pose
        .rot_local
        .iter()
        .position(|q| q.length_squared() < EPS_LEN * EPS_LEN)
    {
        return Err(KeyError::ZeroRotation { frame, joint });
    }
    let rot_local = pose.rot_local.into_iter().map(unit_or_normalized).collect();
    Ok(Pose {
        root_pos: pose.root_pos,
        rot_local,
    })
}

/// Why an interpolator could not fill a clip.
#[derive(Debug, Error, PartialEq)]
pub enum InterpError {
    #[error("the keyframes have {keys} joints but the skeleton has {skeleton}")]
    JointCountMismatch { keys: usize, skeleton: usize },
    #[error("a clip of {frames} frames cannot hold the key at frame {frame}")]
    KeyOutOfRange { frame: usize, frames: usize },
    #[error("invalid keyframes: {source}")]
    Keys {
        #[from]
        source: KeyError,
    },
    #[error("could not build the filled clip: {source}")]
    Clip {
        #[from]
        source: ClipError,
    },
    #[error("{method} failed: {reason}")]
    Failed { method: String, reason: String },
}

/// Fills a clip from keyframes. Contract, for every implementation:
/// - the result has `frames` frames at `fps` and the skeleton's joint count;
/// - at every keyed frame it holds the key's pose bit for bit;
/// - frames before the first key hold the first key, frames after the last key hold the last;
/// - one key gives a constant clip.
///
/// `frames` may differ from `keys.frames()` (an editor growing or trimming a clip) as long as every
/// key fits; [`check_fill_inputs`] does that check.
///
/// Object-safe, so the CLI and editor can hold a `Box<dyn Interpolator>` chosen by name.
pub trait Interpolator: Send + Sync {
    /// Short, unique, lower-case name (`lerp`, `cubic`, …) used on the command line and in reports.
    fn name(&self) -> &str;

    /// The full clip through `keys`.
    fn fill(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<Clip, InterpError>;
}

/// The checks every [`Interpolator::fill`] starts with: joint counts agree, every key fits.
pub fn check_fill_inputs(
    skeleton: &Skeleton,
    keys: &Keyframes,
    frames: usize,
) -> Result<(), InterpError> {
    if keys.num_joints() != skeleton.len() {
        return Err(InterpError::JointCountMismatch {
            keys: keys.num_joints(),
            skeleton: skeleton.len(),
        });
    }
    let last = keys.last_frame();
    if last >= frames {
        return Err(InterpError::KeyOutOfRange {
            frame: last,
            frames,
        });
    }
    Ok(())
}

/// Root positions and `frames × joints` local rotations with the keys written exactly and the
/// frames outside the keyed range holding the nearest key; the in-betweens are left for the
/// caller.
fn held_keys(keys: &Keyframes, frames: usize) -> (Vec<Vec3>, Vec<Quat>) {
    let n = keys.num_joints();
    let mut root_pos = vec![Vec3::ZERO; frames];
    let mut rot_local = vec![Quat::IDENTITY; frames * n];
    let mut write = |t: usize, pose: &Pose| {
        root_pos[t] = pose.root_pos;
        rot_local[t * n..(t + 1) * n].copy_from_slice(&pose.rot_local);
    };
    let first = &keys.as_slice()[0];
    let last = &keys.as_slice()[keys.len() - 1];
    for t in 0..first.0 {
        write(t, &first.1);
    }
    for t in last.0 + 1..frames {
        write(t, &last.1);
    }
    for (t, pose) in keys.iter() {
        write(t, pose);
    }
    (root_pos, rot_local)
}

fn frame_f32(frame: usize) -> f32 {
    frame as f32
}

/// Linear interpolation: root positions linear, local rotations SLERP on the shortest arc.
#[derive(Clone, Copy, Debug, Default)]
pub struct Lerp;

impl Interpolator for Lerp {
    fn name(&self) -> &str {
        FillMethod::Lerp.name()
    }

    fn fill(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<Clip, InterpError> {
        check_fill_inputs(skeleton, keys, frames)?;
        let n = skeleton.len();
        let (mut root_pos, mut rot_local) = held_keys(keys, frames);
        for pair in keys.as_slice().windows(2) {
            let ((ta, a), (tb, b)) = (&pair[0], &pair[1]);
            let span = frame_f32(tb - ta);
            for t in ta + 1..*tb {
                let s = frame_f32(t - ta) / span;
                root_pos[t] = a.root_pos.lerp(b.root_pos, s);
                for j in 0..n {
                    rot_local[t * n + j] = slerp_shortest(a.rot_local[j], b.rot_local[j], s);
                }
            }
        }
        Ok(Clip::new(n, fps, root_pos, rot_local)?)
    }
}

/// A C1 cubic spline through the keys.
///
/// Each channel is a cubic Hermite spline over the key times. Tangents follow the finite-difference
/// rule `m_k = (v_{k+1} − v_{k−1}) / (t_{k+1} − t_{k−1})` (one-sided at the first and last key),
/// which handles uneven key spacing and reproduces constant velocity exactly.
/// - Root positions: that spline on x, y, z.
/// - Rotations: that spline on the four components of sign-aligned unit quaternions (each key
///   flipped to the hemisphere of the previous one), then normalised. The tangent at a key is its
///   angular velocity, found by the same rule on the log map of the relative rotations to the
///   neighbouring keys, `ω_k = (log(q_{k−1}⁻¹ q_k) + log(q_k⁻¹ q_{k+1})) / (t_{k+1} − t_{k−1})`,
///   turned into a quaternion derivative `½ q_k ⊗ (0, ω_k)`. That tangent is perpendicular to
///   `q_k`, so after normalising the curve passes each key exactly with exactly that angular
///   velocity from both sides: C1 across keys, and a constant-rate turn is followed to within
///   the cubic's O(h⁴) error (chord-based R⁴ tangents would be O(h²) off). Simpler than SQUAD
///   or a full log-space spline, which need corrections for uneven spacing.
///
/// Each segment is output with the sign of its starting key, so output signs match the keys' own
/// wherever consecutive keys already lie in one hemisphere.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cubic;

impl Interpolator for Cubic {
    fn name(&self) -> &str {
        FillMethod::Cubic.name()
    }

    fn fill(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<Clip, InterpError> {
        check_fill_inputs(skeleton, keys, frames)?;
        let n = skeleton.len();
        let key_frames = keys.key_frames();
        let roots: Vec<Vec3> = keys.iter().map(|(_, p)| p.root_pos).collect();
        let root_pos = cubic_position_track(&key_frames, &roots, frames);
        let mut rot_local = vec![Quat::IDENTITY; frames * n];
        let mut values = Vec::with_capacity(keys.len());
        for j in 0..n {
            values.clear();
            values.extend(keys.iter().map(|(_, pose)| pose.rot_local[j]));
            for (t, q) in cubic_rotation_track(&key_frames, &values, frames)
                .into_iter()
                .enumerate()
            {
                rot_local[t * n + j] = q;
            }
        }
        Ok(Clip::new(n, fps, root_pos, rot_local)?)
    }
}

/// One track of values at strictly increasing `key_frames`, at every frame of `0..frames`: the
/// keys exactly, the nearest key outside the keyed range, and `in_between` for the rest.
fn track<T: Copy>(
    key_frames: &[usize],
    values: &[T],
    frames: usize,
    mut in_between: impl FnMut(usize, usize) -> T,
) -> Vec<T> {
    let (Some(&first), Some(&last)) = (values.first(), values.last()) else {
        return Vec::new();
    };
    let mut out = vec![first; frames];
    let after_last = key_frames.last().map_or(frames, |&l| l + 1).min(frames);
    out[after_last..].fill(last);
    for (&t, &v) in key_frames.iter().zip(values) {
        if t < frames {
            out[t] = v;
        }
    }
    for_each_in_between(key_frames, |k, t| {
        if t < frames {
            out[t] = in_between(k, t);
        }
    });
    out
}

/// The [`Cubic`] interpolator's curve through positions at strictly increasing `key_frames`,
/// at every frame of `0..frames` (held outside the keyed range).
#[must_use]
pub fn cubic_position_track(key_frames: &[usize], values: &[Vec3], frames: usize) -> Vec<Vec3> {
    let times: Vec<f32> = key_frames.iter().map(|&t| frame_f32(t)).collect();
    let points: Vec<Vec4> = values.iter().map(|p| p.extend(0.0)).collect();
    let slopes = tangents(&times, &points);
    track(key_frames, values, frames, |k, t| {
        hermite_segment(&times, &points, &slopes, k, frame_f32(t)).truncate()
    })
}

/// The [`Cubic`] interpolator's curve through unit quaternions at strictly increasing
/// `key_frames`, at every frame of `0..frames` (held outside the keyed range). Keys come back
/// exactly; each segment has the sign of its starting key.
#[must_use]
pub fn cubic_rotation_track(key_frames: &[usize], values: &[Quat], frames: usize) -> Vec<Quat> {
    let times: Vec<f32> = key_frames.iter().map(|&t| frame_f32(t)).collect();
    let mut aligned: Vec<Quat> = Vec::with_capacity(values.len());
    let mut signs = Vec::with_capacity(values.len());
    for &q in values {
        let a = aligned.last().map_or(q, |&prev| align_sign(q, prev));
        signs.push(if a == q { 1.0 } else { -1.0 });
        aligned.push(a);
    }
    let points: Vec<Vec4> = aligned.iter().map(|&q| Vec4::from(q)).collect();
    let slopes = rotation_tangents(&times, &aligned);
    track(key_frames, values, frames, |k, t| {
        let v = hermite_segment(&times, &points, &slopes, k, frame_f32(t));
        normalize_or_identity(Quat::from_vec4(v)) * signs[k]
    })
}

/// Calls `f(k, t)` for every frame `t` strictly between key `k` and key `k + 1`.
fn for_each_in_between(key_frames: &[usize], mut f: impl FnMut(usize, usize)) {
    for (k, pair) in key_frames.windows(2).enumerate() {
        for t in pair[0] + 1..pair[1] {
            f(k, t);
        }
    }
}

/// Finite-difference tangents (per frame) of values at strictly increasing times.
fn tangents(times: &[f32], values: &[Vec4]) -> Vec<Vec4> {
    let last = values.len().saturating_sub(1);
    (0..values.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(last));
            if a == b {
                Vec4::ZERO
            } else {
                (values[b] - values[a]) / (times[b] - times[a])
            }
        })
        .collect()
}

/// Quaternion derivatives (per frame) at sign-aligned unit quaternions: `½ q_k ⊗ (0, ω_k)`
/// with `ω_k` the finite-difference angular velocity in the key's own frame (see [`Cubic`]).
fn rotation_tangents(times: &[f32], aligned: &[Quat]) -> Vec<Vec4> {
    let last = aligned.len().saturating_sub(1);
    (0..aligned.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(last));
            if a == b {
                return Vec4::ZERO;
            }
            // Aligned neighbours have w ≥ 0 relative rotations: the logs take the short way.
            let mut turn = Vec3::ZERO;
            if a < k {
                turn += (aligned[a].conjugate() * aligned[k]).to_scaled_axis();
            }
            if k < b {
                turn += (aligned[k].conjugate() * aligned[b]).to_scaled_axis();
            }
            let half_omega = turn * (0.5 / (times[b] - times[a]));
            // q ⊗ (0, v) = (−q_xyz · v, q_w v + q_xyz × v), written out to keep glam's
            // unit-quaternion product away from a pure (non-unit) quaternion.
            let q = aligned[k];
            let q_xyz = Vec3::new(q.x, q.y, q.z);
            (q.w * half_omega + q_xyz.cross(half_omega)).extend(-q_xyz.dot(half_omega))
        })
        .collect()
}

/// The cubic Hermite segment between key `k` and key `k + 1`, evaluated at time `t`.
fn hermite_segment(times: &[f32], values: &[Vec4], tangents: &[Vec4], k: usize, t: f32) -> Vec4 {
    let h = times[k + 1] - times[k];
    let s = (t - times[k]) / h;
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    values[k] * h00 + tangents[k] * (h10 * h) + values[k + 1] * h01 + tangents[k + 1] * (h11 * h)
}

/// A fill method, as the CLI, the editor and the project file name it. The only place that turns
/// method names into methods and back ([`FillMethod::name`], [`FromStr`](std::str::FromStr)).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum FillMethod {
    /// [`Lerp`].
    Lerp,
    /// [`Cubic`].
    #[default]
    Cubic,
    /// The learned in-betweener (PC-MRL); needs a trained model, which lives above the core.
    Pcmrl,
}

impl FillMethod {
    /// Every method, in the order reports and menus list them.
    pub const ALL: [Self; 3] = [Self::Lerp, Self::Cubic, Self::Pcmrl];
    /// The methods that need no model.
    pub const BASELINES: [Self; 2] = [Self::Lerp, Self::Cubic];

    /// The name on the command line and in files: `lerp`, `cubic`, `pcmrl`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Lerp => "lerp",
            Self::Cubic => "cubic",
            Self::Pcmrl => "pcmrl",
        }
    }

    /// The name for people: `LERP`, `Cubic`, `PC-MRL`.
    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::Lerp => "LERP",
            Self::Cubic => "Cubic",
            Self::Pcmrl => "PC-MRL",
        }
    }

    /// The interpolator of a baseline; `None` for the learned method, which needs a model.
    #[must_use]
    pub fn baseline(self) -> Option<Box<dyn Interpolator>> {
        match self {
            Self::Lerp => Some(Box::new(Lerp)),
            Self::Cubic => Some(Box::new(Cubic)),
            Self::Pcmrl => None,
        }
    }

    /// Whether the method needs a trained model.
    #[must_use]
    pub const fn is_learned(self) -> bool {
        matches!(self, Self::Pcmrl)
    }
}

impl std::fmt::Display for FillMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a [`FillMethod`].
#[derive(Clone, Debug, PartialEq, Eq, Error)]
#[error("unknown fill method `{0}` (expected lerp, cubic or pcmrl)")]
pub struct UnknownMethod(pub String);

impl std::str::FromStr for FillMethod {
    type Err = UnknownMethod;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(name.trim()))
            .ok_or_else(|| UnknownMethod(name.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::test_humanoid;

    const FPS: f32 = 30.0;

    /// A pose with every joint turned by `angle` about a joint-specific axis.
    fn pose(root: Vec3, angle: f32) -> Pose {
        let n = test_humanoid().len();
        let rot_local = (0..n)
            .map(|j| {
                let axis =
                    Vec3::new(1.0, frame_f32(j) * 0.3, 0.5 - frame_f32(j % 3) * 0.4).normalize();
                Quat::from_axis_angle(axis, angle * (1.0 + 0.1 * frame_f32(j)))
            })
            .collect();
        Pose {
            root_pos: root,
            rot_local,
        }
    }

    /// A smooth 40-frame clip on the test humanoid.
    fn wavy_clip() -> Clip {
        let poses: Vec<Pose> = (0..40)
            .map(|t| {
                let x = frame_f32(t) * 0.1;
                pose(
                    Vec3::new(x, 0.9 + 0.05 * (x * 3.0).sin(), x * x * 0.1),
                    (x * 1.7).sin(),
                )
            })
            .collect();
        Clip::from_poses(&poses, test_humanoid().len(), FPS).unwrap()
    }

    fn all_methods() -> Vec<Box<dyn Interpolator>> {
        FillMethod::BASELINES
            .iter()
            .map(|m| m.baseline().expect("a baseline"))
            .collect()
    }

    #[test]
    fn key_frames_every_matches_the_protocol() {
        assert_eq!(
            key_frames_every(30, 128).unwrap(),
            vec![0, 30, 60, 90, 120, 127]
        );
        assert_eq!(key_frames_every(5, 128).unwrap().len(), 27);
        assert_eq!(key_frames_every(127, 128).unwrap(), vec![0, 127]);
        assert_eq!(key_frames_every(4, 1).unwrap(), vec![0]);
        assert_eq!(key_frames_every(0, 128), Err(KeyError::BadGap { gap: 0 }));
    }

    #[test]
    fn keyframes_validate_their_input() {
        let n = test_humanoid().len();
        let p = pose(Vec3::ZERO, 0.3);
        assert_eq!(Keyframes::new(10, n, vec![]), Err(KeyError::Empty));
        assert_eq!(
            Keyframes::new(10, n, vec![(10, p.clone())]),
            Err(KeyError::OutOfRange {
                frame: 10,
                frames: 10
            })
        );
        assert_eq!(
            Keyframes::new(10, n + 1, vec![(0, p.clone())]),
            Err(KeyError::WrongJointCount {
                frame: 0,
                expected: n + 1,
                got: n
            })
        );
        assert_eq!(
            Keyframes::new(10, n, vec![(4, p.clone()), (4, p.clone())]),
            Err(KeyError::Duplicate { frame: 4 })
        );
        let mut bad = p.clone();
        bad.root_pos.y = f32::INFINITY;
        assert_eq!(
            Keyframes::new(10, n, vec![(2, bad)]),
            Err(KeyError::NonFinite { frame: 2 })
        );
        let mut bad = p.clone();
        bad.rot_local[3] = Quat::from_xyzw(0.0, f32::NAN, 0.0, 1.0);
        assert_eq!(
            Keyframes::new(10, n, vec![(2, bad)]),
            Err(KeyError::NonFinite { frame: 2 })
        );
        let mut bad = p.clone();
        bad.rot_local[5] = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        assert_eq!(
            Keyframes::new(10, n, vec![(2, bad)]),
            Err(KeyError::ZeroRotation { frame: 2, joint: 5 })
        );

        let keys = Keyframes::new(10, n, vec![(7, p.clone()), (3, p.clone())]).unwrap();
        assert_eq!(keys.key_frames(), vec![3, 7], "keys come out sorted");
        assert_eq!(
            keys.require_first_at_zero(),
            Err(KeyError::FirstNotAtZero { first: 3 })
        );
        let mut scaled = p.clone();
        scaled.rot_local[0] *= 2.0;
        let keys = Keyframes::new(10, n, vec![(0, scaled)]).unwrap();
        assert!(
            (keys.get(0).unwrap().rot_local[0].length() - 1.0).abs() < 1e-6,
            "rotations are normalised"
        );
        assert_eq!(keys.require_first_at_zero(), Ok(()));
    }

    #[test]
    fn keyframe_edits_keep_the_set_valid() {
        let clip = wavy_clip();
        let mut keys = Keyframes::from_clip(&clip, &[0, 10, 39]).unwrap();
        let p = clip.pose(20);
        assert_eq!(keys.insert(20, p.clone()), Ok(None));
        assert_eq!(keys.key_frames(), vec![0, 10, 20, 39]);
        assert_eq!(
            keys.insert(20, clip.pose(21)),
            Ok(Some(p)),
            "insert on a keyed frame replaces"
        );
        assert_eq!(keys.get(20), Some(&clip.pose(21)));
        assert_eq!(
            keys.insert(40, clip.pose(0)),
            Err(KeyError::OutOfRange {
                frame: 40,
                frames: 40
            })
        );

        assert_eq!(keys.move_key(10, 20), Err(KeyError::Occupied { frame: 20 }));
        assert_eq!(keys.move_key(11, 12), Err(KeyError::NoKeyAt { frame: 11 }));
        assert_eq!(
            keys.move_key(10, 40),
            Err(KeyError::OutOfRange {
                frame: 40,
                frames: 40
            })
        );
        keys.move_key(10, 30).unwrap();
        assert_eq!(keys.key_frames(), vec![0, 20, 30, 39]);
        assert_eq!(
            keys.get(30),
            Some(&clip.pose(10)),
            "the pose moves with its key"
        );
        keys.move_key(30, 30).unwrap();

        assert_eq!(keys.remove(5), Err(KeyError::NoKeyAt { frame: 5 }));
        for frame in [0, 20, 30] {
            keys.remove(frame).unwrap();
        }
        assert_eq!(keys.remove(39), Err(KeyError::LastKey { frame: 39 }));
        assert_eq!(
            keys.set_frames(39),
            Err(KeyError::OutOfRange {
                frame: 39,
                frames: 39
            })
        );
        keys.set_frames(60).unwrap();
        assert_eq!(keys.frames(), 60);
    }

    #[test]
    fn keys_are_preserved_bit_for_bit() {
        let clip = wavy_clip();
        let s = test_humanoid();
        let keys = Keyframes::from_clip(&clip, &[2, 9, 10, 25, 31]).unwrap();
        for method in all_methods() {
            let out = method.fill(&s, &keys, clip.frames(), FPS).unwrap();
            assert_eq!(out.frames(), clip.frames());
            assert_eq!(out.fps(), FPS);
            for (t, key) in keys.iter() {
                assert_eq!(&out.pose(t), key, "{}: key at frame {t}", method.name());
                assert_eq!(
                    out.pose(t),
                    clip.pose(t),
                    "{}: source frame {t}",
                    method.name()
                );
            }
            for t in 0..2 {
                assert_eq!(
                    out.pose(t),
                    clip.pose(2),
                    "{}: held before the first key",
                    method.name()
                );
            }
            for t in 32..40 {
                assert_eq!(
                    out.pose(t),
                    clip.pose(31),
                    "{}: held after the last key",
                    method.name()
                );
            }
        }
    }

    #[test]
    fn one_key_gives_a_constant_clip() {
        let s = test_humanoid();
        let p = pose(Vec3::new(1.0, 2.0, 3.0), 0.4);
        let keys = Keyframes::new(12, s.len(), vec![(5, p.clone())]).unwrap();
        for method in all_methods() {
            let out = method.fill(&s, &keys, 12, FPS).unwrap();
            for t in 0..12 {
                assert_eq!(out.pose(t), p, "{} frame {t}", method.name());
            }
        }
    }

    #[test]
    fn fill_checks_skeleton_and_length() {
        let s = test_humanoid();
        let clip = wavy_clip();
        let keys = Keyframes::from_clip(&clip, &[0, 39]).unwrap();
        for method in all_methods() {
            assert_eq!(
                method.fill(&s, &keys, 39, FPS).unwrap_err(),
                InterpError::KeyOutOfRange {
                    frame: 39,
                    frames: 39
                }
            );
            assert!(matches!(
                method.fill(&s, &keys, 40, 0.0),
                Err(InterpError::Clip { .. })
            ));
            let small = Keyframes::new(
                5,
                2,
                vec![(
                    0,
                    Pose {
                        root_pos: Vec3::ZERO,
                        rot_local: vec![Quat::IDENTITY; 2],
                    },
                )],
            )
            .unwrap();
            assert_eq!(
                method.fill(&s, &small, 5, FPS).unwrap_err(),
                InterpError::JointCountMismatch {
                    keys: 2,
                    skeleton: s.len()
                }
            );
            // A longer output than the keys' own clip is allowed: the tail holds the last key.
            assert_eq!(method.fill(&s, &keys, 50, FPS).unwrap().frames(), 50);
        }
    }

    #[test]
    fn lerp_midpoint_is_the_average() {
        let s = test_humanoid();
        let a = pose(Vec3::new(0.0, 1.0, 0.0), 0.2);
        let b = pose(Vec3::new(2.0, 1.0, -4.0), 0.8);
        let keys = Keyframes::new(11, s.len(), vec![(0, a.clone()), (10, b.clone())]).unwrap();
        let out = Lerp.fill(&s, &keys, 11, FPS).unwrap();
        assert!((out.root_positions()[5] - Vec3::new(1.0, 1.0, -2.0)).length() < 1e-6);
        assert!((out.root_positions()[2] - Vec3::new(0.4, 1.0, -0.8)).length() < 1e-6);
        for j in 0..s.len() {
            // Both keys turn about the same axis, so the SLERP midpoint is the mean angle.
            let mid = pose(Vec3::ZERO, 0.5).rot_local[j];
            let got = out.frame_rotations(5)[j];
            assert!(
                (Vec4::from(got) - Vec4::from(mid)).length() < 1e-5,
                "joint {j}: {got:?} vs {mid:?}"
            );
        }
    }

    #[test]
    fn cubic_reproduces_linear_root_motion() {
        let s = test_humanoid();
        // Uneven key spacing: tangents must account for the interval lengths.
        let key_frames = [0_usize, 3, 11, 12, 30, 47];
        let line =
            |t: usize| Vec3::new(0.5, 0.9, -1.0) + Vec3::new(0.02, -0.01, 0.035) * frame_f32(t);
        let keys = Keyframes::new(
            48,
            s.len(),
            key_frames
                .iter()
                .map(|&t| (t, pose(line(t), 0.1)))
                .collect(),
        )
        .unwrap();
        let out = Cubic.fill(&s, &keys, 48, FPS).unwrap();
        for t in 0..48 {
            assert!(
                (out.root_positions()[t] - line(t)).length() < 1e-5,
                "frame {t}: {:?}",
                out.root_positions()[t]
            );
        }
    }

    /// Second differences `x(t+1) − 2x(t) + x(t−1)` of the root and of one joint's rotation.
    fn second_difference(clip: &Clip, joint: usize, t: usize) -> (f32, f32) {
        let p = clip.root_positions();
        let q = |t: usize| Vec4::from(clip.frame_rotations(t)[joint]);
        (
            (p[t + 1] - 2.0 * p[t] + p[t - 1]).length(),
            (q(t + 1) - 2.0 * q(t) + q(t - 1)).length(),
        )
    }

    /// Whether every interior key of `clip` is free of velocity kinks: a C1 curve's second
    /// difference at a key is about its curvature there, close to that of the frames beside it,
    /// while a C0 curve (LERP) has straight segments and all its bending at the keys.
    fn smooth_at_keys(clip: &Clip, key_frames: &[usize]) -> bool {
        key_frames[1..key_frames.len() - 1].iter().all(|&k| {
            (0..clip.num_joints()).all(|j| {
                let at = second_difference(clip, j, k);
                let (before, after) = (
                    second_difference(clip, j, k - 1),
                    second_difference(clip, j, k + 1),
                );
                at.0 <= 2.0 * before.0.max(after.0) + 1e-6
                    && at.1 <= 2.0 * before.1.max(after.1) + 1e-6
            })
        })
    }

    #[test]
    fn cubic_is_c1_across_keys() {
        let s = test_humanoid();
        let key_frames = [0_usize, 8, 20, 27, 39];
        // A sharp turn in the root path and in every rotation at each key.
        let keys = Keyframes::new(
            40,
            s.len(),
            key_frames
                .iter()
                .enumerate()
                .map(|(i, &t)| {
                    let odd = i % 2 == 1;
                    let root = Vec3::new(frame_f32(t) * 0.05, if odd { 1.2 } else { 0.9 }, 0.0);
                    (t, pose(root, if odd { 0.9 } else { 0.1 }))
                })
                .collect(),
        )
        .unwrap();
        let lerp = Lerp.fill(&s, &keys, 40, FPS).unwrap();
        let cubic = Cubic.fill(&s, &keys, 40, FPS).unwrap();
        assert!(
            smooth_at_keys(&cubic, &key_frames),
            "cubic has a velocity kink at a key"
        );
        assert!(
            !smooth_at_keys(&lerp, &key_frames),
            "the kink test must catch LERP's corners"
        );

        // On the continuous curves the one-sided derivatives at a key agree as dt → 0: the root
        // spline, and the normalised rotation spline (which also hits the key's angular velocity).
        let times: Vec<f32> = key_frames.iter().map(|&t| frame_f32(t)).collect();
        let roots: Vec<Vec4> = keys.iter().map(|(_, p)| p.root_pos.extend(0.0)).collect();
        let root_m = tangents(&times, &roots);
        let rots: Vec<Quat> = keys.iter().map(|(_, p)| p.rot_local[7]).collect();
        let rot_values: Vec<Vec4> = rots.iter().map(|&q| Vec4::from(q)).collect();
        let rot_m = rotation_tangents(&times, &rots);
        let unit = |v: Vec4| Vec4::from(normalize_or_identity(Quat::from_vec4(v)));
        let dt = 1e-2;
        for k in 1..key_frames.len() - 1 {
            let (before, after) = (times[k] - dt, times[k] + dt);
            let left = (roots[k] - hermite_segment(&times, &roots, &root_m, k - 1, before)) / dt;
            let right = (hermite_segment(&times, &roots, &root_m, k, after) - roots[k]) / dt;
            assert!(
                (left - root_m[k]).length() < 2e-3 && (right - root_m[k]).length() < 2e-3,
                "root at key {k}"
            );
            let q = rot_values[k];
            let left = (q - unit(hermite_segment(&times, &rot_values, &rot_m, k - 1, before))) / dt;
            let right = (unit(hermite_segment(&times, &rot_values, &rot_m, k, after)) - q) / dt;
            assert!(
                (left - rot_m[k]).length() < 2e-3 && (right - rot_m[k]).length() < 2e-3,
                "rotation at key {k}: {left} {right} {}",
                rot_m[k]
            );
        }
    }

    #[test]
    fn sign_flipped_keys_interpolate_the_short_way() {
        let s = test_humanoid();
        let a = pose(Vec3::ZERO, 0.2);
        let mut b = pose(Vec3::ZERO, 0.6);
        for q in &mut b.rot_local {
            *q = -*q;
        }
        let c = pose(Vec3::ZERO, 1.0);
        let keys = Keyframes::new(21, s.len(), vec![(0, a), (10, b.clone()), (20, c)]).unwrap();
        for method in all_methods() {
            let out = method.fill(&s, &keys, 21, FPS).unwrap();
            assert_eq!(
                out.pose(10),
                b,
                "{}: the key keeps its own sign",
                method.name()
            );
            for t in [3_usize, 5, 7, 13, 15, 17] {
                let expected = pose(Vec3::ZERO, 0.2 + 0.04 * frame_f32(t)).rot_local;
                for (j, (got, want)) in out.frame_rotations(t).iter().zip(&expected).enumerate() {
                    // Short way round: close to the evenly turned pose, never the long way.
                    assert!(
                        got.angle_between(*want) < 0.02,
                        "{} frame {t} joint {j}",
                        method.name()
                    );
                }
            }
        }
    }

    #[test]
    fn identical_and_opposite_quaternions_give_no_nan() {
        let s = test_humanoid();
        let n = s.len();
        let same = Pose {
            root_pos: Vec3::ZERO,
            rot_local: vec![Quat::from_rotation_z(0.3); n],
        };
        let negated = Pose {
            root_pos: Vec3::ONE,
            rot_local: vec![-Quat::from_rotation_z(0.3); n],
        };
        let half_turn = Pose {
            root_pos: Vec3::ZERO,
            rot_local: vec![Quat::from_rotation_x(std::f32::consts::PI); n],
        };
        let keys = Keyframes::new(
            30,
            n,
            vec![
                (0, same.clone()),
                (5, same.clone()),
                (10, negated),
                (
                    20,
                    Pose {
                        rot_local: vec![Quat::IDENTITY; n],
                        ..same
                    },
                ),
                (29, half_turn),
            ],
        )
        .unwrap();
        for method in all_methods() {
            let out = method.fill(&s, &keys, 30, FPS).unwrap();
            for (i, q) in out.rotations().iter().enumerate() {
                assert!(
                    is_finite_quat(*q) && (q.length() - 1.0).abs() < 1e-5,
                    "{} entry {i}: {q:?}",
                    method.name()
                );
            }
            // Keys 0 and 5 are equal and frame 0 has a one-sided tangent of zero: nothing moves.
            for t in 1..5 {
                for q in out.frame_rotations(t) {
                    assert!(
                        q.angle_between(Quat::from_rotation_z(0.3)) < 1e-3,
                        "{} frame {t}",
                        method.name()
                    );
                }
            }
        }
    }

    #[test]
    fn registry_knows_the_baselines() {
        for method in FillMethod::BASELINES {
            assert_eq!(method.baseline().unwrap().name(), method.name());
        }
        assert!(FillMethod::Pcmrl.baseline().is_none());
    }

    #[test]
    fn fill_method_names_round_trip() {
        for method in FillMethod::ALL {
            assert_eq!(method.name().parse::<FillMethod>(), Ok(method));
            assert_eq!(method.to_string(), method.name());
            let json = serde_json::to_string(&method).unwrap();
            assert_eq!(json, format!("\"{}\"", method.name()));
            assert_eq!(serde_json::from_str::<FillMethod>(&json).unwrap(), method);
        }
        assert_eq!(" Cubic ".parse::<FillMethod>(), Ok(FillMethod::Cubic));
        assert!(
            "spline"
                .parse::<FillMethod>()
                .unwrap_err()
                .to_string()
                .contains("lerp, cubic or pcmrl")
        );
    }
}
