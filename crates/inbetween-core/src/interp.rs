//! Keyframes and the interpolators that fill the frames between them (METHOD §5–6 baselines).
//!
//! A [`Keyframes`] set (poses at frames of a clip of known length) goes into an
//! [`Interpolator`], which returns the whole clip with every key preserved bit for bit. The
//! baselines here ([`Lerp`], [`Cubic`], [`Hold`]) and the learned in-betweener share that one
//! trait, so the editor, the CLI and the evaluation protocol never need to know which one they run.
//!
//! Per-joint keys: a key may hold only some joints ([`KeyMeta::joints`]; the root position belongs
//! to the root joint, joint 0). Interpolators see whole poses only: [`Keyframes::completed_with`]
//! gives every key frame's unkeyed joints the value that joint's own keys give there (see there
//! for the rule), and every baseline, the learned model and [`fill_mixed`] complete first. Each
//! key also has a [`KeyKind`] (data only) and an optional fill method for the interval to the
//! next key ([`KeyMeta::method_to_next`]); [`fill_mixed`] honours those.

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
    #[error("the key at frame {frame} names joint {joint}, but there are only {joints} joints")]
    JointOutOfRange {
        frame: usize,
        joint: usize,
        joints: usize,
    },
    #[error("the key at frame {frame} holds no joint")]
    NoJoints { frame: usize },
    /// Boxed: errors travel inside others, and the limit's words are long.
    #[error(transparent)]
    TooLarge(Box<crate::limits::LimitError>),
}

impl From<crate::limits::LimitError> for KeyError {
    fn from(e: crate::limits::LimitError) -> Self {
        Self::TooLarge(Box::new(e))
    }
}

/// What kind of key a key is, for people: a key (an extreme) or a breakdown (a key that shapes
/// the motion between two extremes). Data only: both fill alike.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum KeyKind {
    #[default]
    Key,
    Breakdown,
}

impl KeyKind {
    /// The name in files: `key`, `breakdown`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Key => "key",
            Self::Breakdown => "breakdown",
        }
    }
}

/// What a key holds besides its pose. The default is a whole-pose key of kind
/// [`KeyKind::Key`] whose next interval takes the document's method.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct KeyMeta {
    /// The joints the key holds, by index (joint 0, the root, also holds the root position);
    /// `None` = every joint (a whole pose). Inside a [`Keyframes`] this is kept sorted, without
    /// repeats, never empty, and `None` whenever every joint is listed.
    pub joints: Option<Vec<usize>>,
    pub kind: KeyKind,
    /// The fill method of the interval from this key to the next one; `None` = the document's
    /// (or the command line's) method. Ignored on the last key.
    pub method_to_next: Option<FillMethod>,
}

impl KeyMeta {
    /// Whether the key holds `joint`.
    #[must_use]
    pub fn holds(&self, joint: usize) -> bool {
        self.joints
            .as_ref()
            .is_none_or(|js| js.binary_search(&joint).is_ok())
    }

    /// Whether the key holds every joint.
    #[must_use]
    pub fn is_whole(&self) -> bool {
        self.joints.is_none()
    }
}

/// `joints` sorted, without repeats, checked against `num_joints`; `None` when all are there.
fn normalized_joints(
    frame: usize,
    joints: Option<Vec<usize>>,
    num_joints: usize,
) -> Result<Option<Vec<usize>>, KeyError> {
    let Some(mut js) = joints else {
        return Ok(None);
    };
    js.sort_unstable();
    js.dedup();
    if let Some(&joint) = js.iter().find(|&&j| j >= num_joints) {
        return Err(KeyError::JointOutOfRange {
            frame,
            joint,
            joints: num_joints,
        });
    }
    if js.is_empty() {
        return Err(KeyError::NoJoints { frame });
    }
    Ok((js.len() < num_joints).then_some(js))
}

/// Poses at some frames of a clip of `frames` frames: sorted by frame, no frame twice, at least
/// one key, every rotation finite and normalised. Each key has a [`KeyMeta`]: the joints it holds
/// (all by default), its kind and the method of the interval to the next key.
///
/// A partial key still stores a whole [`Pose`]; the values of the joints it does not hold are
/// placeholders that no fill reads (the editor stores the pose on screen, files the rest pose).
/// [`Keyframes::completed_with`] replaces them before any interpolator runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframes {
    frames: usize,
    num_joints: usize,
    keys: Vec<(usize, Pose)>,
    /// One per key, in the same order.
    meta: Vec<KeyMeta>,
}

impl Keyframes {
    /// Validates and sorts keys for a clip of `frames` frames and `num_joints` joints. Rotations
    /// are normalised (already-unit ones are kept bit for bit).
    pub fn new(
        frames: usize,
        num_joints: usize,
        keys: Vec<(usize, Pose)>,
    ) -> Result<Self, KeyError> {
        Self::with_meta(
            frames,
            num_joints,
            keys.into_iter()
                .map(|(frame, pose)| (frame, pose, KeyMeta::default()))
                .collect(),
        )
    }

