//! Stage-II training: random windows of target-skeleton motion (stage I's output on source clips)
//! → RPA, FOQ, random keys → in-betweener → L1 on root and FOQ + 0.1 × L1 on FK positions and
//! global rotations (METHOD §5) → AdamW step; checkpoints as in stage I.

use std::path::{Path, PathBuf};

use burn::tensor::{Device, Tensor, TensorData};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::model::{InbetweenConfig, InbetweenInput, Inbetweener, KeyRows, MASKED};
pub use super::window::TargetMotionSet;
use super::window::{WindowSample, augmented_window, output_width, training_keys};
use crate::checkpoint::{self, ModelError, RunMeta, StageMeta};
use crate::geometry::{quat_mul, quat_normalize, quat_to_wxyz};
use crate::train::Target;
use inbetween_core::kinematics::GlobalMotion;
use inbetween_core::rpa::RpaError;

pub const META_FORMAT: &str = "inbetween-stage2-v1";
pub const WEIGHTS_FILE: &str = "inbetweener.safetensors";

/// One training batch of windows with their inputs and targets.
#[derive(Clone)]
pub struct Stage2Batch {
    pub samples: Vec<WindowSample>,
    pub frames: usize,
}

impl crate::parallel::Parts for Stage2Batch {
    fn parts(&self, threads: usize) -> Vec<(Self, f32)> {
        let n = self.samples.len().max(1) as f32;
        crate::parallel::split_ranges(self.samples.len(), threads)
            .into_iter()
            .map(|r| {
                let share = r.len() as f32 / n;
                let part = Self {
                    samples: self.samples[r].to_vec(),
                    frames: self.frames,
                };
                (part, share)
            })
            .collect()
    }
}

