//! The trained in-betweener as an [`Interpolator`] (`pcmrl`): keys in, a filled clip out.
//!
//! METHOD §5 inference per window: predict, put the keys back exactly, smooth the non-keys with
//! four passes of `x_t ← (x_{t−1} + x_{t+1})/2` on root positions and global quaternions, and
//! turn the global rotations back into local ones. Clips longer than a window are filled window
//! by window from key to key (each window starts and ends on a key, so the pieces meet
//! exactly); a gap longer than a window gets LERP keys every `window − 1` frames. Joints the
//! model does not predict (fingers, toe tips: METHOD §1's invalid joints) keep the LERP fill.

// Frame × joint layouts read best as index loops over both axes.
#![allow(clippy::needless_range_loop)]

use std::path::Path;

use burn::tensor::Device;
use glam::{Quat, Vec3, Vec4};

use super::familiar::{Familiarity, FloorAtCubic, interval_features};
use super::model::{InbetweenConfig, Inbetweener};
use super::train::{Stage2Meta, WEIGHTS_FILE, check_skeleton, input_tensors, read_meta};
use super::window::{RigMotion, WindowSample, output_width, rotation_from_feature};
use crate::checkpoint::META_FILE;
use crate::checkpoint::{ModelError, load_weights};
use crate::geometry::{quat_from_wxyz, to_vec};
use crate::train::Target;
use inbetween_core::blend::{GapShares, blend_toward_each};
use inbetween_core::interp::{
    Cubic, InterpError, Interpolator, Keyframes, Lerp, check_fill_inputs,
};
use inbetween_core::kinematics::fk_clip;
use inbetween_core::{Clip, Skeleton};
use rayon::prelude::*;

/// A trained in-betweener ready for inference (no autodiff).
pub struct Pcmrl {
    pub meta: Stage2Meta,
    pub target: Target,
    pub model: Inbetweener,
    pub device: Device,
    /// Where it was loaded from (for messages).
    pub dir: std::path::PathBuf,
    name: String,
    /// Average each window's prediction with the mirror image of the prediction for the
    /// mirrored keys (test-time augmentation; skipped on skeletons that are not symmetric).
    pub mirror_average: bool,
    /// Further models of the same target whose predictions are averaged with this one's (an
    /// ensemble; empty: this model alone).
    members: Vec<Pcmrl>,
    /// Fill as before the speed-ups of 2026-12-17: windows, members and mirror images one after
    /// another on the calling thread, the encoder over every frame (off by default: jobs on
    /// every core, the encoder on the key frames only). Benchmarks and tests compare the two.
    pub unoptimised: bool,
    /// How far each in-between is moved toward the cubic baseline, by the length of its
    /// interval (beyond the paper; [`crate::recipe::cubic_share`] by default, zero for the
    /// paper's fill).
    pub cubic_share: GapShares,
    /// A sample of the training intervals ([`super::familiar`]; `None` for a model saved
    /// before they were kept): how unlike them each interval's keys are.
    pub familiarity: Option<Familiarity>,
    /// How far each interval moves toward the cubic fill as its keys grow unlike the training
    /// motion, on top of `cubic_share` (the model folder's, [`super::Stage2Meta::floor_at_cubic`],
    /// by default; `None`: off, the paper's fill where `cubic_share` is zero too).
    pub floor: Option<FloorAtCubic>,
    /// How far each interval moves toward the cubic fill as the model predicts the keys at its
    /// ends, held out, worse than cubic does (its doubt: [`Pcmrl::fill_reported`], beyond the
    /// paper): none up to a doubt of `from`, all of it from `to`, on top of the other two (the
    /// model folder's, [`super::Stage2Meta::doubt_floor`], by default; `None`: off). On, a fill
    /// costs the model one or two more fills ([`Self::held_out`]).
    pub doubt_floor: Option<FloorAtCubic>,
    /// Which keys the doubt holds out (the model folder's, [`super::Stage2Meta::held_out`], by
    /// default).
    pub held_out: HeldOut,
}

impl std::fmt::Debug for Pcmrl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pcmrl")
            .field("dir", &self.dir)
            .field("preset", &self.meta.config.preset)
            .field("target", &self.meta.run.target_fingerprint)
            .finish_non_exhaustive()
    }
}

/// The sub-folder of a stage-II model folder that holds further model folders of the same
/// target, each averaged with it at inference (an ensemble stored as one model).
pub const MEMBERS_DIR: &str = "members";

impl Pcmrl {
    /// Loads a model directory written by `inbetween train stage2`, with the models in its
    /// [`MEMBERS_DIR`] sub-folder (sorted by name) as ensemble members.
    pub fn load(dir: &Path) -> Result<Self, ModelError> {
        Self::load_on(dir, &Device::flex())
    }

    /// [`Self::load`] onto `device` (a GPU: [`crate::Compute::device`]); it fills there.
    pub fn load_on(dir: &Path, device: &Device) -> Result<Self, ModelError> {
        let model = Self::load_one(dir, device)?;
        let members = member_dirs(dir)
            .iter()
            .map(|d| Self::load_one(d, device))
            .collect::<Result<Vec<_>, _>>()?;
        if members.is_empty() {
            Ok(model)
        } else {
            model.with_members(members)
        }
    }

    /// One model folder, without its members.
    fn load_one(dir: &Path, device: &Device) -> Result<Self, ModelError> {
        let meta = read_meta(dir)?;
        let bad = |what: String| ModelError::BadMetadata {
            path: dir.join(META_FILE),
            what,
        };
        let skeleton = meta
            .run
            .target_skeleton
            .skeleton()
            .map_err(|e| bad(e.to_string()))?;
        if skeleton.fingerprint() != meta.run.target_fingerprint {
            return Err(bad(
                "the stored skeleton does not match its fingerprint".into()
            ));
        }
        let target = Target::for_run(skeleton, &meta.run).map_err(bad)?;
        let mut model = Inbetweener::new(&meta.config, target.rig.valid.len(), device);
        load_weights(&mut model, &dir.join(WEIGHTS_FILE))?;
        let familiarity = Familiarity::load(dir, target.rig.valid.len())?;
        let mut out = Self::from_parts(meta, target, model);
        out.dir = dir.to_path_buf();
        out.familiarity = familiarity;
        Ok(out)
    }

    /// From a model in memory (e.g. right after training); it fills on the model's device.
    #[must_use]
    pub fn from_parts(meta: Stage2Meta, target: Target, model: Inbetweener) -> Self {
        let device = crate::device::model_device(&model);
        let floor = meta
            .floor_at_cubic
            .unwrap_or_else(|| Some(crate::recipe::floor_at_cubic_unrecorded()));
        let doubt_floor = meta.doubt_floor;
        let held_out = meta.held_out.unwrap_or(crate::recipe::HELD_OUT);
        Self {
            meta,
            target,
            model,
            device,
            dir: "(in memory)".into(),
            name: inbetween_core::interp::FillMethod::Pcmrl.name().into(),
            mirror_average: false,
            members: Vec::new(),
            unoptimised: false,
            cubic_share: crate::recipe::cubic_share(),
            familiarity: None,
            floor,
            doubt_floor,
            held_out,
        }
    }

    /// An ensemble: every window is predicted by this model, its members and each of `others`
    /// (same target skeleton and window length), and the predictions are averaged.
    pub fn with_members(mut self, others: Vec<Pcmrl>) -> Result<Self, ModelError> {
        for m in &others {
            if m.meta.run.target_fingerprint != self.meta.run.target_fingerprint
                || m.meta.config.window_frames != self.meta.config.window_frames
                || m.model.num_valid() != self.model.num_valid()
            {
                return Err(ModelError::BadMetadata {
                    path: m.dir.clone(),
                    what: format!(
                        "an ensemble needs one target skeleton and window length: {} ({} frames) and {} ({} frames)",
                        self.meta.run.target_fingerprint,
                        self.meta.config.window_frames,
                        m.meta.run.target_fingerprint,
                        m.meta.config.window_frames
                    ),
                });
            }
        }
        self.members.extend(others);
        Ok(self)
    }

