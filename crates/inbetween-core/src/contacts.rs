//! Contacts: frame ranges in which a foot (or a hand) is planted, found automatically (near the
//! ground and slow) or pinned by hand, and the **contact pass** that makes any fill respect them:
//! over each range the effector's world position is held, the limb is corrected with two-bone IK
//! ([`crate::limb_ik`]), the correction blends in and out over a few frames at the range ends, and
//! the root is lowered where a leg cannot reach.
//!
//! The ground is the plane y = 0 of the core's Y-up metres ([`GROUND_Y`]); the importers put the
//! floor of every data set there (measured in `docs/CONTACTS.md`).
//!
//! A foot is pinned at its ankle (the joint a toe hangs from, the foot itself where there is no
//! toe), so the pinned limb is thigh → shin → ankle; the foot keeps the world orientation the fill
//! gave it. Hands are pinned at the wrist (upper arm → forearm → hand).

use std::sync::Arc;

use glam::Vec3;
use thiserror::Error;

use crate::anatomy::Anatomy;
use crate::body_map::BodyMap;
use crate::interp::{InterpError, Interpolator, Keyframes};
use crate::kinematics::{GlobalMotion, fk_clip};
use crate::limb_ik::{LimbChain, solve_limb_with};
use crate::{Clip, Skeleton};

/// Height of the ground plane, metres (Y up).
pub const GROUND_Y: f32 = 0.0;

/// Frames over which the contact pass blends in and out at each range end by default (chosen on
/// `cmu_mb`: 8 frames cut more foot skate at gaps 15 and 30 than 4, see docs/CONTACTS.md).
pub const DEFAULT_BLEND_FRAMES: usize = 8;

/// The most the pass lowers the root to let a leg reach, as a share of the leg's length: lowering
/// moves the whole body, which costs more position error than a foot that stops short.
pub const MAX_ROOT_DROP_OF_REACH: f32 = 0.005;

/// When a joint counts as in contact: lower than `height_m` above the ground and slower than
/// `speed_m_per_s` (3D speed between neighbouring frames).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactThresholds {
    pub height_m: f32,
    pub speed_m_per_s: f32,
}

impl ContactThresholds {
    /// Accepted heights, metres.
    pub const HEIGHT_RANGE: (f32, f32) = (0.005, 0.5);
    /// Accepted speeds, metres per second.
    pub const SPEED_RANGE: (f32, f32) = (0.01, 5.0);

    /// Whether both values are finite and in range, else which one is not.
    pub fn validate(&self) -> Result<(), ContactError> {
        let check = |what: &'static str, value: f32, (lo, hi): (f32, f32), unit: &'static str| {
            if value.is_finite() && (lo..=hi).contains(&value) {
                Ok(())
            } else {
                Err(ContactError::BadThreshold {
                    what,
                    value,
                    min: lo,
                    max: hi,
                    unit,
                })
            }
        };
        check("height", self.height_m, Self::HEIGHT_RANGE, "m")?;
        check("speed", self.speed_m_per_s, Self::SPEED_RANGE, "m/s")
    }
}

impl Default for ContactThresholds {
    /// Chosen on `cmu_mb` and `bandai` (never on the `cmu_daz` test windows), see
    /// `docs/CONTACTS.md`: ankles of slow feet are 0.06 m (`cmu_mb`, median) and 0.12 m
    /// (`bandai`) above y = 0, and three quarters of low ankles move slower than 0.1 m/s there;
    /// swinging feet move at metres per second.
    fn default() -> Self {
        Self {
            height_m: 0.14,
            speed_m_per_s: 0.3,
        }
    }
}

/// A joint planted over frames `start..=end`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct ContactRange {
    pub joint: usize,
    pub start: usize,
    pub end: usize,
}

impl ContactRange {
    /// Frames in the range.
    #[must_use]
    pub fn len(&self) -> usize {
        self.end + 1 - self.start.min(self.end + 1)
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.end < self.start
    }

    #[must_use]
    pub fn contains(&self, frame: usize) -> bool {
        (self.start..=self.end).contains(&frame)
    }
}

/// Why contacts could not be read or applied.
#[derive(Debug, Error, PartialEq)]
pub enum ContactError {
    #[error(
        "contact {what} threshold {value} {unit} is out of range: expected {min} to {max} {unit}"
    )]
    BadThreshold {
        what: &'static str,
        value: f32,
        min: f32,
        max: f32,
        unit: &'static str,
    },
    #[error(
        "the contacts are for skeleton {file}, but this skeleton is {skeleton}: contacts name joints of one skeleton"
    )]
    WrongSkeleton { file: String, skeleton: String },
    #[error("no joint called `{name}` in this skeleton")]
    UnknownJoint { name: String },
    #[error(
        "`{name}` is not an end effector, so it cannot be pinned (the end effectors are {effectors})"
    )]
    NotAnEndEffector { name: String, effectors: String },
    #[error("no arm or leg ends at `{name}` (it needs two bones above it)")]
    NoLimb { name: String },
    #[error("the pin on `{name}` covers frames {start}..={end}, outside a clip of {frames} frames")]
    BadRange {
        name: String,
        start: usize,
        end: usize,
        frames: usize,
    },
    #[error("the clip has {clip} joints but the skeleton has {skeleton}")]
    JointCountMismatch { clip: usize, skeleton: usize },
    #[error("could not write the corrected clip: {0}")]
    Clip(String),
}

/// The joint a pin on `joint` holds: the ankle for a toe, the joint itself for a foot without a
/// toe, a hand or an ankle; `None` when `joint` is not an end effector.
#[must_use]
pub fn pinned_joint(anatomy: &Anatomy, joint: usize) -> Option<usize> {
    let e = anatomy.end_effectors;
    if joint == e.left_foot || joint == e.left_ankle {
        Some(e.left_ankle)
    } else if joint == e.right_foot || joint == e.right_ankle {
        Some(e.right_ankle)
    } else if joint == e.left_hand || joint == e.right_hand {
        Some(joint)
    } else {
        None
    }
}

/// The joints automatic detection looks at: both ankles.
#[must_use]
pub fn foot_joints(anatomy: &Anatomy) -> [usize; 2] {
    [
        anatomy.end_effectors.left_ankle,
        anatomy.end_effectors.right_ankle,
    ]
}