impl Stage2Batch {
    /// Random windows (uniform over every start of every clip long enough), random yaw, RPA,
    /// random keys.
    pub fn sample(
        set: &TargetMotionSet,
        target: &Target,
        config: &InbetweenConfig,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self, RpaError> {
        let f = config.window_frames;
        let starts = |c: &GlobalMotion| (c.frames() + 1).saturating_sub(f);
        let total: usize = set.clips.iter().map(|c| starts(&c.1)).sum();
        let mut samples = Vec::with_capacity(config.batch_clips);
        for _ in 0..config.batch_clips {
            let mut r = rng.random_range(0..total.max(1));
            let (mut clip, mut start) = (0, 0);
            for (i, c) in set.clips.iter().enumerate() {
                let n = starts(&c.1);
                if r < n {
                    (clip, start) = (i, r);
                    break;
                }
                r -= n;
            }
            let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let source = &set.clips[clip].1;
            let warped;
            let (source, start) = match config.time_warp {
                Some([lo, hi]) if hi > lo => {
                    let speed = rng.random_range(lo..hi);
                    warped = time_warped(source, start, f, speed);
                    (&warped, 0)
                }
                _ => (source, start),
            };
            let motion = augmented_window(target, source, start, f, yaw, config.rpa_gamma_m, rng)?;
            let keys = training_keys(f, config, rng);
            samples.push(WindowSample::build(
                &target.rig,
                &motion,
                &keys,
                config.foq,
                config.canonical_heading,
                config.base,
                true,
            ));
        }
        Ok(Self { samples, frames: f })
    }
}

/// `frames` frames of `clip` played at `speed` from about `start` (moved back where the clip
/// would run out): positions interpolated linearly, rotations by slerp.
#[must_use]
pub fn time_warped(clip: &GlobalMotion, start: usize, frames: usize, speed: f32) -> GlobalMotion {
    let n = clip.num_joints;
    let last = clip.frames().saturating_sub(1);
    let span = (frames.saturating_sub(1) as f32 * speed).min(last as f32);
    let start = (start as f32).min(last as f32 - span).max(0.0);
    let step = if frames > 1 {
        span / (frames - 1) as f32
    } else {
        0.0
    };
    let mut pos = Vec::with_capacity(frames * n);
    let mut rot = Vec::with_capacity(frames * n);
    for t in 0..frames {
        let x = (start + step * t as f32).clamp(0.0, last as f32);
        let a = (x.floor() as usize).min(last);
        let b = (a + 1).min(last);
        let w = x - a as f32;
        for j in 0..n {
            pos.push(clip.pos[a * n + j].lerp(clip.pos[b * n + j], w));
            rot.push(inbetween_core::math::slerp_shortest(
                clip.rot[a * n + j],
                clip.rot[b * n + j],
                w,
            ));
        }
    }
    GlobalMotion {
        num_joints: n,
        pos,
        rot,
    }
}

/// The model's input tensors for windows of equal length.
#[must_use]
pub fn input_tensors(samples: &[WindowSample], device: &Device) -> InbetweenInput {
    let b = samples.len();
    let f = samples.first().map_or(0, |s| s.frames);
    let in_w = samples.first().map_or(0, |s| s.inputs.len() / f.max(1));
    let out_w = samples.first().map_or(0, |s| s.base.len() / f.max(1));
    let cat = |get: &dyn Fn(&WindowSample) -> &[f32]| -> Vec<f32> {
        samples
            .iter()
            .flat_map(|s| get(s).iter().copied())
            .collect()
    };
    let mask: Vec<f32> = samples
        .iter()
        .flat_map(|s| s.keys.iter().map(|&k| if k { 0.0 } else { MASKED }))
        .collect();
    InbetweenInput {
        features: Tensor::from_data(TensorData::new(cat(&|s| &s.inputs), [b, f, in_w]), device),
        key_mask: Tensor::from_data(TensorData::new(mask, [b, 1, 1, f]), device),
        base: Tensor::from_data(TensorData::new(cat(&|s| &s.base), [b, f, out_w]), device),
        alt: samples
            .iter()
            .all(|s| !s.alt.is_empty())
            .then(|| Tensor::from_data(TensorData::new(cat(&|s| &s.alt), [b, f, out_w]), device)),
        phase: Tensor::from_data(
            TensorData::new(cat(&|s| &s.phase), [b, f, super::window::PHASE_FEATURES]),
            device,
        ),
        bracket: Tensor::from_data(
            TensorData::new(cat(&|s| &s.bracket), [b, f, 2 * in_w]),
            device,
        ),
    }
}

/// Loss terms of one batch (means over the batch).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stage2Terms {
    pub total: f32,
    /// L1 on root positions and rotation features.
    pub main: f32,
    /// L1 on FK positions.
    pub fk_pos: f32,
    /// L1 on global rotations.
    pub fk_rot: f32,
    /// L1 on the ankles' horizontal velocity over true contacts (0 when that term is off).
    pub skate: f32,
}

impl Stage2Terms {
    /// The terms of a batch from its parts' terms and shares (shares summing to 1).
    #[must_use]
    pub fn weighted_mean(parts: &[(Self, f32)]) -> Self {
        parts.iter().fold(Self::default(), |sum, &(t, w)| Self {
            total: sum.total + w * t.total,
            main: sum.main + w * t.main,
            fk_pos: sum.fk_pos + w * t.fk_pos,
            fk_rot: sum.fk_rot + w * t.fk_rot,
            skate: sum.skate + w * t.skate,
        })
    }
}