    /// The other models averaged with this one (empty: this model alone).
    #[must_use]
    pub fn members(&self) -> &[Pcmrl] {
        &self.members
    }

    /// With or without mirror averaging at inference.
    #[must_use]
    pub fn with_mirror_average(mut self, on: bool) -> Self {
        self.mirror_average = on;
        self
    }

    /// As the editor runs it: without mirror averaging, which changed L2P by under 0.1 % on the
    /// validation split, for a model alone and for an ensemble (docs/EXPERIMENTS.md, "One
    /// model"), and would double the work of a fill.
    #[must_use]
    pub fn for_live_fill(self) -> Self {
        self.with_mirror_average(false)
    }

    /// With another share of the cubic baseline (zero: the paper's fill).
    #[must_use]
    pub fn with_cubic_share(mut self, share: GapShares) -> Self {
        self.cubic_share = share;
        self
    }

    /// The floor at cubic it fills with (`None`: off): the model folder's own, else the
    /// recipe's, unless [`Self::with_floor`] replaced it.
    #[must_use]
    pub fn floor(&self) -> Option<FloorAtCubic> {
        self.floor
    }

    /// With another floor at cubic (`None`: off).
    #[must_use]
    pub fn with_floor(mut self, floor: Option<FloorAtCubic>) -> Self {
        self.floor = floor;
        self
    }

    /// Whether a floor can move an interval of its fill toward cubic: the doubt's, or the
    /// familiarity floor where the model keeps a sample of its training motion.
    #[must_use]
    pub fn has_floor(&self) -> bool {
        self.doubt_floor.is_some() || (self.floor.is_some() && self.familiarity.is_some())
    }

    /// With the doubt holding out other keys.
    #[must_use]
    pub fn with_held_out(mut self, held_out: HeldOut) -> Self {
        self.held_out = held_out;
        self
    }

    /// With another floor by doubt (`None`: off).
    #[must_use]
    pub fn with_doubt_floor(mut self, floor: Option<FloorAtCubic>) -> Self {
        self.doubt_floor = floor;
        self
    }

    /// How unlike the training motion each interval between `keys` is
    /// ([`Familiarity::unlikeness`]: about 1 for training motion), in key order; `None` where the
    /// model keeps no sample of its training intervals.
    pub fn unlikeness(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
    ) -> Result<Option<Vec<f32>>, InterpError> {
        let Some(familiarity) = &self.familiarity else {
            return Ok(None);
        };
        check_fill_inputs(skeleton, keys, frames)?;
        let keys = &*keys.whole_poses(inbetween_core::interp::FillMethod::Pcmrl);
        self.check(skeleton)
            .map_err(|e| self.failed(e.to_string()))?;
        let target = self.target_for(skeleton)?;
        let lerp = Lerp.fill(skeleton, keys, frames, 30.0)?;
        let global = fk_clip(skeleton, &lerp);
        Ok(Some(interval_unlikeness(
            familiarity,
            &target.rig,
            &global,
            keys,
        )))
    }

    /// The model's target, or `skeleton` read as it (same joints, other bone lengths).
    fn target_for(&self, skeleton: &Skeleton) -> Result<std::borrow::Cow<'_, Target>, InterpError> {
        if skeleton.fingerprint() == self.meta.run.target_fingerprint {
            Ok(std::borrow::Cow::Borrowed(&self.target))
        } else {
            Target::for_run(skeleton.clone(), &self.meta.run)
                .map(std::borrow::Cow::Owned)
                .map_err(|e| self.failed(e))
        }
    }

    /// The same model under another name (to compare several in one report).
    #[must_use]
    pub fn named(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    #[must_use]
    pub fn config(&self) -> &InbetweenConfig {
        &self.meta.config
    }

    /// Whether `skeleton` can use this model (same joints and hierarchy; bone lengths may differ).
    pub fn check(&self, skeleton: &Skeleton) -> Result<(), ModelError> {
        check_skeleton(&self.dir, &self.meta, skeleton, false)
    }

    fn failed(&self, reason: impl Into<String>) -> InterpError {
        InterpError::Failed {
            method: self.name.clone(),
            reason: reason.into(),
        }
    }

    /// Root positions and valid-joint global rotations of one window `[start, end]` whose
    /// keys are `keys` (relative frames), from the LERP fill's motion.
    fn fill_window(
        &self,
        target: &Target,
        lerp: &RigMotion,
        keys: &[bool],
        parts: usize,
    ) -> RigMotion {
        let rig = &target.rig;
        let v = rig.valid.len();
        let frames = lerp.frames();
        let foq = self.meta.config.foq;
        let sample = WindowSample::build(
            rig,
            lerp,
            keys,
            foq,
            self.meta.config.canonical_heading,
            self.meta.config.base,
            false,
        );
        let back = sample.heading.inverse();
        let key_frames: Vec<usize> = (0..frames).filter(|&t| keys[t]).collect();
        let input = input_tensors(std::slice::from_ref(&sample), &self.device);
        let residual = self.meta.config.residual;
        let out = if self.unoptimised {
            self.model.forward(input, residual)
        } else {
            self.model
                .forward_parts(&input, residual, &key_frames, parts)
        };
        let out = to_vec(out);
        let w = output_width(v);
        let mut motion = lerp.clone();
        for t in 0..frames {
            if keys[t] {
                continue; // keys exactly as given
            }
            let row = &out[t * w..(t + 1) * w];
            motion.root[t] = back * Vec3::from_slice(&row[..3]) + sample.centre;
            for j in 0..v {
                let q = quat_from_wxyz([
                    row[3 + 4 * j],
                    row[4 + 4 * j],
                    row[5 + 4 * j],
                    row[6 + 4 * j],
                ]);
                motion.rot[t * v + j] =
                    (back * rotation_from_feature(q, sample.g0[j], foq)).normalize();
            }
        }
        smooth(&mut motion, keys, v, self.meta.config.smoothing_passes);
        motion
    }
}

/// The model folders under `dir/members/`, sorted (none when there is no such folder).
pub(crate) fn member_dirs(dir: &Path) -> Vec<std::path::PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir.join(MEMBERS_DIR)) else {
        return Vec::new();
    };
    let mut dirs: Vec<_> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|d| d.join(META_FILE).is_file())
        .collect();
    dirs.sort();
    dirs
}

/// `passes` rounds of `x_t ← (x_{t−1} + x_{t+1})/2` on the non-keys (never the ends), on root
/// positions and on quaternions (sign-aligned, renormalised).
fn smooth(motion: &mut RigMotion, keys: &[bool], v: usize, passes: usize) {
    let frames = motion.frames();
    for _ in 0..passes {
        let before = motion.clone();
        for t in 1..frames.saturating_sub(1) {
            if keys[t] {
                continue;
            }
            motion.root[t] = (before.root[t - 1] + before.root[t + 1]) * 0.5;
            for j in 0..v {
                let a = Vec4::from(before.rot[(t - 1) * v + j]);
                let mut b = Vec4::from(before.rot[(t + 1) * v + j]);
                if a.dot(b) < 0.0 {
                    b = -b;
                }
                let mid = (a + b) * 0.5;
                if mid.length_squared() > 1e-12 {
                    motion.rot[t * v + j] = Quat::from_vec4(mid).normalize();
                }
            }
        }
    }
}

