//! `inbetween train stage1`: trains the point cloud decoder for one target skeleton.
//!
//! Loads every source clip (any skeletons, resampled to 30 fps), then steps with a progress bar,
//! appends every loss term to `OUT/log.csv`, checkpoints every few minutes and on Ctrl-C.

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::{Args, Subcommand};

use super::LoadArgs;
use crate::io::load_motion;
use crate::learn::DecoderConfig;
use crate::learn::train::{
    Batch, LOG_FILE, META_FORMAT, ModelMeta, SkeletonRecord, SourceSet, Target, Trainer, batch_rng,
};

#[derive(Debug, Args)]
pub struct TrainArgs {
    #[command(subcommand)]
    pub stage: TrainStage,
}

#[derive(Debug, Subcommand)]
pub enum TrainStage {
    /// Stage I: the point cloud decoder (METHOD §4), unsupervised, from source clips only.
    Stage1(Stage1Args),
}

#[derive(Debug, Args)]
pub struct Stage1Args {
    /// Source files or folders (BVH/glTF, any skeletons).
    #[arg(long, num_args = 1.., required = true)]
    pub source: Vec<PathBuf>,
    /// A file whose skeleton is the target (its motion is never used).
    #[arg(long)]
    pub target: PathBuf,
    /// `cpu`, `reference` or `tiny`.
    #[arg(long, default_value = "cpu")]
    pub preset: String,
    /// Total optimisation steps (the learning rate decays to zero at the last).
    #[arg(long, default_value_t = 5000)]
    pub steps: usize,
    /// Output folder for weights, metadata and the CSV log.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue from the checkpoint in `--out`.
    #[arg(long)]
    pub resume: bool,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Minutes between checkpoints.
    #[arg(long, default_value_t = 5.0)]
    pub checkpoint_minutes: f64,
    /// Weight of the end-effector L1 term (hands and feet relative to the cloud centre),
    /// replacing the preset's (also on `--resume`).
    #[arg(long)]
    pub end_effector_weight: Option<f32>,
    /// Stop after this many steps of this run (for benchmarks), still saving a checkpoint.
    #[arg(long)]
    pub max_run_steps: Option<usize>,
    #[command(flatten)]
    pub load: LoadArgs,
}

pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    match &args.stage {
        TrainStage::Stage1(a) => stage1(a),
    }
}

