//! `inbetween train stage1 | stage2 | all`: trains PC-MRL's two networks for one target skeleton.
//!
//! Both stages load every source clip (any skeletons, resampled to 30 fps), then step with a
//! progress bar, append every loss term to `OUT/log.csv`, checkpoint every few minutes and on
//! Ctrl-C, and continue with `--resume`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use clap::{Args, Subcommand};

use super::LoadArgs;
use inbetween_core::kinematics::fk_clip;
use inbetween_io::{Motion, load_motion};
use inbetween_learn::checkpoint::{META_FILE, RunMeta, StageMeta as _};
use inbetween_learn::recipe;
use inbetween_learn::run_loop::{Progress, RunLoop, RunSettings, StepReport};
use inbetween_learn::stage2::familiar::{FAMILIAR_FILE, Familiarity};
use inbetween_learn::stage2::store::BLEND_WORK_DIR;
use inbetween_learn::stage2::train::{
    META_FORMAT as STAGE2_FORMAT, Stage2, Stage2Batch, Stage2Meta, Stage2Trainer, TargetMotionSet,
};
use inbetween_learn::stage2::window::training_keys;
use inbetween_learn::stage2::{BaseCurve, InbetweenConfig, KeyCount, KeyLayout, MEMBERS_DIR};
use inbetween_learn::train::{
    Batch, META_FORMAT, ModelMeta, SourceSet, Stage1, Target, Trainer, batch_rng,
};
use inbetween_learn::trainer::{Stage, Trainer as StageTrainer};
use inbetween_learn::{DecoderConfig, PointActivation, PointEncoder, Retargeter};

#[derive(Debug, Args)]
pub struct TrainArgs {
    #[command(subcommand)]
    pub stage: TrainStage,
}

#[derive(Debug, Subcommand)]
pub enum TrainStage {
    /// Stage I: the point cloud decoder (METHOD §4), unsupervised, from source clips only.
    Stage1(Stage1Args),
    /// Stage II: the in-betweener (METHOD §5) on stage I's output for the source clips.
    Stage2(Stage2Args),
    /// Both stages for a target skeleton: OUT/stage1, then OUT/stage2.
    All(AllArgs),
}

/// What every training run takes: length, output, resume, seed, checkpoints.
#[derive(Clone, Debug, Args)]
pub struct RunArgs {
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
    /// Stop after this many steps of this run (for benchmarks), still saving a checkpoint.
    #[arg(long)]
    pub max_run_steps: Option<usize>,
    /// Stop (saving a checkpoint) as soon as this file exists: how the editor cancels a run.
    #[arg(long)]
    pub stop_file: Option<PathBuf>,
    /// Threads each step's batch is split over (default: every core). The split changes only
    /// float rounding; 1 runs the whole batch on one thread, as before the sixth round.
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub device: super::DeviceArgs,
}

#[derive(Debug, Args)]
pub struct Stage1Args {
    /// Source files or folders (BVH/glTF, any skeletons).
    #[arg(long, num_args = 1.., required = true)]
    pub source: Vec<PathBuf>,
    /// A file whose skeleton is the target (its motion is never used), or `default` for the
    /// editor's bundled default character.
    #[arg(long)]
    pub target: PathBuf,
    /// `cpu`, `reference` or `tiny`.
    #[arg(long, default_value = "cpu")]
    pub preset: String,
    #[command(flatten)]
    pub body_map: super::body_map::BodyMapArgs,
    #[command(flatten)]
    pub source_maps: super::body_map::SourceMapArgs,
    /// Weight of the end-effector L1 term (hands and feet relative to the cloud centre),
    /// replacing the preset's (also on `--resume`).
    #[arg(long)]
    pub end_effector_weight: Option<f32>,
    /// The end-effector term also compares the pelvis and the head (beyond the paper), so that
    /// the decoder puts the root where the source's is. Not on `--resume`.
    #[arg(long)]
    pub end_effector_torso: bool,
    /// Weight of the self-rebuild term (beyond the paper; 0, the paper's loss, by default): the
    /// decoder's own prediction, sampled into a cloud on the target, is decoded again and must
    /// come back as it was. Replaces the preset's (also on `--resume`).
    #[arg(long)]
    pub self_rebuild_weight: Option<f32>,
    /// Weight of the copied-pose term (beyond the paper; 0, the paper's loss, by default): each
    /// source window is also copied onto the target by body roles, sampled into a cloud there,
    /// and the decoder must give the copied pose back. Replaces the preset's (also on `--resume`).
    #[arg(long)]
    pub copied_pose_weight: Option<f32>,
    /// K of the KNN loss, replacing the preset's.
    #[arg(long)]
    pub k_neighbours: Option<usize>,
    /// The per-frame point encoder, replacing the preset's: `point-transformer` (the paper's;
    /// the `reference` preset) or `point-net` (the `cpu` preset). Fresh runs only.
    #[arg(long, value_parser = ["point-transformer", "point-net"])]
    pub encoder: Option<String>,
    /// The per-point MLP's activation, replacing the preset's GELU: `leaky-relu` (the official
    /// code's, cheaper). Fresh runs only.
    #[arg(long, value_parser = ["gelu", "leaky-relu"])]
    pub point_activation: Option<String>,
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub load: LoadArgs,
}