fn effector_names(skeleton: &Skeleton, anatomy: &Anatomy) -> String {
    let e = anatomy.end_effectors;
    let mut joints = vec![e.left_hand, e.right_hand, e.left_foot, e.right_foot];
    joints.extend([e.left_ankle, e.right_ankle]);
    joints.sort_unstable();
    joints.dedup();
    joints
        .iter()
        .map(|&j| skeleton.joint(j).name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Per frame, whether `joint` is in contact: below the height threshold and slower than the
/// speed threshold, the speed being the slower of the one-sided speeds to the frame before and
/// after (so the frame a foot lands on and the frame it lifts off from count as planted).
fn contact_flags(
    motion: &GlobalMotion,
    fps: f32,
    joint: usize,
    t: &ContactThresholds,
) -> Vec<bool> {
    let frames = motion.frames();
    let p = |f: usize| motion.frame_pos(f)[joint];
    let step = |f: usize| (p(f + 1) - p(f)).length() * fps;
    (0..frames)
        .map(|f| {
            let back = if f > 0 { step(f - 1) } else { f32::INFINITY };
            let ahead = if f + 1 < frames {
                step(f)
            } else {
                f32::INFINITY
            };
            let speed = if frames < 2 { 0.0 } else { back.min(ahead) };
            p(f).y - GROUND_Y < t.height_m && speed < t.speed_m_per_s
        })
        .collect()
}

/// Ranges of consecutive `true` flags, after closing one-frame gaps and dropping one-frame
/// contacts (flicker).
fn ranges_of(joint: usize, flags: &mut [bool]) -> Vec<ContactRange> {
    let n = flags.len();
    for f in 1..n.saturating_sub(1) {
        if !flags[f] && flags[f - 1] && flags[f + 1] {
            flags[f] = true;
        }
    }
    let mut out = Vec::new();
    let mut f = 0;
    while f < n {
        if flags[f] {
            let start = f;
            while f + 1 < n && flags[f + 1] {
                f += 1;
            }
            if f > start {
                out.push(ContactRange {
                    joint,
                    start,
                    end: f,
                });
            }
        }
        f += 1;
    }
    out
}

/// Contact ranges of `joints` in `motion` (global motion of `skeleton` at `fps`): frames where the
/// joint is lower than `thresholds.height_m` above the ground and slower than
/// `thresholds.speed_m_per_s`, one-frame gaps closed and one-frame contacts dropped. Sorted by
/// joint (in the order given), then by frame.
#[must_use]
pub fn detect_contacts(
    skeleton: &Skeleton,
    motion: &GlobalMotion,
    fps: f32,
    joints: &[usize],
    thresholds: &ContactThresholds,
) -> Vec<ContactRange> {
    let fps = if fps.is_finite() && fps > 0.0 {
        fps
    } else {
        30.0
    };
    joints
        .iter()
        .filter(|&&j| j < skeleton.len() && j < motion.num_joints)
        .flat_map(|&j| ranges_of(j, &mut contact_flags(motion, fps, j, thresholds)))
        .collect()
}

/// Around a key, how far (horizontally, metres) the fill may carry a low foot from the keyed
/// position and still count as the same contact, by default.
pub const DEFAULT_KEY_RADIUS_M: f32 = 0.1;

/// [`detect_contacts`] on a fill, helped by its keys: a fill between keys far apart moves a
/// planted foot too fast to look planted, so a key where the foot is low also starts a contact,
/// over the frames around it where the fill keeps the foot low and within `key_radius_m`
/// (horizontally) of the keyed position, and two consecutive keys with the foot low at nearly
/// the same place (within `key_radius_m`) are one contact over the whole interval. Where a
/// contact would hold two consecutive keys that put the foot further apart than that (a step the
/// fill makes slowly), it is split between them: each part keeps the frames near its own key.
#[must_use]
pub fn detect_contacts_keyed(
    skeleton: &Skeleton,
    motion: &GlobalMotion,
    fps: f32,
    joints: &[usize],
    thresholds: &ContactThresholds,
    key_frames: &[usize],
    key_radius_m: f32,
) -> Vec<ContactRange> {
    let fps = if fps.is_finite() && fps > 0.0 {
        fps
    } else {
        30.0
    };
    let frames = motion.frames();
    let keys: Vec<usize> = key_frames.iter().copied().filter(|&k| k < frames).collect();
    let mut out = Vec::new();
    for &j in joints {
        if j >= skeleton.len() || j >= motion.num_joints {
            continue;
        }
        let mut flags = contact_flags(motion, fps, j, thresholds);
        let p = |f: usize| motion.frame_pos(f)[j];
        let low = |f: usize| p(f).y - GROUND_Y < thresholds.height_m;
        let near = |f: usize, k: usize| {
            let d = p(f) - p(k);
            (d.x * d.x + d.z * d.z).sqrt() < key_radius_m
        };
        for &k in &keys {
            if !low(k) {
                continue;
            }
            flags[k] = true;
            let mut f = k;
            while f > 0 && low(f - 1) && near(f - 1, k) {
                f -= 1;
                flags[f] = true;
            }
            let mut f = k;
            while f + 1 < frames && low(f + 1) && near(f + 1, k) {
                f += 1;
                flags[f] = true;
            }
        }
        for w in keys.windows(2) {
            if low(w[0]) && low(w[1]) && near(w[1], w[0]) {
                flags[w[0]..=w[1]].fill(true);
            }
        }
        // Two keys in one contact hold the foot where each was keyed: where they keyed it in
        // different places (a step), the contact ends near the first key and starts again near
        // the second, so the foot steps between them instead of sliding all the way.
        for w in keys.windows(2) {
            let (k0, k1) = (w[0], w[1]);
            if k1 <= k0 + 2 || near(k1, k0) || !flags[k0..=k1].iter().all(|&f| f) {
                continue;
            }
            // Keep the frames next to each key that stay within the radius of it and closer
            // to it than to the other key; clear the rest (at least two frames, so the two
            // contacts do not close up again).
            let closer = |f: usize, k: usize, other: usize| {
                near(f, k) && (p(f) - p(k)).length_squared() < (p(f) - p(other)).length_squared()
            };
            let mut a = k0;
            while a + 1 < k1 && closer(a + 1, k0, k1) {
                a += 1;
            }
            let mut b = k1;
            while b > a + 1 && closer(b - 1, k1, k0) {
                b -= 1;
            }
            if b < a + 3 {
                if a > k0 {
                    a -= 1;
                }
                b = (a + 3).min(k1);
            }
            flags[a + 1..b].fill(false);
        }
        out.extend(ranges_of(j, &mut flags));
    }
    out
}

/// Per frame, whether `joint` is in contact ([`detect_contacts`] as flags), for the evaluation.
#[must_use]
pub fn contact_mask(
    motion: &GlobalMotion,
    fps: f32,
    joint: usize,
    thresholds: &ContactThresholds,
) -> Vec<bool> {
    let mut mask = vec![false; motion.frames()];
    let mut flags = contact_flags(motion, fps, joint, thresholds);
    for r in ranges_of(joint, &mut flags) {
        mask[r.start..=r.end].fill(true);
    }
    mask
}

/// One pin of a contacts file: a joint by name and an inclusive frame range.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PinRecord {
    pub joint: String,
    pub start: usize,
    pub end: usize,
}

/// The contacts file (`--contacts FILE.json`): for one skeleton (its [`Skeleton::fingerprint`]),
/// the thresholds of automatic detection and the pins by joint name.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactsFile {
    /// [`Skeleton::fingerprint`] of the skeleton the pins name joints of.
    pub skeleton: String,
    #[serde(default)]
    pub thresholds: ContactThresholdsRecord,
    /// Frames over which the pass blends in and out at each range end.
    #[serde(default = "default_blend")]
    pub blend_frames: usize,
    pub pins: Vec<PinRecord>,
}

fn default_blend() -> usize {
    DEFAULT_BLEND_FRAMES
}

/// [`ContactThresholds`] as a file stores them (missing fields take the defaults).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ContactThresholdsRecord {
    pub height_m: f32,
    pub speed_m_per_s: f32,
}

impl Default for ContactThresholdsRecord {
    fn default() -> Self {
        let d = ContactThresholds::default();
        Self {
            height_m: d.height_m,
            speed_m_per_s: d.speed_m_per_s,
        }
    }
}

impl ContactsFile {
    /// A file of `ranges` (joint indices of `skeleton`).
    #[must_use]
    pub fn new(
        skeleton: &Skeleton,
        thresholds: ContactThresholds,
        blend_frames: usize,
        ranges: &[ContactRange],
    ) -> Self {
        Self {
            skeleton: skeleton.fingerprint(),
            thresholds: ContactThresholdsRecord {
                height_m: thresholds.height_m,
                speed_m_per_s: thresholds.speed_m_per_s,
            },
            blend_frames,
            pins: ranges
                .iter()
                .filter(|r| r.joint < skeleton.len())
                .map(|r| PinRecord {
                    joint: skeleton.joint(r.joint).name.clone(),
                    start: r.start,
                    end: r.end,
                })
                .collect(),
        }
    }

