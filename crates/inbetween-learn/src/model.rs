//! The point cloud decoder of METHOD §4 and its configuration.
//!
//! Per frame, a point-set encoder turns the cloud (`N × (3 + 5)`) into one vector: the paper's
//! Point Transformer with farthest-point sampling ([`super::point_transformer`]), or a shared
//! per-point MLP then a max over the points (PointNet-style, cheaper: the `cpu` preset). A 16-d
//! sinusoidal frame index is appended, post-norm transformer layers (RMSNorm, GELU) mix the
//! frames, and a linear layer gives the root position (3) and one global quaternion (4) per valid
//! target joint.

use burn::module::{Initializer, Module};
use burn::nn::attention::{MhaInput, MultiHeadAttention, MultiHeadAttentionConfig};
use burn::nn::{Linear, LinearConfig, RmsNorm, RmsNormConfig};
use burn::tensor::activation::{gelu, leaky_relu};
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use super::point_transformer::PointTransformerEncoder;
use inbetween_core::BodyGroup;

/// Width of one input point: position (3) and one-hot body group (5).
pub const POINT_FEATURES: usize = 3 + BodyGroup::COUNT;

/// Everything that defines a decoder and how it is trained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecoderConfig {
    /// Preset name (`reference`, `cpu`, or `custom`).
    pub preset: String,
    /// Points per frame of the clouds the decoder reads (METHOD: 256).
    pub source_points: usize,
    /// Points per frame drawn from the prediction for the loss (METHOD: 1024).
    pub prediction_points: usize,
    /// Point spread σ, metres (METHOD: 0.05).
    pub sigma_m: f32,
    /// The per-frame point encoder.
    #[serde(default)]
    pub encoder: PointEncoder,
    /// The activation after each layer of the per-point MLP (PointNet).
    #[serde(default)]
    pub point_activation: PointActivation,
    /// Widths of the per-point MLP (PointNet), or of the levels (Point Transformer: one level
    /// per width, a quarter of the points each); the last is the frame vector's width.
    pub point_widths: Vec<usize>,
    /// Width of the sinusoidal frame index (METHOD: 16).
    pub frame_index_dim: usize,
    /// Transformer width, heads, layers and feed-forward width.
    pub d_model: usize,
    pub n_heads: usize,
    pub n_layers: usize,
    pub d_ff: usize,
    /// Frames per training window (METHOD: 128, at 30 fps).
    pub window_frames: usize,
    /// Clips per step (METHOD: 24).
    pub batch_clips: usize,
    /// K of the KNN loss (METHOD: 8).
    pub k_neighbours: usize,
    /// Peak learning rate, warm-up steps (then linear decay to zero at the last step).
    pub learning_rate: f64,
    pub warmup_steps: usize,
    /// AdamW weight decay.
    pub weight_decay: f32,
    /// Weight of the end-effector L1 term (reference 0).
    pub end_effector_weight: f32,
    /// The end-effector term compares hands and ankles (a toe effector's parent) instead of the
    /// effectors as found, which are toes on some skeletons and feet on others (beyond the
    /// paper; off in models trained before it existed).
    #[serde(default)]
    pub end_effector_ankles: bool,
    /// The end-effector term also compares the pelvis and the head (beyond the paper; off in
    /// models trained before it existed). The cloud loss lets the root slide along the spine
    /// and the legs, so on its own skeleton a decoder puts the root centimetres off (9.6 cm too
    /// high on a walk) while the hands and feet are near their place; this pins the pelvis to
    /// the source's.
    #[serde(default)]
    pub end_effector_torso: bool,
    /// Weight of the self-rebuild term (beyond the paper; 0 is the paper's loss): each step the
    /// decoder's own prediction, sampled into a cloud on the target, is decoded again, and the
    /// second pose must match the first (mean L1 of the joint positions, metres). It teaches the
    /// decoder to give back its own skeleton's motion without using any motion of the target.
    #[serde(default)]
    pub self_rebuild_weight: f32,
    /// Weight of the copied-pose term (beyond the paper; 0 is the paper's loss): each step every
    /// source window is also copied onto the target by body roles ([`crate::copied_pose`]),
    /// sampled into a cloud on the target, and the decoder must give the copied pose back (mean
    /// L1 of the joint positions, metres). The decoder then sees its own skeleton's cloud, in the
    /// source's poses, with a known answer; no motion of the target is used.
    #[serde(default)]
    pub copied_pose_weight: f32,
}