#[derive(Debug, Args)]
pub struct Stage2Args {
    /// The stage-I model (its target skeleton is stage II's).
    #[arg(long)]
    pub stage1: PathBuf,
    /// Source files or folders (BVH/glTF, any skeletons), retargeted through stage I.
    #[arg(long, num_args = 1.., required = true)]
    pub source: Vec<PathBuf>,
    #[command(flatten)]
    pub source_maps: super::body_map::SourceMapArgs,
    /// `cpu` (the paper's method), `cpu-delta` (a correction of LERP), `reference` or `tiny`.
    #[arg(long, default_value = "cpu")]
    pub preset: String,
    /// Ablation: global rotations instead of First-frame Offset Quaternions.
    #[arg(long)]
    pub no_foq: bool,
    /// Ablation: no Rest Pose Augmentation.
    #[arg(long)]
    pub no_rpa: bool,
    /// Keys per training window, first and last included, as `MIN,MAX` (replacing the preset's).
    #[arg(long, value_delimiter = ',')]
    pub keys: Option<Vec<usize>>,
    /// How a window's key count is drawn from the key range: `uniform` (METHOD §5) or
    /// `log-uniform` (each doubling of the key spacing equally often; beyond the paper).
    #[arg(long, value_parser = ["uniform", "log-uniform"])]
    pub key_count: Option<String>,
    /// Where a window's keys lie: `random` (METHOD §5) or `mixed` (half the windows keyed every
    /// N frames, as animators and the protocol key; beyond the paper).
    #[arg(long, value_parser = ["random", "mixed"])]
    pub key_layout: Option<String>,
    /// The curve under the Δ variant's correction: `lerp` (the presets'), `cubic` (the cubic
    /// baseline's curves) or `blend` (LERP moved towards cubic by a learned share per frame and
    /// channel); the last two are beyond the paper. Only with a residual preset (`cpu-delta`).
    #[arg(long, value_parser = ["lerp", "cubic", "blend"])]
    pub base: Option<String>,
    /// Peak learning rate (replacing the preset's).
    #[arg(long)]
    pub learning_rate: Option<f64>,
    /// Add the left/right mirror image of every retargeted clip (twice the motion; beyond the
    /// paper). The target skeleton must be symmetric.
    #[arg(long)]
    pub mirror: bool,
    /// Time-warp augmentation: play each training window at a random speed in `MIN,MAX`
    /// (beyond the paper; e.g. `0.8,1.25`).
    #[arg(long, value_delimiter = ',')]
    pub time_warp: Option<Vec<f32>>,
    /// Weight of the foot-contact term (beyond the paper; 0, the paper's loss, by default): the
    /// predicted ankles' horizontal velocity must match the truth's where the true foot is in
    /// contact.
    #[arg(long)]
    pub skate_weight: Option<f32>,
    /// How the source clips reach the target skeleton: `stage1` (METHOD: through the stage-I
    /// model) or `copy` (beyond the paper: each bone aimed where the source's bone points, by
    /// body roles, with no learned step; `inbetween_learn::copied_pose`).
    #[arg(long, value_parser = ["stage1", "copy"], default_value = "stage1")]
    pub moved_by: String,
    #[command(flatten)]
    pub shape: Stage2ShapeArgs,
    #[command(flatten)]
    pub run: RunArgs,
}

/// The in-betweener's size, regularisation and loss balance, replacing the preset's (the scaling
/// study's axes).
#[derive(Debug, Default, Args)]
pub struct Stage2ShapeArgs {
    /// Width: the model dimension (the feed-forward layers twice it); must divide by the heads.
    #[arg(long)]
    pub width: Option<usize>,
    /// Depth: layers of each of the three stacks (encoder, intermediate, decoder).
    #[arg(long)]
    pub depth: Option<usize>,
    /// Dropout after each layer's attention and feed-forward block while training, in [0, 1)
    /// (beyond the paper).
    #[arg(long)]
    pub dropout: Option<f32>,
    /// AdamW's decoupled weight decay.
    #[arg(long)]
    pub weight_decay: Option<f32>,
    /// Weight of the L1 terms on FK positions and global rotations beside the main L1 on root
    /// positions and rotation features (METHOD: 0.1): the loss' balance between the features
    /// the model outputs and the joint positions the evaluation scores.
    #[arg(long)]
    pub fk_weight: Option<f32>,
}

impl Stage2ShapeArgs {
    /// Puts the given sizes and regularisers into `config`, naming each in its preset.
    fn apply(&self, config: &mut InbetweenConfig) -> anyhow::Result<()> {
        if let Some(width) = self.width {
            anyhow::ensure!(
                (8..=2048).contains(&width) && width % config.n_heads == 0,
                "--width {width}: expected 8–2048 and a multiple of the {} heads",
                config.n_heads
            );
            (config.d_model, config.d_ff) = (width, 2 * width);
            config.preset.push_str(&format!("+width{width}"));
        }
        if let Some(depth) = self.depth {
            anyhow::ensure!((1..=12).contains(&depth), "--depth {depth}: expected 1–12");
            config.layers = [depth; 3];
            config.preset.push_str(&format!("+depth{depth}"));
        }
        if let Some(p) = self.dropout {
            anyhow::ensure!(
                p.is_finite() && (0.0..1.0).contains(&p),
                "--dropout {p}: expected 0 ≤ P < 1"
            );
            config.dropout = p;
            config.preset.push_str(&format!("+dropout{p}"));
        }
        check_weights(&[
            ("--weight-decay", self.weight_decay),
            ("--fk-weight", self.fk_weight),
        ])?;
        if let Some(w) = self.weight_decay {
            config.weight_decay = w;
            config.preset.push_str(&format!("+wd{w}"));
        }
        if let Some(w) = self.fk_weight {
            config.fk_weight = w;
            config.preset.push_str(&format!("+fk{w}"));
        }
        Ok(())
    }
}

