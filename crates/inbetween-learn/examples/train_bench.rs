//! Times training on this machine, old and new side by side (steps interleaved, so both see the
//! same machine load), both split over every core: stage I with the preset's point activation
//! against LeakyReLU, and stage II with every layer on every frame against the encoder on the key
//! rows. Each reports the median step, steps/s and the mean loss of its last tenth of steps;
//! then the stage-I decoder's inference on 128 frames.
//!
//! `cargo run --release -p inbetween-learn --example train_bench [preset] [steps] [stage-II preset]`
//! (presets `cpu` and `cpu-delta` by default; data from `$INBETWEEN_DATA`, default `../shared/data`:
//! Bandai as stage I's source, CMU Daz 02_01 as the target, CMU Daz clips as stage II's motion).

use std::time::Instant;

use burn::tensor::{Device, Tensor, TensorData};
use inbetween_io::{LoadOptions, load_motion};
use inbetween_learn::geometry::quat_to_wxyz;
use inbetween_learn::model::{DecoderOutput, POINT_FEATURES};
use inbetween_learn::stage2::train::{Stage2, Stage2Batch, TargetMotionSet};
use inbetween_learn::stage2::{InbetweenConfig, Stage2Trainer};
use inbetween_learn::train::{Batch, SourceSet, Target, Trainer, batch_rng, prediction_loss};
use inbetween_learn::trainer::Trainer as StageTrainer;
use inbetween_learn::{DecoderConfig, PointActivation, PointDecoder};

/// One side of a comparison: its median step in seconds and the mean loss of its last tenth of
/// steps.
struct Side {
    median_secs: f64,
    late_loss: f64,
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:.3} s a step ({:.2} steps/s), late loss {:.4}",
            self.median_secs,
            1.0 / self.median_secs,
            self.late_loss
        )
    }
}

/// Old and new on the same batches, their steps interleaved; each closure returns its loss.
fn side_by_side<B>(
    steps: usize,
    mut batch: impl FnMut(usize) -> B,
    mut old: impl FnMut(&B) -> f32,
    mut new: impl FnMut(&B) -> f32,
) -> (Side, Side) {
    let steps = steps.max(1);
    let (mut secs, mut losses) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
    for step in 0..steps {
        let b = batch(step);
        let t = Instant::now();
        losses[0].push(f64::from(old(&b)));
        secs[0].push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        losses[1].push(f64::from(new(&b)));
        secs[1].push(t.elapsed().as_secs_f64());
    }
    let late = (steps / 10).max(1);
    let side = |secs: &mut Vec<f64>, losses: &[f64]| {
        secs.sort_by(f64::total_cmp);
        Side {
            median_secs: secs[secs.len() / 2],
            late_loss: losses[steps - late..].iter().sum::<f64>() / late as f64,
        }
    };
    let [s0, s1] = &mut secs;
    (side(s0, &losses[0]), side(s1, &losses[1]))
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let preset = args.first().map_or("cpu", String::as_str);
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let preset2 = args.get(2).map_or("cpu-delta", String::as_str);
    let config =
        DecoderConfig::preset(preset).ok_or_else(|| anyhow::anyhow!("no preset {preset}"))?;
    let config2 = InbetweenConfig::preset(preset2)
        .ok_or_else(|| anyhow::anyhow!("no stage-II preset {preset2}"))?;
    let data = std::env::var_os("INBETWEEN_DATA").map_or_else(
        || std::path::PathBuf::from("../shared/data"),
        std::path::PathBuf::from,
    );
    let target = load_motion(&data.join("cmu_daz/02_01.bvh"), &LoadOptions::default())?;
    let target = Target::new(target.skeleton)?;
    let device = Device::flex();
    let bandai = source_set(&data.join("bandai/dataset1"), 40, &config)?;
    stage1_activations(&config, &target, &bandai, steps, &device);
    let daz = source_set(&data.join("cmu_daz"), 12, &config)?;
    loss_floor(&config, &target, &daz, &device);
    stage2_key_rows(&config2, &target, &daz, steps, &device);
    decoder_forward(&config, &target, &device);
    Ok(())
}

/// The first `files` clips under `dir`, ready to be windowed for `config`.
fn source_set(
    dir: &std::path::Path,
    files: usize,
    config: &DecoderConfig,
) -> anyhow::Result<SourceSet> {
    let mut set = SourceSet::default();
    for file in inbetween_io::motion_files(&[dir.to_path_buf()])?
        .iter()
        .take(files)
    {
        let m = load_motion(file, &LoadOptions::default())?;
        for c in &m.clips {
            set.add(&m.skeleton, &c.clip, &c.name, config.window_frames, None)?;
        }
    }
    Ok(set)
}