/// Which per-frame point encoder the decoder uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PointEncoder {
    /// Shared per-point MLP and a max over the points.
    #[default]
    PointNet,
    /// Point Transformer blocks with farthest-point sampling and kNN max-pooling (METHOD §4).
    PointTransformer,
}

/// The activation of the per-point MLP.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PointActivation {
    /// GELU (models saved before the field existed).
    #[default]
    Gelu,
    /// LeakyReLU, slope 0.01 below zero (PyTorch's default), as the official code's point
    /// layers: cheaper than GELU's error function.
    LeakyRelu,
}

impl PointActivation {
    /// Slope of [`PointActivation::LeakyRelu`] below zero.
    pub const LEAKY_SLOPE: f64 = 0.01;

    fn apply<const D: usize>(self, x: Tensor<D>) -> Tensor<D> {
        match self {
            Self::Gelu => gelu(x),
            Self::LeakyRelu => leaky_relu(x, Self::LEAKY_SLOPE),
        }
    }
}

impl DecoderConfig {
    /// The paper's sizes (for a GPU): the Point Transformer encoder, 256 → 64 → 16 → 4 → 1 points
    /// at widths 64 → 1024, six transformer layers over time.
    #[must_use]
    pub fn reference() -> Self {
        Self {
            preset: "reference".into(),
            encoder: PointEncoder::PointTransformer,
            point_activation: PointActivation::Gelu,
            source_points: 256,
            prediction_points: 1024,
            sigma_m: 0.05,
            point_widths: vec![64, 128, 256, 512, 1024],
            frame_index_dim: 16,
            d_model: 1024,
            n_heads: 4,
            n_layers: 6,
            d_ff: 2048,
            window_frames: 128,
            batch_clips: 24,
            k_neighbours: 8,
            learning_rate: 1e-4,
            warmup_steps: 500,
            weight_decay: 0.01,
            end_effector_weight: 0.0,
            end_effector_ankles: true,
            end_effector_torso: false,
            self_rebuild_weight: 0.0,
            copied_pose_weight: 0.0,
        }
    }

    /// Sized for a 2-core CPU (docs/EXPERIMENTS.md, "Stage I: learned retargeting through point clouds", gives the measurements behind it): fewer points
    /// and frames, a narrow encoder, a 4-layer d128 transformer, and the end-effector term on.
    #[must_use]
    pub fn cpu() -> Self {
        Self {
            preset: "cpu".into(),
            encoder: PointEncoder::PointNet,
            point_activation: PointActivation::Gelu,
            source_points: 128,
            prediction_points: 256,
            sigma_m: 0.05,
            point_widths: vec![32, 64, 128],
            frame_index_dim: 16,
            d_model: 128,
            n_heads: 4,
            n_layers: 4,
            d_ff: 256,
            window_frames: 64,
            batch_clips: 8,
            k_neighbours: 8,
            learning_rate: 5e-4,
            warmup_steps: 200,
            weight_decay: 0.01,
            // On: without it a run here kept the right arm raised over the head (a compromise
            // found while the heading was still unknown) for 1000 steps; the paper's ablation
            // also finds K = 8 with this term best.
            end_effector_weight: 0.3,
            end_effector_ankles: true,
            end_effector_torso: false,
            self_rebuild_weight: 0.0,
            copied_pose_weight: 0.0,
        }
    }