/// The mean of several predictions of one window: root positions, and rotations sign-aligned to
/// the first and renormalised.
fn average(mut motions: Vec<RigMotion>) -> RigMotion {
    let rest = motions.split_off(1);
    let mut a = motions.pop().expect("at least one prediction");
    if rest.is_empty() {
        return a;
    }
    let count = (rest.len() + 1) as f32;
    for (i, x) in a.root.iter_mut().enumerate() {
        *x = (*x + rest.iter().map(|m| m.root[i]).sum::<glam::Vec3>()) / count;
    }
    for (i, x) in a.rot.iter_mut().enumerate() {
        let p = Vec4::from(*x);
        let mut sum = p;
        for m in &rest {
            let q = Vec4::from(m.rot[i]);
            sum += if p.dot(q) < 0.0 { -q } else { q };
        }
        if sum.length_squared() > 1e-12 {
            *x = Quat::from_vec4(sum).normalize();
        }
    }
    a
}

/// Windows `[start, end]` from key to key covering `keys` (sorted, first and last included),
/// each at most `window` frames long.
fn windows(keys: &[usize], window: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i + 1 < keys.len() {
        let start = keys[i];
        let mut j = i + 1;
        while j + 1 < keys.len() && keys[j + 1] < start + window {
            j += 1;
        }
        out.push((start, keys[j]));
        i = j;
    }
    out
}

impl Interpolator for Pcmrl {
    fn name(&self) -> &str {
        &self.name
    }

    fn fill(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<Clip, InterpError> {
        self.fill_reported(skeleton, keys, frames, fps)
            .map(|(clip, _)| clip)
    }
}

/// Which keys the doubt ([`Pcmrl::doubt_floor`]) holds out and predicts from the others
/// ([`crate::recipe::HELD_OUT`] by default). Stored by [`HeldOut::name`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeldOut {
    /// Every key between the first and the last, every other one at a time: two more fills of
    /// the model. An interval is judged at both its ends.
    EveryKey,
    /// Every other key (the 2nd, 4th, …), in one more fill. An interval is judged at the one
    /// end held out (the last interval, when neither of its ends is: as the one before).
    EveryOtherKey,
}

impl HeldOut {
    /// The name `--held-out` takes.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::EveryKey => "every-key",
            Self::EveryOtherKey => "every-other-key",
        }
    }
}

impl std::fmt::Display for HeldOut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for HeldOut {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        [Self::EveryKey, Self::EveryOtherKey]
            .into_iter()
            .find(|h| h.name() == s)
            .ok_or_else(|| format!("{s}: expected every-key or every-other-key"))
    }
}

/// How one interval between two keys of a learned fill was filled (beyond the paper).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntervalReport {
    /// Frames from its first key to its second.
    pub gap: usize,
    /// How unlike the training motion its keys are ([`Familiarity::unlikeness`]; `None` where
    /// the model keeps no sample of its training intervals).
    pub unlikeness: Option<f32>,
    /// The model's error at the keys at its ends, each held out and predicted from the others,
    /// divided by cubic's ([`Pcmrl::doubt_floor`]; `None` where it is off, or where both ends
    /// are the first and last key).
    pub doubt: Option<f32>,
    /// The share of the cubic fill the floors gave it, by familiarity and by doubt together,
    /// without the gap's (0: neither moved it; the model's confidence in it is 1 − this).
    pub floor_share: f32,
    /// The share of the cubic fill in its in-betweens: the gap's, the floor's and the doubt's
    /// together (0: the model's own fill; 1: cubic).
    pub cubic_share: f32,
}

