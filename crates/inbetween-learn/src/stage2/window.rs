//! Windows of target-skeleton motion as the in-betweener sees them (METHOD §5), in plain Rust.
//!
//! A window holds, per frame, the root position and the global rotations of the valid joints.
//! [`WindowSample::build`] turns it and a set of keys into the model's input (zero except at
//! keys: position minus the mean key root position, first-frame bone direction, FOQ), the LERP
//! base between the keys (what the Δ variant corrects), and the targets the loss compares with.

// Frame × joint layouts read best as index loops over both axes.
#![allow(clippy::needless_range_loop)]

use glam::{Quat, Vec3};
use rand::Rng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;

use crate::geometry::{Rig, quat_to_wxyz};
use crate::stage2::config::{BaseCurve, InbetweenConfig, KeyCount, KeyLayout};
use crate::train::Target;
use inbetween_core::interp::{cubic_position_track, cubic_rotation_track};
use inbetween_core::kinematics::GlobalMotion;
use inbetween_core::math::{make_sign_continuous, normalize_or_identity, slerp_shortest};
use inbetween_core::rpa::{RpaError, rest_pose_augmentation};

/// Target-skeleton motion at 30 fps to draw training windows from.
#[derive(Clone, Debug, Default)]
pub struct TargetMotionSet {
    /// (name, global motion of the target skeleton).
    pub clips: Vec<(String, GlobalMotion)>,
}

impl TargetMotionSet {
    #[must_use]
    pub fn frames(&self) -> usize {
        self.clips.iter().map(|c| c.1.frames()).sum()
    }
}

/// Input width of one valid joint at a key: position − centre (3), bone direction (3), rotation (4).
pub const JOINT_FEATURES: usize = 10;

/// Input width of one frame for `valid` joints (the joint features and a key flag).
#[must_use]
pub fn input_width(valid: usize) -> usize {
    JOINT_FEATURES * valid + 1
}

/// Per-frame position between the surrounding keys, from the keys alone (no absolute frame
/// index): `s` (0 at the previous key, 1 at the next), `4s(1−s)` (1 mid-gap) and the gap length
/// in units of 128 frames.
pub const PHASE_FEATURES: usize = 3;

/// Output width of one frame: root position (3) and one rotation (4) per valid joint.
#[must_use]
pub fn output_width(valid: usize) -> usize {
    3 + 4 * valid
}

/// One window of motion on the target rig: root positions and valid-joint global rotations.
#[derive(Clone, Debug, PartialEq)]
pub struct RigMotion {
    pub root: Vec<Vec3>,
    /// `frames × valid` global rotations.
    pub rot: Vec<Quat>,
}

impl RigMotion {
    #[must_use]
    pub fn frames(&self) -> usize {
        self.root.len()
    }

    /// The valid joints' part of global motion of the target skeleton.
    #[must_use]
    pub fn of(rig: &Rig, global: &GlobalMotion) -> Self {
        let n = global.num_joints;
        let root = (0..global.frames()).map(|t| global.pos[t * n]).collect();
        let rot = (0..global.frames())
            .flat_map(|t| rig.valid.iter().map(move |&j| global.rot[t * n + j]))
            .collect();
        Self { root, rot }
    }

    /// The mirror image about `x = 0` (see `core::mirror`); `partners` pairs the valid joints
    /// (indices into the valid list).
    #[must_use]
    pub fn mirrored(&self, partners: &[usize]) -> Self {
        let v = partners.len();
        let root = self
            .root
            .iter()
            .map(|p| Vec3::new(-p.x, p.y, p.z))
            .collect();
        let rot = (0..self.frames())
            .flat_map(|t| {
                partners.iter().map(move |&p| {
                    let q = self.rot[t * v + p];
                    Quat::from_xyzw(q.x, -q.y, -q.z, q.w)
                })
            })
            .collect();
        Self { root, rot }
    }