    /// A very small configuration for tests.
    #[must_use]
    pub fn tiny() -> Self {
        Self {
            preset: "tiny".into(),
            encoder: PointEncoder::PointNet,
            point_activation: PointActivation::Gelu,
            source_points: 32,
            prediction_points: 48,
            sigma_m: 0.02,
            point_widths: vec![16, 32],
            frame_index_dim: 16,
            d_model: 32,
            n_heads: 2,
            n_layers: 1,
            d_ff: 64,
            window_frames: 8,
            batch_clips: 2,
            k_neighbours: 4,
            learning_rate: 3e-3,
            warmup_steps: 2,
            weight_decay: 0.0,
            end_effector_weight: 0.0,
            end_effector_ankles: true,
            end_effector_torso: false,
            self_rebuild_weight: 0.0,
            copied_pose_weight: 0.0,
        }
    }

    /// A preset by name.
    #[must_use]
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "reference" => Some(Self::reference()),
            "cpu" => Some(Self::cpu()),
            "tiny" => Some(Self::tiny()),
            _ => None,
        }
    }

    /// Learning rate at a step: linear warm-up, then linear decay to zero at `total_steps`.
    #[must_use]
    pub fn learning_rate_at(&self, step: usize, total_steps: usize) -> f64 {
        warmup_then_decay(self.learning_rate, self.warmup_steps, step, total_steps)
    }
}

/// `peak` after a linear warm-up over `warmup` steps, then a linear decay to zero at `total`.
#[must_use]
pub fn warmup_then_decay(peak: f64, warmup: usize, step: usize, total: usize) -> f64 {
    let (s, w, n) = (step as f64, warmup.max(1) as f64, total.max(1) as f64);
    if s < w {
        peak * (s + 1.0) / w
    } else {
        peak * ((n - s) / (n - w).max(1.0)).clamp(0.0, 1.0)
    }
}

/// One post-norm transformer layer over time: `x = norm(x + attn(x)); x = norm(x + ff(x))`.
#[derive(Module, Debug)]
pub struct TemporalLayer {
    attention: MultiHeadAttention,
    norm_attention: RmsNorm,
    ff_in: Linear,
    ff_out: Linear,
    norm_ff: RmsNorm,
}

impl TemporalLayer {
    fn new(config: &DecoderConfig, device: &Device) -> Self {
        Self {
            attention: MultiHeadAttentionConfig::new(config.d_model, config.n_heads)
                .with_dropout(0.0)
                .init(device),
            norm_attention: RmsNormConfig::new(config.d_model).init(device),
            ff_in: LinearConfig::new(config.d_model, config.d_ff).init(device),
            ff_out: LinearConfig::new(config.d_ff, config.d_model).init(device),
            norm_ff: RmsNormConfig::new(config.d_model).init(device),
        }
    }

    fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let attended = self
            .attention
            .forward(MhaInput::self_attn(x.clone()))
            .context;
        let x = self.norm_attention.forward(x + attended);
        let ff = self.ff_out.forward(gelu(self.ff_in.forward(x.clone())));
        self.norm_ff.forward(x + ff)
    }
}

/// The decoder: point clouds of any skeleton → root position and global rotations of the
/// target's valid joints.
#[derive(Module, Debug)]
pub struct PointDecoder {
    point_mlp: Vec<Linear>,
    point_transformer: Option<PointTransformerEncoder>,
    input: Linear,
    layers: Vec<TemporalLayer>,
    output: Linear,
}

/// The decoder's output for `B` clips of `F` frames.
pub struct DecoderOutput {
    /// Root position `[B, F, 3]` in the source cloud's centred frame, metres.
    pub root_pos: Tensor<3>,
    /// Raw (unnormalised) global quaternions `(w, x, y, z)` of the valid joints `[B, F, V, 4]`.
    pub raw_quats: Tensor<4>,
}