impl Pcmrl {
    /// [`Interpolator::fill`], with a report on each interval between the keys (in order).
    pub fn fill_reported(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<(Clip, Vec<IntervalReport>), InterpError> {
        check_fill_inputs(skeleton, keys, frames)?;
        // Partial keys become whole poses first: the model sees whole poses only.
        let keys = &*keys.whole_poses(inbetween_core::interp::FillMethod::Pcmrl);
        self.check(skeleton)
            .map_err(|e| self.failed(e.to_string()))?;
        let lerp = Lerp.fill(skeleton, keys, frames, fps)?;
        if keys.len() < 2 {
            return Ok((lerp, Vec::new()));
        }
        // The given skeleton's own anatomy (its bone lengths may differ from the trained one's).
        let target = &*self.target_for(skeleton)?;
        let v = target.rig.valid.len();
        if v != self.model.num_valid() {
            return Err(self.failed(format!(
                "the skeleton has {v} usable joints, the model predicts {}",
                self.model.num_valid()
            )));
        }
        let global = fk_clip(skeleton, &lerp);
        let own = || self.own_fill(skeleton, target, keys, &lerp, &global);
        // The held-out fills beside the model's own (one after the other when unoptimised).
        let doubt = || {
            self.doubt_floor
                .map(|_| self.held_out_doubt(skeleton, target, keys, &global, fps))
                .transpose()
        };
        let (out, doubts) = if self.unoptimised {
            (own(), doubt())
        } else {
            rayon::join(own, doubt)
        };
        let out = out?;
        let mut reports = self.interval_reports(&target.rig, &global, keys);
        if let (Some(floor), Some(doubts)) = (self.doubt_floor, doubts?) {
            for (report, doubt) in reports.iter_mut().zip(doubts) {
                if let Some(d) = doubt {
                    report.doubt = Some(d);
                    report.floor_share = together(report.floor_share, floor.share(d));
                    report.cubic_share = together(report.cubic_share, floor.share(d));
                }
            }
        }
        if reports.iter().all(|r| r.cubic_share == 0.0) {
            return Ok((out, reports));
        }
        let cubic = Cubic.fill(skeleton, keys, frames, fps)?;
        let shares: Vec<f32> = reports.iter().map(|r| r.cubic_share).collect();
        Ok((blend_toward_each(&out, &cubic, keys, &shares)?, reports))
    }

    /// The model's own fill between `keys` (whole poses; no share of cubic): `lerp` is their
    /// LERP fill and `global` its FK.
    fn own_fill(
        &self,
        skeleton: &Skeleton,
        target: &Target,
        keys: &Keyframes,
        lerp: &Clip,
        global: &inbetween_core::kinematics::GlobalMotion,
    ) -> Result<Clip, InterpError> {
        let v = target.rig.valid.len();
        let window = self.meta.config.window_frames.max(2);
        let key_frames = window_key_frames(keys, window);
        let partners = self
            .mirror_average
            .then(|| RigMotion::valid_partners(&target.rig, skeleton))
            .flatten();
        let all = RigMotion::of(&target.rig, global);
        let mut filled = all.clone();
        let windows = model_windows(&all, &key_frames, window, v, partners.as_deref());
        self.fill_windows(target, &windows, partners.as_deref(), v, &mut filled);
        let (root_pos, rot_local) = to_local(skeleton, &target.rig, keys, &filled, lerp);
        Ok(Clip::new(skeleton.len(), lerp.fps(), root_pos, rot_local)?)
    }

    /// Each interval's **doubt** (beyond the paper): every key between the first and the last is
    /// held out in turn (every other one at a time) and predicted from the keys left, by the
    /// model and by the cubic fill; an interval's doubt is the model's mean joint distance to the
    /// held-out poses at its two ends divided by cubic's (those of its ends that are not the
    /// first or last key). Above 1 the model predicts the animator's own poses worse than cubic
    /// does here. `None` for an interval with no such end. Costs two more fills of the model.
    fn held_out_doubt(
        &self,
        skeleton: &Skeleton,
        target: &Target,
        keys: &Keyframes,
        truth: &inbetween_core::kinematics::GlobalMotion,
        fps: f32,
    ) -> Result<Vec<Option<f32>>, InterpError> {
        let key_frames = keys.key_frames();
        let (n, joints, frames) = (key_frames.len(), skeleton.len(), truth.frames());
        // The mean joint distance to the truth at frame `t`.
        let error = |motion: &inbetween_core::kinematics::GlobalMotion, t: usize| -> f64 {
            (0..joints)
                .map(|j| f64::from(motion.pos[t * joints + j].distance(truth.pos[t * joints + j])))
                .sum::<f64>()
                / joints.max(1) as f64
        };
        // (key, (model, cubic) error) at each key of one parity held out (none where there is
        // none).
        type Held = Vec<(usize, (f64, f64))>;
        let held_out = |parity: usize| -> Result<Held, InterpError> {
            let kept: Vec<(usize, inbetween_core::Pose)> = (0..n)
                .filter(|&j| j == 0 || j == n - 1 || j % 2 != parity)
                .filter_map(|j| keys.get(key_frames[j]).map(|p| (key_frames[j], p.clone())))
                .collect();
            if kept.len() == n {
                return Ok(Vec::new());
            }
            let fewer =
                Keyframes::new(frames, joints, kept).map_err(|e| self.failed(e.to_string()))?;
            let lerp = Lerp.fill(skeleton, &fewer, frames, fps)?;
            let model = fk_clip(
                skeleton,
                &self.own_fill(skeleton, target, &fewer, &lerp, &fk_clip(skeleton, &lerp))?,
            );
            let cubic = fk_clip(skeleton, &Cubic.fill(skeleton, &fewer, frames, fps)?);
            Ok((1..n - 1)
                .filter(|j| j % 2 == parity)
                .map(|j| {
                    (
                        j,
                        (error(&model, key_frames[j]), error(&cubic, key_frames[j])),
                    )
                })
                .collect())
        };
        let parities: &[usize] = match self.held_out {
            HeldOut::EveryKey => &[0, 1],
            HeldOut::EveryOtherKey => &[1],
        };
        let parities: Vec<_> = if self.unoptimised {
            parities.iter().copied().map(held_out).collect()
        } else {
            parities.par_iter().copied().map(held_out).collect()
        };
        let mut held: Vec<Option<(f64, f64)>> = vec![None; n];
        for parity in parities {
            for (j, errors) in parity? {
                held[j] = Some(errors);
            }
        }
        let mut doubts: Vec<Option<f32>> = (0..n - 1)
            .map(|i| {
                let (model, cubic) = [held[i], held[i + 1]]
                    .into_iter()
                    .flatten()
                    .fold((0.0, 0.0), |(a, b), (m, c)| (a + m, b + c));
                if model == 0.0 && cubic == 0.0 {
                    None
                } else if cubic == 0.0 {
                    Some(f32::INFINITY)
                } else {
                    Some((model / cubic) as f32)
                }
            })
            .collect();
        // Holding out the odd keys, only the last interval can have neither end held out (when
        // its first end is even): it takes the one before's.
        if let (HeldOut::EveryOtherKey, [.., before, last @ None]) =
            (self.held_out, doubts.as_mut_slice())
        {
            *last = *before;
        }
        Ok(doubts)
    }
}

/// One window of a fill: its first frame, which of its frames are keys, and the model inputs
/// (the motion, then its mirror image when mirror averaging).
struct FillWindow {
    start: usize,
    mask: Vec<bool>,
    inputs: Vec<RigMotion>,
}

/// Keys, with LERP keys added where a gap is longer than a window.
fn window_key_frames(keys: &Keyframes, window: usize) -> Vec<usize> {
    let mut key_frames = Vec::new();
    for pair in keys.key_frames().windows(2) {
        let mut k = pair[0];
        while pair[1] - k > window - 1 {
            key_frames.push(k);
            k += window - 1;
        }
        key_frames.push(k);
    }
    key_frames.push(keys.last_frame());
    key_frames
}

/// The windows from key to key over `all`, each with its inputs made sign continuous.
fn model_windows(
    all: &RigMotion,
    key_frames: &[usize],
    window: usize,
    v: usize,
    partners: Option<&[usize]>,
) -> Vec<FillWindow> {
    windows(key_frames, window)
        .into_iter()
        .map(|(start, end)| {
            let mut part = RigMotion {
                root: all.root[start..=end].to_vec(),
                rot: all.rot[start * v..=end * v + v - 1].to_vec(),
            };
            part.make_sign_continuous(v);
            let mask = (start..=end)
                .map(|t| key_frames.binary_search(&t).is_ok())
                .collect();
            let mut inputs = vec![part];
            if let Some(partners) = partners {
                let mut mirror = inputs[0].mirrored(partners);
                mirror.make_sign_continuous(v);
                inputs.push(mirror);
            }
            FillWindow {
                start,
                mask,
                inputs,
            }
        })
        .collect()
}

impl Pcmrl {
    /// Predicts every window with every model (and mirror image), and writes each window's
    /// average over its unkeyed frames into `filled`.
    fn fill_windows(
        &self,
        target: &Target,
        windows: &[FillWindow],
        partners: Option<&[usize]>,
        v: usize,
        filled: &mut RigMotion,
    ) {
        // Every window, model and mirror image is one job; the jobs run on rayon's pool (the
        // one burn's matrix products use) unless `unoptimised`, and come back in order, so the
        // averages are the same either way.
        let models: Vec<&Pcmrl> = std::iter::once(self).chain(&self.members).collect();
        let jobs: Vec<(usize, usize, &Pcmrl)> = windows
            .iter()
            .enumerate()
            .flat_map(|(w, win)| {
                let models = &models;
                (0..win.inputs.len()).flat_map(move |i| models.iter().map(move |&m| (w, i, m)))
            })
            .collect();
        // Fewer jobs than threads (one model, one window: the editor's usual fill): each job
        // also splits its frames over the threads left, on the CPU (a GPU runs a window at once).
        let parts = if self.unoptimised || self.device != crate::device::cpu_device() {
            1
        } else {
            (rayon::current_num_threads() / jobs.len().max(1)).max(1)
        };
        let predict = |&(w, i, m): &(usize, usize, &Pcmrl)| {
            let win = &windows[w];
            let out = m.fill_window(target, &win.inputs[i], &win.mask, parts);
            match (i, partners) {
                (1, Some(partners)) => out.mirrored(partners),
                _ => out,
            }
        };
        let mut predictions: Vec<RigMotion> = if self.unoptimised {
            jobs.iter().map(predict).collect()
        } else {
            jobs.par_iter().map(predict).collect()
        };
        for (w, win) in windows.iter().enumerate().rev() {
            let first = jobs
                .iter()
                .position(|j| j.0 == w)
                .expect("each window has jobs");
            let out = average(predictions.split_off(first));
            for (i, &key) in win.mask.iter().enumerate() {
                if !key {
                    let t = win.start + i;
                    filled.root[t] = out.root[i];
                    filled.rot[t * v..(t + 1) * v].copy_from_slice(&out.rot[i * v..(i + 1) * v]);
                }
            }
        }
    }