    /// Mirror partners among the rig's valid joints, when its sampled joints are symmetric
    /// ([`inbetween_core::mirror::body_mirror_partners`]) and every valid joint's partner is
    /// valid too.
    #[must_use]
    pub fn valid_partners(rig: &Rig, skeleton: &inbetween_core::Skeleton) -> Option<Vec<usize>> {
        let mut sampled = vec![false; skeleton.len()];
        for &j in &rig.valid {
            if let Some(s) = sampled.get_mut(j) {
                *s = true;
            }
        }
        let all =
            inbetween_core::mirror::body_mirror_partners(skeleton, &sampled, &rig.tails).ok()?;
        rig.valid
            .iter()
            .map(|&j| rig.valid.binary_search(&all[j]).ok())
            .collect()
    }

    /// Flips quaternions so that each valid joint's sequence is sign-continuous (METHOD §5).
    pub fn make_sign_continuous(&mut self, valid: usize) {
        let frames = self.frames();
        let mut seq = vec![Quat::IDENTITY; frames];
        for j in 0..valid {
            for t in 0..frames {
                seq[t] = self.rot[t * valid + j];
            }
            make_sign_continuous(&mut seq);
            for t in 0..frames {
                self.rot[t * valid + j] = seq[t];
            }
        }
    }
}

/// FK on the rig's prepared offsets (what the model's FK uses): joint positions and global
/// rotations of every joint from the root and the valid joints' rotations of one frame.
pub fn rig_fk(rig: &Rig, root: Vec3, rot_valid: &[Quat], pos: &mut [Vec3], rot_all: &mut [Quat]) {
    for j in 0..rig.num_joints {
        rot_all[j] = rot_valid
            .get(rig.rotation_source[j])
            .copied()
            .unwrap_or(Quat::IDENTITY);
    }
    pos[0] = root;
    for j in 1..rig.num_joints {
        let m = rig.parent[j];
        pos[j] = pos[m] + rot_all[m] * rig.offsets[j];
    }
}

/// The rotation feature of a global rotation: its FOQ `g_t ⊗ g_0⁻¹`, or itself without FOQ.
#[must_use]
pub fn rotation_feature(g: Quat, g0: Quat, foq: bool) -> Quat {
    if foq { g * g0.inverse() } else { g }
}

/// The global rotation from a (raw) rotation feature: `normalise(FOQ) ⊗ g_0`, or `normalise(q)`.
#[must_use]
pub fn rotation_from_feature(feature: Quat, g0: Quat, foq: bool) -> Quat {
    let q = normalize_or_identity(feature);
    if foq { (q * g0).normalize() } else { q }
}

/// A window ready for the model, with its targets when built for training.
#[derive(Clone, Debug)]
pub struct WindowSample {
    pub frames: usize,
    pub keys: Vec<bool>,
    /// Mean root position of the keys (world): inputs, base and targets are relative to it.
    pub centre: Vec3,
    /// The turn about +Y from world into the window's frame (identity unless the heading is
    /// canonical): inputs, base and targets are `heading · (x − centre)`.
    pub heading: Quat,
    /// First-frame global rotation of each valid joint, in the window's frame.
    pub g0: Vec<Quat>,
    /// `frames × input_width`.
    pub inputs: Vec<f32>,
    /// `frames × output_width`: root and rotation features interpolated between the keys.
    pub base: Vec<f32>,
    /// `frames × output_width`: the cubic curves through the keys, which the blend variant
    /// moves the base towards by a learned share (empty for the other variants).
    pub alt: Vec<f32>,
    /// `frames × PHASE_FEATURES`: where each frame lies between its keys (see [`PHASE_FEATURES`]).
    pub phase: Vec<f32>,
    /// `frames × 2·input_width`: the inputs of the previous and the next key of each frame.
    pub bracket: Vec<f32>,
    /// Targets (empty unless built for training): `frames × output_width` in the output layout,
    /// `frames × valid × 4` global rotations, `frames × joints × 3` positions.
    pub target: Vec<f32>,
    pub target_global: Vec<f32>,
    pub target_pos: Vec<f32>,
    /// `frames × 2`: 1 where the target's left / right ankle is in contact (the evaluation's
    /// detector at its default thresholds), else 0 (empty unless built for training).
    pub contacts: Vec<f32>,
}