impl PointDecoder {
    /// A freshly initialised decoder for a target with `num_valid` valid joints.
    #[must_use]
    pub fn new(config: &DecoderConfig, num_valid: usize, device: &Device) -> Self {
        let mut point_mlp = Vec::new();
        let mut point_transformer = None;
        let mut width = POINT_FEATURES;
        match config.encoder {
            PointEncoder::PointNet => {
                for &w in &config.point_widths {
                    point_mlp.push(LinearConfig::new(width, w).init(device));
                    width = w;
                }
            }
            PointEncoder::PointTransformer => {
                point_transformer = Some(PointTransformerEncoder::new(
                    POINT_FEATURES,
                    &config.point_widths,
                    device,
                ));
                width = *config.point_widths.last().expect("at least one width");
            }
        }
        let input = LinearConfig::new(width + config.frame_index_dim, config.d_model).init(device);
        let layers = (0..config.n_layers)
            .map(|_| TemporalLayer::new(config, device))
            .collect();
        // Small outputs at first: root at the cloud's centre, every rotation near the identity.
        let output = LinearConfig::new(config.d_model, 3 + 4 * num_valid)
            .with_initializer(Initializer::Normal {
                mean: 0.0,
                std: 0.01,
            })
            .init(device);
        Self {
            point_mlp,
            point_transformer,
            input,
            layers,
            output,
        }
    }

    /// Number of valid target joints this decoder predicts.
    #[must_use]
    pub fn num_valid(&self) -> usize {
        let [_, out] = self.output.weight.dims();
        (out - 3) / 4
    }

    /// Reads point clouds `[B, F, N, 3 + 5]`; `config` is the decoder's own.
    #[must_use]
    pub fn forward(&self, clouds: Tensor<4>, config: &DecoderConfig) -> DecoderOutput {
        let frame_index_dim = config.frame_index_dim;
        let [b, f, n, c] = clouds.dims();
        let device = clouds.device();
        let frame_vec = if let Some(encoder) = &self.point_transformer {
            encoder.forward(clouds)
        } else {
            let mut x = clouds.reshape([b * f * n, c]);
            for layer in &self.point_mlp {
                x = config.point_activation.apply(layer.forward(x));
            }
            let [_, width] = x.dims();
            x.reshape([b * f, n, width])
                .max_dim(1)
                .reshape([b, f, width])
        };
        let index = frame_index(f, frame_index_dim, &device)
            .unsqueeze_dim::<3>(0)
            .repeat_dim(0, b);
        let mut h = self.input.forward(Tensor::cat(vec![frame_vec, index], 2));
        for layer in &self.layers {
            h = layer.forward(h);
        }
        let out = self.output.forward(h);
        let v = self.num_valid();
        let root_pos = out.clone().narrow(2, 0, 3);
        // Start near the identity rotation: the raw output is an offset from (1, 0, 0, 0).
        let identity = Tensor::<4>::from_data(
            TensorData::new(vec![1.0_f32, 0.0, 0.0, 0.0], [1, 1, 1, 4]),
            &device,
        );
        let raw_quats = out.narrow(2, 3, 4 * v).reshape([b, f, v, 4]) + identity;
        DecoderOutput {
            root_pos,
            raw_quats,
        }
    }
}

/// Sinusoidal encoding of the frame index `[F, dim]`: `sin`/`cos` of `t / 10000^(2i/dim)`.
#[must_use]
pub fn frame_index(frames: usize, dim: usize, device: &Device) -> Tensor<2> {
    let mut v = vec![0.0_f32; frames * dim];
    for t in 0..frames {
        for i in 0..dim / 2 {
            let angle = t as f32 / 10000_f32.powf(2.0 * i as f32 / dim as f32);
            v[t * dim + 2 * i] = angle.sin();
            v[t * dim + 2 * i + 1] = angle.cos();
        }
    }
    Tensor::from_data(TensorData::new(v, [frames, dim]), device)
}