/// The loss of METHOD §5 for a batch, the model's encoder on the key rows only
/// ([`Inbetweener::forward_keys`]; `every_row` runs every layer on every frame instead, the
/// same loss to float rounding for more work).
#[must_use]
pub fn stage2_loss(
    model: &Inbetweener,
    config: &InbetweenConfig,
    target: &Target,
    batch: &Stage2Batch,
    every_row: bool,
    device: &Device,
) -> (Tensor<1>, Stage2Terms) {
    let samples = &batch.samples;
    let (b, f) = (samples.len(), batch.frames);
    let v = target.rig.valid.len();
    let j = target.rig.num_joints;
    let input = input_tensors(samples, device);
    let out = if every_row {
        model.forward(input, config.residual)
    } else {
        let keys: Vec<Vec<usize>> = samples
            .iter()
            .map(|s| (0..f).filter(|&t| s.keys[t]).collect())
            .collect();
        model.forward_keys(input, config.residual, &KeyRows::new(&keys, f, device))
    };
    let cat = |get: &dyn Fn(&WindowSample) -> &[f32]| -> Vec<f32> {
        samples
            .iter()
            .flat_map(|s| get(s).iter().copied())
            .collect()
    };
    let expected = Tensor::<3>::from_data(
        TensorData::new(cat(&|s| &s.target), [b, f, output_width(v)]),
        device,
    );
    let main = (out.clone() - expected).abs().mean();

    let g0: Vec<f32> = samples
        .iter()
        .flat_map(|s| s.g0.iter().flat_map(|&q| quat_to_wxyz(q)))
        .collect();
    let g0 = Tensor::<4>::from_data(TensorData::new(g0, [b, 1, v, 4]), device);
    let root = out.clone().narrow(2, 0, 3);
    let mut rot = quat_normalize(out.narrow(2, 3, 4 * v).reshape([b, f, v, 4]));
    if config.foq {
        rot = quat_mul(&rot, &g0);
    }
    let pos = target.rig.fk(root, &target.rig.all_rotations(rot.clone()));
    let expected_pos = Tensor::<4>::from_data(
        TensorData::new(cat(&|s| &s.target_pos), [b, f, j, 3]),
        device,
    );
    let expected_rot = Tensor::<4>::from_data(
        TensorData::new(cat(&|s| &s.target_global), [b, f, v, 4]),
        device,
    );
    let skate = (config.skate_weight > 0.0 && f > 1).then(|| {
        let contacts =
            Tensor::<3>::from_data(TensorData::new(cat(&|s| &s.contacts), [b, f, 2]), device);
        skate_loss(target, &pos, &expected_pos, contacts)
    });
    let fk_pos = (pos - expected_pos).abs().mean();
    let fk_rot = (rot - expected_rot).abs().mean();
    let mut total = main.clone() + (fk_pos.clone() + fk_rot.clone()).mul_scalar(config.fk_weight);
    if let Some(skate) = &skate {
        total = total + skate.clone().mul_scalar(config.skate_weight);
    }
    let scalar = |t: &Tensor<1>| t.clone().into_scalar::<f32>();
    let terms = Stage2Terms {
        total: scalar(&total),
        main: scalar(&main),
        fk_pos: scalar(&fk_pos),
        fk_rot: scalar(&fk_rot),
        skate: skate.as_ref().map_or(0.0, scalar),
    };
    (total, terms)
}

/// The foot-contact term: the L1 distance between predicted and true horizontal ankle velocity
/// (metres per frame) where the true ankle is in contact on both frames, as a mean over every
/// ankle and frame pair of the batch (so that a batch split over threads sums to the whole).
/// `pos` and `truth` are `[B, F, J, 3]`, `contacts` `[B, F, 2]` (left, right ankle).
#[must_use]
pub fn skate_loss(
    target: &Target,
    pos: &Tensor<4>,
    truth: &Tensor<4>,
    contacts: Tensor<3>,
) -> Tensor<1> {
    let [_, f, _, _] = pos.dims();
    let ankles = crate::geometry::int_tensor(
        &[target.rig.landmarks[2], target.rig.landmarks[3]],
        &pos.device(),
    );
    let velocity = |x: &Tensor<4>| {
        let feet = x.clone().select(2, ankles.clone());
        feet.clone().narrow(1, 1, f - 1) - feet.narrow(1, 0, f - 1)
    };
    let error = (velocity(pos) - velocity(truth)).abs();
    let horizontal = error.clone().narrow(3, 0, 1) + error.narrow(3, 2, 1);
    let both =
        (contacts.clone().narrow(1, 1, f - 1) * contacts.narrow(1, 0, f - 1)).unsqueeze_dim::<4>(3);
    (horizontal * both).mean()
}