    /// Each interval's report before the doubt: its share of the cubic fill is the recipe's by
    /// its length, then the floor's by how unlike the training motion its keys are.
    fn interval_reports(
        &self,
        rig: &crate::geometry::Rig,
        global: &inbetween_core::kinematics::GlobalMotion,
        keys: &Keyframes,
    ) -> Vec<IntervalReport> {
        let unlikeness: Vec<Option<f32>> = match &self.familiarity {
            Some(familiarity) => interval_unlikeness(familiarity, rig, global, keys)
                .into_iter()
                .map(Some)
                .collect(),
            None => vec![None; keys.len() - 1],
        };
        keys.key_frames()
            .windows(2)
            .zip(unlikeness)
            .map(|(pair, unlikeness)| {
                let gap = pair[1] - pair[0];
                let floor = match (unlikeness, self.floor) {
                    (Some(u), Some(floor)) => floor.share(u),
                    _ => 0.0,
                };
                IntervalReport {
                    gap,
                    unlikeness,
                    doubt: None,
                    floor_share: floor,
                    cubic_share: together(self.cubic_share.at(gap), floor),
                }
            })
            .collect()
    }
}

/// Two shares of the cubic fill applied one after the other: `b` of what `a` left to the model.
fn together(a: f32, b: f32) -> f32 {
    1.0 - (1.0 - a) * (1.0 - b)
}

/// [`Familiarity::unlikeness`] of each interval between `keys` (whole poses) on `global`, the
/// motion through them.
fn interval_unlikeness(
    familiarity: &Familiarity,
    rig: &crate::geometry::Rig,
    global: &inbetween_core::kinematics::GlobalMotion,
    keys: &Keyframes,
) -> Vec<f32> {
    keys.key_frames()
        .windows(2)
        .map(|pair| familiarity.unlikeness(&interval_features(rig, global, pair[0], pair[1])))
        .collect()
}

/// The filled root and valid-joint global rotations back to local rotations; the keys (and
/// everything outside them) stay `lerp`'s, i.e. exact. Each in-between's quaternions are made
/// sign-continuous with the frame before, as METHOD §6 makes the ground truth: the same
/// rotations, but L2Q and NPSS compare quaternions.
fn to_local(
    skeleton: &Skeleton,
    rig: &crate::geometry::Rig,
    keys: &Keyframes,
    filled: &RigMotion,
    lerp: &Clip,
) -> (Vec<Vec3>, Vec<Quat>) {
    let (n, v) = (skeleton.len(), rig.valid.len());
    let mut root_pos = lerp.root_positions().to_vec();
    let mut rot_local = lerp.rotations().to_vec();
    let mut g = vec![Quat::IDENTITY; n];
    for t in keys.first_frame()..=keys.last_frame() {
        if keys.contains(t) {
            continue;
        }
        root_pos[t] = filled.root[t];
        // The first frame is a key, so an in-between always has a frame before it.
        let (before, here) = rot_local.split_at_mut(t * n);
        let (previous, local) = (&before[(t - 1) * n..], &mut here[..n]);
        for j in 0..n {
            let parent_g = skeleton.parent(j).map_or(Quat::IDENTITY, |m| g[m]);
            match rig.valid.binary_search(&j) {
                Ok(i) => {
                    g[j] = filled.rot[t * v + i];
                    local[j] =
                        inbetween_core::math::normalize_or_identity(parent_g.inverse() * g[j]);
                }
                Err(_) => g[j] = parent_g * local[j],
            }
            if local[j].dot(previous[j]) < 0.0 {
                local[j] = -local[j];
            }
        }
    }
    (root_pos, rot_local)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stage2::model::BaseCurve;
    use inbetween_core::Pose;
    use inbetween_core::fixtures::test_humanoid;
    use inbetween_core::skeleton::SkeletonRecord;

    fn untrained(config: InbetweenConfig) -> Pcmrl {
        let skeleton = test_humanoid();
        let target = Target::new(skeleton.clone()).expect("target");
        let model = Inbetweener::new(&config, target.rig.valid.len(), &Device::flex());
        let meta = Stage2Meta {
            config,
            target_topology: skeleton.topology_fingerprint(),
            stage1: "none".into(),
            floor_at_cubic: None,
            doubt_floor: None,
            held_out: None,
            run: crate::checkpoint::RunMeta {
                format: super::super::train::META_FORMAT.into(),
                target_fingerprint: skeleton.fingerprint(),
                target_skeleton: SkeletonRecord::of(&skeleton),
                sources: vec![],
                source_clips: 0,
                source_frames: 0,
                step: 0,
                total_steps: 0,
                seed: 0,
                train_secs: 0.0,
                last_loss: None,
                body_map: None,
            },
        };
        // The model's own fill: the tests below check the network, not the recipe's blend.
        Pcmrl::from_parts(meta, target, model)
            .with_cubic_share(GapShares::constant(0.0).expect("zero"))
    }

    #[test]
    fn the_default_recipe_moves_in_betweens_toward_cubic_by_gap() {
        // Gaps of 5 and 30 frames: all and 0.1 of the way from the model's fill to cubic.
        let skeleton = test_humanoid();
        let k = keys(&[0, 5, 35]);
        let plain = untrained(InbetweenConfig::tiny());
        let model = plain.fill(&skeleton, &k, 36, 30.0).expect("model");
        // The same weights, as loading a model folder gives them: the recipe's share.
        let blended = Pcmrl::from_parts(
            plain.meta.clone(),
            plain.target.clone(),
            plain.model.clone(),
        )
        .fill(&skeleton, &k, 36, 30.0)
        .expect("blended");
        let cubic = Cubic.fill(&skeleton, &k, 36, 30.0).expect("cubic");
        let share = crate::recipe::cubic_share();
        for t in 0..36 {
            let s = match t {
                1..=4 => share.at(5),
                6..=34 => share.at(30),
                _ => 0.0,
            };
            let want = model.root_positions()[t].lerp(cubic.root_positions()[t], s);
            let got = blended.root_positions()[t];
            assert!(got.distance(want) < 1e-5, "frame {t}: {got} vs {want}");
        }
        assert!((share.at(5) - 1.0).abs() < 1e-6 && (share.at(30) - 0.1).abs() < 1e-6);
        // The report says the same of each interval.
        let (clip, reports) = Pcmrl::from_parts(
            plain.meta.clone(),
            plain.target.clone(),
            plain.model.clone(),
        )
        .fill_reported(&skeleton, &k, 36, 30.0)
        .expect("reported");
        assert_eq!(clip, blended);
        let gaps: Vec<usize> = reports.iter().map(|r| r.gap).collect();
        assert_eq!(gaps, vec![5, 30]);
        for r in &reports {
            assert!((r.cubic_share - share.at(r.gap)).abs() < 1e-6, "{r:?}");
        }
        assert!(
            reports
                .iter()
                .all(|r| r.unlikeness.is_none() && r.doubt.is_none())
        );
        for &t in &[0, 5, 35] {
            assert_eq!(blended.pose(t).rot_local, k.get(t).expect("key").rot_local);
        }
    }

    #[test]
    fn the_floor_moves_unlike_intervals_to_cubic_and_needs_a_sample() {
        use crate::stage2::familiar::{Familiarity, FloorAtCubic};
        let skeleton = test_humanoid();
        let k = keys(&[0, 5, 35]);
        let mut model = untrained(InbetweenConfig::tiny());
        let own = model.fill(&skeleton, &k, 36, 30.0).expect("own");
        let all_the_way = Some(FloorAtCubic {
            from: 1e-6,
            to: 2e-6,
        });
        // No sample of training motion: the floor has nothing to compare with.
        model = model.with_floor(all_the_way);
        assert_eq!(model.unlikeness(&skeleton, &k, 36).expect("none"), None);
        assert_eq!(model.fill(&skeleton, &k, 36, 30.0).expect("same"), own);
        // A sample of other motion (standing still): every interval is unlike it.
        let still = Keyframes::new(
            40,
            skeleton.len(),
            vec![(0, k.get(0).expect("key").clone())],
        )
        .expect("still");
        let set = super::super::train::TargetMotionSet {
            clips: vec![(
                "still".into(),
                fk_clip(
                    &skeleton,
                    &Lerp.fill(&skeleton, &still, 40, 30.0).expect("still"),
                ),
            )],
        };
        model.familiarity = Some(
            Familiarity::build(&set, &model.target.rig, 16, 1, |f, _| {
                (0..f).map(|t| t % 5 == 0 || t == f - 1).collect()
            })
            .expect("sample"),
        );
        let unlikeness = model
            .unlikeness(&skeleton, &k, 36)
            .expect("fits")
            .expect("sample");
        assert_eq!(unlikeness.len(), 2);
        assert!(unlikeness.iter().all(|&u| u > 1.0), "{unlikeness:?}");
        let floored = model.fill(&skeleton, &k, 36, 30.0).expect("floored");
        let cubic = Cubic.fill(&skeleton, &k, 36, 30.0).expect("cubic");
        for t in 0..36 {
            let (a, b) = (floored.root_positions()[t], cubic.root_positions()[t]);
            assert!(a.distance(b) < 1e-5, "frame {t}: {a} vs cubic {b}");
        }
        // Off: the model's own fill again.
        let off = model
            .with_floor(None)
            .fill(&skeleton, &k, 36, 30.0)
            .expect("off");
        assert_eq!(off, own);
    }

    #[test]
    fn the_doubt_floor_moves_intervals_whose_held_out_keys_the_model_misses_to_cubic() {
        let skeleton = test_humanoid();
        let k = keys(&[0, 5, 35]);
        let cubic = Cubic.fill(&skeleton, &k, 36, 30.0).expect("cubic");
        let off_cubic = |clip: &Clip| {
            (0..36)
                .map(|t| clip.root_positions()[t].distance(cubic.root_positions()[t]))
                .fold(0.0f32, f32::max)
        };
        // One untrained model (random weights), as many times as needed.
        let base = untrained(InbetweenConfig::tiny());
        let model = || {
            Pcmrl::from_parts(base.meta.clone(), base.target.clone(), base.model.clone())
                .with_cubic_share(GapShares::constant(0.0).expect("zero"))
        };
        let own = model().fill(&skeleton, &k, 36, 30.0).expect("own");
        assert!(off_cubic(&own) > 1e-3, "the model departs from cubic");
        // Both intervals end on the middle key, so both get a doubt from its held-out prediction
        // (positive: an untrained model does not hit it exactly; whether above or below cubic's
        // error depends on the random weights), and a floor it reaches moves them to cubic.
        let all_the_way = Some(FloorAtCubic {
            from: 0.0,
            to: 1e-6,
        });
        let (doubted, reports) = model()
            .with_doubt_floor(all_the_way)
            .fill_reported(&skeleton, &k, 36, 30.0)
            .expect("doubted");
        assert_eq!(reports.len(), 2);
        for r in &reports {
            assert!(r.doubt.is_some_and(|d| d > 0.0), "{r:?}");
            assert!((r.cubic_share - 1.0).abs() < 1e-6, "{r:?}");
        }
        assert!(off_cubic(&doubted) < 1e-5, "{}", off_cubic(&doubted));
        // A floor no doubt reaches leaves the fill as it was.
        let never = Some(FloorAtCubic { from: 1e6, to: 2e6 });
        let kept = model()
            .with_doubt_floor(never)
            .fill(&skeleton, &k, 36, 30.0)
            .expect("kept");
        assert_eq!(kept, own);
        // Two keys: nothing to hold out, no doubt, the model's own fill.
        let two = keys(&[0, 35]);
        let alone = model();
        let plain = alone.fill(&skeleton, &two, 36, 30.0).expect("plain");
        let (same, reports) = model()
            .with_doubt_floor(all_the_way)
            .fill_reported(&skeleton, &two, 36, 30.0)
            .expect("two keys");
        assert_eq!(same, plain);
        assert_eq!(reports.len(), 1);
        assert_eq!(reports[0].doubt, None);
        // Every other key held out, in one fill: with four keys only the second is, so the
        // first two intervals are judged at it and the last takes the nearest's doubt; holding
        // out every key judges the middle interval at both its ends.
        let n = skeleton.len();
        let wave = |t: usize| (t as f32 * 0.3).sin();
        let four = Keyframes::new(
            36,
            n,
            [0, 10, 20, 35]
                .into_iter()
                .map(|t| {
                    let rot_local = (0..n)
                        .map(|j| Quat::from_rotation_x(wave(t) * (j % 3) as f32))
                        .collect();
                    let root_pos = Vec3::new(0.0, 0.9, wave(t));
                    (
                        t,
                        Pose {
                            root_pos,
                            rot_local,
                        },
                    )
                })
                .collect(),
        )
        .expect("keys");
        let doubts = |held_out| {
            let (_, reports) = model()
                .with_doubt_floor(never)
                .with_held_out(held_out)
                .fill_reported(&skeleton, &four, 36, 30.0)
                .expect("four keys");
            reports
                .iter()
                .map(|r| r.doubt.expect("a doubt"))
                .collect::<Vec<_>>()
        };
        let one = doubts(HeldOut::EveryOtherKey);
        assert!(
            one.iter().all(|&d| d > 0.0 && (d - one[0]).abs() < 1e-6),
            "{one:?}"
        );
        let both = doubts(HeldOut::EveryKey);
        assert!((both[0] - one[0]).abs() < 1e-6, "{both:?} {one:?}");
        assert!((both[1] - one[1]).abs() > 1e-6, "{both:?} {one:?}");
        assert_eq!("every-other-key".parse(), Ok(HeldOut::EveryOtherKey));
        assert!("some-keys".parse::<HeldOut>().is_err());
    }

    fn keys(frames: &[usize]) -> Keyframes {
        let n = test_humanoid().len();
        let poses = frames
            .iter()
            .map(|&t| {
                let a = t as f32 * 0.05;
                (
                    t,
                    Pose {
                        root_pos: Vec3::new(0.0, 0.9, a),
                        rot_local: (0..n)
                            .map(|j| Quat::from_rotation_x(a * (j % 3) as f32))
                            .collect(),
                    },
                )
            })
            .collect();
        Keyframes::new(frames.last().map_or(1, |l| l + 1), n, poses).expect("keys")
    }

    #[test]
    fn fills_are_sign_continuous_on_a_spinning_clip() {
        // The body spins about the vertical (a quaternion's sign turns every half turn), keys
        // every 15 frames made sign-continuous as the evaluation makes its ground truth, and a
        // prediction whose quaternions flip sign every frame (the same rotations): what comes
        // back has each frame in the hemisphere of the frame before, so L2Q and NPSS compare
        // rotations, not signs; keys stay exactly as given.
        let skeleton = test_humanoid();
        let target = Target::new(skeleton.clone()).expect("target");
        let (n, frames) = (skeleton.len(), 61);
        let spin = |t: usize, j: usize| match j {
            0 => Quat::from_rotation_y(t as f32 * 0.45),
            _ => Quat::from_rotation_x(0.1 * j as f32 + 0.05 * t as f32),
        };
        let rot = (0..frames)
            .flat_map(|t| (0..n).map(move |j| spin(t, j)))
            .collect();
        let mut truth =
            Clip::new(n, 30.0, vec![Vec3::new(0.0, 0.9, 0.0); frames], rot).expect("clip");
        truth.make_sign_continuous();
        let key_frames: Vec<usize> = (0..frames).step_by(15).collect();
        let k = Keyframes::from_clip(&truth, &key_frames).expect("keys");
        let lerp = Lerp.fill(&skeleton, &k, frames, 30.0).expect("lerp");
        let mut flipping = RigMotion::of(&target.rig, &fk_clip(&skeleton, &truth));
        let v = target.rig.valid.len();
        for t in (1..frames).step_by(2) {
            for q in &mut flipping.rot[t * v..(t + 1) * v] {
                *q = -*q;
            }
        }
        let (_, rot) = to_local(&skeleton, &target.rig, &k, &flipping, &lerp);
        for t in 1..frames {
            for j in 0..n {
                let (a, b) = (rot[(t - 1) * n + j], rot[t * n + j]);
                if k.contains(t) {
                    assert_eq!(b, truth.rotations()[t * n + j], "keys exactly as given");
                } else {
                    assert!(a.dot(b) > 0.0, "joint {j} flips at frame {t}");
                    let same = b.angle_between(truth.rotations()[t * n + j]);
                    assert!(same < 1e-3, "joint {j} at {t}: {same} rad from the truth");
                }
            }
        }
    }

    #[test]
    fn mirror_averaging_of_a_mirror_symmetric_motion_changes_nothing_and_twice_is_identity() {
        let skeleton = test_humanoid();
        let target = Target::new(skeleton.clone()).expect("target");
        let partners = RigMotion::valid_partners(&target.rig, &skeleton).expect("symmetric");
        let v = partners.len();
        let m = RigMotion {
            root: vec![Vec3::new(0.3, 0.9, 0.1), Vec3::new(-0.2, 0.8, 0.4)],
            rot: (0..2 * v)
                .map(|i| Quat::from_euler(glam::EulerRot::XYZ, 0.1 * i as f32, 0.3, -0.2))
                .collect(),
        };
        let back = m.mirrored(&partners).mirrored(&partners);
        assert_eq!(back.root, m.root);
        for (a, b) in back.rot.iter().zip(&m.rot) {
            assert!(a.dot(*b).abs() > 1.0 - 1e-6);
        }
        // A motion equal to its own mirror image is left as it is by the average.
        let mut avg = RigMotion {
            root: vec![Vec3::new(0.0, 0.9, 0.2)],
            rot: vec![Quat::IDENTITY; v],
        };
        let same = avg.clone();
        avg = average(vec![avg, same.mirrored(&partners)]);
        assert_eq!(avg.root, same.root);
        assert!(
            avg.rot
                .iter()
                .all(|q| q.dot(Quat::IDENTITY).abs() > 1.0 - 1e-6)
        );
    }

    #[test]
    fn windows_go_key_to_key() {
        assert_eq!(windows(&[0, 5, 10], 128), vec![(0, 10)]);
        assert_eq!(
            windows(&[0, 100, 200, 250], 128),
            vec![(0, 100), (100, 200), (200, 250)]
        );
        assert_eq!(windows(&[0, 127], 128), vec![(0, 127)]);
    }

    #[test]
    fn keys_are_exact_and_any_length_fills() {
        let skeleton = test_humanoid();
        for (residual, mirror_average) in [(false, false), (true, false), (true, true)] {
            let model = untrained(InbetweenConfig {
                residual,
                ..InbetweenConfig::tiny()
            })
            .with_mirror_average(mirror_average);
            // Windows of 16 frames: these keys need several windows and one LERP key.
            let k = keys(&[0, 3, 12, 20, 50, 53]);
            let clip = model.fill(&skeleton, &k, 60, 30.0).expect("fill");
            assert_eq!(clip.frames(), 60);
            for (t, pose) in k.iter() {
                assert_eq!(clip.pose(t), *pose, "key at {t}");
            }
            assert_eq!(clip.pose(59), k.get(53).expect("last").clone());
            assert!(
                clip.rotations()
                    .iter()
                    .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-3)
            );
            assert!(clip.root_positions().iter().all(|p| p.is_finite()));
        }
    }

