//! Times training on this machine: a stage-I step of a preset on one thread and split over every
//! core, side by side (steps interleaved), the same for a stage-II step, and the stage-I decoder's
//! inference on 128 frames.
//!
//! `cargo run --release -p inbetween-learn --example train_bench [preset] [steps] [stage-II preset]`
//! (presets `cpu` and `cpu-delta` by default; data from `$INBETWEEN_DATA`, default `../shared/data`:
//! Bandai as stage I's source, CMU Daz 02_01 as the target, CMU Daz clips as stage II's motion).

use std::time::Instant;

use burn::tensor::{Device, Tensor, TensorData};
use inbetween_io::{LoadOptions, load_motion};
use inbetween_learn::geometry::quat_to_wxyz;
use inbetween_learn::model::{DecoderOutput, POINT_FEATURES};
use inbetween_learn::stage2::train::{Stage2Batch, TargetMotionSet};
use inbetween_learn::stage2::{InbetweenConfig, Stage2Trainer};
use inbetween_learn::train::{Batch, SourceSet, Target, Trainer, batch_rng, prediction_loss};
use inbetween_learn::{DecoderConfig, PointDecoder};

/// Median seconds of a step on one thread and on every core, steps interleaved.
fn side_by_side<B>(
    steps: usize,
    mut batch: impl FnMut(usize) -> B,
    mut one: impl FnMut(&B),
    mut all: impl FnMut(&B),
) -> (f64, f64) {
    let (mut one_secs, mut all_secs) = (Vec::new(), Vec::new());
    for step in 0..steps.max(1) {
        let b = batch(step);
        let t = Instant::now();
        one(&b);
        one_secs.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        all(&b);
        all_secs.push(t.elapsed().as_secs_f64());
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (median(&mut one_secs), median(&mut all_secs))
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let preset = args.first().map_or("cpu", String::as_str);
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let config =
        DecoderConfig::preset(preset).ok_or_else(|| anyhow::anyhow!("no preset {preset}"))?;
    let data = std::env::var_os("INBETWEEN_DATA").map_or_else(
        || std::path::PathBuf::from("../shared/data"),
        std::path::PathBuf::from,
    );
    let target = load_motion(&data.join("cmu_daz/02_01.bvh"), &LoadOptions::default())?;
    let target = Target::new(target.skeleton)?;
    let mut set = SourceSet::default();
    let files = inbetween_io::motion_files(&[data.join("bandai/dataset1")])?;
    for file in files.iter().take(40) {
        let m = load_motion(file, &LoadOptions::default())?;
        for c in &m.clips {
            set.add(&m.skeleton, &c.clip, &c.name, config.window_frames, None)?;
        }
    }
    let device = Device::flex();
    // Old (the whole batch on one thread) and new (split over every core) side by side, their
    // steps interleaved so that both see the same machine load.
    let threads = inbetween_learn::parallel::default_threads();
    let mut one = Trainer::new(config.clone(), target.clone(), 10_000, &device).with_threads(1);
    let mut all =
        Trainer::new(config.clone(), target.clone(), 10_000, &device).with_threads(threads);
    let t0 = Instant::now();
    let (m1, mn) = side_by_side(
        steps,
        |step| Batch::sample(&set, &target, &config, &mut batch_rng(0, step)),
        |b| {
            let _ = one.train_step(b);
        },
        |b| {
            let _ = all.train_step(b);
        },
    );
    let per_step = t0.elapsed().as_secs_f64() / steps.max(1) as f64;
    println!(
        "{preset}: batch {} × {} frames, {} → {} points: step median {m1:.3} s on 1 thread ({:.2} steps/s), {mn:.3} s on {threads} ({:.2} steps/s, {:.2}×); {:.1} ms a step besides (batch sampling)",
        config.batch_clips,
        config.window_frames,
        config.source_points,
        config.prediction_points,
        1.0 / m1,
        1.0 / mn,
        m1 / mn,
        (per_step - m1 - mn) * 1e3
    );

    // The loss's floor at these point counts: CMU Daz clips as source, the true motion as the
    // prediction (other draws), on the Daz skeleton itself.
    let mut daz = SourceSet::default();
    for file in inbetween_io::motion_files(&[data.join("cmu_daz")])?
        .iter()
        .take(12)
    {
        let m = load_motion(file, &LoadOptions::default())?;
        for c in &m.clips {
            daz.add(&m.skeleton, &c.clip, &c.name, config.window_frames, None)?;
        }
    }
    let batch = Batch::sample(&daz, &target, &config, &mut batch_rng(7, 0));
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
        root_pos: Tensor::from_data(TensorData::new(root, [b, f, 3]), &device),
        raw_quats: Tensor::from_data(TensorData::new(rot, [b, f, v, 4]), &device),
    };
    let (_, floor) = prediction_loss(oracle, &config, &target, &batch, 1.0, &device);
    println!(
        "{preset}: loss of the true motion (Daz on Daz, other draws): global {:.4} m, normalised {:.4}, velocity {:.4} m",
        floor.global, floor.normalised, floor.velocity
    );

    // Stage II on CMU Daz motion (as stage I would give it back), old and new side by side.
    let preset2 = args.get(2).map_or("cpu-delta", String::as_str);
    let config2 = InbetweenConfig::preset(preset2)
        .ok_or_else(|| anyhow::anyhow!("no stage-II preset {preset2}"))?;
    let motion = TargetMotionSet {
        clips: daz
            .clips
            .iter()
            .map(|(_, n, g)| (n.clone(), g.clone()))
            .collect(),
    };
    let mut one2 =
        Stage2Trainer::new(config2.clone(), target.clone(), 10_000, &device).with_threads(1);
    let mut all2 =
        Stage2Trainer::new(config2.clone(), target.clone(), 10_000, &device).with_threads(threads);
    let (s1, sn) = side_by_side(
        steps,
        |step| {
            Stage2Batch::sample(&motion, &target, &config2, &mut batch_rng(1, step))
                .expect("Daz clips are long enough")
        },
        |b| {
            let _ = one2.train_step(b);
        },
        |b| {
            let _ = all2.train_step(b);
        },
    );
    println!(
        "{preset2}: batch {} × {} frames: step median {s1:.3} s on 1 thread ({:.2} steps/s), {sn:.3} s on {threads} ({:.2} steps/s, {:.2}×)",
        config2.batch_clips,
        config2.window_frames,
        1.0 / s1,
        1.0 / sn,
        s1 / sn
    );

    let model = PointDecoder::new(&config, target.rig.valid.len(), &device);
    let frames: usize = 128;
    let w = config.window_frames.min(frames);
    // As `Retargeter::retarget` cuts a clip: half-overlapping windows, the last one flush.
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
            &device,
        );
        let out = model.forward(x, config.frame_index_dim);
        let _ = out.raw_quats.into_data();
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{preset}: decoder forward for {frames} frames ({windows} half-overlapping windows of {w}): median {:.1} ms",
        times[times.len() / 2] * 1e3
    );
    Ok(())
}