    /// [`Keyframes::new`] with each key's [`KeyMeta`] (partial keys, kinds, interval methods).
    pub fn with_meta(
        frames: usize,
        num_joints: usize,
        keys: Vec<(usize, Pose, KeyMeta)>,
    ) -> Result<Self, KeyError> {
        if keys.is_empty() {
            return Err(KeyError::Empty);
        }
        crate::limits::check_frames(frames, num_joints)?;
        let mut checked = Vec::with_capacity(keys.len());
        for (frame, pose, mut meta) in keys {
            let pose = checked_pose(frame, pose, frames, num_joints)?;
            meta.joints = normalized_joints(frame, meta.joints, num_joints)?;
            checked.push((frame, pose, meta));
        }
        checked.sort_by_key(|(frame, _, _)| *frame);
        if let Some(pair) = checked.windows(2).find(|p| p[0].0 == p[1].0) {
            return Err(KeyError::Duplicate { frame: pair[0].0 });
        }
        let (keys, meta) = checked
            .into_iter()
            .map(|(frame, pose, meta)| ((frame, pose), meta))
            .unzip();
        Ok(Self {
            frames,
            num_joints,
            keys,
            meta,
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

    /// Inserts a whole-pose key, or replaces the one at that frame (returning the old pose); a
    /// replaced key becomes whole and keeps its kind and interval method.
    pub fn insert(&mut self, frame: usize, pose: Pose) -> Result<Option<Pose>, KeyError> {
        let pose = checked_pose(frame, pose, self.frames, self.num_joints)?;
        match self.position(frame) {
            Ok(i) => {
                self.meta[i].joints = None;
                Ok(Some(std::mem::replace(&mut self.keys[i].1, pose)))
            }
            Err(i) => {
                self.keys.insert(i, (frame, pose));
                self.meta.insert(i, KeyMeta::default());
                Ok(None)
            }
        }
    }

    /// Keys `joints` of `pose` at `frame`: merged into the key there (those joints take
    /// `pose`'s values and join the key's joints), or a new partial key (whose other joints
    /// store `pose`'s values as placeholders). Joint 0 carries the root position.
    pub fn insert_joints(
        &mut self,
        frame: usize,
        pose: Pose,
        joints: &[usize],
    ) -> Result<(), KeyError> {
        let pose = checked_pose(frame, pose, self.frames, self.num_joints)?;
        let Some(joints) = normalized_joints(frame, Some(joints.to_vec()), self.num_joints)? else {
            self.insert(frame, pose)?;
            return Ok(());
        };
        match self.position(frame) {
            Ok(i) => {
                let (_, key) = &mut self.keys[i];
                for &j in &joints {
                    key.rot_local[j] = pose.rot_local[j];
                    if j == 0 {
                        key.root_pos = pose.root_pos;
                    }
                }
                let meta = &mut self.meta[i];
                if let Some(held) = meta.joints.take() {
                    let union = held.into_iter().chain(joints).collect();
                    meta.joints = normalized_joints(frame, Some(union), self.num_joints)?;
                }
            }
            Err(i) => {
                self.keys.insert(i, (frame, pose));
                self.meta.insert(
                    i,
                    KeyMeta {
                        joints: Some(joints),
                        ..KeyMeta::default()
                    },
                );
            }
        }
        Ok(())
    }

    /// Takes `joints` out of the key at `frame`. A key left with no joint is removed (returns
    /// `true`), unless it is the last key.
    pub fn remove_joints(&mut self, frame: usize, joints: &[usize]) -> Result<bool, KeyError> {
        let i = self
            .position(frame)
            .map_err(|_| KeyError::NoKeyAt { frame })?;
        if let Some(&joint) = joints.iter().find(|&&j| j >= self.num_joints) {
            return Err(KeyError::JointOutOfRange {
                frame,
                joint,
                joints: self.num_joints,
            });
        }
        let left: Vec<usize> = (0..self.num_joints)
            .filter(|j| self.meta[i].holds(*j) && !joints.contains(j))
            .collect();
        if left.is_empty() {
            self.remove(frame)?;
            return Ok(true);
        }
        self.meta[i].joints = normalized_joints(frame, Some(left), self.num_joints)?;
        Ok(false)
    }

    /// Removes the key at `frame` and returns its pose; the last remaining key cannot be removed.
    pub fn remove(&mut self, frame: usize) -> Result<Pose, KeyError> {
        let i = self
            .position(frame)
            .map_err(|_| KeyError::NoKeyAt { frame })?;
        if self.keys.len() == 1 {
            return Err(KeyError::LastKey { frame });
        }
        self.meta.remove(i);
        Ok(self.keys.remove(i).1)
    }

    /// The [`KeyMeta`] of the key at `frame`.
    #[must_use]
    pub fn meta(&self, frame: usize) -> Option<&KeyMeta> {
        self.position(frame).ok().map(|i| &self.meta[i])
    }

    /// Every key's [`KeyMeta`], in the order of [`Keyframes::as_slice`].
    #[must_use]
    pub fn metas(&self) -> &[KeyMeta] {
        &self.meta
    }

    /// The joints the key at `frame` holds, ascending (every joint for a whole key).
    #[must_use]
    pub fn key_joints(&self, frame: usize) -> Option<Vec<usize>> {
        let meta = self.meta(frame)?;
        Some(match &meta.joints {
            Some(js) => js.clone(),
            None => (0..self.num_joints).collect(),
        })
    }

    /// Whether the key at `frame` holds `joint` (false where there is no key).
    #[must_use]
    pub fn holds(&self, frame: usize, joint: usize) -> bool {
        joint < self.num_joints && self.meta(frame).is_some_and(|m| m.holds(joint))
    }

    /// The frames of the keys that hold `joint`, ascending: that joint's own keys.
    #[must_use]
    pub fn joint_key_frames(&self, joint: usize) -> Vec<usize> {
        self.keys
            .iter()
            .zip(&self.meta)
            .filter(|(_, m)| joint < self.num_joints && m.holds(joint))
            .map(|((frame, _), _)| *frame)
            .collect()
    }

    /// Whether some key holds only some joints.
    #[must_use]
    pub fn is_partial(&self) -> bool {
        self.meta.iter().any(|m| !m.is_whole())
    }

    /// Sets the kind of the key at `frame`, returning the old one.
    pub fn set_kind(&mut self, frame: usize, kind: KeyKind) -> Result<KeyKind, KeyError> {
        let i = self
            .position(frame)
            .map_err(|_| KeyError::NoKeyAt { frame })?;
        Ok(std::mem::replace(&mut self.meta[i].kind, kind))
    }

    /// Sets the method of the interval from the key at `frame` to the next key (`None`: the
    /// document's), returning the old one.
    pub fn set_method_to_next(
        &mut self,
        frame: usize,
        method: Option<FillMethod>,
    ) -> Result<Option<FillMethod>, KeyError> {
        let i = self
            .position(frame)
            .map_err(|_| KeyError::NoKeyAt { frame })?;
        Ok(std::mem::replace(&mut self.meta[i].method_to_next, method))
    }

    /// The method of each interval between consecutive keys (`len() − 1` of them), `default`
    /// where a key names none.
    #[must_use]
    pub fn interval_methods(&self, default: FillMethod) -> Vec<FillMethod> {
        self.meta[..self.meta.len() - 1]
            .iter()
            .map(|m| m.method_to_next.unwrap_or(default))
            .collect()
    }

    /// These keys when every key is whole, else [`Keyframes::completed_with`] `default`: what an
    /// interpolator fills from (borrowed, no copy, in the common whole-pose case).
    #[must_use]
    pub fn whole_poses(&self, default: FillMethod) -> std::borrow::Cow<'_, Keyframes> {
        if self.is_partial() {
            std::borrow::Cow::Owned(self.completed_with(default))
        } else {
            std::borrow::Cow::Borrowed(self)
        }
    }

    /// [`Keyframes::completed_with`] the cubic method as the default.
    #[must_use]
    pub fn completed(&self) -> Keyframes {
        self.completed_with(FillMethod::Cubic)
    }

    /// The same keys with whole poses: at every key frame, each joint the key does not hold
    /// takes the value its own keys (the keys that hold it) give at that frame. The rule, for
    /// joint `j` not keyed at key frame `f`:
    /// - before `j`'s first own key it holds that key's value, after its last own key that one's;
    /// - between two own keys `a < f < b` it follows the method of the interval that ends at
    ///   `f` (the previous key's `method_to_next`, else `default`): hold keeps `a`'s value,
    ///   LERP interpolates `a` → `b` linearly (SLERP for rotations), cubic and PC-MRL take the
    ///   [`Cubic`] spline through all of `j`'s own keys (a learned model cannot fill one joint);
    /// - a joint that no key holds keeps the value stored in the first key, at every key.
    ///
    /// Whole keys keep their poses bit for bit (a set of whole keys comes back equal); kinds and
    /// interval methods are kept, and every key becomes whole.
    #[must_use]
    pub fn completed_with(&self, default: FillMethod) -> Keyframes {
        let mut out = self.clone();
        if !self.is_partial() {
            return out;
        }
        let into: Vec<Option<FillMethod>> = std::iter::once(None)
            .chain(
                self.meta[..self.meta.len() - 1]
                    .iter()
                    .map(|m| Some(m.method_to_next.unwrap_or(default))),
            )
            .collect();
        let frames = self.frames;
        for j in 0..self.num_joints {
            let own: Vec<usize> = (0..self.keys.len())
                .filter(|&k| self.meta[k].holds(j))
                .collect();
            if own.len() == self.keys.len() {
                continue;
            }
            let own_frames: Vec<usize> = own.iter().map(|&k| self.keys[k].0).collect();
            let rots: Vec<Quat> = own.iter().map(|&k| self.keys[k].1.rot_local[j]).collect();
            let roots: Vec<Vec3> = own.iter().map(|&k| self.keys[k].1.root_pos).collect();
            let mut cubic_rot: Option<Vec<Quat>> = None;
            let mut cubic_root: Option<Vec<Vec3>> = None;
            for (k, (meta, &(f, _))) in self.meta.iter().zip(&self.keys).enumerate() {
                if meta.holds(j) {
                    continue;
                }
                let (rot, root) = if own.is_empty() {
                    (self.keys[0].1.rot_local[j], self.keys[0].1.root_pos)
                } else {
                    let next = own_frames.partition_point(|&t| t < f);
                    if next == 0 {
                        (rots[0], roots[0])
                    } else if next == own.len() {
                        (rots[next - 1], roots[next - 1])
                    } else {
                        let a = next - 1;
                        match into[k].unwrap_or(default) {
                            FillMethod::Hold => (rots[a], roots[a]),
                            FillMethod::Lerp => {
                                let s = frame_f32(f - own_frames[a])
                                    / frame_f32(own_frames[next] - own_frames[a]);
                                (
                                    slerp_shortest(rots[a], rots[next], s),
                                    roots[a].lerp(roots[next], s),
                                )
                            }
                            FillMethod::Cubic | FillMethod::Pcmrl => {
                                let r = cubic_rot.get_or_insert_with(|| {
                                    cubic_rotation_track(&own_frames, &rots, frames)
                                })[f];
                                let p = if j == 0 {
                                    cubic_root.get_or_insert_with(|| {
                                        cubic_position_track(&own_frames, &roots, frames)
                                    })[f]
                                } else {
                                    Vec3::ZERO
                                };
                                (r, p)
                            }
                        }
                    }
                };
                let pose = &mut out.keys[k].1;
                pose.rot_local[j] = rot;
                if j == 0 {
                    pose.root_pos = root;
                }
            }
        }
        for meta in &mut out.meta {
            meta.joints = None;
        }
        out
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
        let meta = self.meta.remove(i);
        let j = self.position(to).unwrap_or_else(|j| j);
        self.keys.insert(j, (to, pose));
        self.meta.insert(j, meta);
        Ok(())
    }

    /// Changes the clip length; refused when a key would fall outside it.
    pub fn set_frames(&mut self, frames: usize) -> Result<(), KeyError> {
        crate::limits::check_frames(frames, self.num_joints)?;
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
    #[error("no {} interpolator to fill with (the learned method needs a trained model)", .method.label())]
    Unavailable { method: FillMethod },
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

/// A shared interpolator fills as the one it shares.
impl<T: Interpolator + ?Sized> Interpolator for std::sync::Arc<T> {
    fn name(&self) -> &str {
        (**self).name()
    }

    fn fill(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<Clip, InterpError> {
        (**self).fill(skeleton, keys, frames, fps)
    }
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
        let keys = &*keys.whole_poses(FillMethod::Lerp);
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

/// Hold (a step): every frame from a key up to the next key holds that key's pose.
#[derive(Clone, Copy, Debug, Default)]
pub struct Hold;

impl Interpolator for Hold {
    fn name(&self) -> &str {
        FillMethod::Hold.name()
    }

    fn fill(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<Clip, InterpError> {
        check_fill_inputs(skeleton, keys, frames)?;
        let keys = &*keys.whole_poses(FillMethod::Hold);
        let n = skeleton.len();
        let (mut root_pos, mut rot_local) = held_keys(keys, frames);
        for pair in keys.as_slice().windows(2) {
            let ((ta, a), (tb, _)) = (&pair[0], &pair[1]);
            for t in ta + 1..*tb {
                root_pos[t] = a.root_pos;
                rot_local[t * n..(t + 1) * n].copy_from_slice(&a.rot_local);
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
        let keys = &*keys.whole_poses(FillMethod::Cubic);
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

/// The methods [`fill_mixed`] runs for `keys`: each interval's method (`default` where a key
/// names none), each once, in [`FillMethod::ALL`] order; `default` alone for a single key.
#[must_use]
pub fn methods_needed(keys: &Keyframes, default: FillMethod) -> Vec<FillMethod> {
    let used = keys.interval_methods(default);
    if used.is_empty() {
        return vec![default];
    }
    FillMethod::ALL
        .into_iter()
        .filter(|m| used.contains(m))
        .collect()
}

/// Fills with a method per interval: the keys are completed ([`Keyframes::completed_with`]
/// `default`), each method of [`methods_needed`] fills the whole completed key set (so a learned
/// model still sees every key as context), and the frames strictly between two keys come from
/// their interval's method. Key frames are exact in every method's output, so the seams at keys
/// are continuous; frames outside the keyed range hold the nearest key as in every method. With a
/// single method this is that method's fill of the completed keys, bit for bit.
///
/// `lookup` gives the interpolator of a method (`FillMethod::interpolator` for those that need
/// no model); a method it does not give is [`InterpError::Unavailable`].
pub fn fill_mixed<'a>(
    skeleton: &Skeleton,
    keys: &Keyframes,
    frames: usize,
    fps: f32,
    default: FillMethod,
    lookup: impl Fn(FillMethod) -> Option<&'a dyn Interpolator>,
) -> Result<Clip, InterpError> {
    check_fill_inputs(skeleton, keys, frames)?;
    let keys = &*keys.whole_poses(default);
    let needed = methods_needed(keys, default);
    let mut clips = Vec::with_capacity(needed.len());
    for &method in &needed {
        let interpolator = lookup(method).ok_or(InterpError::Unavailable { method })?;
        clips.push((method, interpolator.fill(skeleton, keys, frames, fps)?));
    }
    if clips.len() == 1 {
        return Ok(clips.remove(0).1);
    }
    let n = skeleton.len();
    let mut root_pos = clips[0].1.root_positions().to_vec();
    let mut rot_local = clips[0].1.rotations().to_vec();
    let methods = keys.interval_methods(default);
    for (pair, method) in keys.as_slice().windows(2).zip(methods) {
        let (ta, tb) = (pair[0].0, pair[1].0);
        let Some((_, clip)) = clips.iter().find(|(m, _)| *m == method) else {
            continue;
        };
        let (from, to) = ((ta + 1).min(frames), tb.min(frames));
        root_pos[from..to].copy_from_slice(&clip.root_positions()[from..to]);
        rot_local[from * n..to * n].copy_from_slice(&clip.rotations()[from * n..to * n]);
    }
    for (t, pose) in keys.iter() {
        root_pos[t] = pose.root_pos;
        rot_local[t * n..(t + 1) * n].copy_from_slice(&pose.rot_local);
    }
    Ok(Clip::new(n, fps, root_pos, rot_local)?)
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
    /// [`Hold`]: a step, each key held until the next.
    Hold,
}

impl FillMethod {
    /// Every method, in the order reports and menus list them.
    pub const ALL: [Self; 4] = [Self::Lerp, Self::Cubic, Self::Pcmrl, Self::Hold];
    /// The baselines of the evaluation protocol (METHOD §6), which need no model. [`Hold`] needs
    /// none either but is an animator's tool, not a baseline: see [`FillMethod::interpolator`].
    pub const BASELINES: [Self; 2] = [Self::Lerp, Self::Cubic];

    /// The name on the command line and in files: `lerp`, `cubic`, `pcmrl`, `hold`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Lerp => "lerp",
            Self::Cubic => "cubic",
            Self::Pcmrl => "pcmrl",
            Self::Hold => "hold",
        }
    }

    /// The name for people: `LERP`, `Cubic`, `PC-MRL`, `Hold`.
    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::Lerp => "LERP",
            Self::Cubic => "Cubic",
            Self::Pcmrl => "PC-MRL",
            Self::Hold => "Hold",
        }
    }

    /// The interpolator of a method that needs no model (a baseline or hold), boxed; `None` for
    /// the learned method.
    #[must_use]
    pub fn baseline(self) -> Option<Box<dyn Interpolator>> {
        match self {
            Self::Lerp => Some(Box::new(Lerp)),
            Self::Cubic => Some(Box::new(Cubic)),
            Self::Hold => Some(Box::new(Hold)),
            Self::Pcmrl => None,
        }
    }

    /// [`FillMethod::baseline`] as a shared reference, for [`fill_mixed`]'s lookup.
    #[must_use]
    pub fn interpolator(self) -> Option<&'static dyn Interpolator> {
        match self {
            Self::Lerp => Some(&Lerp),
            Self::Cubic => Some(&Cubic),
            Self::Hold => Some(&Hold),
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
#[error("unknown fill method `{0}` (expected lerp, cubic, pcmrl or hold)")]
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

    /// The keys of `clip` at `frames`, with the keys at `partial` holding only `joints`.
    fn partial_keys(
        clip: &Clip,
        frames: &[usize],
        partial: &[usize],
        joints: &[usize],
    ) -> Keyframes {
        Keyframes::with_meta(
            clip.frames(),
            clip.num_joints(),
            frames
                .iter()
                .map(|&t| {
                    let meta = KeyMeta {
                        joints: partial.contains(&t).then(|| joints.to_vec()),
                        ..KeyMeta::default()
                    };
                    (t, clip.pose(t), meta)
                })
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn whole_keys_complete_to_themselves() {
        let clip = wavy_clip();
        let keys = Keyframes::from_clip(&clip, &[0, 7, 20, 39]).unwrap();
        assert!(!keys.is_partial());
        assert_eq!(keys.completed(), keys);
        for method in FillMethod::ALL {
            assert_eq!(keys.completed_with(method), keys);
        }
        assert!(matches!(
            keys.whole_poses(FillMethod::Cubic),
            std::borrow::Cow::Borrowed(_)
        ));
        // A whole key given as every joint is stored as whole.
        let all: Vec<usize> = (0..clip.num_joints()).rev().collect();
        let listed = partial_keys(&clip, &[0, 7, 20, 39], &[7], &all);
        assert_eq!(listed, keys);
    }

    #[test]
    fn a_partial_key_takes_each_joints_own_track() {
        let clip = wavy_clip();
        let s = test_humanoid();
        let n = s.len();
        let arm = [4_usize, 5];
        // Key 17 holds the arm only; keys 0, 30 and 39 are whole.
        let keys = partial_keys(&clip, &[0, 17, 30, 39], &[17], &arm);
        assert!(keys.is_partial());
        assert_eq!(keys.key_joints(17), Some(arm.to_vec()));
        assert!(keys.holds(17, 4) && !keys.holds(17, 0) && !keys.holds(3, 4));
        assert_eq!(keys.joint_key_frames(4), vec![0, 17, 30, 39]);
        assert_eq!(keys.joint_key_frames(0), vec![0, 30, 39]);

        let done = keys.completed_with(FillMethod::Cubic);
        assert!(!done.is_partial());
        let own = [0_usize, 30, 39];
        let key17 = done.get(17).unwrap();
        for j in 0..n {
            if arm.contains(&j) {
                assert_eq!(key17.rot_local[j], clip.pose(17).rot_local[j], "joint {j}");
            } else {
                let rots: Vec<Quat> = own.iter().map(|&t| clip.pose(t).rot_local[j]).collect();
                let track = cubic_rotation_track(&own, &rots, 40);
                assert_eq!(key17.rot_local[j], track[17], "joint {j}");
                assert_ne!(key17.rot_local[j], clip.pose(17).rot_local[j], "joint {j}");
            }
        }
        let roots: Vec<Vec3> = own.iter().map(|&t| clip.pose(t).root_pos).collect();
        assert_eq!(key17.root_pos, cubic_position_track(&own, &roots, 40)[17]);
        for t in [0, 30, 39] {
            assert_eq!(done.get(t), keys.get(t), "whole keys unchanged at {t}");
        }

        // LERP and hold intervals complete by their own rule.
        let lerp = keys
            .completed_with(FillMethod::Lerp)
            .get(17)
            .unwrap()
            .clone();
        let expected = slerp_shortest(
            clip.pose(0).rot_local[2],
            clip.pose(30).rot_local[2],
            17.0 / 30.0,
        );
        assert_eq!(lerp.rot_local[2], expected);
        assert_eq!(
            lerp.root_pos,
            clip.pose(0)
                .root_pos
                .lerp(clip.pose(30).root_pos, 17.0 / 30.0)
        );
        let mut held = keys.clone();
        held.set_method_to_next(0, Some(FillMethod::Hold)).unwrap();
        let hold = held
            .completed_with(FillMethod::Lerp)
            .get(17)
            .unwrap()
            .clone();
        assert_eq!(hold.rot_local[2], clip.pose(0).rot_local[2]);
        assert_eq!(hold.root_pos, clip.pose(0).root_pos);
        assert_eq!(hold.rot_local[4], clip.pose(17).rot_local[4]);

        // Every baseline fills a partial key as its completion.
        for method in FillMethod::ALL {
            let Some(interp) = method.interpolator() else {
                continue;
            };
            let direct = interp.fill(&s, &keys, 40, FPS).unwrap();
            let via = interp
                .fill(&s, &keys.completed_with(method), 40, FPS)
                .unwrap();
            assert_eq!(direct, via, "{method}");
        }
    }

    #[test]
    fn joints_before_their_first_key_and_never_keyed_hold() {
        let clip = wavy_clip();
        let n = clip.num_joints();
        // Key 0 holds joint 3 only; joint 3 is keyed nowhere else, joint 1 only at 20.
        let keys = Keyframes::with_meta(
            40,
            n,
            vec![
                (
                    0,
                    clip.pose(0),
                    KeyMeta {
                        joints: Some(vec![3]),
                        ..KeyMeta::default()
                    },
                ),
                (
                    20,
                    clip.pose(20),
                    KeyMeta {
                        joints: Some(vec![1]),
                        ..KeyMeta::default()
                    },
                ),
                (
                    30,
                    clip.pose(30),
                    KeyMeta {
                        joints: Some(vec![1, 3]),
                        ..KeyMeta::default()
                    },
                ),
            ],
        )
        .unwrap();
        let done = keys.completed();
        // Joint 1 before its first own key (20) holds it.
        assert_eq!(
            done.get(0).unwrap().rot_local[1],
            clip.pose(20).rot_local[1]
        );
        // Joint 2 and the root, keyed nowhere, keep key 0's values at every key.
        assert_eq!(
            done.get(20).unwrap().rot_local[2],
            clip.pose(0).rot_local[2]
        );
        assert_eq!(
            done.get(30).unwrap().rot_local[2],
            clip.pose(0).rot_local[2]
        );
        assert_eq!(done.get(30).unwrap().root_pos, clip.pose(0).root_pos);
    }

    #[test]
    fn partial_key_edits() {
        let clip = wavy_clip();
        let n = clip.num_joints();
        let mut keys = Keyframes::from_clip(&clip, &[0, 39]).unwrap();
        keys.insert_joints(10, clip.pose(10), &[5, 2, 5]).unwrap();
        assert_eq!(keys.key_joints(10), Some(vec![2, 5]));
        // Merging into that key: joint 0 brings the root position.
        keys.insert_joints(10, clip.pose(12), &[0]).unwrap();
        assert_eq!(keys.key_joints(10), Some(vec![0, 2, 5]));
        let key = keys.get(10).unwrap();
        assert_eq!(key.root_pos, clip.pose(12).root_pos);
        assert_eq!(key.rot_local[0], clip.pose(12).rot_local[0]);
        assert_eq!(key.rot_local[2], clip.pose(10).rot_local[2]);
        // Merging into a whole key leaves it whole.
        keys.insert_joints(0, clip.pose(3), &[1]).unwrap();
        assert!(keys.meta(0).unwrap().is_whole());
        assert_eq!(keys.get(0).unwrap().rot_local[1], clip.pose(3).rot_local[1]);
        assert_eq!(keys.get(0).unwrap().rot_local[2], clip.pose(0).rot_local[2]);

        assert_eq!(keys.remove_joints(0, &[1, 2]), Ok(false));
        assert_eq!(keys.key_joints(0).unwrap().len(), n - 2);
        assert_eq!(keys.remove_joints(10, &[0, 2]), Ok(false));
        assert_eq!(keys.key_joints(10), Some(vec![5]));
        assert_eq!(keys.remove_joints(10, &[5]), Ok(true), "an empty key goes");
        assert_eq!(keys.key_frames(), vec![0, 39]);
        assert_eq!(
            keys.remove_joints(10, &[5]),
            Err(KeyError::NoKeyAt { frame: 10 })
        );
        assert_eq!(
            keys.remove_joints(0, &[n]),
            Err(KeyError::JointOutOfRange {
                frame: 0,
                joint: n,
                joints: n
            })
        );
        assert_eq!(
            keys.insert_joints(5, clip.pose(5), &[]),
            Err(KeyError::NoJoints { frame: 5 })
        );
        assert_eq!(
            keys.insert_joints(5, clip.pose(5), &[n + 3]),
            Err(KeyError::JointOutOfRange {
                frame: 5,
                joint: n + 3,
                joints: n
            })
        );
        // A whole insert makes the key whole again; kinds and methods move with their key.
        keys.insert(0, clip.pose(0)).unwrap();
        assert!(keys.meta(0).unwrap().is_whole());
        keys.set_kind(39, KeyKind::Breakdown).unwrap();
        keys.set_method_to_next(0, Some(FillMethod::Hold)).unwrap();
        keys.insert(20, clip.pose(20)).unwrap();
        keys.move_key(39, 35).unwrap();
        assert_eq!(keys.meta(35).unwrap().kind, KeyKind::Breakdown);
        assert_eq!(
            keys.interval_methods(FillMethod::Cubic),
            vec![FillMethod::Hold, FillMethod::Cubic]
        );
        assert_eq!(
            keys.set_kind(7, KeyKind::Key),
            Err(KeyError::NoKeyAt { frame: 7 })
        );
        keys.remove(20).unwrap();
        assert_eq!(keys.metas().len(), keys.len());
        assert_eq!(
            Keyframes::with_meta(
                40,
                n,
                vec![(
                    0,
                    clip.pose(0),
                    KeyMeta {
                        joints: Some(vec![]),
                        ..KeyMeta::default()
                    }
                )]
            ),
            Err(KeyError::NoJoints { frame: 0 })
        );
    }

    #[test]
    fn hold_steps_from_key_to_key() {
        let clip = wavy_clip();
        let s = test_humanoid();
        let keys = Keyframes::from_clip(&clip, &[3, 10, 30]).unwrap();
        let out = Hold.fill(&s, &keys, 40, FPS).unwrap();
        for t in 0..40 {
            let from = match t {
                0..10 => 3,
                10..30 => 10,
                _ => 30,
            };
            assert_eq!(out.pose(t), clip.pose(from), "frame {t}");
        }
    }

    #[test]
    fn mixed_fill_takes_each_interval_from_its_method() {
        let clip = wavy_clip();
        let s = test_humanoid();
        let mut keys = Keyframes::from_clip(&clip, &[2, 10, 20, 30, 39]).unwrap();
        keys.set_method_to_next(2, Some(FillMethod::Hold)).unwrap();
        keys.set_method_to_next(10, Some(FillMethod::Lerp)).unwrap();
        keys.set_method_to_next(39, Some(FillMethod::Hold)).unwrap(); // last key: no interval
        let lookup = |m: FillMethod| m.interpolator();
        let out = fill_mixed(&s, &keys, 40, FPS, FillMethod::Cubic, lookup).unwrap();
        assert_eq!(
            methods_needed(&keys, FillMethod::Cubic),
            vec![FillMethod::Lerp, FillMethod::Cubic, FillMethod::Hold]
        );
        let lerp = Lerp.fill(&s, &keys, 40, FPS).unwrap();
        let cubic = Cubic.fill(&s, &keys, 40, FPS).unwrap();
        for t in 0..40 {
            let want = match t {
                0..=2 => clip.pose(2),
                3..10 => clip.pose(2),
                10..=20 => lerp.pose(t),
                21..39 => cubic.pose(t),
                _ => clip.pose(39),
            };
            assert_eq!(out.pose(t), want, "frame {t}");
        }
        for (t, key) in keys.iter() {
            assert_eq!(&out.pose(t), key, "key {t} exact");
        }
        assert_ne!(lerp.pose(25), cubic.pose(25), "the test tells them apart");

        // One method throughout: that method's fill, bit for bit.
        let plain = Keyframes::from_clip(&clip, &[2, 10, 20, 30, 39]).unwrap();
        assert_eq!(
            fill_mixed(&s, &plain, 40, FPS, FillMethod::Cubic, lookup).unwrap(),
            cubic
        );
        // A method that the lookup lacks is an error naming it.
        keys.set_method_to_next(20, Some(FillMethod::Pcmrl))
            .unwrap();
        let err = fill_mixed(&s, &keys, 40, FPS, FillMethod::Cubic, lookup).unwrap_err();
        assert_eq!(
            err,
            InterpError::Unavailable {
                method: FillMethod::Pcmrl
            }
        );
        assert!(err.to_string().contains("PC-MRL"), "{err}");
        // A stand-in for the learned model gets every key: here cubic answers for PC-MRL.
        let stand_in = |m: FillMethod| m.interpolator().or(Some(&Cubic as &dyn Interpolator));
        let out = fill_mixed(&s, &keys, 40, FPS, FillMethod::Lerp, stand_in).unwrap();
        for t in 21..30 {
            assert_eq!(out.pose(t), cubic.pose(t), "frame {t}");
        }
        for t in 31..39 {
            assert_eq!(out.pose(t), lerp.pose(t), "default method at frame {t}");
        }
    }

    #[test]
    fn mixed_fill_completes_partial_keys_first() {
        let clip = wavy_clip();
        let s = test_humanoid();
        let keys = partial_keys(&clip, &[0, 15, 39], &[15], &[6]);
        let out = fill_mixed(&s, &keys, 40, FPS, FillMethod::Lerp, |m| m.interpolator()).unwrap();
        let done = keys.completed_with(FillMethod::Lerp);
        assert_eq!(out, Lerp.fill(&s, &done, 40, FPS).unwrap());
        assert_eq!(&out.pose(15), done.get(15).unwrap());
        assert_eq!(out.frame_rotations(15)[6], clip.pose(15).rot_local[6]);
    }

    #[test]
    fn registry_knows_the_baselines() {
        for method in FillMethod::BASELINES.into_iter().chain([FillMethod::Hold]) {
            assert_eq!(method.baseline().unwrap().name(), method.name());
            assert_eq!(method.interpolator().unwrap().name(), method.name());
        }
        assert!(FillMethod::Pcmrl.baseline().is_none());
        assert!(FillMethod::Pcmrl.interpolator().is_none());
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
                .contains("lerp, cubic, pcmrl or hold")
        );
    }
}
