//! Stage-I training: random windows of source clips → point clouds → decoder → FK and sampling on
//! the target → KNN loss → AdamW step; checkpoints as safetensors plus a JSON metadata file.
//!
//! The data side ([`SourceSet`], [`Batch`]) is plain Rust on the core; only [`Trainer`] touches
//! tensors.

use std::path::{Path, PathBuf};

use burn::grad_clipping::GradientClippingConfig;
use burn::module::Module;
use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::store::{ModuleSnapshot, SafetensorsStore};
use burn::tensor::{Device, Tensor, TensorData};
use glam::{Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::geometry::{Rig, quat_normalize};
use super::loss::{CloudGroups, LossInput, LossTerms, LossWeights, knn_loss};
use super::model::{DecoderConfig, POINT_FEATURES, PointDecoder};
use crate::core::kinematics::{GlobalMotion, fk_clip};
use crate::core::pointcloud::{PointDraws, sample_clip};
use crate::core::{Anatomy, Clip, Joint, Skeleton};

/// Frame rate every clip is resampled to (METHOD §6).
pub const TRAIN_FPS: f32 = 30.0;

/// Why a model could not be saved, loaded or used.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error(
        "{dir}: this model was trained for skeleton {trained} ({trained_joints} joints), not for the given one ({given}, {given_joints} joints)"
    )]
    WrongSkeleton {
        dir: PathBuf,
        trained: String,
        trained_joints: usize,
        given: String,
        given_joints: usize,
    },
    #[error("{path}: {what}")]
    Io { path: PathBuf, what: String },
    #[error("{path}: not a model metadata file of this kind: {what}")]
    BadMetadata { path: PathBuf, what: String },
    #[error("{path}: could not read the weights: {what}")]
    Weights { path: PathBuf, what: String },
}

/// The target skeleton with what stage I needs of it.
#[derive(Clone, Debug)]
pub struct Target {
    pub skeleton: Skeleton,
    pub anatomy: Anatomy,
    pub rig: Rig,
}

impl Target {
    pub fn new(skeleton: Skeleton) -> Result<Self, crate::core::anatomy::AnatomyError> {
        let anatomy = Anatomy::analyse(&skeleton)?;
        let rig = Rig::new(&skeleton, &anatomy);
        Ok(Self {
            skeleton,
            anatomy,
            rig,
        })
    }
}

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