/// What a stage-II model folder records besides its weights.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Stage2Meta {
    pub config: InbetweenConfig,
    /// [`inbetween_core::Skeleton::topology_fingerprint`]: skeletons with the same joints and
    /// hierarchy (other bone lengths) can use the model too.
    pub target_topology: String,
    /// The stage-I model whose output it was trained on.
    pub stage1: String,
    /// The floor at cubic by familiarity it fills with (`"FROM:TO"` or `"off"`): training
    /// writes the recipe's ([`crate::recipe::FLOOR_AT_CUBIC`]), and a folder may keep its own,
    /// chosen on its validation. Absent (`None`, a folder saved before training recorded it):
    /// [`crate::recipe::FLOOR_AT_CUBIC_UNRECORDED`].
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "super::familiar::setting"
    )]
    pub floor_at_cubic: Option<Option<super::familiar::FloorAtCubic>>,
    /// The floor by doubt it fills with ([`super::Pcmrl::doubt_floor`]): training writes the
    /// recipe's ([`crate::recipe::DOUBT_FLOOR`]). Absent: off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub doubt_floor: Option<super::familiar::FloorAtCubic>,
    /// Which keys the doubt holds out ([`super::Pcmrl::held_out`]): training writes the
    /// recipe's ([`crate::recipe::HELD_OUT`]), so that a later recipe does not change how this
    /// model fills. Absent (a folder saved before it was recorded): the recipe's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_out: Option<super::HeldOut>,
    #[serde(flatten)]
    pub run: RunMeta,
}

impl StageMeta for Stage2Meta {
    const FORMAT: &'static str = META_FORMAT;
    fn run(&self) -> &RunMeta {
        &self.run
    }
}

/// Reads a stage-II model's metadata (any skeleton).
pub fn read_meta(dir: &Path) -> Result<Stage2Meta, ModelError> {
    checkpoint::read_meta(dir)
}

/// Stage II for the shared [`crate::trainer::Trainer`]: the in-betweener and its loss.
/// `Stage2<true>` runs every layer on every frame ([`stage2_loss`]'s `every_row`): the same
/// training for more work, kept as the reference for `train_bench` and the tests.
pub struct Stage2<const EVERY_ROW: bool = false>;

impl<const EVERY_ROW: bool> crate::trainer::Stage for Stage2<EVERY_ROW> {
    type Config = InbetweenConfig;
    type Model = Inbetweener;
    type Meta = Stage2Meta;
    type Batch = Stage2Batch;
    type Terms = Stage2Terms;
    const WEIGHTS_FILE: &'static str = WEIGHTS_FILE;

    fn new_model(config: &InbetweenConfig, num_valid: usize, device: &Device) -> Inbetweener {
        Inbetweener::new(config, num_valid, device)
    }
    fn weight_decay(config: &InbetweenConfig) -> f32 {
        config.weight_decay
    }
    fn learning_rate_at(config: &InbetweenConfig, step: usize, total_steps: usize) -> f64 {
        config.learning_rate_at(step, total_steps)
    }
    fn loss(
        model: &Inbetweener,
        config: &InbetweenConfig,
        target: &Target,
        batch: &Stage2Batch,
        _lr: f64,
        device: &Device,
    ) -> (Tensor<1>, Stage2Terms) {
        stage2_loss(model, config, target, batch, EVERY_ROW, device)
    }
    fn mean_terms(parts: &[(Stage2Terms, f32)]) -> Stage2Terms {
        Stage2Terms::weighted_mean(parts)
    }
    fn read_meta_for(dir: &Path, target: &Target) -> Result<Stage2Meta, ModelError> {
        let meta = read_meta(dir)?;
        check_skeleton(dir, &meta, &target.skeleton, true)?;
        Ok(meta)
    }
    fn config_of(meta: &Stage2Meta) -> &InbetweenConfig {
        &meta.config
    }
}

