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
//!
//! Tangents (the graph view's handles): each key has a [`TangentMode`] (Auto, Auto clamped,
//! Flat, as Blender's handle types) and may hold a [`FreeTangent`] per channel (the root
//! position, each joint's rotation): a velocity the curve passes the key with, the same on both
//! sides. Only [`Cubic`] reads them (and the cubic completion of partial keys); [`Lerp`] and
//! [`Hold`] have no tangents, and the learned fill (PC-MRL) ignores them. Every key Auto with no
//! free tangent fills bit for bit as before tangents existed.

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
    #[error("the key at frame {frame} has a non-finite tangent")]
    NonFiniteTangent { frame: usize },
    #[error("the key at frame {frame} has a tangent for joint {joint}, which it does not hold")]
    TangentOfUnheldJoint { frame: usize, joint: usize },
    #[error("the key at frame {frame} has two tangents for one channel")]
    DuplicateTangent { frame: usize },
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

/// How the cubic fill's curve passes through a key, for every channel of the key that has no
/// [`FreeTangent`] (Blender's handle types; a free tangent is Blender's "aligned" handle).
/// Only the [`Cubic`] fill reads it: LERP and hold have no tangents, and the learned fill
/// (PC-MRL) ignores them.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum TangentMode {
    /// The finite-difference tangent of [`Cubic`] (one-sided at the first and last key).
    #[default]
    Auto,
    /// Zero where the key is an extreme, else [`TangentMode::Auto`] shortened so that the curve
    /// does not overshoot the neighbouring keys (Blender's auto clamped). An extreme: per
    /// component of a position, the key above or below both neighbours; for a rotation, the
    /// turn from the previous key and the turn to the next pointing back against each other
    /// (dot ≤ 0). The first and last key count as extremes (the clip holds them outside the
    /// keyed range, as Blender's constant extrapolation makes their auto handles flat).
    AutoClamped,
    /// A zero tangent: the motion eases in and out of the key.
    Flat,
}

impl TangentMode {
    /// Every mode, in the order menus list them.
    pub const ALL: [Self; 3] = [Self::Auto, Self::AutoClamped, Self::Flat];

    /// The name in files: `auto`, `auto-clamped`, `flat`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::AutoClamped => "auto-clamped",
            Self::Flat => "flat",
        }
    }

    /// The name for people: `Auto`, `Auto clamped`, `Flat`.
    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::Auto => "Auto",
            Self::AutoClamped => "Auto clamped",
            Self::Flat => "Flat",
        }
    }
}

/// What a [`FreeTangent`] shapes: the root position, or the local rotation of a joint.
/// Ordered root position first, then rotations by joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum TangentChannel {
    RootPosition,
    Rotation(usize),
}

impl TangentChannel {
    /// The joint the channel belongs to (the root position to the root joint, 0).
    #[must_use]
    pub const fn joint(self) -> usize {
        match self {
            Self::RootPosition => 0,
            Self::Rotation(j) => j,
        }
    }
}

/// A free (user-set) tangent of one channel at one key, the same on both sides of the key (an
/// aligned handle of one length). `velocity` is, for a rotation, the angular velocity ω in the
/// key's local frame in radians per frame (the cubic's quaternion tangent is `½ q ⊗ (0, ω)`);
/// for the root position, metres per frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeTangent {
    pub channel: TangentChannel,
    pub velocity: Vec3,
}

/// What the [`Cubic`] fill takes from one key for one channel: the key's mode and the channel's
/// free tangent, which wins over the mode. The default is [`TangentMode::Auto`] with none.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KeyTangent {
    pub mode: TangentMode,
    pub free: Option<Vec3>,
}

/// What a key holds besides its pose. The default is a whole-pose key of kind
/// [`KeyKind::Key`] whose next interval takes the document's method, with [`TangentMode::Auto`]
/// tangents.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KeyMeta {
    /// The joints the key holds, by index (joint 0, the root, also holds the root position);
    /// `None` = every joint (a whole pose). Inside a [`Keyframes`] this is kept sorted, without
    /// repeats, never empty, and `None` whenever every joint is listed.
    pub joints: Option<Vec<usize>>,
    pub kind: KeyKind,
    /// The fill method of the interval from this key to the next one; `None` = the document's
    /// (or the command line's) method. Ignored on the last key.
    pub method_to_next: Option<FillMethod>,
    /// How the cubic fill passes through the key, where no free tangent says otherwise.
    pub tangent: TangentMode,
    /// Free tangents of channels of the key. Inside a [`Keyframes`] this is kept sorted by
    /// channel, one per channel, finite, and only for joints the key holds.
    pub free_tangents: Vec<FreeTangent>,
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

    /// The free tangent of `channel`, if it has one.
    #[must_use]
    pub fn free_tangent(&self, channel: TangentChannel) -> Option<Vec3> {
        self.free_tangents
            .binary_search_by_key(&channel, |t| t.channel)
            .ok()
            .map(|i| self.free_tangents[i].velocity)
    }

    /// What the cubic fill takes from this key for `channel`.
    #[must_use]
    pub fn key_tangent(&self, channel: TangentChannel) -> KeyTangent {
        KeyTangent {
            mode: self.tangent,
            free: self.free_tangent(channel),
        }
    }

    /// Whether the key's tangents are the default: [`TangentMode::Auto`], no free tangent.
    #[must_use]
    pub fn has_default_tangents(&self) -> bool {
        self.tangent == TangentMode::Auto && self.free_tangents.is_empty()
    }
}