/// A window's motion in its own frame: relative to the keys' mean root position and, with a
/// canonical heading, turned so that the first key faces +Z; with each valid joint's rotation
/// feature against its first-frame rotation.
struct Canonical {
    motion: RigMotion,
    /// The keys' mean root position (world).
    world_centre: Vec3,
    heading: Quat,
    /// First-frame global rotation of each valid joint, in the window's frame.
    g0: Vec<Quat>,
    foq: bool,
    valid: usize,
}

impl Canonical {
    fn new(
        motion: &RigMotion,
        key_frames: &[usize],
        valid: usize,
        foq: bool,
        canonical_heading: bool,
    ) -> Self {
        let world_centre = key_frames.iter().map(|&t| motion.root[t]).sum::<Vec3>()
            / key_frames.len().max(1) as f32;
        let heading = if canonical_heading && valid > 0 {
            let forward = motion.rot[0] * Vec3::Z;
            Quat::from_rotation_y(-forward.x.atan2(forward.z))
        } else {
            Quat::IDENTITY
        };
        let motion = RigMotion {
            root: motion
                .root
                .iter()
                .map(|&p| heading * (p - world_centre))
                .collect(),
            rot: motion.rot.iter().map(|&q| heading * q).collect(),
        };
        let g0 = motion.rot[..valid].to_vec();
        Self {
            motion,
            world_centre,
            heading,
            g0,
            foq,
            valid,
        }
    }

    /// The rotation feature of valid joint `j` at frame `t`.
    fn feature(&self, t: usize, j: usize) -> Quat {
        rotation_feature(self.motion.rot[t * self.valid + j], self.g0[j], self.foq)
    }

    /// The positions of every joint at frame `t` (the root at `root`).
    fn fk(&self, rig: &Rig, t: usize, root: Vec3, pos: &mut [Vec3], rot_all: &mut [Quat]) {
        let v = self.valid;
        rig_fk(
            rig,
            root,
            &self.motion.rot[t * v..(t + 1) * v],
            pos,
            rot_all,
        );
    }

    /// `frames × input_width`: each key's joint positions, rest directions and rotation
    /// features, and a key flag; zero on the other frames.
    fn key_inputs(&self, rig: &Rig, key_frames: &[usize], frames: usize) -> Vec<f32> {
        let in_w = input_width(self.valid);
        let mut inputs = vec![0.0_f32; frames * in_w];
        let mut pos = vec![Vec3::ZERO; rig.num_joints];
        let mut rot_all = vec![Quat::IDENTITY; rig.num_joints];
        let directions: Vec<Vec3> = rig
            .valid
            .iter()
            .zip(&self.g0)
            .map(|(&j, &g)| g * rig.tails[j].normalize_or_zero())
            .collect();
        for &t in key_frames {
            self.fk(rig, t, self.motion.root[t], &mut pos, &mut rot_all);
            let row = &mut inputs[t * in_w..(t + 1) * in_w];
            for (i, &j) in rig.valid.iter().enumerate() {
                let cell = &mut row[i * JOINT_FEATURES..(i + 1) * JOINT_FEATURES];
                cell[..3].copy_from_slice(&pos[j].to_array());
                cell[3..6].copy_from_slice(&directions[i].to_array());
                cell[6..].copy_from_slice(&quat_to_wxyz(self.feature(t, i)));
            }
            row[in_w - 1] = 1.0;
        }
        inputs
    }

    /// The cubic curves through the keys: root positions and each joint's rotation features.
    fn cubic_tracks(&self, key_frames: &[usize], frames: usize) -> (Vec<Vec3>, Vec<Vec<Quat>>) {
        let roots: Vec<Vec3> = key_frames.iter().map(|&t| self.motion.root[t]).collect();
        let rots = (0..self.valid)
            .map(|j| {
                let values: Vec<Quat> = key_frames.iter().map(|&t| self.feature(t, j)).collect();
                cubic_rotation_track(key_frames, &values, frames)
            })
            .collect();
        (cubic_position_track(key_frames, &roots, frames), rots)
    }