    #[test]
    fn the_encoder_on_key_frames_only_and_frames_split_over_threads_give_the_whole_window_output() {
        // A faithful model (its untrained output is far from the base) and the blend variant.
        let skeleton = test_humanoid();
        for config in [
            InbetweenConfig::tiny(),
            InbetweenConfig {
                residual: true,
                base: BaseCurve::Blend,
                ..InbetweenConfig::tiny()
            },
        ] {
            let m = untrained(config.clone());
            let frames = config.window_frames;
            let k = keys(&[0, 3, 4, 11, frames - 1]);
            let lerp = Lerp.fill(&skeleton, &k, frames, 30.0).expect("lerp");
            let motion = RigMotion::of(&m.target.rig, &fk_clip(&skeleton, &lerp));
            let mask: Vec<bool> = (0..frames).map(|t| k.contains(t)).collect();
            let sample = WindowSample::build(
                &m.target.rig,
                &motion,
                &mask,
                config.foq,
                config.canonical_heading,
                config.base,
                false,
            );
            let input = || input_tensors(std::slice::from_ref(&sample), &m.device);
            let whole = to_vec(m.model.forward(input(), config.residual));
            assert!(whole.iter().any(|x| x.abs() > 1e-3), "a non-trivial output");
            // The encoder on the keys only, the frames in one part, in 2, and in 3 of unequal
            // length (split over threads): the same.
            for parts in [1, 2, 3] {
                let split = to_vec(m.model.forward_parts(
                    &input(),
                    config.residual,
                    &[0, 3, 4, 11, frames - 1],
                    parts,
                ));
                let apart = whole
                    .iter()
                    .zip(&split)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0_f32, f32::max);
                assert!(
                    apart < 1e-5,
                    "{} in {parts} part(s): {apart}",
                    config.preset
                );
            }
        }
    }

    /// Two fills' rotations and root positions agree to 1e-5.
    fn assert_same_fill(p: &Clip, q: &Clip) {
        for (x, y) in p.rotations().iter().zip(q.rotations()) {
            assert!((*x - *y).length() < 1e-5, "{x} vs {y}");
        }
        for (x, y) in p.root_positions().iter().zip(q.root_positions()) {
            assert!(x.distance(*y) < 1e-5, "{x} vs {y}");
        }
    }

    #[test]
    fn the_fast_fill_equals_the_unoptimised_fill() {
        // Several windows (tiny models have 16 frames), two members and mirror averaging: every
        // job on the pool with the encoder on the keys gives the numbers of one job after another
        // over whole windows.
        let skeleton = test_humanoid();
        let config = InbetweenConfig {
            residual: true,
            ..InbetweenConfig::tiny()
        };
        let a = untrained(config.clone())
            .with_members(vec![untrained(config.clone())])
            .expect("same target")
            .with_mirror_average(true);
        // The same weights, one thread.
        let copy = |m: &Pcmrl| {
            Pcmrl::from_parts(m.meta.clone(), m.target.clone(), m.model.clone())
                .with_cubic_share(m.cubic_share.clone())
        };
        let mut b = copy(&a)
            .with_members(vec![copy(&a.members[0])])
            .expect("same target")
            .with_mirror_average(true);
        b.unoptimised = true;
        assert!(!a.unoptimised, "fast by default");
        let k = keys(&[0, 5, 15, 28, 40]);
        let (p, q) = (
            a.fill(&skeleton, &k, 41, 30.0).expect("fill"),
            b.fill(&skeleton, &k, 41, 30.0).expect("fill"),
        );
        assert_same_fill(&p, &q);
        // One model, one window, no mirror (the editor's usual fill): its frames split over
        // the three threads of the pool, against the unoptimised fill.
        let one = copy(&a);
        let mut slow = copy(&a);
        slow.unoptimised = true;
        let k = keys(&[0, 5, 15]);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .expect("pool");
        let (p, q) = pool.install(|| {
            (
                one.fill(&skeleton, &k, 16, 30.0).expect("fill"),
                slow.fill(&skeleton, &k, 16, 30.0).expect("fill"),
            )
        });
        assert_same_fill(&p, &q);
    }

    #[test]
    fn an_ensemble_averages_its_members_and_keeps_the_keys() {
        let skeleton = test_humanoid();
        let config = InbetweenConfig {
            residual: true,
            ..InbetweenConfig::tiny()
        };
        let a = untrained(config.clone());
        let twin = Pcmrl::from_parts(a.meta.clone(), a.target.clone(), a.model.clone());
        let k = keys(&[0, 5, 15]);
        let alone = a.fill(&skeleton, &k, 16, 30.0).expect("fill");
        let a = a.with_members(vec![twin]).expect("same target");
        // With itself: the same fill.
        let doubled = a.fill(&skeleton, &k, 16, 30.0).expect("fill");
        for (p, q) in alone.rotations().iter().zip(doubled.rotations()) {
            assert!(p.dot(*q).abs() > 1.0 - 1e-5);
        }
        // With another model: keys exact, and a different fill from either member alone.
        let other = untrained(config.clone());
        let other_alone = other.fill(&skeleton, &k, 16, 30.0).expect("fill");
        let pair = untrained(config.clone())
            .with_members(vec![other])
            .expect("same target");
        let mixed = pair.fill(&skeleton, &k, 16, 30.0).expect("fill");
        for (t, pose) in k.iter() {
            assert_eq!(mixed.pose(t), *pose, "key at {t}");
        }
        assert_ne!(mixed.rotations(), other_alone.rotations());
        // Another window length cannot join.
        let longer = untrained(InbetweenConfig {
            window_frames: 24,
            ..config
        });
        assert!(
            untrained(InbetweenConfig::tiny())
                .with_members(vec![longer])
                .is_err()
        );
    }

    /// A model saved from the CPU loads on the GPU (lavapipe where there is no GPU) and fills
    /// there what it fills on the CPU, or the test says why it could not run.
    #[cfg(feature = "wgpu")]
    #[test]
    fn a_model_from_the_cpu_fills_the_same_on_the_gpu_or_says_why_not() {
        let gpu = match crate::Compute::Wgpu.device() {
            Ok(d) => d,
            Err(e) => {
                eprintln!("skipped: {e}");
                return;
            }
        };
        let dir = std::env::temp_dir().join(format!("inbetween-gpu-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let skeleton = test_humanoid();
        let config = InbetweenConfig::tiny();
        let target = Target::new(skeleton.clone()).expect("target");
        super::super::Stage2Trainer::new(config.clone(), target, 1, &Device::flex())
            .save(&dir, &untrained(config).meta)
            .expect("save");
        let k = keys(&[0, 5, 15]);
        let on_cpu = Pcmrl::load(&dir)
            .expect("cpu")
            .fill(&skeleton, &k, 16, 30.0);
        let on_gpu = Pcmrl::load_on(&dir, &gpu)
            .expect("gpu")
            .fill(&skeleton, &k, 16, 30.0);
        let (a, b) = (on_cpu.expect("cpu fill"), on_gpu.expect("gpu fill"));
        for (x, y) in a.rotations().iter().zip(b.rotations()) {
            assert!(x.dot(*y).abs() > 1.0 - 1e-4, "{x:?} vs {y:?}");
        }
        for (x, y) in a.root_positions().iter().zip(b.root_positions()) {
            assert!((*x - *y).length() < 1e-4, "{x:?} vs {y:?}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_model_folder_with_members_loads_as_an_ensemble() {
        let root = std::env::temp_dir().join(format!("inbetween-members-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let skeleton = test_humanoid();
        let config = InbetweenConfig {
            residual: true,
            ..InbetweenConfig::tiny()
        };
        let save = |dir: &Path, config: &InbetweenConfig| {
            let target = Target::new(skeleton.clone()).expect("target");
            let trainer =
                super::super::Stage2Trainer::new(config.clone(), target, 1, &Device::flex());
            trainer
                .save(dir, &untrained(config.clone()).meta)
                .expect("save");
        };
        save(&root, &config);
        let member = root.join(MEMBERS_DIR).join("blend");
        save(&member, &config);
        let ensemble = Pcmrl::load(&root).expect("loads");
        assert_eq!(ensemble.members().len(), 1);
        let by_hand = Pcmrl::load_one(&root, &Device::flex())
            .expect("first")
            .with_members(vec![
                Pcmrl::load_one(&member, &Device::flex()).expect("member"),
            ])
            .expect("same target");
        let k = keys(&[0, 5, 15]);
        let a = ensemble.fill(&skeleton, &k, 16, 30.0).expect("fill");
        let b = by_hand.fill(&skeleton, &k, 16, 30.0).expect("fill");
        assert_eq!(a.rotations(), b.rotations());
        assert_eq!(a.root_positions(), b.root_positions());
        // A member that does not fit is a clear error naming it, not a smaller ensemble.
        save(
            &root.join(MEMBERS_DIR).join("longer"),
            &InbetweenConfig {
                window_frames: 24,
                ..config
            },
        );
        let err = Pcmrl::load(&root).expect_err("refused").to_string();
        assert!(
            err.contains("longer") && err.contains("window length"),
            "{err}"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn an_untrained_delta_model_fills_the_root_like_lerp_in_any_heading() {
        // The Δ variant starts at its base exactly: the root comes back through the window's
        // turn and centre unchanged (two keys: the root is linear, smoothing keeps it).
        let skeleton = test_humanoid();
        let model = untrained(InbetweenConfig {
            residual: true,
            canonical_heading: true,
            ..InbetweenConfig::tiny()
        });
        let mut k = keys(&[0, 12]);
        let n = skeleton.len();
        let mut turned = Pose {
            root_pos: Vec3::new(1.0, 0.9, -2.0),
            rot_local: vec![Quat::IDENTITY; n],
        };
        turned.rot_local[0] = Quat::from_rotation_y(2.2);
        k.insert(0, turned).expect("key");
        let ours = model.fill(&skeleton, &k, 13, 30.0).expect("fill");
        let lerp = Lerp.fill(&skeleton, &k, 13, 30.0).expect("lerp");
        for (a, b) in ours.root_positions().iter().zip(lerp.root_positions()) {
            assert!(a.distance(*b) < 1e-4, "{a} vs {b}");
        }
    }

    #[test]
    fn an_untrained_delta_model_fills_the_root_like_cubic_on_the_cubic_base_and_half_way_on_the_blend()
     {
        // Three keys on a bent root path: LERP would cut the corner, the cubic base does not.
        let skeleton = test_humanoid();
        let model = untrained(InbetweenConfig {
            residual: true,
            canonical_heading: true,
            base: BaseCurve::Cubic,
            smoothing_passes: 0,
            ..InbetweenConfig::tiny()
        });
        let n = skeleton.len();
        let pose = |x: f32, z: f32| Pose {
            root_pos: Vec3::new(x, 0.9, z),
            rot_local: vec![Quat::IDENTITY; n],
        };
        let k = Keyframes::new(
            13,
            n,
            vec![
                (0, pose(0.0, 0.0)),
                (6, pose(1.0, 0.5)),
                (12, pose(1.5, 2.0)),
            ],
        )
        .expect("keys");
        let ours = model.fill(&skeleton, &k, 13, 30.0).expect("fill");
        let cubic = Cubic.fill(&skeleton, &k, 13, 30.0).expect("cubic");
        let lerp = Lerp.fill(&skeleton, &k, 13, 30.0).expect("lerp");
        for t in 0..13 {
            let (a, b) = (ours.root_positions()[t], cubic.root_positions()[t]);
            assert!(a.distance(b) < 1e-4, "frame {t}: {a} vs {b}");
        }
        assert!(ours.root_positions()[3].distance(lerp.root_positions()[3]) > 1e-2);
        // The blend variant starts half way between the two curves.
        let blend = untrained(InbetweenConfig {
            residual: true,
            canonical_heading: true,
            base: BaseCurve::Blend,
            smoothing_passes: 0,
            ..InbetweenConfig::tiny()
        })
        .fill(&skeleton, &k, 13, 30.0)
        .expect("blend");
        for t in 0..13 {
            let half = cubic.root_positions()[t].lerp(lerp.root_positions()[t], 0.5);
            let a = blend.root_positions()[t];
            assert!(a.distance(half) < 1e-4, "frame {t}: {a} vs {half}");
        }
    }

    #[test]
    fn another_skeleton_is_refused() {
        let model = untrained(InbetweenConfig::tiny());
        let other = inbetween_core::Skeleton::new(vec![inbetween_core::Joint {
            name: "Root".into(),
            parent: None,
            offset: Vec3::ZERO,
            end_site: None,
        }])
        .expect("skeleton");
        let k = Keyframes::new(
            4,
            1,
            vec![
                (
                    0,
                    Pose {
                        root_pos: Vec3::ZERO,
                        rot_local: vec![Quat::IDENTITY],
                    },
                ),
                (
                    3,
                    Pose {
                        root_pos: Vec3::X,
                        rot_local: vec![Quat::IDENTITY],
                    },
                ),
            ],
        )
        .expect("keys");
        let err = model.fill(&other, &k, 4, 30.0).expect_err("other skeleton");
        assert!(err.to_string().contains("trained for skeleton"), "{err}");
    }
}