#[derive(Debug, Args)]
pub struct AllArgs {
    /// Source files or folders (BVH/glTF, any skeletons).
    #[arg(long, num_args = 1.., required = true)]
    pub source: Vec<PathBuf>,
    /// A file whose skeleton is the target, or `default`.
    #[arg(long)]
    pub target: PathBuf,
    /// Stage-I preset (the default recipe's by default).
    #[arg(long, default_value = recipe::PRESET1)]
    pub preset1: String,
    /// Stage-II preset. The default, `cpu-delta`, is a residual model, trained on the blend base
    /// (`cpu` is the faithful preset of the paper, which loses to LERP at these sizes).
    #[arg(long, default_value = recipe::PRESET2)]
    pub preset2: String,
    /// How long the run may take: `quick` (500 + 1,200 steps, under 20 minutes on 2 cores),
    /// `standard` (the default recipe's 2,500 + 3,000), `long` (5,000 + 12,000: overnight;
    /// `--resume` carries it on). `--steps1` and `--steps2` replace its counts.
    #[arg(long, default_value_t = recipe::Budget::Standard)]
    pub budget: recipe::Budget,
    /// Stage-I steps (the budget's by default).
    #[arg(long)]
    pub steps1: Option<usize>,
    /// Steps of the stage-II model (of each, with `--ensemble`; the budget's by default).
    #[arg(long)]
    pub steps2: Option<usize>,
    /// Output folder: the stages go to OUT/stage1 and OUT/stage2.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue whichever stage is unfinished.
    #[arg(long)]
    pub resume: bool,
    /// The earlier default (the ensemble): two stage-II models averaged at inference, the
    /// correction of LERP with log-uniform key counts in `OUT/stage2`, then the blend base in
    /// `OUT/stage2/members/blend`. It needs a residual preset. Validation chose the blend-base
    /// model alone over it (docs/EXPERIMENTS.md, "One model").
    #[arg(long)]
    pub ensemble: bool,
    /// Stage I's self-rebuild term (`train stage1 --self-rebuild-weight`; beyond the paper, off
    /// by default).
    #[arg(long)]
    pub self_rebuild_weight: Option<f32>,
    /// Stage I's copied-pose term (`train stage1 --copied-pose-weight`; beyond the paper, off by
    /// default).
    #[arg(long)]
    pub copied_pose_weight: Option<f32>,
    /// Stage II's foot-contact term (`train stage2 --skate-weight`; beyond the paper, the
    /// default recipe's weight by default; 0 is the paper's loss).
    #[arg(long, default_value_t = recipe::SKATE_WEIGHT2)]
    pub skate_weight: f32,
    /// How stage II's source clips reach the target (`train stage2 --moved-by`): the default
    /// recipe's `copy` (beyond the paper), or `stage1` (the paper's: through the stage-I model).
    #[arg(long, value_parser = ["stage1", "copy"], default_value = recipe::MOVED_BY2)]
    pub moved_by: String,
    /// Train stage II without the augmentations beyond the paper that `train all` uses by
    /// default: mirrored clips (when the target is left/right symmetric) and time warp 0.8–1.25.
    #[arg(long)]
    pub no_augment: bool,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Stop (saving a checkpoint) as soon as this file exists.
    #[arg(long)]
    pub stop_file: Option<PathBuf>,
    /// Threads each step's batch is split over (default: every core; one on a GPU).
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub device: super::DeviceArgs,
    #[command(flatten)]
    pub body_map: super::body_map::BodyMapArgs,
    #[command(flatten)]
    pub source_maps: super::body_map::SourceMapArgs,
    #[command(flatten)]
    pub load: LoadArgs,
}

pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("installing the Ctrl-C handler")?;
    }
    match &args.stage {
        TrainStage::Stage1(a) => stage1(a, &stop),
        TrainStage::Stage2(a) => stage2(a, &stop),
        TrainStage::All(a) => all(a, &stop),
    }
}

/// The skeleton of a target: a motion file, a project, or `default` (the bundled character).
pub fn target_skeleton(
    path: &Path,
    opts: &inbetween_io::LoadOptions,
) -> anyhow::Result<inbetween_core::Skeleton> {
    Ok(super::input::load_any(path, opts)?.skeleton)
}