impl SourceSet {
    /// Adds a clip of a skeleton (resampled to 30 fps; skipped when shorter than `min_frames`).
    /// Returns whether it was kept.
    pub fn add(
        &mut self,
        skeleton: &Skeleton,
        clip: &Clip,
        name: &str,
        min_frames: usize,
    ) -> Result<bool, crate::core::anatomy::AnatomyError> {
        let fingerprint = skeleton.fingerprint();
        let index = match self
            .skeletons
            .iter()
            .position(|s| s.skeleton.fingerprint() == fingerprint)
        {
            Some(i) => i,
            None => {
                let anatomy = Anatomy::analyse(skeleton)?;
                self.skeletons.push(SourceSkeleton {
                    skeleton: skeleton.clone(),
                    anatomy,
                });
                self.skeletons.len() - 1
            }
        };
        let clip = if (clip.fps() - TRAIN_FPS).abs() > 1e-3 {
            clip.resampled(TRAIN_FPS)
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
pub struct Batch {
    pub clips: usize,
    pub frames: usize,
    /// Source clouds `[B, F, Ns, 3+5]`, centred per clip.
    pub features: Vec<f32>,
    /// Source positions `[B, F, Ns, 3]`.
    pub source_pos: Vec<f32>,
    pub source_groups: Vec<Vec<crate::core::BodyGroup>>,
    /// Draws on the target for the predicted clouds, one per clip.
    pub pred_draws: Vec<PointDraws>,
    /// Source hands and feet, centred `[B, F, 4, 3]`.
    pub source_end_effectors: Vec<f32>,
    /// Each clip's window of source motion (turned) and the centre subtracted from its cloud.
    pub windows: Vec<(GlobalMotion, Vec3)>,
}

impl Batch {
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
            for t in 0..f {
                for &j in &effector_joints(&src.anatomy, config) {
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
        }
        batch
    }
}

/// What a model directory records besides its weights.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelMeta {
    pub format: String,
    pub config: DecoderConfig,
    /// [`Skeleton::fingerprint`] of the target.
    pub target_fingerprint: String,
    pub target_skeleton: SkeletonRecord,
    pub target_file: String,
    /// Source files and folders, and what they held.
    pub sources: Vec<String>,
    pub source_clips: usize,
    pub source_frames: usize,
    pub step: usize,
    pub total_steps: usize,
    pub seed: u64,
    pub train_secs: f64,
    pub last_loss: Option<f32>,
}

pub const META_FORMAT: &str = "inbetween-stage1-v1";
pub const META_FILE: &str = "model.json";
pub const WEIGHTS_FILE: &str = "decoder.safetensors";
pub const OPTIMIZER_FILE: &str = "optimizer.bpk";
pub const LOG_FILE: &str = "log.csv";

/// One joint as JSON: name, parent, offset (m), end site (m).
pub type JointRecord = (String, Option<usize>, [f32; 3], Option<[f32; 3]>);

/// A skeleton as JSON (names, hierarchy, offsets, end sites, rest rotations).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SkeletonRecord {
    pub joints: Vec<JointRecord>,
    pub rest_rot_local: Vec<[f32; 4]>,
}

impl SkeletonRecord {
    #[must_use]
    pub fn of(skeleton: &Skeleton) -> Self {
        Self {
            joints: skeleton
                .joints()
                .iter()
                .map(|j| {
                    (
                        j.name.clone(),
                        j.parent,
                        j.offset.to_array(),
                        j.end_site.map(|e| e.to_array()),
                    )
                })
                .collect(),
            rest_rot_local: skeleton
                .rest_rot_local()
                .iter()
                .map(|q| q.to_array())
                .collect(),
        }
    }

    pub fn skeleton(&self) -> Result<Skeleton, crate::core::skeleton::SkeletonError> {
        let joints = self
            .joints
            .iter()
            .map(|(name, parent, offset, end)| Joint {
                name: name.clone(),
                parent: *parent,
                offset: Vec3::from_array(*offset),
                end_site: end.map(Vec3::from_array),
            })
            .collect();
        Skeleton::with_rest_pose(
            joints,
            self.rest_rot_local
                .iter()
                .map(|q| Quat::from_array(*q))
                .collect(),
        )
    }
}

/// The decoder with its optimizer, on an autodiff device.
pub struct Trainer {
    pub config: DecoderConfig,
    pub target: Target,
    pub model: PointDecoder,
    pub optimizer: ModuleOptimizer,
    pub device: Device,
    pub step: usize,
    pub total_steps: usize,
}

impl Trainer {
    /// A fresh decoder for `target`.
    #[must_use]
    pub fn new(config: DecoderConfig, target: Target, total_steps: usize, device: &Device) -> Self {
        let device = device.clone().autodiff();
        let model = PointDecoder::new(&config, target.rig.valid.len(), &device);
        let optimizer = Self::optimizer(&config);
        Self {
            config,
            target,
            model,
            optimizer,
            device,
            step: 0,
            total_steps,
        }
    }

    fn optimizer(config: &DecoderConfig) -> ModuleOptimizer {
        AdamWConfig::new()
            .with_weight_decay(config.weight_decay)
            .with_grad_clipping(Some(GradientClippingConfig::Norm(1.0)))
            .init()
    }

    /// The loss of a batch (with gradients) and its terms.
    #[must_use]
    pub fn loss(
        &self,
        model: &PointDecoder,
        batch: &Batch,
        normalised_weight: f32,
    ) -> (Tensor<1>, LossTerms) {
        forward_loss(
            model,
            &self.config,
            &self.target,
            batch,
            normalised_weight,
            &self.device,
        )
    }

    /// One optimisation step on a batch; returns its loss terms.
    pub fn train_step(&mut self, batch: &Batch) -> LossTerms {
        let lr = self.config.learning_rate_at(self.step, self.total_steps);
        #[allow(clippy::cast_possible_truncation)]
        let ramp = (lr / self.config.learning_rate) as f32;
        let (loss, terms) = self.loss(&self.model, batch, ramp);
        let grads = GradientsParams::from_grads(loss.backward(), &self.model);
        self.model = self.optimizer.step(lr, self.model.clone(), grads);
        self.step += 1;
        terms
    }

