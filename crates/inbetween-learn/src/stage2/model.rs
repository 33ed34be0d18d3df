//! The in-betweener of METHOD §5 (CITL-style) and its configuration.
//!
//! Three stacks of post-norm layers (RMSNorm, GELU) with relative position attention (a learned
//! bias per head and frame offset, clipped at ±`relative_clip`; no absolute positions):
//! an encoder whose attention sees keyframes only, an intermediate stack whose queries start at
//! zero and cross-attend the keyframe encodings, and a decoder over all frames. The output is the
//! root position and one rotation feature (FOQ) per valid joint for every frame; the Δ variant
//! adds it to the LERP between the keys instead of predicting it from scratch.

pub use super::config::{BaseCurve, InbetweenConfig, KeyCount, KeyLayout};
use super::window::{PHASE_FEATURES, input_width, output_width};
use crate::geometry::int_tensor;
use burn::module::{Initializer, Module, Param};
use burn::nn::{Linear, LinearConfig, RmsNorm, RmsNormConfig};
use burn::tensor::activation::{gelu, sigmoid, softmax};
use burn::tensor::{Device, Tensor, TensorData};

/// Multi-head attention with a learned bias per head and clipped frame offset.
#[derive(Module, Debug)]
pub struct RelativeAttention {
    query: Linear,
    key: Linear,
    value: Linear,
    output: Linear,
    /// `[heads, 2·clip + 1]`, indexed by `clamp(j − i, −clip, clip) + clip`.
    bias: Param<Tensor<2>>,
    n_heads: usize,
    clip: usize,
}

impl RelativeAttention {
    fn new(config: &InbetweenConfig, device: &Device) -> Self {
        let d = config.d_model;
        Self {
            query: LinearConfig::new(d, d).init(device),
            key: LinearConfig::new(d, d).init(device),
            value: LinearConfig::new(d, d).init(device),
            output: LinearConfig::new(d, d).init(device),
            bias: Param::from_tensor(local_bias(config.n_heads, config.relative_clip, device)),
            n_heads: config.n_heads,
            clip: config.relative_clip,
        }
    }

    /// `queries [B, Fq, D]` at frames `at.queries` attend `context [B, Fc, D]` at frames
    /// `at.context`; `mask [B, 1, 1, Fc]` is added to the logits (0 where a frame may be
    /// attended, a large negative number where not).
    fn forward(
        &self,
        queries: Tensor<3>,
        context: Tensor<3>,
        at: Frames<'_>,
        mask: Option<&Tensor<4>>,
    ) -> Tensor<3> {
        let [b, fq, d] = queries.dims();
        let fc = context.dims()[1];
        let h = self.n_heads;
        let dh = d / h;
        let split = |x: Tensor<3>, f: usize| x.reshape([b, f, h, dh]).swap_dims(1, 2);
        let q = split(self.query.forward(queries), fq);
        let k = split(self.key.forward(context.clone()), fc);
        let v = split(self.value.forward(context), fc);
        let scale = 1.0 / (dh as f32).sqrt();
        let mut logits = q.matmul(k.swap_dims(2, 3)).mul_scalar(scale);
        let device = logits.device();
        logits = logits + self.relative_bias(at, &device);
        if let Some(mask) = mask {
            logits = logits + mask.clone();
        }
        let attended = softmax(logits, 3).matmul(v);
        self.output
            .forward(attended.swap_dims(1, 2).reshape([b, fq, d]))
    }