    /// The training targets: output rows, global rotations (rebuilt from the features so that
    /// their signs match what the model rebuilds) and joint positions.
    fn targets(&self, rig: &Rig, frames: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let v = self.valid;
        let mut target = Vec::with_capacity(frames * output_width(v));
        let mut target_global = Vec::with_capacity(frames * v * 4);
        let mut target_pos = Vec::with_capacity(frames * rig.num_joints * 3);
        let mut pos = vec![Vec3::ZERO; rig.num_joints];
        let mut rot_all = vec![Quat::IDENTITY; rig.num_joints];
        for t in 0..frames {
            target.extend(self.motion.root[t].to_array());
            for j in 0..v {
                let feature = self.feature(t, j);
                target.extend(quat_to_wxyz(feature));
                target_global.extend(quat_to_wxyz(rotation_from_feature(
                    feature, self.g0[j], self.foq,
                )));
            }
            self.fk(rig, t, self.motion.root[t], &mut pos, &mut rot_all);
            target_pos.extend(pos.iter().flat_map(|p| p.to_array()));
        }
        (target, target_global, target_pos)
    }
}

/// The keys around frame `t` (`(t, t)` on a key; the nearest key outside the keyed range).
fn bracketing_keys(t: usize, keys: &[bool], key_frames: &[usize]) -> (usize, usize) {
    let next = key_frames.partition_point(|&k| k < t);
    match (next.checked_sub(1), key_frames.get(next)) {
        _ if keys[t] => (t, t),
        (Some(p), Some(&n)) => (key_frames[p], n),
        (None, Some(&n)) => (n, n),
        (Some(p), None) => (key_frames[p], key_frames[p]),
        (None, None) => (t, t),
    }
}

/// An output row: the root, then each rotation feature (w, x, y, z).
fn write_row(row: &mut [f32], root: Vec3, rots: impl Iterator<Item = Quat>) {
    row[..3].copy_from_slice(&root.to_array());
    for (i, q) in rots.enumerate() {
        row[3 + 4 * i..3 + 4 * i + 4].copy_from_slice(&quat_to_wxyz(q));
    }
}

impl WindowSample {
    /// Builds the model's view of `motion` with `keys` (first and last frame must be keys).
    /// Only the keyed frames of `motion` are read unless `with_targets`.
    #[must_use]
    pub fn build(
        rig: &Rig,
        motion: &RigMotion,
        keys: &[bool],
        foq: bool,
        canonical_heading: bool,
        base_curve: BaseCurve,
        with_targets: bool,
    ) -> Self {
        let frames = motion.frames();
        let v = rig.valid.len();
        let key_frames: Vec<usize> = (0..frames).filter(|&t| keys[t]).collect();
        let canon = Canonical::new(motion, &key_frames, v, foq, canonical_heading);
        let inputs = canon.key_inputs(rig, &key_frames, frames);

        // The base: root and rotation features interpolated between the keys (LERP/SLERP or
        // the cubic curves), held outside the keys; the blend variant also gets the cubic
        // curves as `alt`.
        let (in_w, out_w) = (input_width(v), output_width(v));
        let cubic =
            (base_curve != BaseCurve::Lerp).then(|| canon.cubic_tracks(&key_frames, frames));
        let mut base = vec![0.0_f32; frames * out_w];
        let mut alt = if base_curve == BaseCurve::Blend {
            vec![0.0_f32; frames * out_w]
        } else {
            Vec::new()
        };
        let mut phase = vec![0.0_f32; frames * PHASE_FEATURES];
        let mut bracket = vec![0.0_f32; frames * 2 * in_w];
        for t in 0..frames {
            let (a, b) = bracketing_keys(t, keys, &key_frames);
            let s = if b > a {
                (t - a) as f32 / (b - a) as f32
            } else {
                0.0
            };
            phase[t * PHASE_FEATURES..(t + 1) * PHASE_FEATURES].copy_from_slice(&[
                s,
                4.0 * s * (1.0 - s),
                (b - a) as f32 / 128.0,
            ]);
            let row = &mut bracket[t * 2 * in_w..(t + 1) * 2 * in_w];
            row[..in_w].copy_from_slice(&inputs[a * in_w..(a + 1) * in_w]);
            row[in_w..].copy_from_slice(&inputs[b * in_w..(b + 1) * in_w]);
            let row = t * out_w..(t + 1) * out_w;
            let cubic_row = |out: &mut [f32], (roots, rots): &(Vec<Vec3>, Vec<Vec<Quat>>)| {
                write_row(out, roots[t], rots.iter().map(|track| track[t]));
            };
            match &cubic {
                Some(curves) if base_curve == BaseCurve::Cubic => {
                    cubic_row(&mut base[row], curves);
                }
                _ => {
                    let root = canon.motion.root[a].lerp(canon.motion.root[b], s);
                    write_row(
                        &mut base[row.clone()],
                        root,
                        (0..v).map(|j| slerp_shortest(canon.feature(a, j), canon.feature(b, j), s)),
                    );
                    if let (Some(curves), false) = (&cubic, alt.is_empty()) {
                        cubic_row(&mut alt[row], curves);
                    }
                }
            }
        }
        let (target, target_global, target_pos) = if with_targets {
            canon.targets(rig, frames)
        } else {
            (Vec::new(), Vec::new(), Vec::new())
        };
        let contacts = if with_targets {
            ankle_contacts(rig, &target_pos, frames, canon.world_centre.y)
        } else {
            Vec::new()
        };
        Self {
            frames,
            keys: keys.to_vec(),
            centre: canon.world_centre,
            heading: canon.heading,
            g0: canon.g0,
            inputs,
            base,
            alt,
            phase,
            bracket,
            target,
            target_global,
            target_pos,
            contacts,
        }
    }
}