/// The target of stage I: read with `--body-map`, else with the body map stored for its skeleton
/// (the editor's Body map panel keeps one per skeleton in the model store), else as the anatomy
/// guesses it.
fn target_with_map(
    path: &Path,
    map: &super::body_map::BodyMapArgs,
    opts: &inbetween_io::LoadOptions,
) -> anyhow::Result<Target> {
    let skeleton = target_skeleton(path, opts)?;
    let stored = || {
        let store = inbetween_learn::stage2::store::user_store()?;
        let found = inbetween_io::body_maps::load_stored(&store, &skeleton).ok()??;
        let at = inbetween_io::body_maps::stored_map_path(&store, &skeleton.fingerprint());
        eprintln!(
            "target: reading the skeleton with the body map stored in {}",
            at.display()
        );
        Some(found)
    };
    let map = match map.read()? {
        Some(map) => Some(map),
        None => stored(),
    };
    match map {
        Some(map) => Target::with_body_map(skeleton, &map)
            .with_context(|| format!("{}: target skeleton with its body map", path.display())),
        None => Target::new(skeleton).with_context(|| {
            format!(
                "{}: target skeleton (`inbetween inspect {} --body-map-out MAP.json` writes the \
                 guess as a body map to fix; train with `--body-map MAP.json`)",
                path.display(),
                path.display()
            )
        }),
    }
}

/// Every readable source file (each with its own units and frame rate); unreadable ones are
/// reported and skipped.
fn load_sources(paths: &[PathBuf]) -> anyhow::Result<(Vec<Motion>, usize)> {
    let files = super::motion_files(paths)?;
    let bar = super::progress_bar(files.len() as u64, "loading");
    let mut out = Vec::new();
    let mut skipped = 0;
    for file in &files {
        bar.inc(1);
        match load_motion(file, &inbetween_io::LoadOptions::default()) {
            Ok(m) => out.push(m),
            Err(e) => {
                bar.println(format!("skipping {}: {e}", file.display()));
                skipped += 1;
            }
        }
    }
    bar.finish_and_clear();
    Ok((out, skipped))
}

impl RunArgs {
    /// Threads a step uses: `--threads`, or every core (one on a GPU).
    fn threads(&self) -> anyhow::Result<usize> {
        Ok(match self.threads {
            Some(n) => n,
            None => self.device.compute()?.default_threads(),
        })
    }

    /// The settings of the training loop.
    fn settings(&self) -> RunSettings {
        RunSettings {
            steps: self.steps,
            out: self.out.clone(),
            resume: self.resume,
            seed: self.seed,
            checkpoint_minutes: self.checkpoint_minutes,
            max_run_steps: self.max_run_steps,
            stop_file: self.stop_file.clone(),
        }
    }
}

/// The training loop's progress as a bar on stderr.
struct Bar(indicatif::ProgressBar);

impl Bar {
    fn new(label: &'static str, total: usize) -> Self {
        let bar = super::progress_bar(total as u64, label);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} {spinner} [{bar:25}] {pos}/{len} {elapsed}<{eta} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar.set_prefix(label);
        Self(bar)
    }
}

impl Progress for Bar {
    fn update(&mut self, step: usize, _: usize, message: &str) {
        self.0.set_position(step as u64);
        self.0.set_message(message.to_string());
    }

    fn finish(&mut self) {
        self.0.finish_and_clear();
    }
}

/// A stage's trainer for `run` on `device`, its batches split over `--threads`, and resumed
/// from `--out` with `--resume`; with the training seconds of the runs before (zero for a new
/// run).
fn open_trainer<S: Stage>(
    config: S::Config,
    target: Target,
    run: &RunArgs,
    device: &burn::tensor::Device,
) -> anyhow::Result<(StageTrainer<S>, f64)> {
    let mut trainer =
        StageTrainer::<S>::new(config, target, run.steps, device).with_threads(run.threads()?);
    let mut earlier_secs = 0.0;
    if run.resume {
        let meta = trainer.resume(&run.out)?;
        earlier_secs = meta.run().train_secs;
        eprintln!("resuming {} at step {}", run.out.display(), meta.run().step);
    }
    Ok((trainer, earlier_secs))
}