    /// `[1, heads, Fq, Fc]` (or `[B, heads, Fq, Fc]` when a side lists frames per window): each
    /// head's bias for the offset from query to context frame.
    fn relative_bias(&self, at: Frames<'_>, device: &Device) -> Tensor<4> {
        let c = self.clip as isize;
        let (fq, fc) = (at.queries.len(), at.context.len());
        let windows = at.queries.windows().max(at.context.windows());
        let mut index = Vec::with_capacity(windows * fq * fc);
        for w in 0..windows {
            for i in at.queries.iter(w) {
                for j in at.context.iter(w) {
                    index.push(((j as isize - i as isize).clamp(-c, c) + c) as usize);
                }
            }
        }
        let bias = self.bias.val().select(1, int_tensor(&index, device));
        if windows == 1 {
            bias.reshape([1, self.n_heads, fq, fc])
        } else {
            bias.reshape([self.n_heads, windows, fq, fc])
                .swap_dims(0, 1)
        }
    }
}

/// Which frames of the window a layer's rows are.
#[derive(Clone, Copy, Debug)]
pub struct Frames<'a> {
    pub queries: Rows<'a>,
    pub context: Rows<'a>,
}

impl<'a> Frames<'a> {
    /// Rows are frames `0..f` on both sides (training, and the layers over every frame).
    #[must_use]
    pub fn all(f: usize) -> Self {
        Self {
            queries: Rows::All(f),
            context: Rows::All(f),
        }
    }
}

/// The frames of a tensor's rows: `0..f`, or listed.
#[derive(Clone, Copy, Debug)]
pub enum Rows<'a> {
    All(usize),
    Listed(&'a [usize]),
    /// Frames `start..end`.
    Range(usize, usize),
    /// Each window of the batch its own frames, as many for every window ([`KeyRows`]).
    PerWindow(&'a [Vec<usize>]),
}

impl Rows<'_> {
    fn len(self) -> usize {
        match self {
            Self::All(f) => f,
            Self::Listed(frames) => frames.len(),
            Self::Range(start, end) => end - start,
            Self::PerWindow(windows) => windows.first().map_or(0, Vec::len),
        }
    }

    /// How many windows the rows differ over (1 unless [`Rows::PerWindow`]).
    fn windows(self) -> usize {
        match self {
            Self::PerWindow(windows) => windows.len().max(1),
            _ => 1,
        }
    }

    /// The frames of window `w`'s rows.
    fn iter(self, w: usize) -> impl Iterator<Item = usize> {
        let (range, listed) = match self {
            Self::All(f) => (0..f, &[][..]),
            Self::Listed(frames) => (0..0, frames),
            Self::Range(start, end) => (start..end, &[][..]),
            Self::PerWindow(windows) => (0..0, windows.get(w).map_or(&[][..], Vec::as_slice)),
        };
        range.chain(listed.iter().copied())
    }
}

/// Each window's key frames, padded to the batch's most keys, for
/// [`Inbetweener::forward_keys`]: padding repeats a window's last key and is masked.
pub struct KeyRows {
    frames: Vec<Vec<usize>>,
    /// `[B·K]`: the rows of the keys in the batch's `[B·F, ·]` rows.
    rows: Tensor<1, burn::tensor::Int>,
    /// `[B, 1, 1, K]`: 0 at a key, [`MASKED`] at padding.
    mask: Tensor<4>,
}

impl KeyRows {
    /// `keys[b]` lists window `b`'s key frames (of `frames` frames each).
    #[must_use]
    pub fn new(keys: &[Vec<usize>], frames: usize, device: &Device) -> Self {
        let k = keys.iter().map(Vec::len).max().unwrap_or(0).max(1);
        let mut padded = Vec::with_capacity(keys.len());
        let (mut rows, mut mask) = (Vec::new(), Vec::new());
        for (b, window) in keys.iter().enumerate() {
            let last = window.last().copied().unwrap_or(0);
            let mut listed = window.clone();
            listed.resize(k, last);
            for (i, &frame) in listed.iter().enumerate() {
                rows.push(b * frames + frame);
                mask.push(if i < window.len() { 0.0 } else { MASKED });
            }
            padded.push(listed);
        }
        Self {
            frames: padded,
            rows: int_tensor(&rows, device),
            mask: Tensor::from_data(TensorData::new(mask, [keys.len(), 1, 1, k]), device),
        }
    }
}