/// The ankles' contact flags (`frames × 2`, left then right, 1 or 0) of target positions in a
/// window's frame (`frames × joints × 3`), `lift` being the height the frame took off them.
fn ankle_contacts(rig: &Rig, target_pos: &[f32], frames: usize, lift: f32) -> Vec<f32> {
    use inbetween_core::contacts::{ContactThresholds, contact_mask};
    let j = rig.num_joints;
    let ankles = [rig.landmarks[2], rig.landmarks[3]];
    let pos = (0..frames)
        .flat_map(|t| {
            ankles.map(|a| {
                let i = (t * j + a) * 3;
                Vec3::new(target_pos[i], target_pos[i + 1] + lift, target_pos[i + 2])
            })
        })
        .collect();
    let motion = GlobalMotion {
        num_joints: 2,
        pos,
        rot: vec![Quat::IDENTITY; 2 * frames],
    };
    let thresholds = ContactThresholds::default();
    let masks = [0, 1].map(|k| contact_mask(&motion, crate::train::TRAIN_FPS, k, &thresholds));
    (0..frames)
        .flat_map(|t| masks.iter().map(move |m| if m[t] { 1.0 } else { 0.0 }))
        .collect()
}

/// Random keys for a training window (METHOD §5): first and last always, and in all between
/// `min_keys..=max_keys` distinct frames (as many as fit), the count drawn as `count` says.
#[must_use]
pub fn random_keys(
    frames: usize,
    min_keys: usize,
    max_keys: usize,
    count: KeyCount,
    rng: &mut ChaCha8Rng,
) -> Vec<bool> {
    let mut keys = vec![false; frames];
    if frames == 0 {
        return keys;
    }
    keys[0] = true;
    keys[frames - 1] = true;
    let interior = frames.saturating_sub(2);
    let lo = min_keys.saturating_sub(2).min(interior);
    let hi = max_keys.saturating_sub(2).clamp(lo, interior);
    let n = match count {
        KeyCount::Uniform => rng.random_range(lo..=hi),
        KeyCount::LogUniform => {
            // Over the total key count (ends included), so that the spacing is log-uniform.
            let (a, b) = (((lo + 2) as f64).ln(), ((hi + 3) as f64).ln());
            let x = rng.random_range(a..b).exp().floor();
            let total = x as usize;
            total.saturating_sub(2).clamp(lo, hi)
        }
    };
    for i in sample(rng, interior, n) {
        keys[i + 1] = true;
    }
    keys
}