/// Stage I with the preset's point activation against LeakyReLU.
fn stage1_activations(
    config: &DecoderConfig,
    target: &Target,
    set: &SourceSet,
    steps: usize,
    device: &Device,
) {
    let leaky = DecoderConfig {
        point_activation: PointActivation::LeakyRelu,
        ..config.clone()
    };
    let mut old = Trainer::new(config.clone(), target.clone(), steps, device);
    let mut new = Trainer::new(leaky, target.clone(), steps, device);
    let (a, b) = side_by_side(
        steps,
        |step| Batch::sample(set, target, config, &mut batch_rng(0, step)),
        |b| old.train_step(b).total,
        |b| new.train_step(b).total,
    );
    println!(
        "{}, batch {} × {} frames, {} → {} points, {} threads, {steps} steps:\n  {:?}: {a}\n  LeakyRelu: {b} ({:.2}× the steps/s)",
        config.preset,
        config.batch_clips,
        config.window_frames,
        config.source_points,
        config.prediction_points,
        inbetween_learn::parallel::default_threads(),
        config.point_activation,
        a.median_secs / b.median_secs
    );
}

/// The loss's floor at these point counts: CMU Daz clips as source, the true motion as the
/// prediction (other draws), on the Daz skeleton itself.
fn loss_floor(config: &DecoderConfig, target: &Target, daz: &SourceSet, device: &Device) {
    let batch = Batch::sample(daz, target, config, &mut batch_rng(7, 0));
    let (b, f, v) = (batch.clips, batch.frames, target.rig.valid.len());
    let (mut root, mut rot) = (Vec::new(), Vec::new());
    for (window, centre) in &batch.windows {
        for t in 0..f {
            root.extend((window.frame_pos(t)[0] - *centre).to_array());
            for &j in &target.rig.valid {
                rot.extend(quat_to_wxyz(window.frame_rot(t)[j]));
            }
        }
    }
    let oracle = DecoderOutput {
        root_pos: Tensor::from_data(TensorData::new(root, [b, f, 3]), device),
        raw_quats: Tensor::from_data(TensorData::new(rot, [b, f, v, 4]), device),
    };
    let (_, floor) = prediction_loss(oracle, config, target, &batch, 1.0, device);
    println!(
        "{}: loss of the true motion (Daz on Daz, other draws): global {:.4} m, normalised {:.4}, velocity {:.4} m",
        config.preset, floor.global, floor.normalised, floor.velocity
    );
}

/// Stage II on CMU Daz motion (as stage I would give it back): every layer on every frame
/// against the encoder on the key rows, from the same weights.
fn stage2_key_rows(
    config2: &InbetweenConfig,
    target: &Target,
    daz: &SourceSet,
    steps: usize,
    device: &Device,
) {
    let motion = TargetMotionSet {
        clips: daz
            .clips
            .iter()
            .map(|(_, n, g)| (n.clone(), g.clone()))
            .collect(),
    };
    let mut every_row =
        StageTrainer::<Stage2<true>>::new(config2.clone(), target.clone(), steps, device);
    let mut key_rows = Stage2Trainer::new(config2.clone(), target.clone(), steps, device);
    key_rows.model = every_row.model.clone();
    let (a, b) = side_by_side(
        steps,
        |step| {
            Stage2Batch::sample(&motion, target, config2, &mut batch_rng(1, step))
                .expect("Daz clips are long enough")
        },
        |b| every_row.train_step(b).total,
        |b| key_rows.train_step(b).total,
    );
    println!(
        "{}, batch {} × {} frames, {} threads, {steps} steps:\n  every row: {a}\n  key rows:  {b} ({:.2}× the steps/s)",
        config2.preset,
        config2.batch_clips,
        config2.window_frames,
        inbetween_learn::parallel::default_threads(),
        a.median_secs / b.median_secs
    );
}

/// The stage-I decoder's inference on 128 frames, cut as `Retargeter::retarget` cuts a clip:
/// half-overlapping windows, the last one flush.
fn decoder_forward(config: &DecoderConfig, target: &Target, device: &Device) {
    let model = PointDecoder::new(config, target.rig.valid.len(), device);
    let frames: usize = 128;
    let w = config.window_frames.min(frames);
    let hop = (w / 2).max(1);
    let windows = (0..)
        .map(|i| i * hop)
        .take_while(|&s| s + w < frames)
        .count()
        + 1;
    let input = vec![0.1_f32; windows * w * config.source_points * POINT_FEATURES];
    let mut times = Vec::new();
    for _ in 0..7 {
        let t0 = Instant::now();
        let x = Tensor::<4>::from_data(
            TensorData::new(
                input.clone(),
                [windows, w, config.source_points, POINT_FEATURES],
            ),
            device,
        );
        let out = model.forward(x, config);
        let _ = out.raw_quats.into_data();
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{}: decoder forward for {frames} frames ({windows} half-overlapping windows of {w}): median {:.1} ms",
        config.preset,
        times[times.len() / 2] * 1e3
    );
}
