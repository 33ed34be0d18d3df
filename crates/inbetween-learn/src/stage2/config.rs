//! What defines an in-betweener and how it is trained ([`InbetweenConfig`] and its presets),
//! apart from the network ([`super::model`]) so that the windows ([`super::window`]) read it
//! without the model.

use serde::{Deserialize, Serialize};

/// Everything that defines an in-betweener and how it is trained.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InbetweenConfig {
    /// Preset name (`reference`, `cpu`, `cpu-delta`, `tiny`, or a `+…` suffix for overrides).
    pub preset: String,
    pub d_model: usize,
    pub n_heads: usize,
    /// Layers of the keyframe encoder, the intermediate stack and the decoder.
    pub layers: [usize; 3],
    pub d_ff: usize,
    /// Relative positions are clipped to ±this many frames (METHOD: 50).
    pub relative_clip: usize,
    /// Frames per training window (METHOD: 128 at 30 fps).
    pub window_frames: usize,
    /// Keys per training window, first and last included (METHOD: 5..36).
    pub min_keys: usize,
    pub max_keys: usize,
    pub batch_clips: usize,
    pub learning_rate: f64,
    pub warmup_steps: usize,
    pub weight_decay: f32,
    /// Weight of the L1 terms on FK positions and global rotations (METHOD: 0.1).
    pub fk_weight: f32,
    /// First-frame Offset Quaternions (METHOD §5); off = global rotations (ablation).
    pub foq: bool,
    /// Rest Pose Augmentation range Γ, metres (METHOD: 0.05; 0 = off).
    pub rpa_gamma_m: f32,
    /// Predict a correction of the LERP between keys (Δ-interpolator) instead of the motion.
    pub residual: bool,
    /// Turn each window so that its first key faces +Z (and back after): heading-free inputs.
    #[serde(default)]
    pub canonical_heading: bool,
    /// Smoothing passes over the non-keys at inference (METHOD: 4).
    pub smoothing_passes: usize,
    /// Time-warp augmentation (beyond the paper): each training window plays its source at a
    /// random speed in this range (`None`: off).
    #[serde(default)]
    pub time_warp: Option<[f32; 2]>,
    /// How the key count of a training window is drawn from `min_keys..=max_keys`.
    #[serde(default)]
    pub key_count: KeyCount,
    /// Where the keys of a training window lie.
    #[serde(default)]
    pub key_layout: KeyLayout,
    /// The curve between keys that the Δ variant corrects (and reads as its base input).
    #[serde(default)]
    pub base: BaseCurve,
    /// Weight of the foot-contact term (beyond the paper; 0 is the paper's loss): L1 between the
    /// predicted and the true horizontal ankle velocity over the frames where the true ankle is
    /// in contact (the evaluation's detector), so that fills learn to keep planted feet still.
    #[serde(default)]
    pub skate_weight: f32,
    /// Dropout after each layer's attention and feed-forward block while training (beyond the
    /// paper; 0, the paper's, by default): a regulariser. Inference never drops.
    #[serde(default)]
    pub dropout: f32,
}

/// The interpolation between keys under the Δ variant's correction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BaseCurve {
    /// Root linear, rotation features SLERP (the Δ-interpolator of Oreshkin et al.).
    #[default]
    Lerp,
    /// The `cubic` baseline's Hermite curves through the keys (beyond both papers): closer to
    /// the motion at short gaps, so the correction has less to do there.
    Cubic,
    /// LERP plus a learned share, per frame and output channel, of the step from LERP to the
    /// cubic curves (beyond both papers): the model chooses the curve as well as the correction.
    Blend,
}

/// The distribution of the number of keys in a training window.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KeyCount {
    /// Every count in `min..=max` equally likely (METHOD §5).
    #[default]
    Uniform,
    /// Log-uniform counts (beyond the paper): each doubling of the key spacing gets the same
    /// share of windows, so sparse keys (long gaps) are drawn more often than under `Uniform`.
    LogUniform,
}