/// Trains `trainer` in `run`'s loop with a progress bar and reports how it ended: `step` trains
/// on the batch of a step, and each checkpoint saves the model with `meta_for`'s metadata (at
/// the training seconds and last loss it is given).
fn train_stage<S: Stage>(
    run: &RunArgs,
    (label, terms): (&'static str, &[&str]),
    stop: &AtomicBool,
    (trainer, earlier_secs): (StageTrainer<S>, f64),
    mut step: impl FnMut(&mut StageTrainer<S>, usize) -> anyhow::Result<StepReport>,
    meta_for: impl Fn(&StageTrainer<S>, f64, Option<f32>) -> S::Meta,
) -> anyhow::Result<()> {
    let start = trainer.step;
    let trainer = std::cell::RefCell::new(trainer);
    let settings = run.settings();
    let summary = RunLoop::open(&settings, terms, stop, earlier_secs)?.run(
        start,
        &mut Bar::new(label, run.steps),
        |n| step(&mut trainer.borrow_mut(), n),
        |_, secs, last| {
            let trainer = trainer.borrow();
            Ok::<_, anyhow::Error>(trainer.save(&run.out, &meta_for(&trainer, secs, last))?)
        },
    )?;
    eprintln!(
        "{label}: {} at step {}/{} ({:.1} s this run, {:.3} s/step); last loss {}; saved {}",
        if summary.stopped { "stopped" } else { "done" },
        summary.step,
        run.steps,
        summary.secs,
        summary.secs_per_step,
        summary.last_loss.map_or_else(
            || "none (no step this run)".to_string(),
            |l| format!("{l:.4}")
        ),
        run.out.display()
    );
    Ok(())
}

fn stage1(args: &Stage1Args, stop: &AtomicBool) -> anyhow::Result<()> {
    // Before reading any source: a device that cannot be had ends the run at once.
    let device = args.run.device.device()?;
    // And so does a weight out of range, before the sources load.
    check_weights(&[
        ("--end-effector-weight", args.end_effector_weight),
        ("--self-rebuild-weight", args.self_rebuild_weight),
        ("--copied-pose-weight", args.copied_pose_weight),
    ])?;
    let config = stage1_config(args)?;
    let opts = args.load.to_options()?;
    let target = target_with_map(&args.target, &args.body_map, &opts)?;

    let (set, skipped) = stage1_sources(args, config.window_frames)?;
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

    let run = &args.run;
    let (mut trainer, earlier_secs) = open_trainer::<Stage1>(config, target.clone(), run, &device)?;
    apply_weight_overrides(args, &mut trainer.config)?;
    let run_meta = RunMeta::new(
        META_FORMAT,
        &target.skeleton,
        &args.source,
        (set.clips.len(), set.frames()),
        run.steps,
        run.seed,
    )
    .with_body_map(target.body_map.clone());
    let meta_for = |trainer: &Trainer, secs: f64, last: Option<f32>| ModelMeta {
        config: trainer.config.clone(),
        target_file: args.target.display().to_string(),
        run: run_meta.at(trainer.step, secs, last),
    };
    train_stage(
        run,
        (
            "stage I",
            &[
                "global",
                "normalised",
                "velocity",
                "quat_norm",
                "end_effector",
                "self_rebuild",
                "copied_pose",
            ],
        ),
        stop,
        (trainer, earlier_secs),
        |trainer, step| {
            let batch = Batch::sample(
                &set,
                &trainer.target,
                &trainer.config,
                &mut batch_rng(run.seed, step),
            );
            let lr = trainer.learning_rate();
            let t = trainer.train_step(&batch);
            Ok::<_, anyhow::Error>(StepReport {
                lr,
                total: t.total,
                terms: vec![
                    t.global,
                    t.normalised,
                    t.velocity,
                    t.quat_norm,
                    t.end_effector,
                    t.self_rebuild,
                    t.copied_pose,
                ],
                message: format!(
                    "loss {:.4} (glob {:.4} norm {:.3} vel {:.4} q {:.4} self {:.4} copied {:.4})",
                    t.total,
                    t.global,
                    t.normalised,
                    t.velocity,
                    t.quat_norm,
                    t.self_rebuild,
                    t.copied_pose
                ),
            })
        },
        meta_for,
    )
}

/// Stage I's network: `--preset`, then the encoder, activation and torso options, each named in
/// the preset it changes.
fn stage1_config(args: &Stage1Args) -> anyhow::Result<DecoderConfig> {
    let mut config = DecoderConfig::preset(&args.preset)
        .with_context(|| format!("--preset {}: expected cpu, reference or tiny", args.preset))?;
    match args.encoder.as_deref() {
        Some("point-transformer") if config.encoder != PointEncoder::PointTransformer => {
            config.encoder = PointEncoder::PointTransformer;
            config.preset.push_str("+pt");
        }
        Some("point-net") if config.encoder != PointEncoder::PointNet => {
            config.encoder = PointEncoder::PointNet;
            config.preset.push_str("+pointnet");
        }
        _ => {}
    }
    if args.point_activation.as_deref() == Some("leaky-relu")
        && config.point_activation != PointActivation::LeakyRelu
    {
        config.point_activation = PointActivation::LeakyRelu;
        config.preset.push_str("+leaky");
    }
    if args.end_effector_torso && !config.end_effector_torso {
        config.end_effector_torso = true;
        config.preset.push_str("+torso");
    }
    Ok(config)
}

/// The source clips of stage I, cut to windows of `window_frames`, and how many were skipped.
fn stage1_sources(args: &Stage1Args, window_frames: usize) -> anyhow::Result<(SourceSet, usize)> {
    let (motions, mut skipped) = load_sources(&args.source)?;
    let maps = args.source_maps.read()?;
    maps.check_used(motions.iter().map(|m| &m.skeleton))?;
    let mut set = SourceSet::default();
    for motion in &motions {
        for named in &motion.clips {
            match set.add(
                &motion.skeleton,
                &named.clip,
                &named.name,
                window_frames,
                maps.for_skeleton(&motion.skeleton),
            ) {
                Ok(true) => {}
                Ok(false) => skipped += 1,
                Err(e) => {
                    eprintln!("skipping {}: {e}", motion.source.display());
                    skipped += 1;
                    break;
                }
            }
        }
    }
    drop(motions);
    anyhow::ensure!(
        !set.clips.is_empty(),
        "no source clip of at least {} frames at 30 fps",
        window_frames
    );
    Ok((set, skipped))
}

/// The loss weights and neighbour count given on the command line, over those of the preset (or
/// of the checkpoint resumed), each named in the preset.
fn apply_weight_overrides(args: &Stage1Args, config: &mut DecoderConfig) -> anyhow::Result<()> {
    let mut overrides = Vec::new();
    if let Some(w) = args.end_effector_weight {
        config.end_effector_weight = w;
        overrides.push("ee");
    }
    if let Some(w) = args.self_rebuild_weight {
        config.self_rebuild_weight = w;
        overrides.push("self");
    }
    if let Some(w) = args.copied_pose_weight {
        config.copied_pose_weight = w;
        overrides.push("copied");
    }
    if let Some(k) = args.k_neighbours {
        anyhow::ensure!(k >= 1, "--k-neighbours {k}: expected ≥ 1");
        config.k_neighbours = k;
        overrides.push("k");
    }
    for o in overrides {
        let suffix = format!("+{o}");
        if !config.preset.contains(&suffix) {
            config.preset.push_str(&suffix);
        }
    }
    Ok(())
}

/// Stage I's output for every source clip, once (METHOD retargets fresh windows every step;
/// on a CPU the decoder's cost is paid once per clip instead, and RPA, yaw, windows and keys stay
/// fresh every step); with `--mirror`, each clip mirrored too. Also the clips skipped.
fn retargeted_sources(
    args: &Stage2Args,
    retargeter: &Retargeter,
    config: &mut InbetweenConfig,
) -> anyhow::Result<(TargetMotionSet, usize)> {
    let target = &retargeter.target;
    let (motions, mut skipped) = load_sources(&args.source)?;
    let maps = args.source_maps.read()?;
    maps.check_used(motions.iter().map(|m| &m.skeleton))?;
    let clips: usize = motions.iter().map(|m| m.clips.len()).sum();
    let bar = super::progress_bar(clips as u64, "stage I → target");
    let mut set = TargetMotionSet::default();
    for motion in &motions {
        for named in &motion.clips {
            bar.inc(1);
            let map = maps.for_skeleton(&motion.skeleton);
            let moved = if args.moved_by == "copy" {
                copied_onto(target, &motion.skeleton, &named.clip, map)
            } else {
                retargeter
                    .retarget_mapped(
                        &motion.skeleton,
                        &named.clip,
                        &inbetween_learn::RetargetOptions::default(),
                        map,
                    )
                    .map(|m| fk_clip(&target.skeleton, &m.0))
                    .map_err(anyhow::Error::from)
            };
            match moved {
                Ok(global) if global.frames() >= config.window_frames => set.clips.push((
                    format!("{}#{}", motion.source.display(), named.name),
                    global,
                )),
                Ok(_) => skipped += 1,
                Err(e) => {
                    bar.println(format!("skipping {}: {e}", motion.source.display()));
                    skipped += 1;
                }
            }
        }
    }
    bar.finish_and_clear();
    drop(motions);
    if args.moved_by == "copy" {
        config.preset.push_str("+copy");
    }
    if args.mirror {
        let partners = body_partners(&target.skeleton)
            .context("--mirror needs a left/right symmetric target skeleton")?;
        let mirrored: Vec<_> = set
            .clips
            .iter()
            .map(|(name, g)| {
                (
                    format!("{name} (mirrored)"),
                    inbetween_core::mirror::mirror_motion(g, &partners),
                )
            })
            .collect();
        set.clips.extend(mirrored);
        config.preset.push_str("+mirror");
    }
    Ok((set, skipped))
}

/// A source clip copied onto the target by body roles (`--moved-by copy`), at 30 fps.
fn copied_onto(
    target: &inbetween_learn::Target,
    skeleton: &inbetween_core::Skeleton,
    clip: &inbetween_core::Clip,
    map: Option<&inbetween_core::body_map::BodyMap>,
) -> anyhow::Result<inbetween_core::kinematics::GlobalMotion> {
    let anatomy = match map {
        Some(map) => inbetween_core::Anatomy::from_body_map(skeleton, map)?,
        None => inbetween_core::Anatomy::analyse(skeleton)?,
    };
    Ok(inbetween_learn::copied_pose::copy_motion(
        skeleton,
        &anatomy,
        clip,
        &target.skeleton,
        &target.anatomy,
    )?)
}

/// The stage-II configuration: the preset with the command line's changes, each named in the
/// preset's label.
fn stage2_config(args: &Stage2Args) -> anyhow::Result<InbetweenConfig> {
    let mut config = InbetweenConfig::preset(&args.preset).with_context(|| {
        format!(
            "--preset {}: expected one of {}",
            args.preset,
            InbetweenConfig::PRESETS.join(", ")
        )
    })?;
    if args.no_foq {
        config.foq = false;
        config.preset.push_str("+no-foq");
    }
    if args.no_rpa {
        config.rpa_gamma_m = 0.0;
        config.preset.push_str("+no-rpa");
    }
    if let Some(k) = &args.keys {
        anyhow::ensure!(k.len() == 2, "--keys: expected MIN,MAX");
        anyhow::ensure!(
            2 <= k[0] && k[0] <= k[1],
            "--keys {},{}: expected 2 ≤ MIN ≤ MAX",
            k[0],
            k[1]
        );
        (config.min_keys, config.max_keys) = (k[0], k[1]);
        config.preset.push_str(&format!("+keys{}-{}", k[0], k[1]));
    }
    if args.key_count.as_deref() == Some("log-uniform") {
        config.key_count = KeyCount::LogUniform;
        config.preset.push_str("+logkeys");
    }
    if args.key_layout.as_deref() == Some("mixed") {
        config.key_layout = KeyLayout::Mixed;
        config.preset.push_str("+evenkeys");
    }
    if let Some(name) = args.base.as_deref().filter(|&b| b != "lerp") {
        anyhow::ensure!(
            config.residual,
            "--base {name}: the {} preset predicts the motion, not a correction of a base (use cpu-delta)",
            args.preset
        );
        config.base = if name == "cubic" {
            BaseCurve::Cubic
        } else {
            BaseCurve::Blend
        };
        config.preset.push_str(&format!("+{name}"));
    }
    if let Some(w) = &args.time_warp {
        anyhow::ensure!(
            w.len() == 2 && w[0] > 0.0 && w[0] < w[1] && w[1] <= 4.0,
            "--time-warp: expected MIN,MAX with 0 < MIN < MAX ≤ 4"
        );
        config.time_warp = Some([w[0], w[1]]);
        config.preset.push_str(&format!("+warp{}-{}", w[0], w[1]));
    }
    if let Some(lr) = args.learning_rate {
        anyhow::ensure!(
            lr.is_finite() && lr > 0.0,
            "--learning-rate {lr}: expected > 0"
        );
        config.learning_rate = lr;
        config.preset.push_str(&format!("+lr{lr}"));
    }
    check_weights(&[("--skate-weight", args.skate_weight)])?;
    if let Some(w) = args.skate_weight {
        config.skate_weight = w;
        if w > 0.0 {
            config.preset.push_str(&format!("+skate{w}"));
        }
    }
    args.shape.apply(&mut config)?;
    Ok(config)
}

fn stage2(args: &Stage2Args, stop: &AtomicBool) -> anyhow::Result<()> {
    let device = args.run.device.device()?;
    let mut config = stage2_config(args)?;
    let retargeter = Retargeter::load_on(&args.stage1, &device)
        .with_context(|| format!("loading stage I from {}", args.stage1.display()))?;
    let target = retargeter.target.clone();

    let (set, skipped) = retargeted_sources(args, &retargeter, &mut config)?;
    anyhow::ensure!(
        !set.clips.is_empty(),
        "no source clip of at least {} frames at 30 fps",
        config.window_frames
    );
    eprintln!(
        "{} retargeted clips ({} frames at 30 fps, {skipped} skipped) on {} ({} joints, {} valid)",
        set.clips.len(),
        set.frames(),
        target.skeleton.fingerprint(),
        target.skeleton.len(),
        target.rig.valid.len(),
    );

    let run = &args.run;
    let (trainer, earlier_secs) = open_trainer::<Stage2>(config, target.clone(), run, &device)?;
    // The sample of training intervals the floor at cubic compares keys with: drawn as training
    // draws its windows, from the same clips. A finished run resumed gains it (a model trained
    // before it existed), and nothing else changes.
    std::fs::create_dir_all(&run.out).with_context(|| format!("creating {}", run.out.display()))?;
    Familiarity::build(
        &set,
        &target.rig,
        trainer.config.window_frames,
        run.seed,
        |frames, rng| training_keys(frames, &trainer.config, rng),
    )?
    .save(&run.out)?;
    if run.resume && trainer.step >= run.steps {
        eprintln!(
            "stage II: finished at step {}; wrote {}",
            trainer.step,
            run.out.join(FAMILIAR_FILE).display()
        );
        return Ok(());
    }
    let run_meta = RunMeta::new(
        STAGE2_FORMAT,
        &target.skeleton,
        &args.source,
        (set.clips.len(), set.frames()),
        run.steps,
        run.seed,
    )
    .with_body_map(target.body_map.clone());
    let meta_for = |trainer: &Stage2Trainer, secs: f64, last: Option<f32>| Stage2Meta {
        config: trainer.config.clone(),
        target_topology: target.skeleton.topology_fingerprint(),
        stage1: args.stage1.display().to_string(),
        // The floors the recipe chose for its models, kept with the model.
        floor_at_cubic: Some(recipe::floor_at_cubic()),
        doubt_floor: Some(recipe::doubt_floor()),
        held_out: Some(recipe::HELD_OUT),
        run: run_meta.at(trainer.step, secs, last),
    };
    train_stage(
        run,
        ("stage II", &["main", "fk_pos", "fk_rot", "skate"]),
        stop,
        (trainer, earlier_secs),
        |trainer, step| {
            let batch = Stage2Batch::sample(
                &set,
                &trainer.target,
                &trainer.config,
                &mut batch_rng(run.seed, step),
            )?;
            let lr = trainer.learning_rate();
            let t = trainer.train_step(&batch);
            Ok::<_, anyhow::Error>(StepReport {
                lr,
                total: t.total,
                terms: vec![t.main, t.fk_pos, t.fk_rot, t.skate],
                message: format!(
                    "loss {:.4} (L1 {:.4} fk pos {:.4} rot {:.4} skate {:.4})",
                    t.total, t.main, t.fk_pos, t.fk_rot, t.skate
                ),
            })
        },
        meta_for,
    )
}

/// Refuses a loss weight that is negative or not a number, by its option's name.
fn check_weights(weights: &[(&str, Option<f32>)]) -> anyhow::Result<()> {
    for &(name, weight) in weights {
        if let Some(w) = weight {
            anyhow::ensure!(w.is_finite() && w >= 0.0, "{name} {w}: expected ≥ 0");
        }
    }
    Ok(())
}

fn all(args: &AllArgs, stop: &AtomicBool) -> anyhow::Result<()> {
    // Both stages' weights before stage I trains, not an hour later.
    check_weights(&[
        ("--self-rebuild-weight", args.self_rebuild_weight),
        ("--copied-pose-weight", args.copied_pose_weight),
        ("--skate-weight", Some(args.skate_weight)),
    ])?;
    let residual = InbetweenConfig::preset(&args.preset2).is_some_and(|c| c.residual);
    if args.ensemble && !residual {
        anyhow::bail!(
            "--ensemble averages two corrections of a base curve, so it needs a residual stage-II preset (cpu-delta, tiny-delta), not `{}`",
            args.preset2
        );
    }
    let [steps1, steps2] = args.budget.steps();
    let (steps1, steps2) = (args.steps1.unwrap_or(steps1), args.steps2.unwrap_or(steps2));
    let dir1 = args.out.join("stage1");
    let dir2 = args.out.join("stage2");
    let finished = |dir: &Path, steps: usize| -> bool {
        let path = dir.join(META_FILE);
        std::fs::read_to_string(path)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v.get("step").and_then(serde_json::Value::as_u64))
            .is_some_and(|s| s >= steps as u64)
    };
    let run_args = |out: PathBuf, steps: usize| RunArgs {
        steps,
        out: out.clone(),
        resume: args.resume && out.join(META_FILE).exists(),
        seed: args.seed,
        checkpoint_minutes: 5.0,
        max_run_steps: None,
        stop_file: args.stop_file.clone(),
        threads: args.threads,
        device: args.device.clone(),
    };
    if !(args.resume && finished(&dir1, steps1)) {
        stage1(
            &Stage1Args {
                source: args.source.clone(),
                target: args.target.clone(),
                preset: args.preset1.clone(),
                end_effector_weight: None,
                end_effector_torso: false,
                self_rebuild_weight: args.self_rebuild_weight,
                copied_pose_weight: args.copied_pose_weight,
                k_neighbours: None,
                encoder: None,
                point_activation: None,
                body_map: args.body_map.clone(),
                source_maps: args.source_maps.clone(),
                run: run_args(dir1.clone(), steps1),
                load: args.load.clone(),
            },
            stop,
        )?;
    }
    let stopped =
        || stop.load(Ordering::SeqCst) || args.stop_file.as_ref().is_some_and(|f| f.exists());
    if stopped() {
        eprintln!("stopped during stage I: run again with --resume");
        return Ok(());
    }
    // The stage-I model knows the target skeleton (also when it is `default`).
    let mirror = !args.no_augment && {
        let target = Retargeter::load(&dir1)?.target.skeleton;
        match body_partners(&target) {
            Ok(_) => true,
            Err(e) => {
                eprintln!("stage II trains without mirrored clips: {e:#}");
                false
            }
        }
    };
    // A residual preset trains on the blend base (the default recipe); `--ensemble` trains the
    // correction of LERP on log-uniform key counts first and the blend model as its member.
    let first_base = (!args.ensemble && residual).then_some(recipe::BASE2);
    let stage2_args = |base: Option<&str>, out: PathBuf| Stage2Args {
        stage1: dir1.clone(),
        source: args.source.clone(),
        source_maps: args.source_maps.clone(),
        preset: args.preset2.clone(),
        no_foq: false,
        no_rpa: false,
        keys: None,
        key_count: (args.ensemble && base.is_none()).then(|| "log-uniform".to_owned()),
        key_layout: None,
        base: base.map(str::to_owned),
        learning_rate: None,
        mirror,
        time_warp: (!args.no_augment).then(|| vec![0.8, 1.25]),
        skate_weight: Some(args.skate_weight),
        moved_by: args.moved_by.clone(),
        shape: Stage2ShapeArgs {
            fk_weight: Some(recipe::FK_WEIGHT2),
            ..Stage2ShapeArgs::default()
        },
        run: run_args(out, steps2),
    };
    stage2(&stage2_args(first_base, dir2.clone()), stop)?;
    if stopped() {
        eprintln!("stopped during stage II: run again with --resume");
        return Ok(());
    }
    // The second model of the ensemble trains beside the first and joins it when finished, so
    // the first is never paired with a half-trained member.
    let member = dir2.join(MEMBERS_DIR).join("blend");
    if args.ensemble && !member.exists() {
        let work = args.out.join(BLEND_WORK_DIR);
        stage2(&stage2_args(Some(recipe::BASE2), work.clone()), stop)?;
        if stopped() {
            eprintln!("stopped during stage II (blend): run again with --resume");
            return Ok(());
        }
        std::fs::create_dir_all(dir2.join(MEMBERS_DIR))
            .and_then(|()| std::fs::rename(&work, &member))
            .with_context(|| format!("moving {} to {}", work.display(), member.display()))?;
    }
    eprintln!("the in-betweener is in {}", dir2.display());
    Ok(())
}

/// Mirror partners of a target skeleton whose sampled joints mirror (its face and fingers
/// need not: [`inbetween_core::mirror::body_mirror_partners`]).
fn body_partners(skeleton: &inbetween_core::Skeleton) -> anyhow::Result<Vec<usize>> {
    let anatomy = inbetween_core::anatomy::Anatomy::analyse(skeleton)?;
    Ok(inbetween_core::mirror::body_mirror_partners(
        skeleton,
        &anatomy.valid,
        &anatomy.tails,
    )?)
}