/// The relative bias at initialisation: `−slope_h·|Δ|` with slopes `2^−(h+1)` (as ALiBi), so
/// that from the first step each frame attends most to the keys near it. A zero bias would
/// give every in-between frame the same attention, hence the same output, until it is learned.
fn local_bias(heads: usize, clip: usize, device: &Device) -> Tensor<2> {
    let mut v = Vec::with_capacity(heads * (2 * clip + 1));
    for h in 0..heads {
        let slope = 0.5_f32.powi(h as i32 + 1);
        for r in 0..=2 * clip {
            v.push(-slope * (r as f32 - clip as f32).abs());
        }
    }
    Tensor::from_data(TensorData::new(v, [heads, 2 * clip + 1]), device)
}

/// A post-norm layer: `x = norm(x + attn(x, context)); x = norm(x + ff(x))`.
#[derive(Module, Debug)]
pub struct Layer {
    attention: RelativeAttention,
    norm_attention: RmsNorm,
    ff_in: Linear,
    ff_out: Linear,
    norm_ff: RmsNorm,
    /// [`InbetweenConfig::dropout`] (a constant of the module: not in the weights).
    dropout: f32,
}

impl Layer {
    fn new(config: &InbetweenConfig, device: &Device) -> Self {
        Self {
            attention: RelativeAttention::new(config, device),
            norm_attention: RmsNormConfig::new(config.d_model).init(device),
            ff_in: LinearConfig::new(config.d_model, config.d_ff).init(device),
            ff_out: LinearConfig::new(config.d_ff, config.d_model).init(device),
            norm_ff: RmsNormConfig::new(config.d_model).init(device),
            dropout: config.dropout,
        }
    }

    /// Self-attention when `context` is `None`.
    fn forward(
        &self,
        x: Tensor<3>,
        context: Option<Tensor<3>>,
        at: Frames<'_>,
        mask: Option<&Tensor<4>>,
    ) -> Tensor<3> {
        let context = context.unwrap_or_else(|| x.clone());
        let attended = self.drop(self.attention.forward(x.clone(), context, at, mask));
        let x = self.norm_attention.forward(x + attended);
        let ff = self.drop(self.ff_out.forward(gelu(self.ff_in.forward(x.clone()))));
        self.norm_ff.forward(x + ff)
    }

    /// Inverted dropout while training (the weights on an autodiff device), the identity
    /// otherwise. The weights decide, not `x`: the batch's inputs may come from the device
    /// without autodiff, and so may the activations they lead to.
    fn drop(&self, x: Tensor<3>) -> Tensor<3> {
        if self.dropout <= 0.0 || !self.ff_in.weight.val().device().is_autodiff() {
            return x;
        }
        let keep = 1.0 - f64::from(self.dropout);
        let mask = x.random_like(burn::tensor::Distribution::Bernoulli(keep));
        (x * mask).mul_scalar(1.0 / keep)
    }
}

/// The in-betweener for a target with a fixed number of valid joints.
#[derive(Module, Debug)]
pub struct Inbetweener {
    input: Linear,
    encoder: Vec<Layer>,
    intermediate: Vec<Layer>,
    decoder: Vec<Layer>,
    output: Linear,
    /// The blend variant's logits of the share of the way from LERP to cubic (zero-initialised:
    /// it starts half way).
    gate: Option<Linear>,
}

/// The model's input for `B` windows of `F` frames.
pub struct InbetweenInput {
    /// `[B, F, input_width]`, zero off the keys.
    pub features: Tensor<3>,
    /// `[B, 1, 1, F]`: 0 at keys, −1e4 elsewhere.
    pub key_mask: Tensor<4>,
    /// `[B, F, output_width]`: the LERP base (added to the output by the Δ variant).
    pub base: Tensor<3>,
    /// `[B, F, output_width]`: the cubic curves (the blend variant only).
    pub alt: Option<Tensor<3>>,
    /// `[B, F, PHASE_FEATURES]`: each frame's place between its keys (read by the Δ variant).
    pub phase: Tensor<3>,
    /// `[B, F, 2·input_width]`: the previous and next key's inputs (read by the Δ variant).
    pub bracket: Tensor<3>,
}