/// The keys of a training window as `config` lays them out ([`KeyLayout`]).
#[must_use]
pub fn training_keys(frames: usize, config: &InbetweenConfig, rng: &mut ChaCha8Rng) -> Vec<bool> {
    let random = |rng: &mut ChaCha8Rng| {
        random_keys(
            frames,
            config.min_keys,
            config.max_keys,
            config.key_count,
            rng,
        )
    };
    match config.key_layout {
        KeyLayout::Random => random(rng),
        KeyLayout::Mixed => {
            if frames < 3 || rng.random_bool(0.5) {
                return random(rng);
            }
            let span = (frames - 1) as f64;
            let spacing = |keys: usize| span / keys.saturating_sub(1).max(1) as f64;
            let (a, b) = (spacing(config.max_keys).ln(), spacing(config.min_keys).ln());
            let n = if b > a {
                rng.random_range(a..b).exp()
            } else {
                a.exp()
            };
            spaced_keys(frames, (n.round() as usize).max(1))
        }
    }
}

/// Keys every `spacing` frames from the first, and on the last (the protocol's layout).
#[must_use]
pub fn spaced_keys(frames: usize, spacing: usize) -> Vec<bool> {
    let mut keys: Vec<bool> = (0..frames).map(|t| t % spacing.max(1) == 0).collect();
    if let Some(last) = keys.last_mut() {
        *last = true;
    }
    keys
}