    /// The checked thresholds.
    pub fn thresholds(&self) -> Result<ContactThresholds, ContactError> {
        let t = ContactThresholds {
            height_m: self.thresholds.height_m,
            speed_m_per_s: self.thresholds.speed_m_per_s,
        };
        t.validate()?;
        Ok(t)
    }

    /// The pins as ranges of `skeleton`'s joints in a clip of `frames` frames: the file must be for
    /// this skeleton, name its joints, pin only end effectors, and fit the clip.
    pub fn ranges(
        &self,
        skeleton: &Skeleton,
        anatomy: &Anatomy,
        frames: usize,
    ) -> Result<Vec<ContactRange>, ContactError> {
        let fingerprint = skeleton.fingerprint();
        if self.skeleton != fingerprint {
            return Err(ContactError::WrongSkeleton {
                file: self.skeleton.clone(),
                skeleton: fingerprint,
            });
        }
        self.thresholds()?;
        self.pins
            .iter()
            .map(|pin| {
                let joint =
                    skeleton
                        .find(&pin.joint)
                        .ok_or_else(|| ContactError::UnknownJoint {
                            name: pin.joint.clone(),
                        })?;
                let range = ContactRange {
                    joint,
                    start: pin.start,
                    end: pin.end,
                };
                check_range(skeleton, anatomy, range, frames)?;
                Ok(range)
            })
            .collect()
    }
}

/// A range that can be applied: an end effector with a limb, frames inside the clip.
fn check_range(
    skeleton: &Skeleton,
    anatomy: &Anatomy,
    r: ContactRange,
    frames: usize,
) -> Result<LimbChain, ContactError> {
    let name = || {
        skeleton
            .joints()
            .get(r.joint)
            .map_or_else(|| format!("#{}", r.joint), |j| j.name.clone())
    };
    if r.joint >= skeleton.len() {
        return Err(ContactError::UnknownJoint { name: name() });
    }
    let pinned = pinned_joint(anatomy, r.joint).ok_or_else(|| ContactError::NotAnEndEffector {
        name: name(),
        effectors: effector_names(skeleton, anatomy),
    })?;
    if r.start > r.end || r.end >= frames {
        return Err(ContactError::BadRange {
            name: name(),
            start: r.start,
            end: r.end,
            frames,
        });
    }
    LimbChain::find(skeleton, pinned).ok_or_else(|| ContactError::NoLimb { name: name() })
}

/// What the contact pass did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactReport {
    /// Ranges applied.
    pub ranges: usize,
    /// Frames whose pose changed.
    pub frames_changed: usize,
    /// Frames in a range where a limb could not reach its held position even after lowering the root.
    pub unreached: usize,
    /// The largest root drop, metres.
    pub max_root_drop_m: f32,
}

/// Frames before (after) a range over which the foot is slowed to a stop (from a start).
const BRAKE_FRAMES: usize = 3;

/// Smooth 0 → 1 with zero first and second derivatives at both ends.
fn smootherstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (x * (6.0 * x - 15.0) + 10.0)
}

/// An ease-out time warp of [0, 1]: starts at speed 1, stops at speed 0.
fn ease_out(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x + x * x - x * x * x
}

/// A cubic time warp of [0, 1] that starts at rest and ends at slope `end_slope` (in (0, 3]):
/// x²(3 − k) + x³(k − 2).
fn ease_in_to(x: f32, end_slope: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * ((3.0 - end_slope) + (end_slope - 2.0) * x)
}

/// Where `joint` is at fractional frame `t` of `motion` (linear between frames, clamped to the
/// clip).
fn path_at(motion: &GlobalMotion, joint: usize, t: f32) -> Vec3 {
    let last = motion.frames().saturating_sub(1);
    let t = t.clamp(0.0, last as f32);
    let (i, s) = (t.floor() as usize, t.fract());
    motion.frame_pos(i)[joint].lerp(motion.frame_pos((i + 1).min(last))[joint], s)
}

/// Per-frame target and weight of one range (weight 1 inside, easing to 0 over `blend` frames
/// outside); writes where its weight beats what is there.
fn range_targets(
    r: &ContactRange,
    joint: usize,
    motion: &GlobalMotion,
    keys: Option<&Keyframes>,
    blend: usize,
    target: &mut [Vec3],
    weight: &mut [f32],
) {
    let frames = motion.frames();
    let pos = |f: usize| motion.frame_pos(f)[joint];
    let keyed: Vec<usize> = (r.start..=r.end)
        .filter(|&f| keys.is_some_and(|k| k.contains(f)))
        .collect();
    // Held positions over the range: through the keyed positions (held before the first and
    // after the last key, linear between keys); without a key, the mean of the fill's positions
    // (the one place that moves the fill least, in the least-squares sense).
    let held = |f: usize| -> Vec3 {
        match (keyed.first(), keyed.last()) {
            (Some(&first), _) if f <= first => pos(first),
            (_, Some(&last)) if f >= last => pos(last),
            (Some(_), Some(_)) => {
                let i = keyed.partition_point(|&k| k <= f);
                let (k0, k1) = (keyed[i - 1], keyed[i]);
                let s = (f - k0) as f32 / (k1 - k0) as f32;
                pos(k0).lerp(pos(k1), s)
            }
            _ => {
                let sum: Vec3 = (r.start..=r.end).map(pos).sum();
                sum / r.len() as f32
            }
        }
    };
    let mut put = |f: usize, w: f32, t: Vec3| {
        if w > weight[f] {
            weight[f] = w;
            target[f] = t;
        }
    };
    for f in r.start..=r.end {
        put(f, 1.0, held(f));
    }
    // Beyond the ends the foot follows the fill's own path, slowed down to arrive at (and leave
    // from) the range end with zero speed, plus the correction the range needs there, faded in.
    // So a fast swing keeps its path (no short cut toward the held position) and nothing pops.
    let fill_at = |t: f32| path_at(motion, joint, t);
    // The slow-down spans the last few frames only, where a foot about to land is slow anyway:
    // over a whole blend it would move a fast swing ahead of its time.
    let span = (blend + 1) as f32;
    let brake = (blend.min(BRAKE_FRAMES) + 1) as f32;
    let (first_fix, last_fix) = (held(r.start) - pos(r.start), held(r.end) - pos(r.end));
    for d in 1..=blend {
        let w = smootherstep(1.0 - d as f32 / span);
        let x = 1.0 - d as f32 / brake;
        if let Some(f) = r.start.checked_sub(d) {
            let warped = if x > 0.0 {
                r.start as f32 - brake + brake * ease_out(x)
            } else {
                f as f32
            };
            put(f, w, fill_at(warped) + first_fix * w);
        }
        if r.end + d < frames {
            let warped = if x > 0.0 {
                r.end as f32 + brake - brake * ease_out(x)
            } else {
                (r.end + d) as f32
            };
            put(r.end + d, w, fill_at(warped) + last_fix * w);
        }
    }
}

/// The longest stretch, in seconds, between two anchors of a limb (the ends of its contacts, and
/// keys outside them) that the contact pass turns into a swing; longer stretches keep the plain
/// blend of [`DEFAULT_BLEND_FRAMES`] at each contact end.
pub const SWING_MAX_SECS: f32 = 1.0;