/// Input width of the model: the key features, and for the Δ variant also the LERP base, the
/// phase between keys and the inputs of the two keys around each frame.
#[must_use]
pub fn model_input_width(config: &InbetweenConfig, num_valid: usize) -> usize {
    input_width(num_valid)
        + if config.residual {
            output_width(num_valid)
                + PHASE_FEATURES
                + 2 * input_width(num_valid)
                + if config.base == BaseCurve::Blend {
                    output_width(num_valid)
                } else {
                    0
                }
        } else {
            0
        }
}

/// Logit offset that keeps attention off non-key frames.
pub const MASKED: f32 = -1e4;

impl Inbetweener {
    #[must_use]
    pub fn new(config: &InbetweenConfig, num_valid: usize, device: &Device) -> Self {
        let stack = |n: usize| (0..n).map(|_| Layer::new(config, device)).collect();
        Self {
            input: LinearConfig::new(model_input_width(config, num_valid), config.d_model)
                .init(device),
            encoder: stack(config.layers[0]),
            intermediate: stack(config.layers[1]),
            decoder: stack(config.layers[2]),
            // The Δ variant starts as LERP exactly; the other near the identity rotation.
            output: LinearConfig::new(config.d_model, output_width(num_valid))
                .with_initializer(if config.residual {
                    Initializer::Zeros
                } else {
                    Initializer::Normal {
                        mean: 0.0,
                        std: 0.01,
                    }
                })
                .init(device),
            gate: (config.residual && config.base == BaseCurve::Blend).then(|| {
                LinearConfig::new(config.d_model, output_width(num_valid))
                    .with_initializer(Initializer::Zeros)
                    .init(device)
            }),
        }
    }

    /// Number of valid joints this model predicts.
    #[must_use]
    pub fn num_valid(&self) -> usize {
        let [_, out] = self.output.weight.dims();
        (out - 3) / 4
    }

    /// Root positions and raw rotation features `[B, F, output_width]`: every layer on every
    /// frame, the key mask keeping attention on the keys (the reference for
    /// [`Self::forward_keys`]).
    #[must_use]
    pub fn forward(&self, input: InbetweenInput, residual: bool) -> Tensor<3> {
        let [b, f, _] = input.features.dims();
        let device = input.features.device();
        let step_to_alt = self.step_to_alt(&input);
        let embedded = self.embed(&input, residual, step_to_alt.as_ref(), None);
        let all = Frames::all(f);
        let mask = Some(&input.key_mask);
        let mut keys = embedded.clone();
        for layer in &self.encoder {
            keys = layer.forward(keys, None, all, mask);
        }
        let d = keys.dims()[2];
        let mut x = Tensor::<3>::zeros([b, f, d], &device);
        for layer in &self.intermediate {
            x = layer.forward(x, Some(keys.clone()), all, mask);
        }
        self.decode(x, embedded, &input, residual, step_to_alt)
    }