    /// Writes weights, optimizer state and metadata into `dir`.
    pub fn save(&self, dir: &Path, meta: &ModelMeta) -> Result<(), ModelError> {
        std::fs::create_dir_all(dir).map_err(|e| io_err(dir, &e))?;
        save_weights(&self.model.valid(), &dir.join(WEIGHTS_FILE))?;
        let opt_path = dir.join(OPTIMIZER_FILE);
        self.optimizer
            .save(&opt_path)
            .map_err(|e| ModelError::Weights {
                path: opt_path,
                what: e.to_string(),
            })?;
        write_meta(dir, meta)
    }

    /// Loads weights and optimizer state written by [`Trainer::save`] for this target.
    pub fn resume(&mut self, dir: &Path) -> Result<ModelMeta, ModelError> {
        let meta = read_meta(dir, &self.target.skeleton)?;
        let mut model = PointDecoder::new(&meta.config, self.target.rig.valid.len(), &self.device);
        load_weights(&mut model, &dir.join(WEIGHTS_FILE))?;
        self.model = model;
        self.config = meta.config.clone();
        let opt_path = dir.join(OPTIMIZER_FILE);
        if opt_path.exists() {
            self.optimizer =
                Self::optimizer(&self.config)
                    .load(&opt_path)
                    .map_err(|e| ModelError::Weights {
                        path: opt_path,
                        what: e.to_string(),
                    })?;
        }
        self.step = meta.step;
        Ok(meta)
    }
}

pub(crate) fn io_err(path: &Path, e: &dyn std::fmt::Display) -> ModelError {
    ModelError::Io {
        path: path.to_path_buf(),
        what: e.to_string(),
    }
}

/// Saves a model's weights as safetensors.
pub fn save_weights<M: ModuleSnapshot>(model: &M, path: &Path) -> Result<(), ModelError> {
    let mut store = SafetensorsStore::from_file(path).overwrite(true);
    model
        .save_into(&mut store)
        .map_err(|e| ModelError::Weights {
            path: path.to_path_buf(),
            what: e.to_string(),
        })
}

/// Loads safetensors weights into a model of the right shape.
pub fn load_weights<M: ModuleSnapshot>(model: &mut M, path: &Path) -> Result<(), ModelError> {
    let mut store = SafetensorsStore::from_file(path);
    let result = model
        .load_from(&mut store)
        .map_err(|e| ModelError::Weights {
            path: path.to_path_buf(),
            what: e.to_string(),
        })?;
    if !result.errors.is_empty() || !result.missing.is_empty() {
        return Err(ModelError::Weights {
            path: path.to_path_buf(),
            what: format!("errors {:?}, missing {:?}", result.errors, result.missing),
        });
    }
    Ok(())
}

pub fn write_meta(dir: &Path, meta: &ModelMeta) -> Result<(), ModelError> {
    write_json(&dir.join(META_FILE), meta)
}

/// Reads a model's metadata (any skeleton).
pub fn read_meta_any(dir: &Path) -> Result<ModelMeta, ModelError> {
    let (meta, path): (ModelMeta, _) = read_json(&dir.join(META_FILE))?;
    check_format(&path, &meta.format, META_FORMAT)?;
    Ok(meta)
}

/// Writes a model's JSON metadata atomically.
pub(crate) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), ModelError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| io_err(path, &e))?;
    crate::io::write_atomic(path, text.as_bytes()).map_err(|e| io_err(path, &e))
}

/// Reads a model's JSON metadata (and gives its path back for messages).
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(
    path: &Path,
) -> Result<(T, PathBuf), ModelError> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, &e))?;
    let value = serde_json::from_str(&text).map_err(|e| ModelError::BadMetadata {
        path: path.to_path_buf(),
        what: e.to_string(),
    })?;
    Ok((value, path.to_path_buf()))
}