/// The stage-II trainer: the in-betweener with its optimizer.
pub type Stage2Trainer = crate::trainer::Trainer<Stage2>;

/// Refuses a skeleton the model was not trained for: `exact` asks for the same fingerprint,
/// otherwise the same joints and hierarchy are enough.
pub fn check_skeleton(
    dir: &Path,
    meta: &Stage2Meta,
    skeleton: &inbetween_core::Skeleton,
    exact: bool,
) -> Result<(), ModelError> {
    let fits = if exact {
        meta.run.target_fingerprint == skeleton.fingerprint()
    } else {
        meta.target_topology == skeleton.topology_fingerprint()
    };
    if fits {
        Ok(())
    } else {
        Err(meta.run.wrong_skeleton(dir, skeleton))
    }
}

/// A model directory's path for a skeleton in a model store: `STORE/<fingerprint>`.
#[must_use]
pub fn store_dir(store: &Path, skeleton: &inbetween_core::Skeleton) -> PathBuf {
    store.join(skeleton.fingerprint())
}

#[cfg(test)]
mod warp_tests {
    use super::*;
    use glam::{Quat, Vec3};

    #[test]
    fn a_time_warp_at_speed_one_is_the_window_and_faster_covers_more() {
        let clip = GlobalMotion {
            num_joints: 1,
            pos: (0..50).map(|t| Vec3::new(t as f32, 0.0, 0.0)).collect(),
            rot: (0..50)
                .map(|t| Quat::from_rotation_y(0.01 * t as f32))
                .collect(),
        };
        let same = time_warped(&clip, 10, 8, 1.0);
        assert_eq!(same.pos, clip.pos[10..18].to_vec());
        let fast = time_warped(&clip, 10, 8, 1.5);
        assert!((fast.pos[7].x - (10.0 + 7.0 * 1.5)).abs() < 1e-4);
        // Near the end the window moves back instead of running out.
        let end = time_warped(&clip, 45, 8, 2.0);
        assert!((end.pos[7].x - 49.0).abs() < 1e-4 && (end.pos[0].x - 35.0).abs() < 1e-4);
        assert!(end.rot.iter().all(|q| q.is_normalized()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stage2::model::BaseCurve;
    use crate::train::batch_rng;
    use glam::{Quat, Vec3};
    use inbetween_core::Clip;
    use inbetween_core::fixtures::test_humanoid;
    use inbetween_core::kinematics::fk_clip;

    /// A humanoid walking forward and swinging its limbs.
    pub(crate) fn swing_set(frames: usize) -> TargetMotionSet {
        let skeleton = test_humanoid();
        let n = skeleton.len();
        let mut root = Vec::new();
        let mut rot = Vec::new();
        for t in 0..frames {
            let s = t as f32 / 6.0;
            root.push(Vec3::new(0.0, 0.9 + 0.02 * s.sin(), 0.05 * s));
            for j in 0..n {
                let swing = if matches!(j, 5 | 8 | 11 | 14) {
                    0.6 * s.sin()
                } else {
                    0.1 * (s * 0.5).cos()
                };
                rot.push(Quat::from_rotation_x(swing));
            }
        }
        let clip = Clip::new(n, 30.0, root, rot).expect("clip");
        TargetMotionSet {
            clips: vec![("swing".into(), fk_clip(&skeleton, &clip))],
        }
    }

    #[test]
    fn a_step_split_over_threads_equals_the_whole_batch_step() {
        for skate_weight in [0.0, 1.0] {
            split_step_matches(InbetweenConfig {
                batch_clips: 5,
                skate_weight,
                ..InbetweenConfig::tiny()
            });
        }
    }

    fn split_step_matches(config: InbetweenConfig) {
        let set = swing_set(90);
        let target = Target::new(test_humanoid()).expect("target");
        let whole = Stage2Trainer::new(config.clone(), target.clone(), 3, &Device::flex());
        let mut split = Stage2Trainer::new(config.clone(), target.clone(), 3, &Device::flex());
        split.model = whole.model.clone();
        let (mut whole, mut split) = (whole.with_threads(1), split.with_threads(2));
        // The gradients: one part, or parts of 3 and 2 clips weighed by their shares. Adam's
        // first steps hardly depend on the gradient's scale, so they are compared directly.
        let batch =
            Stage2Batch::sample(&set, &target, &config, &mut batch_rng(5, 0)).expect("batch");
        crate::parallel::assert_split_gradients_match(&whole.model, &batch, |m, b| {
            stage2_loss(m, &config, &target, b, false, &whole.device)
        });
        // And whole training steps agree in their loss terms.
        for step in 0..2 {
            let batch = Stage2Batch::sample(&set, &target, &config, &mut batch_rng(5, step))
                .expect("batch");
            let (a, b) = (whole.train_step(&batch), split.train_step(&batch));
            assert!(
                (a.total - b.total).abs() < 1e-4 * a.total.abs().max(1.0),
                "{a:?} vs {b:?}"
            );
        }
    }

    #[test]
    fn the_key_rows_forward_gives_every_rows_loss_and_gradients() {
        let set = swing_set(90);
        let target = Target::new(test_humanoid()).expect("target");
        for config in [
            InbetweenConfig::tiny(),
            InbetweenConfig {
                base: BaseCurve::Blend,
                ..InbetweenConfig::tiny_delta()
            },
        ] {
            let trainer = Stage2Trainer::new(config.clone(), target.clone(), 3, &Device::flex());
            let batch =
                Stage2Batch::sample(&set, &target, &config, &mut batch_rng(9, 0)).expect("batch");
            // The windows hold different numbers of keys, so the key rows are padded.
            let counts: Vec<usize> = batch
                .samples
                .iter()
                .map(|s| s.keys.iter().filter(|&&k| k).count())
                .collect();
            assert!(counts.iter().any(|&c| c != counts[0]), "{counts:?}");
            let grads = |every_row| {
                let parts = [(batch.clone(), 1.0)];
                let (g, terms) = crate::parallel::gradients(&trainer.model, &parts, |m, b| {
                    stage2_loss(m, &config, &target, b, every_row, &trainer.device)
                });
                (
                    crate::parallel::flat_gradients(&trainer.model, &g),
                    terms[0],
                )
            };
            let ((keyed, a), (every, b)) = (grads(false), grads(true));
            assert!(
                (a.total - b.total).abs() < 1e-5 * a.total.abs().max(1.0),
                "{a:?} vs {b:?}"
            );
            let scale = every.iter().fold(0.0_f32, |m, g| m.max(g.abs()));
            let apart = crate::parallel::max_difference(&keyed, &every);
            assert!(
                scale > 1e-6 && apart < 1e-4 * scale,
                "gradients differ by {apart} of {scale}"
            );
        }
    }

    #[test]
    fn dropout_acts_in_the_training_loss() {
        let set = swing_set(90);
        let target = Target::new(test_humanoid()).expect("target");
        let loss = |dropout| {
            let config = InbetweenConfig {
                dropout,
                ..InbetweenConfig::tiny_delta()
            };
            let mut trainer =
                Stage2Trainer::new(config.clone(), target.clone(), 20, &Device::flex());
            let batch =
                Stage2Batch::sample(&set, &target, &config, &mut batch_rng(9, 0)).expect("batch");
            // A few steps first: the Δ variant's output layer starts at zero, so at first no
            // hidden value reaches the loss.
            for _ in 0..5 {
                trainer.train_step(&batch);
            }
            let parts = [(batch, 1.0)];
            let mut totals = Vec::new();
            for _ in 0..2 {
                let (_, terms) = crate::parallel::gradients(&trainer.model, &parts, |m, b| {
                    stage2_loss(m, &config, &target, b, false, &trainer.device)
                });
                totals.push(terms[0].total);
            }
            totals
        };
        let still = loss(0.0);
        assert_eq!(still[0], still[1], "no dropout: the same loss twice");
        let dropped = loss(0.5);
        assert_ne!(dropped[0], dropped[1], "dropout draws a new mask each time");
    }

    #[test]
    fn a_tiny_inbetweener_learns_each_variant() {
        let set = swing_set(90);
        let target = Target::new(test_humanoid()).expect("target");
        for (foq, residual, base, dropout) in [
            (true, false, BaseCurve::Lerp, 0.0),
            (true, true, BaseCurve::Lerp, 0.0),
            (true, true, BaseCurve::Cubic, 0.0),
            (true, true, BaseCurve::Blend, 0.0),
            (true, true, BaseCurve::Blend, 0.1),
            (false, false, BaseCurve::Lerp, 0.0),
        ] {
            // Few keys, so that the base (where the Δ variant starts) leaves something to learn.
            let config = InbetweenConfig {
                foq,
                residual,
                base,
                dropout,
                min_keys: 2,
                max_keys: 3,
                learning_rate: 1e-3,
                ..InbetweenConfig::tiny()
            };
            let steps = 30;
            let mut trainer =
                Stage2Trainer::new(config.clone(), target.clone(), steps, &Device::flex());
            let batch =
                Stage2Batch::sample(&set, &target, &config, &mut batch_rng(2, 0)).expect("batch");
            let first = trainer.train_step(&batch);
            let mut last = first;
            for _ in 1..steps {
                last = trainer.train_step(&batch);
            }
            assert!(first.total.is_finite() && last.total.is_finite());
            assert!(
                last.total < 0.8 * first.total,
                "foq {foq} residual {residual} base {base:?} dropout {dropout}: loss {first:?} → {last:?}"
            );
        }
    }

    /// On fresh batches (not one memorised batch) of a swing that LERP cannot follow between
    /// sparse keys, both variants must get below where they started: the model reads its keys.
    #[test]
    fn both_variants_learn_from_fresh_batches() {
        let set = swing_set(200);
        let target = Target::new(test_humanoid()).expect("target");
        for residual in [true, false] {
            let config = InbetweenConfig {
                window_frames: 24,
                min_keys: 2,
                max_keys: 3,
                d_model: 32,
                d_ff: 64,
                n_heads: 2,
                layers: [1, 1, 1],
                batch_clips: 8,
                learning_rate: 2e-3,
                warmup_steps: 10,
                residual,
                ..InbetweenConfig::cpu()
            };
            let steps = 300;
            let mut trainer =
                Stage2Trainer::new(config.clone(), target.clone(), steps, &Device::flex());
            let mut losses = Vec::new();
            for step in 0..steps {
                let batch = Stage2Batch::sample(&set, &target, &config, &mut batch_rng(9, step))
                    .expect("batch");
                losses.push(trainer.train_step(&batch).total);
            }
            let mean = |xs: &[f32]| xs.iter().sum::<f32>() / xs.len() as f32;
            let (first, last) = (mean(&losses[..10]), mean(&losses[steps - 10..]));
            assert!(last < 0.8 * first, "residual {residual}: {first} → {last}");
        }
    }

    /// The test humanoid standing still with its root `height` metres up (0.9: feet on the
    /// ground).
    fn standing_set(frames: usize, height: f32) -> TargetMotionSet {
        let skeleton = test_humanoid();
        let n = skeleton.len();
        let root = vec![Vec3::new(0.0, height, 0.0); frames];
        let clip = Clip::new(n, 30.0, root, vec![Quat::IDENTITY; frames * n]).expect("clip");
        TargetMotionSet {
            clips: vec![("stand".into(), fk_clip(&skeleton, &clip))],
        }
    }

    #[test]
    fn windows_flag_planted_feet_and_the_skate_term_measures_a_slide() {
        let target = Target::new(test_humanoid()).expect("target");
        let config = InbetweenConfig {
            rpa_gamma_m: 0.0,
            skate_weight: 1.0,
            ..InbetweenConfig::tiny()
        };
        let f = config.window_frames;
        let sample = |set: &TargetMotionSet| {
            Stage2Batch::sample(set, &target, &config, &mut batch_rng(3, 0)).expect("batch")
        };
        let standing = sample(&standing_set(40, 0.9));
        assert!(
            standing
                .samples
                .iter()
                .all(|s| s.contacts == vec![1.0; 2 * f])
        );
        let flying = sample(&standing_set(40, 1.5));
        assert!(
            flying
                .samples
                .iter()
                .all(|s| s.contacts == vec![0.0; 2 * f])
        );

        // The truth scores 0; the truth sliding 1 cm a frame along x scores 0.01 m a frame.
        let device = Device::flex();
        let s = &standing.samples[0];
        let j = target.rig.num_joints;
        let truth =
            Tensor::<4>::from_data(TensorData::new(s.target_pos.clone(), [1, f, j, 3]), &device);
        let contacts =
            Tensor::<3>::from_data(TensorData::new(s.contacts.clone(), [1, f, 2]), &device);
        let slide: Vec<f32> = (0..f)
            .flat_map(|t| (0..j).flat_map(move |_| [0.01 * t as f32, 0.0, 0.0]))
            .collect();
        let slide = Tensor::<4>::from_data(TensorData::new(slide, [1, f, j, 3]), &device);
        let score = |pos: &Tensor<4>| {
            skate_loss(&target, pos, &truth, contacts.clone()).into_scalar::<f32>()
        };
        assert!(score(&truth).abs() < 1e-7);
        assert!((score(&(truth.clone() + slide)) - 0.01).abs() < 1e-6);

        // In training, the term is logged, and a tiny model lowers the loss with it.
        let walk = swing_set(90);
        let mut trainer = Stage2Trainer::new(config.clone(), target.clone(), 30, &Device::flex());
        let batch =
            Stage2Batch::sample(&walk, &target, &config, &mut batch_rng(2, 0)).expect("batch");
        let first = trainer.train_step(&batch);
        let mut last = first;
        for _ in 1..30 {
            last = trainer.train_step(&batch);
        }
        assert!(
            first.skate.is_finite() && last.total < 0.8 * first.total,
            "{first:?} → {last:?}"
        );
    }

    #[test]
    fn the_loss_of_the_truth_is_zero() {
        // With the targets as the prediction, every term vanishes: the FK and rebuild agree
        // with the data pipeline.
        let set = swing_set(40);
        let target = Target::new(test_humanoid()).expect("target");
        let config = InbetweenConfig::tiny();
        let batch =
            Stage2Batch::sample(&set, &target, &config, &mut batch_rng(4, 0)).expect("batch");
        let device = Device::flex();
        let s = &batch.samples[0];
        let v = target.rig.valid.len();
        let f = batch.frames;
        let out = Tensor::<3>::from_data(
            TensorData::new(s.target.clone(), [1, f, output_width(v)]),
            &device,
        );
        let g0: Vec<f32> = s.g0.iter().flat_map(|&q| quat_to_wxyz(q)).collect();
        let g0 = Tensor::<4>::from_data(TensorData::new(g0, [1, 1, v, 4]), &device);
        let rot = quat_mul(
            &quat_normalize(out.clone().narrow(2, 3, 4 * v).reshape([1, f, v, 4])),
            &g0,
        );
        let pos = target
            .rig
            .fk(out.narrow(2, 0, 3), &target.rig.all_rotations(rot.clone()));
        let expected_pos = Tensor::<4>::from_data(
            TensorData::new(s.target_pos.clone(), [1, f, target.rig.num_joints, 3]),
            &device,
        );
        let expected_rot = Tensor::<4>::from_data(
            TensorData::new(s.target_global.clone(), [1, f, v, 4]),
            &device,
        );
        let dp: f32 = (pos - expected_pos).abs().max().into_scalar::<f32>();
        let dq: f32 = (rot - expected_rot).abs().max().into_scalar::<f32>();
        assert!(dp < 1e-4 && dq < 1e-4, "{dp} {dq}");
    }
}