/// Where the keys of a training window lie.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KeyLayout {
    /// Anywhere: as many distinct frames as [`KeyCount`] draws (METHOD §5).
    #[default]
    Random,
    /// Half the windows as `Random`; the other half keyed every N frames from the first, and on
    /// the last (beyond the paper): the layout an animator keys and the protocol scores, rare
    /// under `Random`. N is drawn log-uniformly over the spacings of the key range
    /// (`(frames − 1) / (max_keys − 1)` to `(frames − 1) / (min_keys − 1)`).
    Mixed,
}

impl InbetweenConfig {
    /// The paper's sizes (for a GPU): 3 × 6 layers, d 512, 8 heads; 50,000 steps of batch 32
    /// with 10,000 warm-up steps are the reference schedule.
    #[must_use]
    pub fn reference() -> Self {
        Self {
            preset: "reference".into(),
            d_model: 512,
            n_heads: 8,
            layers: [6, 6, 6],
            d_ff: 1024,
            relative_clip: 50,
            window_frames: 128,
            min_keys: 5,
            max_keys: 36,
            batch_clips: 32,
            learning_rate: 1e-4,
            warmup_steps: 10_000,
            weight_decay: 0.0,
            fk_weight: 0.1,
            foq: true,
            rpa_gamma_m: 0.05,
            residual: false,
            canonical_heading: false,
            smoothing_passes: 4,
            time_warp: None,
            key_count: KeyCount::Uniform,
            key_layout: KeyLayout::Random,
            base: BaseCurve::Lerp,
            skate_weight: 0.0,
            dropout: 0.0,
        }
    }

    /// The faithful method sized for a 2-core CPU (docs/EXPERIMENTS.md, "Stage II: the learned in-betweener", has the measurements).
    #[must_use]
    pub fn cpu() -> Self {
        Self {
            preset: "cpu".into(),
            d_model: 128,
            n_heads: 4,
            layers: [2, 2, 2],
            d_ff: 256,
            batch_clips: 16,
            learning_rate: 5e-4,
            warmup_steps: 200,
            weight_decay: 0.01,
            ..Self::reference()
        }
    }

    /// [`InbetweenConfig::cpu`] predicting a correction of LERP, in windows turned to face +Z
    /// (both beyond the paper).
    #[must_use]
    pub fn cpu_delta() -> Self {
        Self {
            preset: "cpu-delta".into(),
            residual: true,
            canonical_heading: true,
            ..Self::cpu()
        }
    }

    /// A very small configuration for tests.
    #[must_use]
    pub fn tiny() -> Self {
        Self {
            preset: "tiny".into(),
            d_model: 32,
            n_heads: 2,
            layers: [1, 1, 1],
            d_ff: 64,
            relative_clip: 8,
            window_frames: 16,
            min_keys: 3,
            max_keys: 6,
            batch_clips: 4,
            learning_rate: 3e-3,
            warmup_steps: 2,
            ..Self::cpu()
        }
    }

    /// [`InbetweenConfig::tiny`] as a correction of its base, like `cpu-delta` (for tests).
    #[must_use]
    pub fn tiny_delta() -> Self {
        Self {
            preset: "tiny-delta".into(),
            residual: true,
            canonical_heading: true,
            ..Self::tiny()
        }
    }

    pub const PRESETS: [&str; 5] = ["reference", "cpu", "cpu-delta", "tiny", "tiny-delta"];

    /// A preset by name.
    #[must_use]
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "reference" => Some(Self::reference()),
            "cpu" => Some(Self::cpu()),
            "cpu-delta" => Some(Self::cpu_delta()),
            "tiny" => Some(Self::tiny()),
            "tiny-delta" => Some(Self::tiny_delta()),
            _ => None,
        }
    }

    /// Linear warm-up, then linear decay to zero at `total_steps` (as stage I).
    #[must_use]
    pub fn learning_rate_at(&self, step: usize, total_steps: usize) -> f64 {
        crate::model::warmup_then_decay(self.learning_rate, self.warmup_steps, step, total_steps)
    }
}