/// Refuses metadata of another kind of model (`format` is the file's, `expected` ours).
pub(crate) fn check_format(path: &Path, format: &str, expected: &str) -> Result<(), ModelError> {
    if format == expected {
        Ok(())
    } else {
        Err(ModelError::BadMetadata {
            path: path.to_path_buf(),
            what: format!("format `{format}`, expected `{expected}`"),
        })
    }
}

/// Reads a model's metadata and checks that it was trained for `target`.
pub fn read_meta(dir: &Path, target: &Skeleton) -> Result<ModelMeta, ModelError> {
    let meta = read_meta_any(dir)?;
    let given = target.fingerprint();
    if meta.target_fingerprint != given {
        return Err(ModelError::WrongSkeleton {
            dir: dir.to_path_buf(),
            trained: meta.target_fingerprint,
            trained_joints: meta.target_skeleton.joints.len(),
            given,
            given_joints: target.len(),
        });
    }
    Ok(meta)
}

/// Decoder → FK → sampling on the target → KNN loss, for one batch.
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
    let out = model.forward(features, config.frame_index_dim);
    prediction_loss(out, config, target, batch, normalised_weight, device)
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
    let (b, f, ns) = (batch.clips, batch.frames, config.source_points);
    let source = Tensor::<4>::from_data(
        TensorData::new(batch.source_pos.clone(), [b, f, ns, 3]),
        device,
    );
    let rot = target
        .rig
        .all_rotations(quat_normalize(out.raw_quats.clone()));
    let pos = target.rig.fk(out.root_pos, &rot);
    let pred = target.rig.sample_points(&pos, &rot, &batch.pred_draws);
    let source_groups: Vec<&[crate::core::BodyGroup]> =
        batch.source_groups.iter().map(Vec::as_slice).collect();
    let pred_groups: Vec<&[crate::core::BodyGroup]> = batch
        .pred_draws
        .iter()
        .map(|d| d.group.as_slice())
        .collect();
    let source_groups = CloudGroups::new(&source_groups, device);
    let pred_groups = CloudGroups::new(&pred_groups, device);
    let end_effectors = (config.end_effector_weight > 0.0).then(|| {
        let joints = if config.end_effector_ankles {
            &target.rig.landmarks
        } else {
            &target.rig.end_effectors
        };
        let ee = super::geometry::int_tensor(joints, device);
        let src = Tensor::<4>::from_data(
            TensorData::new(batch.source_end_effectors.clone(), [b, f, 4, 3]),
            device,
        );
        (src, pos.clone().select(2, ee))
    });
    knn_loss(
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
    )
}

/// The four joints the end-effector term compares on a skeleton (hands and feet or ankles).
#[must_use]
pub fn effector_joints(anatomy: &Anatomy, config: &DecoderConfig) -> [usize; 4] {
    if config.end_effector_ankles {
        anatomy.end_effectors.landmarks()
    } else {
        anatomy.end_effectors.all()
    }
}

/// A deterministic RNG for a run and step (so that `--resume` continues with fresh batches).
#[must_use]
pub fn batch_rng(seed: u64, step: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::skeleton::tests::test_humanoid;

    /// A few seconds of a swinging humanoid, as source motion.
    fn source_set(frames: usize) -> SourceSet {
        let skeleton = test_humanoid();
        let n = skeleton.len();
        let mut root = Vec::new();
        let mut rot = Vec::new();
        for t in 0..frames {
            #[allow(clippy::cast_precision_loss)]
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
        let clip = Clip::new(n, 30.0, root, rot).expect("clip");
        let mut set = SourceSet::default();
        assert!(set.add(&skeleton, &clip, "swing", 8).expect("humanoid"));
        set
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
            format: META_FORMAT.into(),
            config: trainer.config.clone(),
            target_fingerprint: target.skeleton.fingerprint(),
            target_skeleton: SkeletonRecord::of(&target.skeleton),
            target_file: "test".into(),
            sources: vec![],
            source_clips: 0,
            source_frames: 0,
            step: 0,
            total_steps: 1,
            seed: 0,
            train_secs: 0.0,
            last_loss: None,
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
            .target_skeleton
            .skeleton()
            .expect("skeleton");
        assert_eq!(skeleton.fingerprint(), target.skeleton.fingerprint());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