/// Share of a swing between two contacts over which the foot stays where the first contact held
/// it (and, at the other end, where the second one will): chosen on the validation split
/// (docs/CONTACTS.md, "The swing between contacts").
const SWING_HOLD_BETWEEN_CONTACTS: f32 = 0.2;

/// The same, at the contact end of a swing between a contact and a key where the foot is free.
const SWING_HOLD_TO_KEY: f32 = 0.15;

/// Between two anchors of one limb's `ranges` from `min_frames` (shorter stretches keep the
/// plain blend, which costs less at dense keys) to `max_frames` apart, the foot swings along
/// the fill's own path, retimed: it leaves a contact from rest (after holding for a share of the
/// stretch) and reaches the next contact at rest, or passes a free key at the fill's own speed,
/// and each end's correction is blended across the stretch (smootherstep). So the catch-up
/// between where a contact held the foot and where the fill carried it happens mid-stretch,
/// not in the frames right after a contact ends, where the true foot is often still planted.
fn swing_targets(
    ranges: &[ContactRange],
    joint: usize,
    motion: &GlobalMotion,
    keys: Option<&Keyframes>,
    (min_frames, max_frames): (usize, usize),
    target: &mut [Vec3],
    weight: &mut [f32],
) {
    let frames = motion.frames();
    if max_frames < 2 || frames == 0 {
        return;
    }
    let pos = |f: usize| motion.frame_pos(f)[joint];
    let fill_at = |t: f32| path_at(motion, joint, t);
    // Anchors in time order: (frame, at rest?, correction there). A contact gives its two ends,
    // at rest with its correction; a key outside every contact is passed at the fill's own
    // speed, with no correction.
    let mut anchors: Vec<(usize, bool, Vec3)> = Vec::new();
    for r in ranges {
        anchors.push((r.start, true, target[r.start] - pos(r.start)));
        anchors.push((r.end, true, target[r.end] - pos(r.end)));
    }
    if let Some(k) = keys {
        for f in k.key_frames() {
            if f < frames && !ranges.iter().any(|r| r.contains(f)) {
                anchors.push((f, false, Vec3::ZERO));
            }
        }
    }
    anchors.sort_by_key(|a| a.0);
    for pair in anchors.windows(2) {
        let ((a, rest_a, fix_a), (b, rest_b, fix_b)) = (pair[0], pair[1]);
        let inside = ranges.iter().any(|r| r.start <= a && b <= r.end);
        if b - a < min_frames.max(2) || b - a > max_frames || inside || !(rest_a || rest_b) {
            continue;
        }
        let span = (b - a) as f32;
        for f in a + 1..b {
            let x = (f - a) as f32 / span;
            // `warp`: where along the fill's path (0 at a, 1 at b); `share`: how much of b's
            // correction against a's.
            let (warp, share) = match (rest_a, rest_b) {
                (true, true) => {
                    let c = SWING_HOLD_BETWEEN_CONTACTS;
                    let s = smootherstep((x - c) / (1.0 - 2.0 * c));
                    (s, s)
                }
                // From rest to the fill's own speed at the key.
                (true, false) => {
                    let c = SWING_HOLD_TO_KEY;
                    let x = ((x - c) / (1.0 - c)).clamp(0.0, 1.0);
                    (ease_in_to(x, 1.0 - c), smootherstep(x))
                }
                _ => {
                    let c = SWING_HOLD_TO_KEY;
                    let x = (x / (1.0 - c)).clamp(0.0, 1.0);
                    (1.0 - ease_in_to(1.0 - x, 1.0 - c), smootherstep(x))
                }
            };
            target[f] = fill_at(a as f32 + span * warp) + fix_a.lerp(fix_b, share);
            weight[f] = weight[f].max(SWING_WEIGHT);
        }
    }
}

/// The weight of a swing frame: it replaces any blend there, but is not a held frame (one the
/// report counts when the leg cannot reach).
const SWING_WEIGHT: f32 = 0.999;

/// The contact pass: over each range, hold the effector's world position (the keyed position
/// where keys lie in the range, else the mean of the clip's positions over the range), correct the
/// limb with two-bone IK in its current bend plane, ease the correction in and out over
/// `blend_frames` frames beyond each range end (or, between two ranges or a range and a key at
/// most [`SWING_MAX_SECS`] apart, swing the effector from one to the other along the clip's
/// retimed path), and lower the root where a leg cannot reach. Keyed
/// frames are left exactly as they are (a key in a range is where the effector is held). Works on
/// the output of any interpolator.
pub fn apply_contacts(
    skeleton: &Skeleton,
    anatomy: &Anatomy,
    clip: &mut Clip,
    ranges: &[ContactRange],
    keys: Option<&Keyframes>,
    blend_frames: usize,
) -> Result<ContactReport, ContactError> {
    if clip.num_joints() != skeleton.len() {
        return Err(ContactError::JointCountMismatch {
            clip: clip.num_joints(),
            skeleton: skeleton.len(),
        });
    }
    let frames = clip.frames();
    let limbs = group_ranges(skeleton, anatomy, ranges, frames)?;
    let mut report = ContactReport {
        ranges: ranges.len(),
        ..ContactReport::default()
    };
    if limbs.is_empty() || frames == 0 {
        return Ok(report);
    }
    let motion = fk_clip(skeleton, clip);
    let fps = if clip.fps().is_finite() && clip.fps() > 0.0 {
        clip.fps()
    } else {
        30.0
    };
    let swing_frames = (SWING_MAX_SECS * fps).round() as usize;
    let targets = limb_targets(&limbs, &motion, keys, frames, (blend_frames, swing_frames));
    let drop = root_drop(
        &limbs,
        &targets,
        &motion,
        anatomy,
        keys,
        frames,
        blend_frames,
    );
    pin_limbs(
        skeleton,
        clip,
        &limbs,
        &targets,
        &motion,
        &drop,
        keys,
        &mut report,
    )?;
    Ok(report)
}

/// A limb and the ranges that hold its effector.
type LimbRanges = (LimbChain, Vec<ContactRange>);

/// A limb's effector target and weight per frame.
type LimbTargets = (Vec<Vec3>, Vec<f32>);

/// Checks the ranges and groups them by the joint they hold.
fn group_ranges(
    skeleton: &Skeleton,
    anatomy: &Anatomy,
    ranges: &[ContactRange],
    frames: usize,
) -> Result<Vec<LimbRanges>, ContactError> {
    let mut limbs: Vec<LimbRanges> = Vec::new();
    for &r in ranges {
        let chain = check_range(skeleton, anatomy, r, frames)?;
        match limbs.iter_mut().find(|(c, _)| *c == chain) {
            Some((_, rs)) => rs.push(r),
            None => limbs.push((chain, vec![r])),
        }
    }
    Ok(limbs)
}

/// Targets and weights per limb and frame: held over the ranges, eased or swung between them.
fn limb_targets(
    limbs: &[LimbRanges],
    motion: &GlobalMotion,
    keys: Option<&Keyframes>,
    frames: usize,
    (blend_frames, swing_frames): (usize, usize),
) -> Vec<LimbTargets> {
    let mut targets = Vec::with_capacity(limbs.len());
    for (chain, rs) in limbs {
        let mut target = vec![Vec3::ZERO; frames];
        let mut weight = vec![0.0f32; frames];
        for r in rs {
            range_targets(
                r,
                chain.end,
                motion,
                keys,
                blend_frames,
                &mut target,
                &mut weight,
            );
        }
        swing_targets(
            rs,
            chain.end,
            motion,
            keys,
            (blend_frames, swing_frames),
            &mut target,
            &mut weight,
        );
        targets.push((target, weight));
    }
    targets
}