    /// [`Self::forward`] with the encoder on each window's key rows only, and the intermediate
    /// layers attending them only: the rows the mask gives no weight (e^−10⁴ is 0 in f32) are
    /// never computed, so the output and its gradients are the same to float rounding, for
    /// less work (training's forward; [`Self::forward_parts`] does the same for one window at
    /// inference).
    #[must_use]
    pub fn forward_keys(&self, input: InbetweenInput, residual: bool, keys: &KeyRows) -> Tensor<3> {
        let [b, f, _] = input.features.dims();
        let device = input.features.device();
        let step_to_alt = self.step_to_alt(&input);
        let embedded = self.embed(&input, residual, step_to_alt.as_ref(), None);
        let d = embedded.dims()[2];
        let k = Rows::PerWindow(&keys.frames).len();
        let on_keys = Rows::PerWindow(&keys.frames);
        let mask = Some(&keys.mask);
        let mut key_rows = embedded
            .clone()
            .reshape([b * f, d])
            .select(0, keys.rows.clone())
            .reshape([b, k, d]);
        for layer in &self.encoder {
            let at = Frames {
                queries: on_keys,
                context: on_keys,
            };
            key_rows = layer.forward(key_rows, None, at, mask);
        }
        let mut x = Tensor::<3>::zeros([b, f, d], &device);
        for layer in &self.intermediate {
            let at = Frames {
                queries: Rows::All(f),
                context: on_keys,
            };
            x = layer.forward(x, Some(key_rows.clone()), at, mask);
        }
        self.decode(x, embedded, &input, residual, step_to_alt)
    }

    /// The decoder over every frame and the output layer, from the intermediate stack's rows.
    fn decode(
        &self,
        x: Tensor<3>,
        embedded: Tensor<3>,
        input: &InbetweenInput,
        residual: bool,
        step_to_alt: Option<Tensor<3>>,
    ) -> Tensor<3> {
        let f = x.dims()[1];
        // The decoder also sees each frame's own input (which frames are keys, and for the Δ
        // variant the LERP there).
        let mut x = x + embedded;
        for layer in &self.decoder {
            x = layer.forward(x, None, Frames::all(f), None);
        }
        self.head(x, input, residual, step_to_alt)
    }

    /// [`Self::forward`] for one window whose keys are at `key_frames`: the encoder runs on the
    /// key frames only, and the intermediate layers attend them only. The other rows of the
    /// encoder are never read, and the mask gives the frames it leaves out no weight (e^−10⁴
    /// is 0 in f32), so the output is the same, for about a third less work.
    ///
    /// The window's frames are split into `parts` runs of rows, each on its own thread of
    /// rayon's pool (one model filling one window used one core). Every row of every layer but
    /// the decoder's attention context depends on its own frame only, so each part runs the
    /// input layer and the intermediate stack on its rows alone, and each decoder layer gathers
    /// the parts as its context. The same numbers for any `parts` to float rounding (the matrix
    /// products have other shapes).
    #[must_use]
    pub fn forward_parts(
        &self,
        input: &InbetweenInput,
        residual: bool,
        key_frames: &[usize],
        parts: usize,
    ) -> Tensor<3> {
        use rayon::prelude::*;
        let f = input.features.dims()[1];
        let device = input.features.device();
        let step_to_alt = self.step_to_alt(input);
        let rows_of = |frames: &[usize]| Some(int_tensor(frames, &device));
        let listed = Rows::Listed(key_frames);
        let on_keys = Frames {
            queries: listed,
            context: listed,
        };
        let mut keys = self.embed(input, residual, step_to_alt.as_ref(), rows_of(key_frames));
        for layer in &self.encoder {
            keys = layer.forward(keys, None, on_keys, None);
        }
        let ranges = crate::parallel::split_ranges(f, parts);
        // Each part's intermediate stack, and the decoder's input on its rows.
        let mut x: Vec<Tensor<3>> = ranges
            .par_iter()
            .map(|r| {
                let frames: Vec<usize> = r.clone().collect();
                let rows = if frames.len() == f {
                    None
                } else {
                    rows_of(&frames)
                };
                let embedded = self.embed(input, residual, step_to_alt.as_ref(), rows);
                let at = Frames {
                    queries: Rows::Range(r.start, r.end),
                    context: listed,
                };
                let [b, rows, d] = embedded.dims();
                let mut x = Tensor::<3>::zeros([b, rows, d], &device);
                for layer in &self.intermediate {
                    x = layer.forward(x, Some(keys.clone()), at, None);
                }
                x + embedded
            })
            .collect();
        for layer in &self.decoder {
            let context = if x.len() == 1 {
                x[0].clone()
            } else {
                Tensor::cat(x.clone(), 1)
            };
            x = ranges
                .par_iter()
                .zip(x)
                .map(|(r, part)| {
                    let at = Frames {
                        queries: Rows::Range(r.start, r.end),
                        context: Rows::All(f),
                    };
                    layer.forward(part, Some(context.clone()), at, None)
                })
                .collect();
        }
        let x = if x.len() == 1 {
            x.swap_remove(0)
        } else {
            Tensor::cat(x, 1)
        };
        self.head(x, input, residual, step_to_alt)
    }