/// A training window of target motion: turned by `yaw`, RPA applied with `gamma_m` (0: off),
/// made sign-continuous.
pub fn augmented_window(
    target: &Target,
    global: &GlobalMotion,
    start: usize,
    frames: usize,
    yaw: f32,
    gamma_m: f32,
    rng: &mut ChaCha8Rng,
) -> Result<RigMotion, RpaError> {
    let mut window = crate::train::window_of(global, start, frames, yaw);
    if gamma_m > 0.0 {
        window.rot =
            rest_pose_augmentation(&target.skeleton, &target.anatomy, &window.rot, gamma_m, rng)?;
    }
    let mut motion = RigMotion::of(&target.rig, &window);
    motion.make_sign_continuous(target.rig.valid.len());
    Ok(motion)
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_core::fixtures::test_humanoid;
    use rand::SeedableRng;

    fn motion(rig: &Rig, frames: usize) -> RigMotion {
        let v = rig.valid.len();
        RigMotion {
            root: (0..frames)
                .map(|t| Vec3::new(0.1 * t as f32, 0.9, 0.0))
                .collect(),
            rot: (0..frames * v)
                .map(|i| Quat::from_rotation_y(0.3 + 0.05 * (i / v) as f32 + 0.01 * (i % v) as f32))
                .collect(),
        }
    }

    #[test]
    fn inputs_are_zero_off_keys_and_foq_is_identity_at_frame_zero() {
        let target = Target::new(test_humanoid()).expect("target");
        let rig = &target.rig;
        let m = motion(rig, 9);
        let keys = [true, false, false, true, false, false, false, false, true];
        let s = WindowSample::build(rig, &m, &keys, true, false, BaseCurve::Lerp, true);
        let w = input_width(rig.valid.len());
        assert!(s.inputs[w..3 * w].iter().all(|&x| x == 0.0));
        assert!((s.inputs[3 * w + w - 1] - 1.0).abs() < 1e-6);
        // Frame 0's FOQ is the identity for every joint.
        for j in 0..rig.valid.len() {
            let q = &s.inputs[j * JOINT_FEATURES + 6..j * JOINT_FEATURES + 10];
            assert!((q[0] - 1.0).abs() < 1e-5 && q[1..].iter().all(|c| c.abs() < 1e-5));
        }
        // The centre is the mean key root: keys at x = 0, 0.3, 0.8.
        assert!((s.centre.x - (0.0 + 0.3 + 0.8) / 3.0).abs() < 1e-5);
        // The base is exact at keys and linear in the root between them.
        let out_w = output_width(rig.valid.len());
        for t in [0, 3, 8] {
            assert_eq!(
                &s.base[t * out_w..t * out_w + 3],
                &s.target[t * out_w..t * out_w + 3]
            );
        }
        assert!((s.base[out_w] - (0.1 - s.centre.x)).abs() < 1e-5);
        // Frame 1 lies a third of the way from key 0 to key 3, and sees both keys' inputs.
        let p = &s.phase[PHASE_FEATURES..2 * PHASE_FEATURES];
        assert!((p[0] - 1.0 / 3.0).abs() < 1e-6 && (p[2] - 3.0 / 128.0).abs() < 1e-6);
        let b = &s.bracket[2 * w..4 * w];
        assert_eq!(&b[..w], &s.inputs[..w]);
        assert_eq!(&b[w..], &s.inputs[3 * w..4 * w]);
    }

    #[test]
    fn the_cubic_base_keeps_the_keys_and_follows_curved_motion_closer_than_lerp() {
        let target = Target::new(test_humanoid()).expect("target");
        let rig = &target.rig;
        let v = rig.valid.len();
        let frames = 25;
        // Accelerating root and joints: LERP cuts every curve between keys, cubic follows it.
        let m = RigMotion {
            root: (0..frames)
                .map(|t| Vec3::new(0.004 * (t * t) as f32, 0.9, 0.0))
                .collect(),
            rot: (0..frames * v)
                .map(|i| Quat::from_rotation_x(0.002 * ((i / v) * (i / v)) as f32))
                .collect(),
        };
        let keys: Vec<bool> = (0..frames).map(|t| t % 6 == 0).collect();
        let lerp = WindowSample::build(rig, &m, &keys, true, false, BaseCurve::Lerp, true);
        let cubic = WindowSample::build(rig, &m, &keys, true, false, BaseCurve::Cubic, true);
        let out_w = output_width(v);
        let error = |s: &WindowSample| -> f32 {
            s.base
                .iter()
                .zip(&s.target)
                .map(|(b, t)| (b - t).abs())
                .sum()
        };
        for t in (0..frames).filter(|&t| keys[t]) {
            let row = t * out_w..(t + 1) * out_w;
            for (b, x) in cubic.base[row.clone()].iter().zip(&cubic.target[row]) {
                assert!((b - x).abs() < 1e-5, "key {t}: {b} vs {x}");
            }
        }
        assert!(
            error(&cubic) < 0.5 * error(&lerp),
            "cubic {} vs lerp {}",
            error(&cubic),
            error(&lerp)
        );
        // The blend variant keeps LERP as its base and carries the cubic curves beside it.
        let blend = WindowSample::build(rig, &m, &keys, true, false, BaseCurve::Blend, true);
        assert_eq!(blend.base, lerp.base);
        assert_eq!(blend.alt, cubic.base);
        assert!(lerp.alt.is_empty() && cubic.alt.is_empty());
    }

    #[test]
    fn a_canonical_heading_makes_inputs_independent_of_the_turn_and_place() {
        let target = Target::new(test_humanoid()).expect("target");
        let rig = &target.rig;
        let m = motion(rig, 9);
        let turn = Quat::from_rotation_y(1.3);
        let moved = RigMotion {
            root: m
                .root
                .iter()
                .map(|&p| turn * p + Vec3::new(2.0, 0.0, -1.0))
                .collect(),
            rot: m.rot.iter().map(|&q| turn * q).collect(),
        };
        let keys = [true, false, true, false, false, true, false, false, true];
        let a = WindowSample::build(rig, &m, &keys, true, true, BaseCurve::Lerp, true);
        let b = WindowSample::build(rig, &moved, &keys, true, true, BaseCurve::Lerp, true);
        for (x, y) in a
            .inputs
            .iter()
            .zip(&b.inputs)
            .chain(a.target.iter().zip(&b.target))
        {
            assert!((x - y).abs() < 1e-4, "{x} vs {y}");
        }
        // Without it, the turn shows in the inputs.
        let c = WindowSample::build(rig, &moved, &keys, true, false, BaseCurve::Lerp, true);
        assert!(
            a.inputs
                .iter()
                .zip(&c.inputs)
                .any(|(x, y)| (x - y).abs() > 1e-2)
        );
    }

    #[test]
    fn rotations_come_back_from_their_features() {
        let g0 = Quat::from_rotation_x(0.7);
        let g = Quat::from_euler(glam::EulerRot::XYZ, 0.1, -0.4, 1.2);
        for foq in [true, false] {
            let back = rotation_from_feature(rotation_feature(g, g0, foq) * 2.0, g0, foq);
            assert!(back.dot(g).abs() > 1.0 - 1e-5);
        }
    }

    #[test]
    fn random_keys_keep_both_ends_and_the_count() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for count in [KeyCount::Uniform, KeyCount::LogUniform] {
            let mut seen = [false; 37];
            for _ in 0..2000 {
                let keys = random_keys(128, 5, 36, count, &mut rng);
                let n = keys.iter().filter(|&&k| k).count();
                assert!(keys[0] && keys[127] && (5..=36).contains(&n), "{n}");
                seen[n] = true;
            }
            assert!(
                seen[5] && seen[36],
                "{count:?}: both ends of the range are drawn"
            );
            assert_eq!(random_keys(2, 5, 36, count, &mut rng), vec![true, true]);
        }
    }

    #[test]
    fn spaced_keys_are_the_protocols_layout() {
        let keys = spaced_keys(128, 30);
        let at: Vec<usize> = (0..128).filter(|&t| keys[t]).collect();
        assert_eq!(at, [0, 30, 60, 90, 120, 127]);
        assert_eq!(spaced_keys(1, 5), [true]);
        assert!(spaced_keys(0, 5).is_empty());
        assert!(spaced_keys(4, 0).iter().all(|&k| k));
    }

    #[test]
    fn the_mixed_layout_keys_half_the_windows_evenly_over_the_key_ranges_spacings() {
        let config = InbetweenConfig {
            key_layout: KeyLayout::Mixed,
            ..InbetweenConfig::cpu_delta()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut even, mut spacings) = (0, Vec::new());
        let draws = 2000;
        for _ in 0..draws {
            let keys = training_keys(128, &config, &mut rng);
            assert!(keys[0] && keys[127]);
            let at: Vec<usize> = (0..128).filter(|&t| keys[t]).collect();
            let first = at[1] - at[0];
            if at.len() > 2 && at[..at.len() - 1].windows(2).all(|w| w[1] - w[0] == first) {
                even += 1;
                spacings.push(first);
            }
        }
        // Random layouts are almost never evenly spaced, so about half are.
        let share = even as f64 / f64::from(draws);
        assert!((0.45..0.56).contains(&share), "{share}");
        // 127 / 35 to 127 / 4 frames, rounded.
        assert!(
            spacings.iter().all(|s| (4..=32).contains(s)),
            "{spacings:?}"
        );
        // Log-uniform: as many spacings in 4..8 as in 16..32.
        let count = |r: std::ops::Range<usize>| spacings.iter().filter(|s| r.contains(s)).count();
        let (short, long) = (count(4..8), count(16..32));
        assert!(short.abs_diff(long) * 4 < short + long, "{short} {long}");
        // The paper's layout draws nothing extra, so old recipes keep their batches.
        let paper = InbetweenConfig::cpu_delta();
        let (mut r1, mut r2) = (ChaCha8Rng::seed_from_u64(9), ChaCha8Rng::seed_from_u64(9));
        let keys = training_keys(128, &paper, &mut r1);
        assert_eq!(keys, random_keys(128, 5, 36, KeyCount::Uniform, &mut r2));
    }

    #[test]
    fn log_uniform_key_counts_halve_per_doubling_of_the_spacing() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let draws = 20_000;
        let counts: Vec<usize> = (0..draws)
            .map(|_| {
                let keys = random_keys(128, 4, 32, KeyCount::LogUniform, &mut rng);
                keys.iter().filter(|&&k| k).count()
            })
            .collect();
        // 4..8, 8..16 and 16..=32 keys: one octave each, so about a third of the windows each
        // (the last bin holds one count more).
        let share = |lo: usize, hi: usize| {
            let n = counts.iter().filter(|&&n| lo <= n && n < hi).count() as f64;
            n / f64::from(draws)
        };
        let (a, b, c) = (share(4, 8), share(8, 16), share(16, 33));
        assert!(
            (a - 1.0 / 3.0).abs() < 0.03 && (b - 1.0 / 3.0).abs() < 0.03,
            "{a} {b} {c}"
        );
        // Uniform would put 4 of 29 counts (14 %) below 8.
        assert!(a > 0.25);
    }
}
