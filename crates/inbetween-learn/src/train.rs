//! Stage-I training: random windows of source clips → point clouds → decoder → FK and sampling on
//! the target → KNN loss → AdamW step; checkpoints through [`crate::checkpoint`].
//!
//! The data side ([`SourceSet`], [`Batch`]) is plain Rust on the core; only [`Trainer`] touches
//! tensors.

use std::path::Path;

use burn::tensor::{Device, Tensor, TensorData};
use glam::{Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::geometry::quat_normalize;
use super::loss::{CloudGroups, LossInput, LossTerms, LossWeights, knn_loss};
use super::model::{DecoderConfig, POINT_FEATURES, PointDecoder};
use crate::checkpoint::{self, ModelError, RunMeta, StageMeta};
use crate::copied_pose::PoseCopy;
pub use crate::target::Target;
use inbetween_core::body_map::BodyMap;
use inbetween_core::kinematics::{GlobalMotion, fk_clip};
use inbetween_core::pointcloud::{PointDraws, sample_clip};
use inbetween_core::{Anatomy, Clip, Skeleton};

/// Frame rate every clip is resampled to (METHOD §6).
pub const TRAIN_FPS: f32 = 30.0;

/// One source skeleton and its prepared anatomy.
#[derive(Clone, Debug)]
pub struct SourceSkeleton {
    pub skeleton: Skeleton,
    pub anatomy: Anatomy,
}

/// Source motion at 30 fps, as global motion ready to be windowed.
#[derive(Clone, Debug, Default)]
pub struct SourceSet {
    pub skeletons: Vec<SourceSkeleton>,
    /// (skeleton index, name, global motion at [`TRAIN_FPS`]).
    pub clips: Vec<(usize, String, GlobalMotion)>,
}

/// Why a source skeleton cannot be read as a body.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error(transparent)]
    Anatomy(#[from] inbetween_core::anatomy::AnatomyError),
    #[error("its body map: {0}")]
    BodyMap(#[from] inbetween_core::body_map::BodyMapError),
    #[error(transparent)]
    Limit(#[from] inbetween_core::limits::LimitError),
}

impl SourceSet {
    /// Adds a clip of a skeleton (resampled to 30 fps; skipped when shorter than `min_frames`),
    /// the skeleton read with `map` when given, else with the anatomy's guess. Returns whether
    /// it was kept.
    pub fn add(
        &mut self,
        skeleton: &Skeleton,
        clip: &Clip,
        name: &str,
        min_frames: usize,
        map: Option<&BodyMap>,
    ) -> Result<bool, SourceError> {
        let fingerprint = skeleton.fingerprint();
        let index = match self
            .skeletons
            .iter()
            .position(|s| s.skeleton.fingerprint() == fingerprint)
        {
            Some(i) => i,
            None => {
                let anatomy = match map {
                    Some(map) => Anatomy::from_body_map(skeleton, map)?,
                    None => Anatomy::analyse(skeleton)?,
                };
                self.skeletons.push(SourceSkeleton {
                    skeleton: skeleton.clone(),
                    anatomy,
                });
                self.skeletons.len() - 1
            }
        };
        let clip = if (clip.fps() - TRAIN_FPS).abs() > 1e-3 {
            clip.resampled(TRAIN_FPS)?
        } else {
            clip.clone()
        };
        if clip.frames() < min_frames {
            return Ok(false);
        }
        self.clips
            .push((index, name.to_string(), fk_clip(skeleton, &clip)));
        Ok(true)
    }

    /// Total frames of all clips.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.clips.iter().map(|c| c.2.frames()).sum()
    }
}

/// A window of global motion, turned about the vertical axis by `yaw`.
#[must_use]
pub fn window_of(global: &GlobalMotion, start: usize, frames: usize, yaw: f32) -> GlobalMotion {
    let n = global.num_joints;
    let turn = Quat::from_rotation_y(yaw);
    let range = start * n..(start + frames) * n;
    GlobalMotion {
        num_joints: n,
        pos: global.pos[range.clone()]
            .iter()
            .map(|&p| turn * p)
            .collect(),
        rot: global.rot[range].iter().map(|&q| turn * q).collect(),
    }
}

/// One training batch, built on the CPU.
#[derive(Clone)]
pub struct Batch {
    pub clips: usize,
    pub frames: usize,
    /// Source clouds `[B, F, Ns, 3+5]`, centred per clip.
    pub features: Vec<f32>,
    /// Source positions `[B, F, Ns, 3]`.
    pub source_pos: Vec<f32>,
    pub source_groups: Vec<Vec<inbetween_core::BodyGroup>>,
    /// Draws on the target for the predicted clouds, one per clip.
    pub pred_draws: Vec<PointDraws>,
    /// Source hands and feet, centred `[B, F, 4, 3]`.
    pub source_end_effectors: Vec<f32>,
    /// Each clip's window of source motion (turned) and the centre subtracted from its cloud.
    pub windows: Vec<(GlobalMotion, Vec3)>,
    /// Draws on the target for the self-rebuild term's input clouds, one per clip (empty when
    /// the term is off).
    pub self_draws: Vec<PointDraws>,
    /// The copied-pose term's input: each clip's window copied onto the target and sampled there,
    /// as clouds `[B, F, Ns, 3+5]` centred per clip, and the copied joint positions less that
    /// centre `[B, F, J, 3]` (both empty when the term is off).
    pub copied_features: Vec<f32>,
    pub copied_pos: Vec<f32>,
}

impl Batch {
    /// The clips in `range`, as a batch of their own.
    #[must_use]
    pub fn part(&self, range: std::ops::Range<usize>) -> Self {
        let per_clip = |v: &[f32]| v.len() / self.clips.max(1);
        let cut = |v: &[f32]| v[range.start * per_clip(v)..range.end * per_clip(v)].to_vec();
        Self {
            clips: range.len(),
            frames: self.frames,
            features: cut(&self.features),
            source_pos: cut(&self.source_pos),
            source_groups: self.source_groups[range.clone()].to_vec(),
            pred_draws: self.pred_draws[range.clone()].to_vec(),
            source_end_effectors: cut(&self.source_end_effectors),
            windows: self.windows[range.clone()].to_vec(),
            self_draws: self
                .self_draws
                .get(range.clone())
                .map_or_else(Vec::new, <[_]>::to_vec),
            copied_features: cut(&self.copied_features),
            copied_pos: cut(&self.copied_pos),
        }
    }

    /// Random windows of random clips (uniform over frames), random yaw, fresh draws per clip.
    pub fn sample(
        set: &SourceSet,
        target: &Target,
        config: &DecoderConfig,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let f = config.window_frames;
        let ns = config.source_points;
        let total: usize = set.clips.iter().map(|c| c.2.frames() + 1 - f).sum();
        let mut batch = Self {
            clips: config.batch_clips,
            frames: f,
            features: Vec::with_capacity(config.batch_clips * f * ns * POINT_FEATURES),
            source_pos: Vec::with_capacity(config.batch_clips * f * ns * 3),
            source_groups: Vec::new(),
            pred_draws: Vec::new(),
            source_end_effectors: Vec::new(),
            windows: Vec::new(),
            self_draws: Vec::new(),
            copied_features: Vec::new(),
            copied_pos: Vec::new(),
        };
        for _ in 0..config.batch_clips {
            // A start uniform over every possible window of every clip.
            let mut r = rng.random_range(0..total.max(1));
            let (mut clip, mut start) = (0, 0);
            for (i, c) in set.clips.iter().enumerate() {
                let starts = c.2.frames() + 1 - f;
                if r < starts {
                    (clip, start) = (i, r);
                    break;
                }
                r -= starts;
            }
            let (skel_index, _, global) = &set.clips[clip];
            let src = &set.skeletons[*skel_index];
            let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let window = window_of(global, start, f, yaw);
            let draws = PointDraws::sample(&src.anatomy, ns, config.sigma_m, rng.random())
                .expect("source skeletons were checked when loaded");
            let cloud = sample_clip(&src.skeleton, &src.anatomy, &window, &draws)
                .expect("draws belong to this skeleton");
            batch.features.extend(cloud.features());
            batch
                .source_pos
                .extend(cloud.pos.iter().flat_map(|p| p.to_array()));
            let effectors = effector_joints(&src.anatomy, config);
            for t in 0..f {
                for &j in &effectors {
                    batch
                        .source_end_effectors
                        .extend((window.frame_pos(t)[j] - cloud.centre).to_array());
                }
            }
            batch.source_groups.push(draws.group.clone());
            batch.windows.push((window, cloud.centre));
            batch.pred_draws.push(
                PointDraws::sample(
                    &target.anatomy,
                    config.prediction_points,
                    config.sigma_m,
                    rng.random(),
                )
                .expect("the target was checked when loaded"),
            );
            // Drawn only when the term is on, so that runs without it keep their batches.
            if config.self_rebuild_weight > 0.0 {
                batch.self_draws.push(
                    PointDraws::sample(&target.anatomy, ns, config.sigma_m, rng.random())
                        .expect("the target was checked when loaded"),
                );
            }
            // Likewise.
            if config.copied_pose_weight > 0.0 {
                let copy = PoseCopy::new(
                    &src.skeleton,
                    &src.anatomy,
                    &target.skeleton,
                    &target.anatomy,
                );
                let copied = copy.copy(&batch.windows.last().expect("pushed above").0);
                let draws = PointDraws::sample(&target.anatomy, ns, config.sigma_m, rng.random())
                    .expect("the target was checked when loaded");
                let cloud = sample_clip(&target.skeleton, &target.anatomy, &copied, &draws)
                    .expect("draws belong to the target");
                batch.copied_features.extend(cloud.features());
                batch.copied_pos.extend(
                    copied
                        .pos
                        .iter()
                        .flat_map(|&p| (p - cloud.centre).to_array()),
                );
            }
        }
        batch
    }
}

impl crate::parallel::Parts for Batch {
    fn parts(&self, threads: usize) -> Vec<(Self, f32)> {
        let n = self.clips.max(1) as f32;
        crate::parallel::split_ranges(self.clips, threads)
            .into_iter()
            .map(|r| {
                let share = r.len() as f32 / n;
                (self.part(r), share)
            })
            .collect()
    }
}

/// What a stage-I model folder records besides its weights.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelMeta {
    pub config: DecoderConfig,
    pub target_file: String,
    #[serde(flatten)]
    pub run: RunMeta,
}

impl StageMeta for ModelMeta {
    const FORMAT: &'static str = META_FORMAT;
    fn run(&self) -> &RunMeta {
        &self.run
    }
}

pub const META_FORMAT: &str = "inbetween-stage1-v1";
pub const WEIGHTS_FILE: &str = "decoder.safetensors";

/// Stage I for the shared [`crate::trainer::Trainer`]: the point-cloud decoder and its KNN loss,
/// the end-effector and velocity terms ramped in with the learning-rate warm-up.
pub struct Stage1;

impl crate::trainer::Stage for Stage1 {
    type Config = DecoderConfig;
    type Model = PointDecoder;
    type Meta = ModelMeta;
    type Batch = Batch;
    type Terms = LossTerms;
    const WEIGHTS_FILE: &'static str = WEIGHTS_FILE;

    fn new_model(config: &DecoderConfig, num_valid: usize, device: &Device) -> PointDecoder {
        PointDecoder::new(config, num_valid, device)
    }
    fn weight_decay(config: &DecoderConfig) -> f32 {
        config.weight_decay
    }
    fn learning_rate_at(config: &DecoderConfig, step: usize, total_steps: usize) -> f64 {
        config.learning_rate_at(step, total_steps)
    }
    fn loss(
        model: &PointDecoder,
        config: &DecoderConfig,
        target: &Target,
        batch: &Batch,
        lr: f64,
        device: &Device,
    ) -> (Tensor<1>, LossTerms) {
        let ramp = (lr / config.learning_rate) as f32;
        forward_loss(model, config, target, batch, ramp, device)
    }
    fn mean_terms(parts: &[(LossTerms, f32)]) -> LossTerms {
        LossTerms::weighted_mean(parts)
    }
    fn read_meta_for(dir: &Path, target: &Target) -> Result<ModelMeta, ModelError> {
        read_meta(dir, &target.skeleton)
    }
    fn config_of(meta: &ModelMeta) -> &DecoderConfig {
        &meta.config
    }
}

/// The stage-I trainer: the decoder with its optimizer.
pub type Trainer = crate::trainer::Trainer<Stage1>;

/// Reads a stage-I model's metadata (any skeleton).
pub fn read_meta_any(dir: &Path) -> Result<ModelMeta, ModelError> {
    checkpoint::read_meta(dir)
}

/// Reads a stage-I model's metadata and checks that it was trained for `target`.
pub fn read_meta(dir: &Path, target: &Skeleton) -> Result<ModelMeta, ModelError> {
    let meta = read_meta_any(dir)?;
    meta.run.check_target(dir, target)?;
    Ok(meta)
}

/// Decoder → FK → sampling on the target → KNN loss, for one batch; with the self-rebuild term
/// when the configuration weighs it.
#[must_use]
pub fn forward_loss(
    model: &PointDecoder,
    config: &DecoderConfig,
    target: &Target,
    batch: &Batch,
    normalised_weight: f32,
    device: &Device,
) -> (Tensor<1>, LossTerms) {
    let (b, f, ns) = (batch.clips, batch.frames, config.source_points);
    let features = Tensor::<4>::from_data(
        TensorData::new(batch.features.clone(), [b, f, ns, POINT_FEATURES]),
        device,
    );
    let out = model.forward(features, config);
    let (mut loss, mut terms, pose) =
        loss_and_pose(out, config, target, batch, normalised_weight, device);
    let weight = config.self_rebuild_weight;
    if weight > 0.0 && batch.self_draws.len() == b {
        let rebuild = self_rebuild_loss(model, config, target, &pose, &batch.self_draws);
        terms.self_rebuild = rebuild.clone().into_scalar::<f32>();
        terms.total += weight * terms.self_rebuild;
        loss = loss + rebuild.mul_scalar(weight);
    }
    let weight = config.copied_pose_weight;
    if weight > 0.0 && !batch.copied_pos.is_empty() {
        let copied = copied_pose_loss(model, config, target, batch, device);
        terms.copied_pose = copied.clone().into_scalar::<f32>();
        terms.total += weight * terms.copied_pose;
        loss = loss + copied.mul_scalar(weight);
    }
    (loss, terms)
}

/// The copied-pose term (beyond the paper): the batch's windows copied onto the target
/// ([`crate::copied_pose`]) and sampled there are decoded; the mean L1 distance (metres) of the
/// decoded joints from the copied ones.
#[must_use]
pub fn copied_pose_loss(
    model: &PointDecoder,
    config: &DecoderConfig,
    target: &Target,
    batch: &Batch,
    device: &Device,
) -> Tensor<1> {
    let (b, f, ns) = (batch.clips, batch.frames, config.source_points);
    let features = Tensor::<4>::from_data(
        TensorData::new(batch.copied_features.clone(), [b, f, ns, POINT_FEATURES]),
        device,
    );
    let out = model.forward(features, config);
    let pose = target_pose(out.root_pos, out.raw_quats, target);
    let want = Tensor::<4>::from_data(
        TensorData::new(batch.copied_pos.clone(), [b, f, target.skeleton.len(), 3]),
        device,
    );
    (pose.pos - want).abs().mean()
}

/// A predicted pose on the target: joint positions `[B, F, J, 3]` and global rotations
/// `[B, F, J, 4]`.
pub struct TargetPose {
    pub pos: Tensor<4>,
    pub rot: Tensor<4>,
}

/// FK of the decoder's output on the target.
#[must_use]
pub fn target_pose(root_pos: Tensor<3>, raw_quats: Tensor<4>, target: &Target) -> TargetPose {
    let rot = target.rig.all_rotations(quat_normalize(raw_quats));
    let pos = target.rig.fk(root_pos, &rot);
    TargetPose { pos, rot }
}

/// The self-rebuild term (beyond the paper): the prediction, held fixed, is sampled into a cloud
/// on the target with `draws` and decoded again; the mean L1 distance (metres) of the second
/// pose's joints from the first's.
#[must_use]
pub fn self_rebuild_loss(
    model: &PointDecoder,
    config: &DecoderConfig,
    target: &Target,
    pose: &TargetPose,
    draws: &[PointDraws],
) -> Tensor<1> {
    let (pos, rot) = (pose.pos.clone().detach(), pose.rot.clone().detach());
    let (features, centre) = target.rig.cloud_features(&pos, &rot, draws);
    let again = model.forward(features, config);
    let again = target_pose(again.root_pos, again.raw_quats, target);
    (again.pos - (pos - centre)).abs().mean()
}

/// FK → sampling on the target → KNN loss of a prediction (the decoder's, or any other: an
/// oracle that knows the true motion gives the loss's floor at these point counts).
#[must_use]
pub fn prediction_loss(
    out: super::model::DecoderOutput,
    config: &DecoderConfig,
    target: &Target,
    batch: &Batch,
    normalised_weight: f32,
    device: &Device,
) -> (Tensor<1>, LossTerms) {
    let (loss, terms, _) = loss_and_pose(out, config, target, batch, normalised_weight, device);
    (loss, terms)
}

/// [`prediction_loss`], also returning the pose.
fn loss_and_pose(
    out: super::model::DecoderOutput,
    config: &DecoderConfig,
    target: &Target,
    batch: &Batch,
    normalised_weight: f32,
    device: &Device,
) -> (Tensor<1>, LossTerms, TargetPose) {
    let pose = target_pose(out.root_pos, out.raw_quats.clone(), target);
    let (b, f, ns) = (batch.clips, batch.frames, config.source_points);
    let source = Tensor::<4>::from_data(
        TensorData::new(batch.source_pos.clone(), [b, f, ns, 3]),
        device,
    );
    let pred = target
        .rig
        .sample_points(&pose.pos, &pose.rot, &batch.pred_draws);
    let source_groups: Vec<&[inbetween_core::BodyGroup]> =
        batch.source_groups.iter().map(Vec::as_slice).collect();
    let pred_groups: Vec<&[inbetween_core::BodyGroup]> = batch
        .pred_draws
        .iter()
        .map(|d| d.group.as_slice())
        .collect();
    let source_groups = CloudGroups::new(&source_groups, device);
    let pred_groups = CloudGroups::new(&pred_groups, device);
    let end_effectors = (config.end_effector_weight > 0.0).then(|| {
        let joints = effector_joints(&target.anatomy, config);
        let ee = super::geometry::int_tensor(&joints, device);
        let src = Tensor::<4>::from_data(
            TensorData::new(batch.source_end_effectors.clone(), [b, f, joints.len(), 3]),
            device,
        );
        (src, pose.pos.clone().select(2, ee))
    });
    let (loss, terms) = knn_loss(
        LossInput {
            source,
            source_groups: &source_groups,
            pred,
            pred_groups: &pred_groups,
            raw_quats: out.raw_quats,
            end_effectors,
        },
        &LossWeights {
            k_neighbours: config.k_neighbours,
            normalised: normalised_weight,
            quat_norm: 0.01,
            end_effector: config.end_effector_weight,
        },
    );
    (loss, terms, pose)
}

/// The joints the end-effector term compares on a skeleton: hands and feet or ankles, then the
/// pelvis and the head with [`DecoderConfig::end_effector_torso`].
#[must_use]
pub fn effector_joints(anatomy: &Anatomy, config: &DecoderConfig) -> Vec<usize> {
    let mut joints = if config.end_effector_ankles {
        anatomy.end_effectors.landmarks()
    } else {
        anatomy.end_effectors.all()
    }
    .to_vec();
    if config.end_effector_torso {
        joints.extend([anatomy.pelvis, anatomy.head]);
    }
    joints
}

/// A deterministic RNG for a run and step (so that `--resume` continues with fresh batches).
#[must_use]
pub fn batch_rng(seed: u64, step: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_core::fixtures::test_humanoid;

    /// A swinging walk of a skeleton of `n` joints (the test humanoid's or a scaled one).
    fn swing_clip(n: usize, frames: usize) -> Clip {
        let mut root = Vec::new();
        let mut rot = Vec::new();
        for t in 0..frames {
            let s = t as f32 / 10.0;
            root.push(Vec3::new(0.0, 0.9, 0.3 * s));
            for j in 0..n {
                let swing = if matches!(j, 5 | 8 | 11 | 14) {
                    0.6 * s.sin()
                } else {
                    0.0
                };
                rot.push(Quat::from_rotation_x(swing));
            }
        }
        Clip::new(n, 30.0, root, rot).expect("clip")
    }

    /// A few seconds of a swinging humanoid, as source motion.
    fn source_set(frames: usize) -> SourceSet {
        let skeleton = test_humanoid();
        let clip = swing_clip(skeleton.len(), frames);
        let mut set = SourceSet::default();
        assert!(
            set.add(&skeleton, &clip, "swing", 8, None)
                .expect("humanoid")
        );
        set
    }

    #[test]
    fn the_self_rebuild_input_is_the_cloud_sampled_on_the_cpu() {
        let target = Target::new(test_humanoid().scaled(1.1)).expect("target");
        let frames = 6;
        let global = fk_clip(&target.skeleton, &swing_clip(target.skeleton.len(), frames));
        let draws: Vec<_> = (0..2)
            .map(|seed| PointDraws::sample(&target.anatomy, 24, 0.02, seed).expect("draws"))
            .collect();
        let device = Device::flex();
        let j = target.skeleton.len();
        let pos: Vec<f32> = global.pos.iter().flat_map(|p| p.to_array()).collect();
        let rot: Vec<f32> = global
            .rot
            .iter()
            .flat_map(|q| [q.w, q.x, q.y, q.z])
            .collect();
        let two = |v: Vec<f32>, c: usize| {
            Tensor::<4>::from_data(TensorData::new(v.repeat(2), [2, frames, j, c]), &device)
        };
        let (features, centre) = target
            .rig
            .cloud_features(&two(pos, 3), &two(rot, 4), &draws);
        let features: Vec<f32> = features.into_data().try_to_vec::<f32>().expect("f32");
        let centre: Vec<f32> = centre.into_data().try_to_vec::<f32>().expect("f32");
        let per_clip = features.len() / 2;
        for (c, d) in draws.iter().enumerate() {
            let cloud = sample_clip(&target.skeleton, &target.anatomy, &global, d).expect("cloud");
            let cpu = cloud.features();
            assert_eq!(cpu.len(), per_clip);
            for (a, b) in features[c * per_clip..(c + 1) * per_clip].iter().zip(&cpu) {
                assert!((a - b).abs() < 1e-5, "{a} vs {b}");
            }
            let got = Vec3::from_slice(&centre[3 * c..3 * c + 3]);
            assert!(
                got.distance(cloud.centre) < 1e-5,
                "{got} vs {}",
                cloud.centre
            );
        }
    }

    #[test]
    fn a_tiny_decoder_learns_with_the_self_rebuild_term() {
        let set = source_set(60);
        let target = Target::new(test_humanoid().scaled(1.1)).expect("target");
        let config = DecoderConfig {
            self_rebuild_weight: 1.0,
            ..DecoderConfig::tiny()
        };
        let steps = 25;
        let mut trainer = Trainer::new(config.clone(), target.clone(), steps, &Device::flex());
        let batch = Batch::sample(&set, &target, &config, &mut batch_rng(1, 0));
        assert_eq!(batch.self_draws.len(), config.batch_clips);
        let first = trainer.train_step(&batch);
        let mut last = first;
        for _ in 1..steps {
            last = trainer.train_step(&batch);
        }
        for t in [first, last] {
            assert!(t.total.is_finite() && t.self_rebuild.is_finite() && t.self_rebuild > 0.0);
        }
        assert!(last.total < 0.7 * first.total, "loss {first:?} → {last:?}");
        // Off, the batch draws nothing for it and the term is zero.
        let off = DecoderConfig::tiny();
        let batch = Batch::sample(&set, &target, &off, &mut batch_rng(1, 0));
        assert!(batch.self_draws.is_empty());
        let mut trainer = Trainer::new(off, target, steps, &Device::flex());
        assert_eq!(trainer.train_step(&batch).self_rebuild, 0.0);
    }

    #[test]
    fn a_tiny_decoder_learns_with_the_copied_pose_term() {
        let set = source_set(60);
        let target = Target::new(test_humanoid().scaled(1.1)).expect("target");
        let config = DecoderConfig {
            copied_pose_weight: 1.0,
            ..DecoderConfig::tiny()
        };
        let steps = 25;
        let mut trainer = Trainer::new(config.clone(), target.clone(), steps, &Device::flex());
        let batch = Batch::sample(&set, &target, &config, &mut batch_rng(1, 0));
        let (b, f, j) = (
            config.batch_clips,
            config.window_frames,
            target.skeleton.len(),
        );
        assert_eq!(batch.copied_pos.len(), b * f * j * 3);
        assert_eq!(
            batch.copied_features.len(),
            b * f * config.source_points * POINT_FEATURES
        );
        let first = trainer.train_step(&batch);
        let mut last = first;
        for _ in 1..steps {
            last = trainer.train_step(&batch);
        }
        for t in [first, last] {
            assert!(t.total.is_finite() && t.copied_pose.is_finite() && t.copied_pose > 0.0);
        }
        assert!(
            last.copied_pose < 0.7 * first.copied_pose,
            "{first:?} → {last:?}"
        );
        assert!(last.total < 0.7 * first.total, "loss {first:?} → {last:?}");
        // Off, the batch holds nothing for it and the term is 0.
        let off = DecoderConfig::tiny();
        let plain = Batch::sample(&set, &target, &off, &mut batch_rng(1, 0));
        assert!(plain.copied_pos.is_empty() && plain.copied_features.is_empty());
        let mut trainer = Trainer::new(off, target, steps, &Device::flex());
        assert_eq!(trainer.train_step(&plain).copied_pose, 0.0);
    }

    #[test]
    fn the_torso_term_compares_the_pelvis_and_head_and_a_tiny_decoder_learns_with_it() {
        let set = source_set(60);
        let target = Target::new(test_humanoid().scaled(1.1)).expect("target");
        let config = DecoderConfig {
            end_effector_weight: 0.3,
            end_effector_torso: true,
            ..DecoderConfig::tiny()
        };
        let joints = effector_joints(&target.anatomy, &config);
        let limbs = target.anatomy.end_effectors.landmarks();
        assert_eq!(
            joints,
            [&limbs[..], &[target.anatomy.pelvis, target.anatomy.head]].concat()
        );
        let batch = Batch::sample(&set, &target, &config, &mut batch_rng(1, 0));
        assert_eq!(
            batch.source_end_effectors.len(),
            config.batch_clips * config.window_frames * 6 * 3
        );
        let steps = 25;
        let mut trainer = Trainer::new(config, target, steps, &Device::flex());
        let first = trainer.train_step(&batch);
        let mut last = first;
        for _ in 1..steps {
            last = trainer.train_step(&batch);
        }
        assert!(first.end_effector > 0.0 && last.end_effector.is_finite());
        assert!(last.total < 0.7 * first.total, "loss {first:?} → {last:?}");
    }

    #[test]
    fn a_tiny_decoder_learns() {
        let set = source_set(60);
        let target = Target::new(test_humanoid().scaled(1.1)).expect("target");
        let config = DecoderConfig::tiny();
        let steps = 25;
        let mut trainer = Trainer::new(config.clone(), target.clone(), steps, &Device::flex());
        // One fixed batch: the loss on it must fall.
        let batch = Batch::sample(&set, &target, &config, &mut batch_rng(1, 0));
        let first = trainer.train_step(&batch).total;
        let mut last = first;
        for _ in 1..steps {
            last = trainer.train_step(&batch).total;
        }
        assert!(first.is_finite() && last.is_finite());
        assert!(last < 0.7 * first, "loss {first} → {last}");
    }

    #[test]
    fn a_step_split_over_threads_equals_the_whole_batch_step() {
        for (self_rebuild_weight, end_effector_torso, copied_pose_weight) in [
            (0.0, false, 0.0),
            (1.0, false, 0.0),
            (0.0, true, 0.0),
            (0.0, false, 1.0),
        ] {
            split_step_matches(DecoderConfig {
                batch_clips: 5, // parts of 3 and 2 clips: the shares must weigh them
                self_rebuild_weight,
                copied_pose_weight,
                end_effector_weight: 0.3,
                end_effector_torso,
                ..DecoderConfig::tiny()
            });
        }
    }

    fn split_step_matches(config: DecoderConfig) {
        let set = source_set(60);
        let target = Target::new(test_humanoid().scaled(1.1)).expect("target");
        let whole = Trainer::new(config.clone(), target.clone(), 3, &Device::flex());
        let mut split = Trainer::new(config.clone(), target.clone(), 3, &Device::flex());
        split.model = whole.model.clone();
        let (mut whole, mut split) = (whole.with_threads(1), split.with_threads(2));
        // The gradients: one part, or parts of 3 and 2 clips weighed by their shares. Adam's
        // first steps hardly depend on the gradient's scale, so they are compared directly.
        let batch = Batch::sample(&set, &target, &config, &mut batch_rng(4, 0));
        crate::parallel::assert_split_gradients_match(&whole.model, &batch, |m, b| {
            forward_loss(m, &config, &target, b, 1.0, &whole.device)
        });
        // And whole training steps agree in their loss terms.
        for step in 0..2 {
            let batch = Batch::sample(&set, &target, &config, &mut batch_rng(4, step));
            let (a, b) = (whole.train_step(&batch), split.train_step(&batch));
            assert!(
                (a.total - b.total).abs() < 1e-4 * a.total.abs().max(1.0),
                "{a:?} vs {b:?}"
            );
        }
    }

    #[test]
    fn a_tiny_point_transformer_decoder_learns() {
        let set = source_set(60);
        let target = Target::new(test_humanoid().scaled(1.1)).expect("target");
        let config = DecoderConfig {
            encoder: super::super::model::PointEncoder::PointTransformer,
            point_widths: vec![16, 24, 32],
            ..DecoderConfig::tiny()
        };
        let steps = 25;
        let mut trainer = Trainer::new(config.clone(), target.clone(), steps, &Device::flex());
        let batch = Batch::sample(&set, &target, &config, &mut batch_rng(1, 0));
        let first = trainer.train_step(&batch).total;
        let mut last = first;
        for _ in 1..steps {
            last = trainer.train_step(&batch).total;
        }
        assert!(first.is_finite() && last.is_finite());
        assert!(last < 0.7 * first, "loss {first} → {last}");
    }

    #[test]
    fn weights_round_trip_and_refuse_another_skeleton() {
        let dir = std::env::temp_dir().join(format!("inbetween-stage1-{}", std::process::id()));
        let target = Target::new(test_humanoid()).expect("target");
        let trainer = Trainer::new(DecoderConfig::tiny(), target.clone(), 1, &Device::flex());
        let meta = ModelMeta {
            config: trainer.config.clone(),
            target_file: "test".into(),
            run: crate::checkpoint::RunMeta {
                format: META_FORMAT.into(),
                target_fingerprint: target.skeleton.fingerprint(),
                target_skeleton: inbetween_core::skeleton::SkeletonRecord::of(&target.skeleton),
                sources: vec![],
                source_clips: 0,
                source_frames: 0,
                step: 0,
                total_steps: 1,
                seed: 0,
                train_secs: 0.0,
                last_loss: None,
                body_map: None,
            },
        };
        trainer.save(&dir, &meta).expect("save");
        let other = test_humanoid().scaled(1.2);
        assert!(matches!(
            read_meta(&dir, &other),
            Err(ModelError::WrongSkeleton { .. })
        ));
        let mut again = Trainer::new(DecoderConfig::tiny(), target.clone(), 1, &Device::flex());
        again.resume(&dir).expect("resume");
        let skeleton = read_meta(&dir, &target.skeleton)
            .expect("meta")
            .run
            .target_skeleton
            .skeleton()
            .expect("skeleton");
        assert_eq!(skeleton.fingerprint(), target.skeleton.fingerprint());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