    /// The blend variant's step from the LERP base to the cubic curves (`None` otherwise).
    fn step_to_alt(&self, input: &InbetweenInput) -> Option<Tensor<3>> {
        match (&self.gate, &input.alt) {
            (Some(_), Some(alt)) => Some(alt.clone() - input.base.clone()),
            _ => None,
        }
    }

    /// The input layer on the frames `rows` (every frame for `None`): the key features, and for
    /// the Δ variant also the base, the phase, the bracketing keys and the step to the cubic.
    fn embed(
        &self,
        input: &InbetweenInput,
        residual: bool,
        step_to_alt: Option<&Tensor<3>>,
        rows: Option<Tensor<1, burn::tensor::Int>>,
    ) -> Tensor<3> {
        let pick = |x: &Tensor<3>| match &rows {
            Some(rows) => x.clone().select(1, rows.clone()),
            None => x.clone(),
        };
        let features = if residual {
            let mut parts = vec![
                pick(&input.features),
                pick(&input.base),
                pick(&input.phase),
                pick(&input.bracket),
            ];
            parts.extend(step_to_alt.map(pick));
            Tensor::cat(parts, 2)
        } else {
            pick(&input.features)
        };
        self.input.forward(features)
    }

    /// The output layer on the decoder's last rows `x` (every frame).
    fn head(
        &self,
        x: Tensor<3>,
        input: &InbetweenInput,
        residual: bool,
        step_to_alt: Option<Tensor<3>>,
    ) -> Tensor<3> {
        let out = self.output.forward(x.clone());
        if residual {
            match (&self.gate, step_to_alt) {
                (Some(gate), Some(step)) => {
                    out + input.base.clone() + sigmoid(gate.forward(x)) * step
                }
                _ => out + input.base.clone(),
            }
        } else {
            // Start near the identity rotation: the raw output is an offset from (1, 0, 0, 0).
            let v = self.num_valid();
            let mut identity = vec![0.0_f32; 3 + 4 * v];
            for j in 0..v {
                identity[3 + 4 * j] = 1.0;
            }
            let device = x.device();
            out + Tensor::<3>::from_data(TensorData::new(identity, [1, 1, 3 + 4 * v]), &device)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropout_drops_while_training_only() {
        let config = InbetweenConfig {
            dropout: 0.5,
            ..InbetweenConfig::tiny()
        };
        let ones = |device: &Device| Tensor::<3>::ones([2, 8, config.d_model], device);
        // Inference (weights without autodiff): the identity, so fills are deterministic.
        let layer = Layer::new(&config, &Device::flex());
        let plain = ones(&Device::flex());
        let kept = layer.drop(plain.clone());
        assert_eq!(kept.into_data(), plain.clone().into_data());
        // Training (weights on an autodiff device, whatever the input's device): about half
        // the values dropped, the rest scaled by 1 / keep.
        let layer = Layer::new(&config, &Device::flex().autodiff());
        let trained: Vec<f32> = layer
            .drop(plain)
            .into_data()
            .try_to_vec::<f32>()
            .expect("f32");
        let zeros = trained.iter().filter(|&&v| v == 0.0).count();
        assert!(trained.iter().all(|&v| v == 0.0 || (v - 2.0).abs() < 1e-6));
        assert!(
            (zeros as f32 / trained.len() as f32 - 0.5).abs() < 0.15,
            "{zeros}"
        );
    }
}