/// How far the root must come down, per frame, for every pinned leg to reach, smoothed so it does
/// not pop.
fn root_drop(
    limbs: &[LimbRanges],
    targets: &[LimbTargets],
    motion: &GlobalMotion,
    anatomy: &Anatomy,
    keys: Option<&Keyframes>,
    frames: usize,
    blend_frames: usize,
) -> Vec<f32> {
    let is_key = |f: usize| keys.is_some_and(|k| k.contains(f));
    let legs = foot_joints(anatomy);
    let mut drop = vec![0.0f32; frames];
    for ((chain, _), (target, weight)) in limbs.iter().zip(targets) {
        if !legs.contains(&chain.end) {
            continue;
        }
        for f in 0..frames {
            if weight[f] <= 0.0 || is_key(f) {
                continue;
            }
            let p = motion.frame_pos(f);
            let reach = ((p[chain.lower] - p[chain.upper]).length()
                + (p[chain.end] - p[chain.lower]).length())
                * 0.999;
            let to = target[f] - p[chain.upper];
            let horizontal_sq = to.x * to.x + to.z * to.z;
            if to.length() <= reach || horizontal_sq >= reach * reach {
                continue;
            }
            let need = -to.y - (reach * reach - horizontal_sq).sqrt();
            drop[f] = drop[f].max(need.clamp(0.0, MAX_ROOT_DROP_OF_REACH * reach));
        }
    }
    smooth_drop(&drop, blend_frames.max(1))
}

/// Lowers the root by `drop` and solves each limb to its target on every unkeyed frame that
/// needs it, counting changed frames and unreached holds in `report`.
#[allow(clippy::too_many_arguments)]
fn pin_limbs(
    skeleton: &Skeleton,
    clip: &mut Clip,
    limbs: &[LimbRanges],
    targets: &[LimbTargets],
    motion: &GlobalMotion,
    drop: &[f32],
    keys: Option<&Keyframes>,
    report: &mut ContactReport,
) -> Result<(), ContactError> {
    let is_key = |f: usize| keys.is_some_and(|k| k.contains(f));
    let n = skeleton.len();
    let mut pos = vec![Vec3::ZERO; n];
    let mut rot = vec![glam::Quat::IDENTITY; n];
    for f in 0..clip.frames() {
        if is_key(f) {
            continue;
        }
        let active = targets.iter().any(|(_, w)| w[f] > 0.0);
        if !active && drop[f] <= 0.0 {
            continue;
        }
        let mut pose = clip.pose(f);
        pose.root_pos.y -= drop[f];
        report.max_root_drop_m = report.max_root_drop_m.max(drop[f]);
        for ((chain, _), (target, weight)) in limbs.iter().zip(targets) {
            if weight[f] <= 0.0 && drop[f] <= 0.0 {
                continue;
            }
            // Where the root came down, a limb outside its ranges keeps its place too.
            let goal = if weight[f] > 0.0 {
                target[f]
            } else {
                motion.frame_pos(f)[chain.end]
            };
            let out = solve_limb_with(skeleton, &mut pose, *chain, goal, None, &mut pos, &mut rot);
            if !out.reached && weight[f] >= 1.0 {
                report.unreached += 1;
            }
        }
        clip.set_pose(f, &pose)
            .map_err(|e| ContactError::Clip(e.to_string()))?;
        report.frames_changed += 1;
    }
    Ok(())
}

/// A running maximum then a running mean, both over `radius` frames each side: never below the
/// input, and without steps.
fn smooth_drop(drop: &[f32], radius: usize) -> Vec<f32> {
    if drop.iter().all(|&d| d <= 0.0) {
        return drop.to_vec();
    }
    let n = drop.len();
    let window = |f: usize| f.saturating_sub(radius)..(f + radius + 1).min(n);
    let maxed: Vec<f32> = (0..n)
        .map(|f| drop[window(f)].iter().copied().fold(0.0, f32::max))
        .collect();
    (0..n)
        .map(|f| {
            let w = window(f);
            let len = w.len() as f32;
            maxed[w].iter().sum::<f32>() / len
        })
        .collect()
}

/// The thresholds for a fill of keys `key_frames` apart: the speed scaled with the mean key
/// spacing in sixths of a second (5 frames at 30 fps), because a fill between keys further apart
/// moves a planted foot faster; capped at the largest accepted speed.
#[must_use]
pub fn fill_thresholds(
    base: &ContactThresholds,
    key_frames: &[usize],
    fps: f32,
) -> ContactThresholds {
    if key_frames.len() < 2 {
        return *base;
    }
    let secs = key_spacing_secs(key_frames, fps);
    ContactThresholds {
        speed_m_per_s: (base.speed_m_per_s * (secs * 6.0).max(1.0))
            .min(ContactThresholds::SPEED_RANGE.1),
        ..*base
    }
}

/// Mean spacing of sorted key frames, seconds (0 for fewer than two keys).
fn key_spacing_secs(key_frames: &[usize], fps: f32) -> f32 {
    let fps = if fps.is_finite() && fps > 0.0 {
        fps
    } else {
        30.0
    };
    match (key_frames.first(), key_frames.last()) {
        (Some(&a), Some(&b)) if key_frames.len() > 1 => {
            (b - a) as f32 / (key_frames.len() - 1) as f32 / fps
        }
        _ => 0.0,
    }
}

/// Where a [`WithContacts`] fill takes its contacts from.
#[derive(Clone, Debug, PartialEq)]
pub enum ContactSource {
    /// Detected on the inner method's fill, on both feet.
    Auto(ContactThresholds),
    /// Given ranges (joints of the skeleton being filled).
    Pins(Vec<ContactRange>),
}

/// Any interpolator followed by the contact pass: fills with the inner method, finds the contacts
/// (detected on the fill, or given), and runs [`apply_contacts`]. Named `"{inner}+contacts"`.
pub struct WithContacts {
    inner: Arc<dyn Interpolator>,
    name: String,
    source: ContactSource,
    blend_frames: usize,
    key_radius_m: f32,
    /// The body's roles for the skeleton it was made for (others are guessed).
    body_map: Option<BodyMap>,
}

impl WithContacts {
    /// `inner` with automatic contacts (the default thresholds scaled for the key spacing by
    /// [`fill_thresholds`], helped by the keys within [`DEFAULT_KEY_RADIUS_M`]) and
    /// [`DEFAULT_BLEND_FRAMES`].
    #[must_use]
    pub fn new(inner: Arc<dyn Interpolator>) -> Self {
        let name = format!("{}+contacts", inner.name());
        Self {
            inner,
            name,
            source: ContactSource::Auto(ContactThresholds::default()),
            blend_frames: DEFAULT_BLEND_FRAMES,
            key_radius_m: DEFAULT_KEY_RADIUS_M,
            body_map: None,
        }
    }

    /// Reads the feet of the skeleton `map` was made for from `map` instead of the anatomy's
    /// guess (other skeletons are still guessed).
    #[must_use]
    pub fn with_body_map(mut self, map: Option<BodyMap>) -> Self {
        self.body_map = map;
        self
    }

    /// How far around a key automatic detection follows a low foot ([`detect_contacts_keyed`]);
    /// 0 detects on the fill alone.
    #[must_use]
    pub fn with_key_radius(mut self, key_radius_m: f32) -> Self {
        self.key_radius_m = if key_radius_m.is_finite() {
            key_radius_m.max(0.0)
        } else {
            0.0
        };
        self
    }