fn stage1(args: &Stage1Args) -> anyhow::Result<()> {
    let config = DecoderConfig::preset(&args.preset)
        .with_context(|| format!("--preset {}: expected cpu, reference or tiny", args.preset))?;
    let opts = args.load.to_options()?;
    let target_motion = load_motion(&args.target, &opts)?;
    let target = Target::new(target_motion.skeleton.clone())
        .with_context(|| format!("{}: target skeleton", args.target.display()))?;

    let files = super::motion_files(&args.source)?;
    let mut set = SourceSet::default();
    let bar = super::progress_bar(files.len() as u64, "loading");
    let mut skipped = 0;
    for file in &files {
        bar.inc(1);
        // Each file's own units and frame rate: `--units`/`--fps` apply to the target only.
        let motion = match load_motion(file, &crate::io::LoadOptions::default()) {
            Ok(m) => m,
            Err(e) => {
                bar.println(format!("skipping {}: {e}", file.display()));
                skipped += 1;
                continue;
            }
        };
        for named in &motion.clips {
            match set.add(
                &motion.skeleton,
                &named.clip,
                &named.name,
                config.window_frames,
            ) {
                Ok(true) => {}
                Ok(false) => skipped += 1,
                Err(e) => {
                    bar.println(format!("skipping {}: {e}", file.display()));
                    skipped += 1;
                    break;
                }
            }
        }
    }
    bar.finish_and_clear();
    anyhow::ensure!(
        !set.clips.is_empty(),
        "no source clip of at least {} frames at 30 fps",
        config.window_frames
    );
    eprintln!(
        "{} source clips ({} frames at 30 fps, {} skeletons, {skipped} skipped); target {} ({} joints, {} valid, fingerprint {})",
        set.clips.len(),
        set.frames(),
        set.skeletons.len(),
        args.target.display(),
        target.skeleton.len(),
        target.rig.valid.len(),
        target.skeleton.fingerprint()
    );

    let device = burn::tensor::Device::flex();
    let mut trainer = Trainer::new(config, target.clone(), args.steps, &device);
    let mut train_secs = 0.0;
    if args.resume {
        let meta = trainer.resume(&args.out)?;
        train_secs = meta.train_secs;
        eprintln!("resuming {} at step {}", args.out.display(), meta.step);
    }
    if let Some(w) = args.end_effector_weight {
        anyhow::ensure!(
            w.is_finite() && w >= 0.0,
            "--end-effector-weight {w}: expected ≥ 0"
        );
        trainer.config.end_effector_weight = w;
        if trainer.config.preset != "custom" && !trainer.config.preset.ends_with("+ee") {
            trainer.config.preset = format!("{}+ee", trainer.config.preset);
        }
    }
    if !args.resume && args.out.join(crate::learn::train::META_FILE).exists() {
        anyhow::bail!(
            "{} already holds a model: pass --resume, or another --out",
            args.out.display()
        );
    }
    std::fs::create_dir_all(&args.out).with_context(|| args.out.display().to_string())?;

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("installing the Ctrl-C handler")?;
    }
    let log_path = args.out.join(LOG_FILE);
    let new_log = !log_path.exists() || !args.resume;
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(args.resume)
        .write(true)
        .truncate(!args.resume)
        .open(&log_path)
        .with_context(|| log_path.display().to_string())?;
    if new_log {
        writeln!(
            log,
            "step,lr,total,global,normalised,velocity,quat_norm,end_effector,secs"
        )?;
    }

    let meta_for = |trainer: &Trainer, secs: f64, last: Option<f32>| ModelMeta {
        format: META_FORMAT.into(),
        config: trainer.config.clone(),
        target_fingerprint: target.skeleton.fingerprint(),
        target_skeleton: SkeletonRecord::of(&target.skeleton),
        target_file: args.target.display().to_string(),
        sources: args
            .source
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        source_clips: set.clips.len(),
        source_frames: set.frames(),
        step: trainer.step,
        total_steps: args.steps,
        seed: args.seed,
        train_secs: secs,
        last_loss: last,
    };

    let bar = super::progress_bar(args.steps as u64, "stage I");
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{bar:25}] {pos}/{len} {elapsed}<{eta} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_position(trainer.step as u64);
    let started = Instant::now();
    let mut last_checkpoint = Instant::now();
    let mut last = None;
    let mut run_steps = 0;
    let mut rate = 0.0_f64;
    while trainer.step < args.steps && !stop.load(Ordering::SeqCst) {
        if args.max_run_steps.is_some_and(|m| run_steps >= m) {
            break;
        }
        let t0 = Instant::now();
        let mut rng = batch_rng(args.seed, trainer.step);
        let batch = Batch::sample(&set, &trainer.target, &trainer.config, &mut rng);
        let lr = trainer.config.learning_rate_at(trainer.step, args.steps);
        let terms = trainer.train_step(&batch);
        let dt = t0.elapsed().as_secs_f64();
        rate = if run_steps == 0 {
            1.0 / dt
        } else {
            0.9 * rate + 0.1 / dt
        };
        run_steps += 1;
        last = Some(terms.total);
        let secs = train_secs + started.elapsed().as_secs_f64();
        writeln!(
            log,
            "{},{lr:.3e},{},{},{},{},{},{},{secs:.1}",
            trainer.step,
            terms.total,
            terms.global,
            terms.normalised,
            terms.velocity,
            terms.quat_norm,
            terms.end_effector
        )?;
        bar.set_position(trainer.step as u64);
        bar.set_message(format!(
            "loss {:.4} (glob {:.4} norm {:.3} vel {:.4} q {:.4}) {rate:.2} steps/s",
            terms.total, terms.global, terms.normalised, terms.velocity, terms.quat_norm
        ));
        anyhow::ensure!(
            terms.total.is_finite(),
            "the loss became {} at step {}",
            terms.total,
            trainer.step
        );
        if last_checkpoint.elapsed() > Duration::from_secs_f64(args.checkpoint_minutes * 60.0) {
            log.flush()?;
            trainer.save(&args.out, &meta_for(&trainer, secs, last))?;
            last_checkpoint = Instant::now();
        }
    }
    bar.finish_and_clear();
    log.flush()?;
    let secs = train_secs + started.elapsed().as_secs_f64();
    trainer.save(&args.out, &meta_for(&trainer, secs, last))?;
    eprintln!(
        "{} at step {}/{} ({:.1} s this run, {:.3} s/step); last loss {:?}; saved {}",
        if stop.load(Ordering::SeqCst) {
            "stopped"
        } else {
            "done"
        },
        trainer.step,
        args.steps,
        started.elapsed().as_secs_f64(),
        started.elapsed().as_secs_f64() / run_steps.max(1) as f64,
        last,
        args.out.display()
    );
    Ok(())
}
