//! Retargeting through point clouds: any clip of any skeleton → the trained decoder's target.
//!
//! The clip is resampled to 30 fps and cut into windows of the training length (half
//! overlapping); each window is sampled with the same draws and centred on its own mean, as in
//! training; the decoder's outputs are cross-faded between windows (root positions linearly,
//! quaternions by sign-aligned weighted sums renormalised), and global rotations become local
//! ones (invalid joints: identity local rotation).
//!
//! Optionally (beyond the paper) the decoder's poses are refined for the clip at hand: a few
//! Adam steps on the windows' root positions and rotations themselves, against the clip's own
//! point cloud with the training loss (no target motion anywhere, as in training).

use std::path::Path;

use burn::module::{Module, Param};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use glam::{Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::geometry::{quat_from_wxyz, to_vec};
use super::loss::LossTerms;
use super::model::{DecoderConfig, DecoderOutput, POINT_FEATURES, PointDecoder};
use super::train::{Batch, TRAIN_FPS, Target, WEIGHTS_FILE, prediction_loss, read_meta_any};
use crate::checkpoint::{ModelError, load_weights};
use inbetween_core::kinematics::{fk_clip, global_to_local};
use inbetween_core::pointcloud::{PointDraws, sample_clip};
use inbetween_core::{Anatomy, Clip, Skeleton};

/// Seed of the draws used at inference (fixed, so that results repeat).
pub const RETARGET_SEED: u64 = 0x5EED;

/// Why a clip could not be retargeted.
#[derive(Debug, thiserror::Error)]
pub enum RetargetError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("the source skeleton: {0}")]
    Anatomy(#[from] inbetween_core::anatomy::AnatomyError),
    #[error("the source skeleton's body map: {0}")]
    BodyMap(#[from] inbetween_core::body_map::BodyMapError),
    #[error("the model's target skeleton: {0}")]
    Skeleton(#[from] inbetween_core::skeleton::SkeletonError),
    #[error("sampling the source: {0}")]
    PointCloud(#[from] inbetween_core::pointcloud::PointCloudError),
    #[error("building the clip: {0}")]
    Clip(#[from] inbetween_core::clip::ClipError),
    #[error("the clip has no frames")]
    Empty,
}

/// What [`Retargeter::retarget_with`] does beyond the decoder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RetargetOptions {
    /// Steps of refinement of the decoder's poses against the clip's own point cloud (0: the
    /// decoder alone, as the paper).
    pub refine_steps: usize,
    /// Adam's step size for the refinement (rotations are raw quaternions, roots metres).
    pub refine_learning_rate: f64,
    /// Scale the source to the target's standing height first (beyond the paper), so that a
    /// small source moves a tall target with the same poses instead of crouching into the
    /// source's reach.
    pub match_height: bool,
    /// The refinement's end-effector term also holds the pelvis and the head to the source's
    /// (beyond the paper; as a decoder trained with
    /// [`DecoderConfig::end_effector_torso`] always does). Without it the root drifts between
    /// the hands and feet that the term holds.
    pub refine_torso: bool,
}

impl Default for RetargetOptions {
    fn default() -> Self {
        Self {
            refine_steps: 0,
            refine_learning_rate: 3e-3,
            match_height: false,
            refine_torso: false,
        }
    }
}

/// The poses that refinement optimises: one window's root positions and raw quaternions each.
#[derive(Module, Debug)]
struct PoseParams {
    root: Param<Tensor<3>>,
    quats: Param<Tensor<4>>,
}

/// Where the windows of `w` frames over a clip of `frames` start: every half window, and the
/// last one flush with the clip's end.
fn window_starts(frames: usize, w: usize) -> Vec<usize> {
    let hop = (w / 2).max(1);
    let mut starts: Vec<usize> = (0..)
        .map(|i| i * hop)
        .take_while(|&s| s + w < frames)
        .collect();
    starts.push(frames - w);
    starts.dedup();
    starts
}

/// `target`'s standing height over `source`'s (1 where either is degenerate).
#[must_use]
pub fn height_ratio(target: &Skeleton, source: &Skeleton) -> f32 {
    let (t, s) = (target.standing_height(), source.standing_height());
    if t.is_finite() && s.is_finite() && t > 1e-3 && s > 1e-3 {
        t / s
    } else {
        1.0
    }
}

/// A trained decoder ready for inference (no autodiff).
pub struct Retargeter {
    pub config: DecoderConfig,
    pub target: Target,
    pub model: PointDecoder,
    pub device: Device,
}

impl Retargeter {
    /// Loads a model directory written by training.
    pub fn load(dir: &Path) -> Result<Self, RetargetError> {
        Self::load_on(dir, &Device::flex())
    }

    /// [`Self::load`] onto `device` (a GPU: [`crate::Compute::device`]); it decodes there.
    pub fn load_on(dir: &Path, device: &Device) -> Result<Self, RetargetError> {
        let meta = read_meta_any(dir)?;
        let skeleton = meta.run.target_skeleton.skeleton()?;
        if skeleton.fingerprint() != meta.run.target_fingerprint {
            return Err(ModelError::BadMetadata {
                path: dir.to_path_buf(),
                what: "the stored skeleton does not match its fingerprint".into(),
            }
            .into());
        }
        let target =
            Target::for_run(skeleton, &meta.run).map_err(|what| ModelError::BadMetadata {
                path: dir.to_path_buf(),
                what,
            })?;
        let mut model = PointDecoder::new(&meta.config, target.rig.valid.len(), device);
        load_weights(&mut model, &dir.join(WEIGHTS_FILE))?;
        Ok(Self {
            config: meta.config,
            target,
            model,
            device: device.clone(),
        })
    }

    /// From a decoder in memory (e.g. right after training).
    #[must_use]
    pub fn from_parts(config: DecoderConfig, target: Target, model: PointDecoder) -> Self {
        let device = crate::device::model_device(&model);
        Self {
            config,
            target,
            model,
            device,
        }
    }

    /// Retargets a clip of `skeleton` onto the target skeleton with the decoder alone; the
    /// result is at 30 fps.
    pub fn retarget(&self, skeleton: &Skeleton, clip: &Clip) -> Result<Clip, RetargetError> {
        Ok(self
            .retarget_with(skeleton, clip, &RetargetOptions::default())?
            .0)
    }

    /// [`Retargeter::retarget`] with options; also returns the loss terms of the refinement's
    /// first and last steps (`None` without refinement).
    pub fn retarget_with(
        &self,
        skeleton: &Skeleton,
        clip: &Clip,
        options: &RetargetOptions,
    ) -> Result<(Clip, Option<[LossTerms; 2]>), RetargetError> {
        self.retarget_mapped(skeleton, clip, options, None)
    }

    /// [`Retargeter::retarget_with`] reading the source skeleton with `source_map` (made for
    /// it) instead of the anatomy's guess.
    pub fn retarget_mapped(
        &self,
        skeleton: &Skeleton,
        clip: &Clip,
        options: &RetargetOptions,
        source_map: Option<&inbetween_core::body_map::BodyMap>,
    ) -> Result<(Clip, Option<[LossTerms; 2]>), RetargetError> {
        // The map must be this skeleton's; scaled below, it is read on the scaled copy.
        if let Some(map) = source_map {
            Anatomy::from_body_map(skeleton, map)?;
        }
        let scale = if options.match_height {
            height_ratio(&self.target.skeleton, skeleton)
        } else {
            1.0
        };
        let scaled_skeleton;
        let scaled_clip;
        let (skeleton, clip) = if (scale - 1.0).abs() > 1e-6 {
            scaled_skeleton = skeleton.scaled(scale);
            scaled_clip = clip.scaled(scale);
            (&scaled_skeleton, &scaled_clip)
        } else {
            (skeleton, clip)
        };
        let anatomy = match source_map {
            Some(map) => Anatomy::from_body_map(
                skeleton,
                &inbetween_core::body_map::BodyMap {
                    fingerprint: skeleton.fingerprint(),
                    ..map.clone()
                },
            )?,
            None => Anatomy::analyse(skeleton)?,
        };
        let clip = if (clip.fps() - TRAIN_FPS).abs() > 1e-3 {
            clip.resampled(TRAIN_FPS)
                .map_err(inbetween_core::clip::ClipError::from)?
        } else {
            clip.clone()
        };
        let frames = clip.frames();
        if frames == 0 {
            return Err(RetargetError::Empty);
        }
        let global = fk_clip(skeleton, &clip);
        let draws = PointDraws::sample(
            &anatomy,
            self.config.source_points,
            self.config.sigma_m,
            RETARGET_SEED,
        )?;
        let w = self.config.window_frames.min(frames);
        let starts = window_starts(frames, w);

        let ns = self.config.source_points;
        // All windows in one batch (the same draws in every window, as one clip).
        let mut batch = Batch {
            clips: starts.len(),
            frames: w,
            features: Vec::with_capacity(starts.len() * w * ns * POINT_FEATURES),
            source_pos: Vec::with_capacity(starts.len() * w * ns * 3),
            source_groups: Vec::new(),
            pred_draws: Vec::new(),
            source_end_effectors: Vec::new(),
            windows: Vec::new(),
            self_draws: Vec::new(),
            copied_features: Vec::new(),
            copied_pos: Vec::new(),
        };
        let mut centres = Vec::new();
        // The loss the refinement uses: the model's, holding the torso too when asked.
        let config = DecoderConfig {
            end_effector_torso: self.config.end_effector_torso || options.refine_torso,
            ..self.config.clone()
        };
        let effectors = super::train::effector_joints(&anatomy, &config);
        for &s in &starts {
            let window = super::train::window_of(&global, s, w, 0.0);
            let cloud = sample_clip(skeleton, &anatomy, &window, &draws)?;
            batch.features.extend(cloud.features());
            if options.refine_steps > 0 {
                batch
                    .source_pos
                    .extend(cloud.pos.iter().flat_map(|p| p.to_array()));
                for t in 0..w {
                    for &j in &effectors {
                        batch
                            .source_end_effectors
                            .extend((window.frame_pos(t)[j] - cloud.centre).to_array());
                    }
                }
                batch.source_groups.push(draws.group.clone());
            }
            centres.push(cloud.centre);
        }
        let input = Tensor::<4>::from_data(
            TensorData::new(
                std::mem::take(&mut batch.features),
                [starts.len(), w, ns, POINT_FEATURES],
            ),
            &self.device,
        );
        let mut out = self.model.forward(input, &self.config);
        let mut terms = None;
        if options.refine_steps > 0 {
            let (refined, first_last) = self.refine(out, &mut batch, &config, options);
            out = refined;
            terms = Some(first_last);
        }
        let root = to_vec(out.root_pos);
        let quats = to_vec(out.raw_quats);
        let clip = self.blended_clip(&starts, w, frames, &centres, &root, &quats)?;
        Ok((clip, terms))
    }

    /// The target clip from the windows' outputs (`root` positions about each window's source
    /// `centres`, and `quats` of the valid joints): windows starting at `starts`, `w` frames
    /// each, cross-faded over the clip's `frames`.
    fn blended_clip(
        &self,
        starts: &[usize],
        w: usize,
        frames: usize,
        centres: &[Vec3],
        root: &[f32],
        quats: &[f32],
    ) -> Result<Clip, RetargetError> {
        let v = self.target.rig.valid.len();
        let mut root_sum = vec![Vec3::ZERO; frames];
        let mut rot_sum = vec![glam::Vec4::ZERO; frames * v];
        let mut weight_sum = vec![0.0_f32; frames];
        for (i, &s) in starts.iter().enumerate() {
            for t in 0..w {
                // Triangular cross-fade weights (never zero, so that the ends are covered).
                let x = (t as f32 + 0.5) / w as f32;
                let weight = 1.0 - (2.0 * x - 1.0).abs() + 1e-3;
                let frame = s + t;
                let r = &root[(i * w + t) * 3..][..3];
                root_sum[frame] += weight * (Vec3::from_slice(r) + centres[i]);
                for j in 0..v {
                    let q = &quats[((i * w + t) * v + j) * 4..][..4];
                    let q = glam::Vec4::from_array(
                        quat_from_wxyz([q[0], q[1], q[2], q[3]])
                            .normalize()
                            .to_array(),
                    );
                    let acc = &mut rot_sum[frame * v + j];
                    *acc += if acc.dot(q) < 0.0 {
                        -weight * q
                    } else {
                        weight * q
                    };
                }
                weight_sum[frame] += weight;
            }
        }
        let n = self.target.skeleton.len();
        let mut root_pos = Vec::with_capacity(frames);
        let mut rot_local = vec![Quat::IDENTITY; frames * n];
        let mut g_valid = vec![Quat::IDENTITY; v + 1];
        let mut g_all = vec![Quat::IDENTITY; n];
        for t in 0..frames {
            root_pos.push(root_sum[t] / weight_sum[t]);
            for j in 0..v {
                g_valid[j] = inbetween_core::math::normalize_or_identity(Quat::from_vec4(
                    rot_sum[t * v + j],
                ));
            }
            for (joint, &src) in self.target.rig.rotation_source.iter().enumerate() {
                g_all[joint] = g_valid[src];
            }
            global_to_local(
                &self.target.skeleton,
                &g_all,
                &mut rot_local[t * n..(t + 1) * n],
            );
        }
        Ok(Clip::new(n, TRAIN_FPS, root_pos, rot_local)?)
    }

    /// Adam on the windows' poses against their source clouds (fresh target draws every step,
    /// the normalised term off as at the end of training); the loss terms of the first and
    /// last steps.
    fn refine(
        &self,
        out: DecoderOutput,
        batch: &mut Batch,
        config: &DecoderConfig,
        options: &RetargetOptions,
    ) -> (DecoderOutput, [LossTerms; 2]) {
        let device = self.device.clone().autodiff();
        let mut params = PoseParams {
            root: Param::from_tensor(Tensor::from_data(out.root_pos.into_data(), &device)),
            quats: Param::from_tensor(Tensor::from_data(out.raw_quats.into_data(), &device)),
        };
        let mut optimizer = AdamConfig::new().init();
        let mut rng = ChaCha8Rng::seed_from_u64(RETARGET_SEED);
        let mut first = None;
        let mut last = None;
        for _ in 0..options.refine_steps {
            batch.pred_draws = (0..batch.clips)
                .map(|_| {
                    PointDraws::sample(
                        &self.target.anatomy,
                        self.config.prediction_points,
                        self.config.sigma_m,
                        rng.random(),
                    )
                    .expect("the target was checked when loaded")
                })
                .collect();
            let prediction = DecoderOutput {
                root_pos: params.root.val(),
                raw_quats: params.quats.val(),
            };
            let (loss, step_terms) =
                prediction_loss(prediction, config, &self.target, batch, 0.0, &device);
            let grads = GradientsParams::from_grads(loss.backward(), &params);
            params = optimizer.step(options.refine_learning_rate, params, grads);
            first.get_or_insert(step_terms);
            last = Some(step_terms);
        }
        let params = params.valid();
        let terms = [
            first.expect("at least one step"),
            last.expect("at least one step"),
        ];
        (
            DecoderOutput {
                root_pos: params.root.val(),
                raw_quats: params.quats.val(),
            },
            terms,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_core::fixtures::test_humanoid;

    #[test]
    fn any_length_comes_back_whole_and_finite() {
        let target = Target::new(test_humanoid().scaled(0.9)).expect("target");
        let config = DecoderConfig::tiny();
        let model = PointDecoder::new(&config, target.rig.valid.len(), &Device::flex());
        let retargeter = Retargeter::from_parts(config, target, model);
        let source = test_humanoid();
        let n = source.len();
        for frames in [1, 5, 8, 21] {
            let clip = Clip::new(
                n,
                60.0,
                (0..frames)
                    .map(|t| Vec3::new(0.0, 0.9, 0.01 * t as f32))
                    .collect(),
                vec![Quat::IDENTITY; frames * n],
            )
            .expect("clip");
            let out = retargeter.retarget(&source, &clip).expect("retarget");
            assert_eq!(
                out.frames(),
                clip.resampled(TRAIN_FPS).unwrap().frames(),
                "{frames} frames at 60 fps"
            );
            assert_eq!(out.num_joints(), retargeter.target.skeleton.len());
            assert!(
                out.rotations()
                    .iter()
                    .all(|q| q.is_finite() && (q.length() - 1.0).abs() < 1e-4)
            );
            assert!(out.root_positions().iter().all(|p| p.is_finite()));
        }
    }

    #[test]
    fn refinement_lowers_the_clips_own_loss_and_heights_are_matched() {
        let target = Target::new(test_humanoid().scaled(0.9)).expect("target");
        let config = DecoderConfig {
            end_effector_weight: 0.3,
            ..DecoderConfig::tiny()
        };
        let model = PointDecoder::new(&config, target.rig.valid.len(), &Device::flex());
        let retargeter = Retargeter::from_parts(config, target, model);
        let source = test_humanoid();
        assert!((height_ratio(&retargeter.target.skeleton, &source) - 0.9).abs() < 1e-5);
        let n = source.len();
        let frames = 12;
        let clip = Clip::new(
            n,
            30.0,
            (0..frames)
                .map(|t| Vec3::new(0.0, 0.9, 0.02 * t as f32))
                .collect(),
            (0..frames * n)
                .map(|i| Quat::from_rotation_x(0.05 * (i / n) as f32))
                .collect(),
        )
        .expect("clip");
        for (match_height, refine_torso) in [(false, false), (true, false), (false, true)] {
            let options = RetargetOptions {
                refine_steps: 30,
                refine_learning_rate: 1e-2,
                match_height,
                refine_torso,
            };
            let (out, terms) = retargeter
                .retarget_with(&source, &clip, &options)
                .expect("retarget");
            let [first, last] = terms.expect("refined");
            assert!(last.total < 0.8 * first.total, "{first:?} → {last:?}");
            assert!(first.end_effector > 0.0 && last.end_effector < first.end_effector);
            assert_eq!(out.frames(), frames);
            assert!(out.rotations().iter().all(|q| q.is_finite()));
        }
        // Without refinement there are no terms, and the decoder alone is what `retarget` gives.
        let (alone, terms) = retargeter
            .retarget_with(&source, &clip, &RetargetOptions::default())
            .expect("retarget");
        assert!(terms.is_none());
        assert_eq!(
            alone.rotations(),
            retargeter
                .retarget(&source, &clip)
                .expect("retarget")
                .rotations()
        );
    }
}