    /// Contacts from `source`; thresholds are checked here.
    pub fn with_source(mut self, source: ContactSource) -> Result<Self, ContactError> {
        if let ContactSource::Auto(t) = &source {
            t.validate()?;
        }
        self.source = source;
        Ok(self)
    }

    #[must_use]
    pub fn with_blend_frames(mut self, blend_frames: usize) -> Self {
        self.blend_frames = blend_frames;
        self
    }

    /// The contact ranges this wrapper applies to `clip`, a fill of `keys`.
    pub fn ranges(
        &self,
        skeleton: &Skeleton,
        anatomy: &Anatomy,
        clip: &Clip,
        keys: Option<&Keyframes>,
    ) -> Vec<ContactRange> {
        match &self.source {
            ContactSource::Auto(t) => {
                let motion = fk_clip(skeleton, clip);
                let feet = foot_joints(anatomy);
                match keys {
                    Some(k) if self.key_radius_m > 0.0 => {
                        let frames = k.key_frames();
                        let t = fill_thresholds(t, &frames, clip.fps());
                        // How far a planted foot may seem to move around a key: what the fill
                        // moves it at the scaled speed in half a key spacing, at most the radius.
                        let radius = self
                            .key_radius_m
                            .min(t.speed_m_per_s * key_spacing_secs(&frames, clip.fps()) / 2.0);
                        detect_contacts_keyed(
                            skeleton,
                            &motion,
                            clip.fps(),
                            &feet,
                            &t,
                            &frames,
                            radius,
                        )
                    }
                    _ => detect_contacts(skeleton, &motion, clip.fps(), &feet, t),
                }
            }
            ContactSource::Pins(r) => r.clone(),
        }
    }
}

impl Interpolator for WithContacts {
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
        let mut clip = self.inner.fill(skeleton, keys, frames, fps)?;
        let failed = |reason: String| InterpError::Failed {
            method: self.name.clone(),
            reason,
        };
        let anatomy = match &self.body_map {
            Some(map) if map.fingerprint == skeleton.fingerprint() => {
                Anatomy::from_body_map(skeleton, map).map_err(|e| failed(e.to_string()))?
            }
            _ => Anatomy::analyse(skeleton).map_err(|e| failed(e.to_string()))?,
        };
        let ranges = self.ranges(skeleton, &anatomy, &clip, Some(keys));
        apply_contacts(
            skeleton,
            &anatomy,
            &mut clip,
            &ranges,
            Some(keys),
            self.blend_frames,
        )
        .map_err(|e| failed(e.to_string()))?;
        Ok(clip)
    }
}