/// `meta`'s free tangents sorted by channel, checked: one per channel, finite, for joints in
/// range that the key holds.
fn normalize_tangents(frame: usize, meta: &mut KeyMeta, num_joints: usize) -> Result<(), KeyError> {
    meta.free_tangents.sort_by_key(|t| t.channel);
    if meta
        .free_tangents
        .windows(2)
        .any(|p| p[0].channel == p[1].channel)
    {
        return Err(KeyError::DuplicateTangent { frame });
    }
    for t in &meta.free_tangents {
        check_free_tangent(frame, meta, *t, num_joints)?;
    }
    Ok(())
}

/// Whether `t` may be a free tangent of the key at `frame` with `meta`.
fn check_free_tangent(
    frame: usize,
    meta: &KeyMeta,
    t: FreeTangent,
    num_joints: usize,
) -> Result<(), KeyError> {
    let joint = t.channel.joint();
    if joint >= num_joints {
        return Err(KeyError::JointOutOfRange {
            frame,
            joint,
            joints: num_joints,
        });
    }
    if !is_finite_vec(t.velocity) {
        return Err(KeyError::NonFiniteTangent { frame });
    }
    if !meta.holds(joint) {
        return Err(KeyError::TangentOfUnheldJoint { frame, joint });
    }
    Ok(())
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
            normalize_tangents(frame, &mut meta, num_joints)?;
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
        let i = self.key_index(frame)?;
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
        let meta = &mut self.meta[i];
        meta.joints = normalized_joints(frame, Some(left), self.num_joints)?;
        meta.free_tangents
            .retain(|t| !joints.contains(&t.channel.joint()));
        Ok(false)
    }

    /// Removes the key at `frame` and returns its pose; the last remaining key cannot be removed.
    pub fn remove(&mut self, frame: usize) -> Result<Pose, KeyError> {
        let i = self.key_index(frame)?;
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
        let i = self.key_index(frame)?;
        Ok(std::mem::replace(&mut self.meta[i].kind, kind))
    }

    /// Sets the method of the interval from the key at `frame` to the next key (`None`: the
    /// document's), returning the old one.
    pub fn set_method_to_next(
        &mut self,
        frame: usize,
        method: Option<FillMethod>,
    ) -> Result<Option<FillMethod>, KeyError> {
        let i = self.key_index(frame)?;
        Ok(std::mem::replace(&mut self.meta[i].method_to_next, method))
    }

    /// Sets the tangent mode of the key at `frame` (its free tangents stay, and win over it),
    /// returning the old one.
    pub fn set_tangent_mode(
        &mut self,
        frame: usize,
        mode: TangentMode,
    ) -> Result<TangentMode, KeyError> {
        let i = self.key_index(frame)?;
        Ok(std::mem::replace(&mut self.meta[i].tangent, mode))
    }

    /// Sets a free tangent of the key at `frame` (replacing the one of that channel), returning
    /// the old one. Refused for a non-finite velocity, a joint out of range or one the key does
    /// not hold.
    pub fn set_free_tangent(
        &mut self,
        frame: usize,
        tangent: FreeTangent,
    ) -> Result<Option<Vec3>, KeyError> {
        let i = self.key_index(frame)?;
        let meta = &mut self.meta[i];
        check_free_tangent(frame, meta, tangent, self.num_joints)?;
        match meta
            .free_tangents
            .binary_search_by_key(&tangent.channel, |t| t.channel)
        {
            Ok(at) => Ok(Some(std::mem::replace(
                &mut meta.free_tangents[at].velocity,
                tangent.velocity,
            ))),
            Err(at) => {
                meta.free_tangents.insert(at, tangent);
                Ok(None)
            }
        }
    }

    /// Takes the free tangent of `channel` (`None`: every channel) off the key at `frame`,
    /// returning what was taken.
    pub fn clear_free_tangents(
        &mut self,
        frame: usize,
        channel: Option<TangentChannel>,
    ) -> Result<Vec<FreeTangent>, KeyError> {
        let i = self.key_index(frame)?;
        let meta = &mut self.meta[i];
        let (taken, kept) = std::mem::take(&mut meta.free_tangents)
            .into_iter()
            .partition(|t| channel.is_none_or(|c| c == t.channel));
        meta.free_tangents = kept;
        Ok(taken)
    }

    /// Every key's [`KeyTangent`] for `channel`, in key order: what [`Cubic`] fills that
    /// channel with.
    #[must_use]
    pub fn channel_tangents(&self, channel: TangentChannel) -> Vec<KeyTangent> {
        self.meta.iter().map(|m| m.key_tangent(channel)).collect()
    }

    /// The velocity of the [`Cubic`] fill at the key at `frame` in `channel`, with the keys
    /// completed by `default` as every fill completes them: for a rotation the angular velocity
    /// in the key's local frame (radians per frame), for the root position metres per frame.
    /// `None` where there is no key or the joint is out of range.
    #[must_use]
    pub fn cubic_velocity(
        &self,
        frame: usize,
        channel: TangentChannel,
        default: FillMethod,
    ) -> Option<Vec3> {
        if channel.joint() >= self.num_joints {
            return None;
        }
        let keys = self.whole_poses(default);
        let k = keys.position(frame).ok()?;
        let key_frames = keys.key_frames();
        let specs = keys.channel_tangents(channel);
        Some(match channel {
            TangentChannel::RootPosition => {
                let roots: Vec<Vec3> = keys.iter().map(|(_, p)| p.root_pos).collect();
                cubic_position_velocities(&key_frames, &roots, &specs)[k]
            }
            TangentChannel::Rotation(j) => {
                let rots: Vec<Quat> = keys.iter().map(|(_, p)| p.rot_local[j]).collect();
                cubic_rotation_velocities(&key_frames, &rots, &specs)[k]
            }
        })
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
                                    let specs =
                                        self.own_tangents(&own, TangentChannel::Rotation(j));
                                    cubic_rotation_track_with(&own_frames, &rots, &specs, frames)
                                })[f];
                                let p = if j == 0 {
                                    cubic_root.get_or_insert_with(|| {
                                        let specs =
                                            self.own_tangents(&own, TangentChannel::RootPosition);
                                        cubic_position_track_with(
                                            &own_frames,
                                            &roots,
                                            &specs,
                                            frames,
                                        )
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
        out.keep_auto_tangents_of_unheld_joints(&self.meta);
        for meta in &mut out.meta {
            meta.joints = None;
        }
        out
    }

    /// The [`KeyTangent`]s of the keys at indices `own` for `channel`.
    fn own_tangents(&self, own: &[usize], channel: TangentChannel) -> Vec<KeyTangent> {
        own.iter()
            .map(|&k| self.meta[k].key_tangent(channel))
            .collect()
    }

    /// In completed keys (whole poses, `held` the metas before completion): a key's tangent
    /// mode is for the joints it holds, so every joint a partial key with a mode other than
    /// Auto did not hold gets a free tangent equal to the Auto one there: its curve passes the
    /// key as if that key did not change its tangents.
    fn keep_auto_tangents_of_unheld_joints(&mut self, held: &[KeyMeta]) {
        let needs: Vec<usize> = (0..held.len())
            .filter(|&k| !held[k].is_whole() && held[k].tangent != TangentMode::Auto)
            .collect();
        if needs.is_empty() {
            return;
        }
        let key_frames = self.key_frames();
        for j in 0..self.num_joints {
            if needs.iter().all(|&k| held[k].holds(j)) {
                continue;
            }
            let rots: Vec<Quat> = self.keys.iter().map(|(_, p)| p.rot_local[j]).collect();
            let omegas = cubic_rotation_velocities(&key_frames, &rots, &[]);
            let velocities = (j == 0).then(|| {
                let roots: Vec<Vec3> = self.keys.iter().map(|(_, p)| p.root_pos).collect();
                cubic_position_velocities(&key_frames, &roots, &[])
            });
            for &k in needs.iter().filter(|&&k| !held[k].holds(j)) {
                let meta = &mut self.meta[k];
                meta.free_tangents.push(FreeTangent {
                    channel: TangentChannel::Rotation(j),
                    velocity: omegas[k],
                });
                if let Some(v) = &velocities {
                    meta.free_tangents.push(FreeTangent {
                        channel: TangentChannel::RootPosition,
                        velocity: v[k],
                    });
                }
            }
        }
        for &k in &needs {
            self.meta[k].free_tangents.sort_by_key(|t| t.channel);
        }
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

    /// The index of the key at `frame`, or [`KeyError::NoKeyAt`].
    fn key_index(&self, frame: usize) -> Result<usize, KeyError> {
        self.position(frame)
            .map_err(|_| KeyError::NoKeyAt { frame })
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
///
/// That is each key's [`TangentMode::Auto`] tangent. A key's [`KeyMeta::tangent`] and its
/// [`FreeTangent`]s change it, per channel: a free tangent is the velocity there (ω for a
/// rotation, turned into `½ q ⊗ (0, ω)` as above, so the curve passes the key with exactly that
/// angular velocity), Flat a zero one, Auto clamped zero at an extreme and else Auto shortened so
/// that the segment's Bézier handles stay within the neighbouring keys (no overshoot).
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
        let root_specs = keys.channel_tangents(TangentChannel::RootPosition);
        let root_pos = cubic_position_track_with(&key_frames, &roots, &root_specs, frames);
        let mut rot_local = vec![Quat::IDENTITY; frames * n];
        let mut values = Vec::with_capacity(keys.len());
        for j in 0..n {
            values.clear();
            values.extend(keys.iter().map(|(_, pose)| pose.rot_local[j]));
            let specs = keys.channel_tangents(TangentChannel::Rotation(j));
            for (t, q) in cubic_rotation_track_with(&key_frames, &values, &specs, frames)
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
/// at every frame of `0..frames` (held outside the keyed range), every key [`TangentMode::Auto`].
#[must_use]
pub fn cubic_position_track(key_frames: &[usize], values: &[Vec3], frames: usize) -> Vec<Vec3> {
    cubic_position_track_with(key_frames, values, &[], frames)
}

/// [`cubic_position_track`] with each key's tangent (`specs[k]`; keys past the end of `specs`
/// take the default, Auto).
#[must_use]
pub fn cubic_position_track_with(
    key_frames: &[usize],
    values: &[Vec3],
    specs: &[KeyTangent],
    frames: usize,
) -> Vec<Vec3> {
    let times: Vec<f32> = key_frames.iter().map(|&t| frame_f32(t)).collect();
    let points: Vec<Vec4> = values.iter().map(|p| p.extend(0.0)).collect();
    let slopes = position_slopes(&times, &points, specs);
    track(key_frames, values, frames, |k, t| {
        hermite_segment(&times, &points, &slopes, k, frame_f32(t)).truncate()
    })
}

/// The velocity (per frame) of [`cubic_position_track_with`]'s curve at each key.
#[must_use]
pub fn cubic_position_velocities(
    key_frames: &[usize],
    values: &[Vec3],
    specs: &[KeyTangent],
) -> Vec<Vec3> {
    let times: Vec<f32> = key_frames.iter().map(|&t| frame_f32(t)).collect();
    let points: Vec<Vec4> = values.iter().map(|p| p.extend(0.0)).collect();
    position_slopes(&times, &points, specs)
        .into_iter()
        .map(Vec4::truncate)
        .collect()
}

/// The [`Cubic`] interpolator's curve through unit quaternions at strictly increasing
/// `key_frames`, at every frame of `0..frames` (held outside the keyed range), every key
/// [`TangentMode::Auto`]. Keys come back exactly; each segment has the sign of its starting key.
#[must_use]
pub fn cubic_rotation_track(key_frames: &[usize], values: &[Quat], frames: usize) -> Vec<Quat> {
    cubic_rotation_track_with(key_frames, values, &[], frames)
}

/// [`cubic_rotation_track`] with each key's tangent (`specs[k]`; keys past the end of `specs`
/// take the default, Auto).
#[must_use]
pub fn cubic_rotation_track_with(
    key_frames: &[usize],
    values: &[Quat],
    specs: &[KeyTangent],
    frames: usize,
) -> Vec<Quat> {
    let times: Vec<f32> = key_frames.iter().map(|&t| frame_f32(t)).collect();
    let (aligned, signs) = sign_aligned(values);
    let points: Vec<Vec4> = aligned.iter().map(|&q| Vec4::from(q)).collect();
    let slopes = rotation_tangents(&times, &aligned, specs);
    track(key_frames, values, frames, |k, t| {
        let v = hermite_segment(&times, &points, &slopes, k, frame_f32(t));
        normalize_or_identity(Quat::from_vec4(v)) * signs[k]
    })
}

/// The angular velocity (radians per frame, in each key's local frame) of
/// [`cubic_rotation_track_with`]'s curve at each key.
#[must_use]
pub fn cubic_rotation_velocities(
    key_frames: &[usize],
    values: &[Quat],
    specs: &[KeyTangent],
) -> Vec<Vec3> {
    let times: Vec<f32> = key_frames.iter().map(|&t| frame_f32(t)).collect();
    let (aligned, _) = sign_aligned(values);
    half_angular_velocities(&times, &aligned, specs)
        .into_iter()
        .map(|h| h * 2.0)
        .collect()
}

/// Each quaternion flipped to the hemisphere of the one before, and the sign it took (±1).
fn sign_aligned(values: &[Quat]) -> (Vec<Quat>, Vec<f32>) {
    let mut aligned: Vec<Quat> = Vec::with_capacity(values.len());
    let mut signs = Vec::with_capacity(values.len());
    for &q in values {
        let a = aligned.last().map_or(q, |&prev| align_sign(q, prev));
        signs.push(if a == q { 1.0 } else { -1.0 });
        aligned.push(a);
    }
    (aligned, signs)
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

/// The tangents (per frame) of positions at strictly increasing times, each key's by its
/// [`KeyTangent`] (see [`TangentMode`]); all Auto gives [`tangents`] bit for bit.
fn position_slopes(times: &[f32], values: &[Vec4], specs: &[KeyTangent]) -> Vec<Vec4> {
    let mut slopes = tangents(times, values);
    let last = values.len().saturating_sub(1);
    for (k, slope) in slopes.iter_mut().enumerate() {
        let spec = specs.get(k).copied().unwrap_or_default();
        *slope = match (spec.free, spec.mode) {
            (Some(v), _) => v.extend(0.0),
            (None, TangentMode::Auto) => *slope,
            (None, TangentMode::Flat) => Vec4::ZERO,
            (None, TangentMode::AutoClamped) if k == 0 || k == last => Vec4::ZERO,
            (None, TangentMode::AutoClamped) => {
                let (before, after) = (values[k] - values[k - 1], values[k + 1] - values[k]);
                let (h0, h1) = (times[k] - times[k - 1], times[k + 1] - times[k]);
                let mut m = *slope;
                for i in 0..4 {
                    m[i] = if before[i] * after[i] <= 0.0 {
                        0.0
                    } else {
                        // A Bézier handle within the neighbour's value: no overshoot.
                        let limit = 3.0 * (before[i].abs() / h0).min(after[i].abs() / h1);
                        m[i].clamp(-limit, limit)
                    };
                }
                m
            }
        };
    }
    slopes
}

/// Half the angular velocity (per frame, in the key's own frame) at each sign-aligned unit
/// quaternion, by its [`KeyTangent`]: Auto is the finite difference of the log map (see
/// [`Cubic`]), Auto clamped that, zero at an extreme and shortened to stay within the
/// neighbouring keys' turns, Flat zero, a free tangent half its ω.
fn half_angular_velocities(times: &[f32], aligned: &[Quat], specs: &[KeyTangent]) -> Vec<Vec3> {
    let last = aligned.len().saturating_sub(1);
    (0..aligned.len())
        .map(|k| {
            let spec = specs.get(k).copied().unwrap_or_default();
            if let Some(omega) = spec.free {
                return omega * 0.5;
            }
            let (a, b) = (k.saturating_sub(1), (k + 1).min(last));
            if a == b || spec.mode == TangentMode::Flat {
                return Vec3::ZERO;
            }
            if spec.mode == TangentMode::AutoClamped && (k == 0 || k == last) {
                return Vec3::ZERO;
            }
            // Aligned neighbours have w ≥ 0 relative rotations: the logs take the short way.
            let before = (a < k).then(|| (aligned[a].conjugate() * aligned[k]).to_scaled_axis());
            let after = (k < b).then(|| (aligned[k].conjugate() * aligned[b]).to_scaled_axis());
            let mut turn = Vec3::ZERO;
            if let Some(v) = before {
                turn += v;
            }
            if let Some(v) = after {
                turn += v;
            }
            let half_omega = turn * (0.5 / (times[b] - times[a]));
            match (spec.mode, before, after) {
                (TangentMode::AutoClamped, Some(v0), Some(v1)) => {
                    if v0.dot(v1) <= 0.0 {
                        Vec3::ZERO
                    } else {
                        let (h0, h1) = (times[k] - times[a], times[b] - times[k]);
                        let limit = 1.5 * (v0.length() / h0).min(v1.length() / h1);
                        half_omega.clamp_length_max(limit)
                    }
                }
                _ => half_omega,
            }
        })
        .collect()
}

/// Quaternion derivatives (per frame) at sign-aligned unit quaternions: `½ q_k ⊗ (0, ω_k)`
/// with `ω_k` the angular velocity in the key's own frame from [`half_angular_velocities`].
fn rotation_tangents(times: &[f32], aligned: &[Quat], specs: &[KeyTangent]) -> Vec<Vec4> {
    half_angular_velocities(times, aligned, specs)
        .into_iter()
        .zip(aligned)
        .map(|(half_omega, &q)| {
            // q ⊗ (0, v) = (−q_xyz · v, q_w v + q_xyz × v), written out to keep glam's
            // unit-quaternion product away from a pure (non-unit) quaternion.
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
        let rot_m = rotation_tangents(&times, &rots, &[]);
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

    // Tangents.

    /// The tangent rules of the cubic before tangents existed, kept to prove Auto unchanged.
    fn old_cubic_rotation_track(key_frames: &[usize], values: &[Quat], frames: usize) -> Vec<Quat> {
        let times: Vec<f32> = key_frames.iter().map(|&t| frame_f32(t)).collect();
        let (aligned, signs) = sign_aligned(values);
        let points: Vec<Vec4> = aligned.iter().map(|&q| Vec4::from(q)).collect();
        let last = aligned.len().saturating_sub(1);
        let slopes: Vec<Vec4> = (0..aligned.len())
            .map(|k| {
                let (a, b) = (k.saturating_sub(1), (k + 1).min(last));
                if a == b {
                    return Vec4::ZERO;
                }
                let mut turn = Vec3::ZERO;
                if a < k {
                    turn += (aligned[a].conjugate() * aligned[k]).to_scaled_axis();
                }
                if k < b {
                    turn += (aligned[k].conjugate() * aligned[b]).to_scaled_axis();
                }
                let half_omega = turn * (0.5 / (times[b] - times[a]));
                let q = aligned[k];
                let q_xyz = Vec3::new(q.x, q.y, q.z);
                (q.w * half_omega + q_xyz.cross(half_omega)).extend(-q_xyz.dot(half_omega))
            })
            .collect();
        track(key_frames, values, frames, |k, t| {
            let v = hermite_segment(&times, &points, &slopes, k, frame_f32(t));
            normalize_or_identity(Quat::from_vec4(v)) * signs[k]
        })
    }

    #[test]
    fn auto_tangents_fill_bit_for_bit_as_before() {
        let clip = wavy_clip();
        let keys = Keyframes::from_clip(&clip, &[0, 5, 13, 14, 27, 39]).unwrap();
        assert!(keys.metas().iter().all(KeyMeta::has_default_tangents));
        let filled = Cubic.fill(&test_humanoid(), &keys, 40, FPS).unwrap();
        let key_frames = keys.key_frames();
        let n = keys.num_joints();
        for j in 0..n {
            let values: Vec<Quat> = keys.iter().map(|(_, p)| p.rot_local[j]).collect();
            let old = old_cubic_rotation_track(&key_frames, &values, 40);
            for (t, q) in old.iter().enumerate() {
                assert_eq!(
                    filled.frame_rotations(t)[j].to_array().map(f32::to_bits),
                    q.to_array().map(f32::to_bits),
                    "joint {j} frame {t}"
                );
            }
        }
        let roots: Vec<Vec4> = keys.iter().map(|(_, p)| p.root_pos.extend(0.0)).collect();
        let times: Vec<f32> = key_frames.iter().map(|&t| frame_f32(t)).collect();
        let slopes = tangents(&times, &roots);
        for (k, pair) in key_frames.windows(2).enumerate() {
            for t in pair[0] + 1..pair[1] {
                let old = hermite_segment(&times, &roots, &slopes, k, frame_f32(t)).truncate();
                assert_eq!(filled.root_positions()[t], old, "root at frame {t}");
            }
        }
    }

    /// The cubic's continuous curve of positions at time `t`.
    fn position_at(key_frames: &[usize], values: &[Vec3], specs: &[KeyTangent], t: f32) -> Vec3 {
        let times: Vec<f32> = key_frames.iter().map(|&f| frame_f32(f)).collect();
        let points: Vec<Vec4> = values.iter().map(|p| p.extend(0.0)).collect();
        let slopes = position_slopes(&times, &points, specs);
        let k = times.partition_point(|&s| s <= t).clamp(1, times.len() - 1) - 1;
        hermite_segment(&times, &points, &slopes, k, t).truncate()
    }

    /// The cubic's continuous curve of rotations at time `t`.
    fn rotation_at(key_frames: &[usize], values: &[Quat], specs: &[KeyTangent], t: f32) -> Quat {
        let times: Vec<f32> = key_frames.iter().map(|&f| frame_f32(f)).collect();
        let (aligned, _) = sign_aligned(values);
        let points: Vec<Vec4> = aligned.iter().map(|&q| Vec4::from(q)).collect();
        let slopes = rotation_tangents(&times, &aligned, specs);
        let k = times.partition_point(|&s| s <= t).clamp(1, times.len() - 1) - 1;
        normalize_or_identity(Quat::from_vec4(hermite_segment(
            &times, &points, &slopes, k, t,
        )))
    }

    fn spec(mode: TangentMode) -> KeyTangent {
        KeyTangent { mode, free: None }
    }

    #[test]
    fn a_flat_key_ends_its_segments_with_zero_slope() {
        let frames = [0, 10, 20];
        let roots = [
            Vec3::ZERO,
            Vec3::new(1.0, 2.0, -1.0),
            Vec3::new(3.0, 2.5, 0.0),
        ];
        let specs = [
            spec(TangentMode::Auto),
            spec(TangentMode::Flat),
            spec(TangentMode::Auto),
        ];
        let d = 1e-3;
        for side in [-d, d] {
            let slope = (position_at(&frames, &roots, &specs, 10.0 + side) - roots[1]) / side;
            assert!(slope.length() < 1e-2, "slope {slope} beside the flat key");
            let auto = (position_at(&frames, &roots, &[], 10.0 + side) - roots[1]) / side;
            assert!(auto.length() > 0.05, "Auto has a slope there: {auto}");
        }
        let axis = Vec3::new(0.3, 1.0, -0.2).normalize();
        let rots: Vec<Quat> = [0.0f32, 0.6, 1.4]
            .iter()
            .map(|&a| Quat::from_axis_angle(axis, a))
            .collect();
        for side in [-d, d] {
            let q = rotation_at(&frames, &rots, &specs, 10.0 + side);
            let omega = (rots[1].conjugate() * q).to_scaled_axis() / side;
            assert!(
                omega.length() < 1e-2,
                "angular velocity {omega} beside the flat key"
            );
        }
        // The fill: every frame next to the flat key is nearer it than Auto's.
        let track = cubic_position_track_with(&frames, &roots, &specs, 21);
        let auto = cubic_position_track(&frames, &roots, 21);
        assert_eq!(track[10], roots[1]);
        for t in [9, 11] {
            assert!(track[t].distance(roots[1]) < auto[t].distance(roots[1]));
        }
    }

    #[test]
    fn auto_clamped_does_not_overshoot_an_extreme() {
        let frames = [0, 4, 8, 12];
        let heights = [0.0f32, 0.9, 1.0, 0.0];
        let roots: Vec<Vec3> = heights.iter().map(|&y| Vec3::new(0.0, y, 0.0)).collect();
        let clamped = [spec(TangentMode::AutoClamped); 4];
        let max = |specs: &[KeyTangent]| {
            (0..=1200)
                .map(|i| position_at(&frames, &roots, specs, i as f32 * 0.01).y)
                .fold(f32::NEG_INFINITY, f32::max)
        };
        assert!(max(&[]) > 1.001, "Auto overshoots: {}", max(&[]));
        assert!(
            max(&clamped) <= 1.0 + 1e-6,
            "clamped peaks at {}",
            max(&clamped)
        );
        // Rotations about one axis: the angle never passes the extreme key's.
        let axis = Vec3::new(0.0, 1.0, 0.2).normalize();
        let rots: Vec<Quat> = heights
            .iter()
            .map(|&a| Quat::from_axis_angle(axis, a))
            .collect();
        let peak = |specs: &[KeyTangent]| {
            (0..=1200)
                .map(|i| {
                    rotation_at(&frames, &rots, specs, i as f32 * 0.01)
                        .angle_between(Quat::IDENTITY)
                })
                .fold(f32::NEG_INFINITY, f32::max)
        };
        assert!(peak(&[]) > 1.001, "Auto overshoots: {}", peak(&[]));
        assert!(
            peak(&clamped) <= 1.0 + 1e-4,
            "clamped peaks at {}",
            peak(&clamped)
        );
        // Away from extremes Auto clamped keeps a slope (no needless easing).
        let rising = [Vec3::ZERO, Vec3::Y, Vec3::Y * 2.0, Vec3::Y * 3.0];
        let v = cubic_position_velocities(&frames, &rising, &clamped);
        assert!((v[1].y - 0.25).abs() < 1e-6 && v[0] == Vec3::ZERO && v[3] == Vec3::ZERO);
    }

    #[test]
    fn a_free_tangent_is_the_curves_velocity_at_the_key() {
        let frames = [0, 7, 19];
        let rots = [
            Quat::from_euler(glam::EulerRot::ZYX, 0.1, 0.4, -0.2),
            Quat::from_euler(glam::EulerRot::ZYX, 0.5, -0.1, 0.3),
            Quat::from_euler(glam::EulerRot::ZYX, 0.9, 0.2, 0.6),
        ];
        let omega = Vec3::new(0.02, -0.05, 0.03);
        let specs = [
            KeyTangent::default(),
            KeyTangent {
                mode: TangentMode::Flat,
                free: Some(omega),
            },
            KeyTangent::default(),
        ];
        let d = 1e-2;
        let (before, after) = (
            rotation_at(&frames, &rots, &specs, 7.0 - d),
            rotation_at(&frames, &rots, &specs, 7.0 + d),
        );
        let central = (before.conjugate() * after).to_scaled_axis() / (2.0 * d);
        assert!((central - omega).length() < 1e-3, "{central} vs {omega}");
        for (q, side) in [(before, -d), (after, d)] {
            let one_sided = (rots[1].conjugate() * q).to_scaled_axis() / side;
            assert!(
                (one_sided - omega).length() < 2e-3,
                "{one_sided} vs {omega}"
            );
        }
        let reported = cubic_rotation_velocities(&frames, &rots, &specs)[1];
        assert!((reported - omega).length() < 1e-6);
        // Positions: the velocity itself.
        let roots = [Vec3::ZERO, Vec3::X, Vec3::new(2.0, 1.0, 0.0)];
        let v = Vec3::new(0.0, 0.3, -0.1);
        let specs = [
            KeyTangent::default(),
            KeyTangent {
                mode: TangentMode::Auto,
                free: Some(v),
            },
            KeyTangent::default(),
        ];
        let slope = (position_at(&frames, &roots, &specs, 7.0 + d)
            - position_at(&frames, &roots, &specs, 7.0 - d))
            / (2.0 * d);
        assert!((slope - v).length() < 1e-3, "{slope} vs {v}");
    }

    #[test]
    fn tangents_are_validated_and_follow_their_keys() {
        let clip = wavy_clip();
        let mut keys = Keyframes::from_clip(&clip, &[0, 10, 20, 39]).unwrap();
        let rot = |j| TangentChannel::Rotation(j);
        let t = |channel, velocity| FreeTangent { channel, velocity };
        assert_eq!(
            keys.set_free_tangent(10, t(rot(2), Vec3::new(f32::NAN, 0.0, 0.0))),
            Err(KeyError::NonFiniteTangent { frame: 10 })
        );
        assert_eq!(
            keys.set_free_tangent(10, t(rot(999), Vec3::ZERO)),
            Err(KeyError::JointOutOfRange {
                frame: 10,
                joint: 999,
                joints: keys.num_joints()
            })
        );
        assert_eq!(
            keys.set_free_tangent(11, t(rot(2), Vec3::ZERO)),
            Err(KeyError::NoKeyAt { frame: 11 })
        );
        let before = Cubic.fill(&test_humanoid(), &keys, 40, FPS).unwrap();
        assert_eq!(
            keys.set_free_tangent(10, t(rot(2), Vec3::X * 0.1)),
            Ok(None)
        );
        assert_eq!(
            keys.set_free_tangent(10, t(TangentChannel::RootPosition, Vec3::Y)),
            Ok(None)
        );
        assert_eq!(
            keys.set_free_tangent(10, t(rot(2), Vec3::X * 0.2)),
            Ok(Some(Vec3::X * 0.1))
        );
        assert_eq!(
            keys.set_tangent_mode(20, TangentMode::Flat),
            Ok(TangentMode::Auto)
        );
        let meta = keys.meta(10).unwrap();
        assert_eq!(meta.free_tangents[0].channel, TangentChannel::RootPosition);
        assert_eq!(meta.free_tangent(rot(2)), Some(Vec3::X * 0.2));
        let after = Cubic.fill(&test_humanoid(), &keys, 40, FPS).unwrap();
        assert_ne!(after.frame_rotations(13)[2], before.frame_rotations(13)[2]);
        assert_eq!(after.frame_rotations(10), before.frame_rotations(10));
        let w = keys.cubic_velocity(10, rot(2), FillMethod::Cubic).unwrap();
        assert!((w - Vec3::X * 0.2).length() < 1e-6);
        // Moving a key takes its tangents along; dropping a joint drops its free tangent.
        keys.move_key(10, 12).unwrap();
        assert_eq!(keys.meta(12).unwrap().free_tangents.len(), 2);
        assert_eq!(keys.meta(20).unwrap().tangent, TangentMode::Flat);
        keys.set_frames(50).unwrap();
        assert_eq!(keys.meta(12).unwrap().free_tangents.len(), 2);
        keys.remove_joints(12, &[2]).unwrap();
        assert_eq!(
            keys.meta(12).unwrap().free_tangent(rot(2)),
            None,
            "gone with the joint"
        );
        assert_eq!(
            keys.set_free_tangent(12, t(rot(2), Vec3::ZERO)),
            Err(KeyError::TangentOfUnheldJoint {
                frame: 12,
                joint: 2
            })
        );
        assert_eq!(keys.clear_free_tangents(12, None).unwrap().len(), 1);
        // A set given whole: two tangents for one channel are refused.
        let meta = KeyMeta {
            free_tangents: vec![t(rot(1), Vec3::ZERO), t(rot(1), Vec3::X)],
            ..KeyMeta::default()
        };
        assert_eq!(
            Keyframes::with_meta(40, clip.num_joints(), vec![(3, clip.pose(3), meta)]),
            Err(KeyError::DuplicateTangent { frame: 3 })
        );
    }

    #[test]
    fn a_partial_keys_mode_leaves_the_joints_it_does_not_hold_alone() {
        let clip = wavy_clip();
        let mut keys = Keyframes::from_clip(&clip, &[0, 20, 39]).unwrap();
        keys.insert_joints(10, clip.pose(10), &[2]).unwrap();
        let auto = Cubic.fill(&test_humanoid(), &keys, 40, FPS).unwrap();
        keys.set_tangent_mode(10, TangentMode::Flat).unwrap();
        let flat = Cubic.fill(&test_humanoid(), &keys, 40, FPS).unwrap();
        for t in 0..40 {
            for j in (0..keys.num_joints()).filter(|&j| j != 2) {
                let (a, b) = (auto.frame_rotations(t)[j], flat.frame_rotations(t)[j]);
                // Components, not `angle_between`: its acos is noisy near 0 in f32.
                let d = (Vec4::from(a) - Vec4::from(b)).length();
                assert!(d < 1e-5, "joint {j} frame {t}: {d}");
            }
            assert!(auto.root_positions()[t].distance(flat.root_positions()[t]) < 1e-5);
        }
        assert_ne!(auto.frame_rotations(11)[2], flat.frame_rotations(11)[2]);
    }
}
