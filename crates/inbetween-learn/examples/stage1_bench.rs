//! Times the stage-I decoder on this machine: one training step of a preset (batch from the
//! built-in test motion is not used; real source clips are) and inference on 128 frames.
//!
//! `cargo run --release -p inbetween-learn --example stage1_bench [preset] [steps]` (preset: `cpu`, default; data
//! from `$INBETWEEN_DATA`, default `../shared/data`: Bandai as source, CMU Daz 02_01 as target).

use std::time::Instant;

use burn::tensor::{Device, Tensor, TensorData};
use inbetween_io::{LoadOptions, load_motion};
use inbetween_learn::geometry::quat_to_wxyz;
use inbetween_learn::model::{DecoderOutput, POINT_FEATURES};
use inbetween_learn::train::{Batch, SourceSet, Target, Trainer, batch_rng, prediction_loss};
use inbetween_learn::{DecoderConfig, PointDecoder};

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
            set.add(&m.skeleton, &c.clip, &c.name, config.window_frames)?;
        }
    }
    let device = Device::flex();
    let mut trainer = Trainer::new(config.clone(), target.clone(), 10_000, &device);
    let mut sample_secs = 0.0;
    let mut step_secs = Vec::new();
    for step in 0..steps.max(1) {
        let t0 = Instant::now();
        let batch = Batch::sample(&set, &target, &config, &mut batch_rng(0, step));
        sample_secs += t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let _ = trainer.train_step(&batch);
        step_secs.push(t1.elapsed().as_secs_f64());
    }
    step_secs.sort_by(f64::total_cmp);
    let median = step_secs[step_secs.len() / 2];
    println!(
        "{preset}: batch {} × {} frames, {} → {} points: step median {:.3} s ({:.2} steps/s), batch sampling {:.1} ms",
        config.batch_clips,
        config.window_frames,
        config.source_points,
        config.prediction_points,
        median,
        1.0 / median,
        sample_secs / steps as f64 * 1e3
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
            daz.add(&m.skeleton, &c.clip, &c.name, config.window_frames)?;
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