/// Per frame, the height of the lowest point of either foot: the ankles, the foot effectors
/// (toes where the skeleton has them) and the tips of the foot effectors.
#[must_use]
pub fn lowest_foot_y(motion: &GlobalMotion, anatomy: &Anatomy) -> Vec<f32> {
    let e = anatomy.end_effectors;
    (0..motion.frames())
        .map(|f| {
            let p = motion.frame_pos(f);
            let r = motion.frame_rot(f);
            let mut low = f32::INFINITY;
            for j in [e.left_ankle, e.right_ankle, e.left_foot, e.right_foot] {
                low = low.min(p[j].y);
            }
            for j in [e.left_foot, e.right_foot] {
                let tail = anatomy.tails.get(j).copied().unwrap_or(Vec3::ZERO);
                low = low.min((p[j] + r[j] * tail).y);
            }
            low
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use glam::Quat;

    use super::*;
    use crate::Pose;
    use crate::fixtures::test_humanoid;
    use crate::interp::Cubic;

    const FPS: f32 = 30.0;
    const L_FOOT: usize = 13;
    const R_FOOT: usize = 16;

    fn anatomy(s: &Skeleton) -> Anatomy {
        Anatomy::analyse(s).unwrap()
    }

    /// Knees a little bent, the body 5 cm lower than standing so that feet touch y ≈ 0.06.
    fn stance(root: Vec3) -> Pose {
        let s = test_humanoid();
        let mut rot = s.rest_rot_local().to_vec();
        for (up, leg, foot) in [(11, 12, 13), (14, 15, 16)] {
            rot[up] = Quat::from_rotation_x(-0.3);
            rot[leg] = Quat::from_rotation_x(0.6);
            rot[foot] = Quat::from_rotation_x(-0.3);
        }
        Pose {
            root_pos: root,
            rot_local: rot,
        }
    }

    /// The whole body (feet too) glides forward 1 cm per frame: the feet skate.
    fn gliding_clip(frames: usize) -> Clip {
        let poses: Vec<Pose> = (0..frames)
            .map(|t| stance(Vec3::new(0.0, 0.84, 0.01 * t as f32)))
            .collect();
        Clip::from_poses(&poses, test_humanoid().len(), FPS).unwrap()
    }

    fn foot_track(s: &Skeleton, clip: &Clip, joint: usize) -> Vec<Vec3> {
        let m = fk_clip(s, clip);
        (0..m.frames()).map(|f| m.frame_pos(f)[joint]).collect()
    }

    /// A global motion of one joint following `track`.
    fn motion_of(track: &[Vec3]) -> GlobalMotion {
        GlobalMotion {
            num_joints: 1,
            pos: track.to_vec(),
            rot: vec![Quat::IDENTITY; track.len()],
        }
    }

    #[test]
    fn thresholds_out_of_range_are_refused_by_name() {
        assert_eq!(ContactThresholds::default().validate(), Ok(()));
        for (t, what) in [
            (
                ContactThresholds {
                    height_m: -0.1,
                    speed_m_per_s: 0.3,
                },
                "height",
            ),
            (
                ContactThresholds {
                    height_m: f32::NAN,
                    speed_m_per_s: 0.3,
                },
                "height",
            ),
            (
                ContactThresholds {
                    height_m: 3.0,
                    speed_m_per_s: 0.3,
                },
                "height",
            ),
            (
                ContactThresholds {
                    height_m: 0.1,
                    speed_m_per_s: 0.0,
                },
                "speed",
            ),
            (
                ContactThresholds {
                    height_m: 0.1,
                    speed_m_per_s: f32::INFINITY,
                },
                "speed",
            ),
        ] {
            let err = t.validate().unwrap_err();
            let text = err.to_string();
            assert!(text.contains(what), "{text}");
            assert!(text.contains("expected"), "{text}");
        }
        let wrapped = WithContacts::new(Arc::new(Cubic)).with_source(ContactSource::Auto(
            ContactThresholds {
                height_m: 0.1,
                speed_m_per_s: -1.0,
            },
        ));
        assert!(matches!(
            wrapped,
            Err(ContactError::BadThreshold { what: "speed", .. })
        ));
    }

    #[test]
    fn detection_finds_low_slow_frames_and_drops_flicker() {
        let s = test_humanoid();
        // Swing (high, fast) 0..10, planted 10..=19 (one noisy frame at 14), swing, a one-frame
        // touch at 26, swing.
        let mut track = Vec::new();
        for t in 0..36 {
            let p = match t {
                10..=19 => Vec3::new(0.0, 0.05, 0.5 + if t == 14 { 0.003 } else { 0.0 }),
                26 => Vec3::new(0.0, 0.05, 0.9),
                _ => Vec3::new(0.0, 0.25, 0.05 * t as f32),
            };
            track.push(p);
        }
        let t = ContactThresholds::default();
        let found = detect_contacts(&s, &motion_of(&track), FPS, &[0], &t);
        assert_eq!(
            found,
            vec![ContactRange {
                joint: 0,
                start: 10,
                end: 19
            }]
        );
        // Faster than the threshold: not a contact even when low.
        let sliding: Vec<Vec3> = (0..20)
            .map(|t| Vec3::new(0.0, 0.05, 0.02 * t as f32))
            .collect();
        assert!(detect_contacts(&s, &motion_of(&sliding), FPS, &[0], &t).is_empty());
        // Slow but high: not a contact.
        let high: Vec<Vec3> = (0..20).map(|_| Vec3::new(0.0, 0.5, 0.0)).collect();
        assert!(detect_contacts(&s, &motion_of(&high), FPS, &[0], &t).is_empty());
        let mask = contact_mask(&motion_of(&track), FPS, 0, &t);
        assert_eq!(mask.iter().filter(|&&m| m).count(), 10);
    }

    #[test]
    fn keys_a_step_apart_are_two_contacts_even_where_the_fill_is_slow() {
        let s = test_humanoid();
        // A low foot keyed at z = 0 (frame 0) and z = 0.3 (frame 30), with a fill that slides it
        // there at 1 cm/frame: slow enough for the scaled speed threshold, low all the way.
        let track: Vec<Vec3> = (0..=30)
            .map(|t| Vec3::new(0.0, 0.05, 0.01 * t as f32))
            .collect();
        let t = ContactThresholds {
            height_m: 0.14,
            speed_m_per_s: 1.8,
        };
        let found = detect_contacts_keyed(&s, &motion_of(&track), FPS, &[0], &t, &[0, 30], 0.1);
        assert_eq!(found.len(), 2, "{found:?}");
        let (a, b) = (found[0], found[1]);
        assert!(a.contains(0) && !a.contains(30), "{a:?}");
        assert!(b.contains(30) && !b.contains(0), "{b:?}");
        // Each part stays within the radius of its own key, with frames between them free.
        assert!(a.end <= 10 && b.start >= 20, "{a:?} {b:?}");
        // Keys at nearly the same place stay one contact over the whole interval.
        let standing: Vec<Vec3> = (0..=30)
            .map(|t| Vec3::new(0.0, 0.05, 0.001 * t as f32))
            .collect();
        let one = detect_contacts_keyed(&s, &motion_of(&standing), FPS, &[0], &t, &[0, 30], 0.1);
        assert_eq!(
            one,
            vec![ContactRange {
                joint: 0,
                start: 0,
                end: 30
            }]
        );
    }

    #[test]
    fn pinned_foot_stays_within_a_millimetre_over_its_range() {
        let s = test_humanoid();
        let a = anatomy(&s);
        let mut clip = gliding_clip(40);
        let before = foot_track(&s, &clip, L_FOOT);
        let range = ContactRange {
            joint: L_FOOT,
            start: 12,
            end: 26,
        };
        let report = apply_contacts(&s, &a, &mut clip, &[range], None, 4).unwrap();
        assert_eq!(report.unreached, 0, "{report:?}");
        let after = foot_track(&s, &clip, L_FOOT);
        let held = after[12];
        for (f, p) in after.iter().enumerate().take(27).skip(12) {
            assert!((*p - held).length() < 1e-3, "frame {f}: {p:?} vs {held:?}");
        }
        // Held at the mean of the fill's positions over the range (no key in it).
        let mean: Vec3 = before[12..=26].iter().copied().sum::<Vec3>() / 15.0;
        assert!((held - mean).length() < 1e-3);
        // Far from the range nothing moved; the other foot still glides.
        for f in (0..7).chain(32..40) {
            assert!((after[f] - before[f]).length() < 1e-6, "frame {f}");
        }
        let right = foot_track(&s, &clip, R_FOOT);
        assert!((right[26] - right[12]).length() > 0.1);
    }

    #[test]
    fn a_key_in_the_range_is_where_the_foot_is_held_and_keys_stay_exact() {
        let s = test_humanoid();
        let a = anatomy(&s);
        let full = gliding_clip(41);
        let keys = Keyframes::from_clip(&full, &[0, 20, 40]).unwrap();
        let mut clip = Cubic.fill(&s, &keys, 41, FPS).unwrap();
        let keyed = foot_track(&s, &clip, L_FOOT)[20];
        let range = ContactRange {
            joint: L_FOOT,
            start: 14,
            end: 27,
        };
        apply_contacts(&s, &a, &mut clip, &[range], Some(&keys), 4).unwrap();
        let after = foot_track(&s, &clip, L_FOOT);
        for (f, p) in after.iter().enumerate().take(28).skip(14) {
            assert!((*p - keyed).length() < 1e-3, "frame {f}");
        }
        for (f, pose) in keys.iter() {
            assert_eq!(&clip.pose(f), pose, "key {f} changed");
        }
    }

    #[test]
    fn the_foot_does_not_pop_at_the_range_ends() {
        let s = test_humanoid();
        let a = anatomy(&s);
        let mut clip = gliding_clip(60);
        let blend = 4;
        let range = ContactRange {
            joint: L_FOOT,
            start: 20,
            end: 35,
        };
        apply_contacts(&s, &a, &mut clip, &[range], None, blend).unwrap();
        let p = foot_track(&s, &clip, L_FOOT);
        let speed: Vec<f32> = p.windows(2).map(|w| (w[1] - w[0]).length()).collect();
        let change = |t: usize| (speed[t] - speed[t - 1]).abs();
        // At each end, the speed changes at the boundary frame no more than it does between the
        // neighbouring frames of the transition.
        for boundary in [range.start, range.end] {
            let neighbours = (boundary - blend - 1..=boundary + blend + 1)
                .filter(|&t| t != boundary)
                .map(change)
                .fold(0.0, f32::max);
            assert!(
                change(boundary) <= neighbours + 1e-6,
                "at {boundary}: {} vs {neighbours}; speeds {speed:?}",
                change(boundary)
            );
        }
        // And no frame jumps: the largest step is well below the 7.5 cm the foot is pulled back.
        let step = speed.iter().copied().fold(0.0, f32::max);
        assert!(step < 0.05, "largest step {step} m; speeds {speed:?}");
    }

    #[test]
    fn between_two_contacts_the_foot_swings_from_rest_to_rest() {
        let s = test_humanoid();
        let a = anatomy(&s);
        // The fill glides 1 cm/frame; two contacts 17 frames apart (under a second at 30 fps).
        let mut clip = gliding_clip(50);
        let ranges = [
            ContactRange {
                joint: L_FOOT,
                start: 5,
                end: 12,
            },
            ContactRange {
                joint: L_FOOT,
                start: 30,
                end: 38,
            },
        ];
        apply_contacts(&s, &a, &mut clip, &ranges, None, 4).unwrap();
        let p = foot_track(&s, &clip, L_FOOT);
        let (held_a, held_b) = (p[12], p[30]);
        assert!((held_b - held_a).length() > 0.2, "{held_a:?} {held_b:?}");
        // It stays where the first contact held it for a share of the stretch, and arrives where
        // the second holds it a share before it.
        for (f, q) in p.iter().enumerate().take(16).skip(13) {
            assert!((*q - held_a).length() < 1e-3, "frame {f}: {q:?}");
        }
        for (f, q) in p.iter().enumerate().take(30).skip(27) {
            assert!((*q - held_b).length() < 1e-3, "frame {f}: {q:?}");
        }
        // In between it only moves forward, without a jump.
        for f in 12..30 {
            assert!(
                p[f + 1].z >= p[f].z - 1e-4,
                "frame {f}: {} → {}",
                p[f].z,
                p[f + 1].z
            );
            assert!((p[f + 1] - p[f]).length() < 0.05, "frame {f}");
        }
    }

    #[test]
    fn a_free_key_between_contacts_is_passed_at_the_fills_speed() {
        let s = test_humanoid();
        let a = anatomy(&s);
        let full = gliding_clip(41);
        let keys = Keyframes::from_clip(&full, &[0, 20, 40]).unwrap();
        let mut clip = Cubic.fill(&s, &keys, 41, FPS).unwrap();
        let fill = foot_track(&s, &clip, L_FOOT);
        let ranges = [
            ContactRange {
                joint: L_FOOT,
                start: 3,
                end: 10,
            },
            ContactRange {
                joint: L_FOOT,
                start: 30,
                end: 37,
            },
        ];
        apply_contacts(&s, &a, &mut clip, &ranges, Some(&keys), 4).unwrap();
        for (f, pose) in keys.iter() {
            assert_eq!(&clip.pose(f), pose, "key {f} changed");
        }
        let p = foot_track(&s, &clip, L_FOOT);
        // Through the key the foot keeps the fill's own speed (no stop, no jump).
        for f in [19, 20] {
            let (ours, theirs) = ((p[f + 1] - p[f]).length(), (fill[f + 1] - fill[f]).length());
            assert!(
                (ours - theirs).abs() < 3e-3,
                "frame {f}: {ours} vs the fill's {theirs}"
            );
        }
        // It leaves the first contact from rest.
        assert!((p[11] - p[10]).length() < 1e-3);
    }

    #[test]
    fn the_root_comes_down_where_a_straight_leg_cannot_reach() {
        let s = test_humanoid();
        let a = anatomy(&s);
        // Straight legs (the rest pose), the body rising 0.3 mm per frame: a held foot is out of
        // reach at the high frames (up to 1.8 mm) unless the root comes down.
        let poses: Vec<Pose> = (0..30)
            .map(|t| Pose {
                root_pos: Vec3::new(0.0, 0.9 + 0.0003 * t as f32, 0.0),
                rot_local: s.rest_rot_local().to_vec(),
            })
            .collect();
        let mut clip = Clip::from_poses(&poses, s.len(), FPS).unwrap();
        let range = ContactRange {
            joint: L_FOOT,
            start: 8,
            end: 20,
        };
        let report = apply_contacts(&s, &a, &mut clip, &[range], None, 4).unwrap();
        assert!(report.max_root_drop_m > 0.0012, "{report:?}");
        assert!(report.max_root_drop_m <= MAX_ROOT_DROP_OF_REACH * 0.82 + 1e-6);
        assert_eq!(report.unreached, 0, "{report:?}");
        let after = foot_track(&s, &clip, L_FOOT);
        for (f, p) in after.iter().enumerate().take(21).skip(8) {
            assert!((*p - after[8]).length() < 1e-3, "frame {f}: {p:?}");
        }
        assert!(clip.root_positions()[20].y < poses[20].root_pos.y - 0.0012);
    }

    #[test]
    fn contacts_file_round_trips_and_refuses_bad_pins() {
        let s = test_humanoid();
        let a = anatomy(&s);
        let ranges = [
            ContactRange {
                joint: L_FOOT,
                start: 3,
                end: 9,
            },
            ContactRange {
                joint: 7,
                start: 0,
                end: 4,
            },
        ];
        let file = ContactsFile::new(&s, ContactThresholds::default(), 4, &ranges);
        let text = serde_json::to_string_pretty(&file).unwrap();
        assert!(text.contains("\"LeftFoot\""), "{text}");
        let back: ContactsFile = serde_json::from_str(&text).unwrap();
        assert_eq!(back.ranges(&s, &a, 20).unwrap(), ranges.to_vec());

        // Another skeleton: both fingerprints in the message.
        let other = s.scaled(1.3);
        let err = back
            .ranges(&other, &Anatomy::analyse(&other).unwrap(), 20)
            .unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains(&s.fingerprint()) && text.contains(&other.fingerprint()),
            "{text}"
        );

        let with_pin = |joint: &str, start: usize, end: usize| ContactsFile {
            pins: vec![PinRecord {
                joint: joint.into(),
                start,
                end,
            }],
            ..file.clone()
        };
        let err = with_pin("Spine", 0, 3).ranges(&s, &a, 20).unwrap_err();
        let text = err.to_string();
        assert!(text.contains("`Spine` is not an end effector"), "{text}");
        assert!(
            text.contains("LeftFoot") && text.contains("RightHand"),
            "{text}"
        );
        assert!(matches!(
            with_pin("Tail", 0, 3).ranges(&s, &a, 20),
            Err(ContactError::UnknownJoint { .. })
        ));
        assert!(matches!(
            with_pin("LeftFoot", 5, 30).ranges(&s, &a, 20),
            Err(ContactError::BadRange {
                end: 30,
                frames: 20,
                ..
            })
        ));
        assert!(matches!(
            with_pin("LeftFoot", 9, 3).ranges(&s, &a, 20),
            Err(ContactError::BadRange { .. })
        ));
        let mut bad = file.clone();
        bad.thresholds.height_m = 7.0;
        assert!(matches!(
            bad.ranges(&s, &a, 20),
            Err(ContactError::BadThreshold { .. })
        ));
        // Missing thresholds take the defaults.
        let minimal = format!(r#"{{"skeleton":"{}","pins":[]}}"#, s.fingerprint());
        let parsed: ContactsFile = serde_json::from_str(&minimal).unwrap();
        assert_eq!(parsed.thresholds().unwrap(), ContactThresholds::default());
        // A bad pin given straight to the pass leaves the clip alone.
        let mut clip = gliding_clip(20);
        let before = clip.clone();
        let pin = ContactRange {
            joint: 2,
            start: 0,
            end: 5,
        };
        assert!(matches!(
            apply_contacts(&s, &a, &mut clip, &[pin], None, 4),
            Err(ContactError::NotAnEndEffector { .. })
        ));
        assert_eq!(clip, before);
    }

    #[test]
    fn with_contacts_wraps_an_interpolator_and_plants_the_feet() {
        let s = test_humanoid();
        // Keys 30 frames apart of a body standing still, then gliding 60 cm: cubic slides the
        // planted feet; the contact pass holds them where they are low and slow.
        let poses: Vec<Pose> = (0..61)
            .map(|t| {
                let z = if t <= 30 { 0.0 } else { 0.02 * (t - 30) as f32 };
                stance(Vec3::new(0.0, 0.84, z))
            })
            .collect();
        let truth = Clip::from_poses(&poses, s.len(), FPS).unwrap();
        let keys = Keyframes::from_clip(&truth, &[0, 30, 60]).unwrap();
        let wrapped = WithContacts::new(Arc::new(Cubic));
        assert_eq!(wrapped.name(), "cubic+contacts");
        let plain = Cubic.fill(&s, &keys, 61, FPS).unwrap();
        let fixed = wrapped.fill(&s, &keys, 61, FPS).unwrap();
        for (f, pose) in keys.iter() {
            assert_eq!(&fixed.pose(f), pose);
        }
        let slide = |clip: &Clip| -> f32 {
            let p = foot_track(&s, clip, L_FOOT);
            p[..=30].windows(2).map(|w| (w[1] - w[0]).length()).sum()
        };
        assert!(
            slide(&plain) > 0.01,
            "cubic should overshoot: {}",
            slide(&plain)
        );
        assert!(
            slide(&fixed) < 0.5 * slide(&plain),
            "{} vs {}",
            slide(&fixed),
            slide(&plain)
        );
        assert!(fixed.rotations().iter().all(|q| q.is_finite()));
    }
}
