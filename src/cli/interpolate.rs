//! `inbetween interpolate`: keys from a JSON file or from a clip every N frames, filled by a
//! baseline, written as BVH or GLB.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;

use super::LoadArgs;
use crate::core::interp::{Keyframes, baseline, key_frames_every};
use crate::io::{keys::read_keys, load_motion, save_motion};

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["keys", "every"])))]
pub struct InterpolateArgs {
    /// A BVH or glTF file: its skeleton, and its motion for `--every`.
    pub skeleton_or_clip: PathBuf,
    /// Keyframes as JSON (see README, "Keyframe JSON").
    #[arg(long)]
    pub keys: Option<PathBuf>,
    /// Key the file's own motion every N frames (and its last frame).
    #[arg(long)]
    pub every: Option<usize>,
    /// `lerp`, `cubic` or `pcmrl` (with `--model`).
    #[arg(long, default_value = "cubic")]
    pub method: String,
    /// The stage-II model folder for `--method pcmrl`.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// One PC-MRL pass per window instead of averaging it with the mirrored keys' prediction.
    #[arg(long)]
    pub no_mirror_average: bool,
    /// Resample the clip to this frame rate first (e.g. 30, the models' rate).
    #[arg(long)]
    pub resample: Option<f32>,
    /// Use only frames START..START+LEN of the clip (after `--resample`), as `START,LEN`.
    #[arg(long, value_delimiter = ',')]
    pub window: Option<Vec<usize>>,
    /// Length of the output in frames (default: the key file's `frames`, or the clip's length).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Output `.bvh` or `.glb`.
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub load: LoadArgs,
}

pub fn run(args: &InterpolateArgs) -> anyhow::Result<()> {
    let method: Box<dyn crate::core::interp::Interpolator> = if args.method == "pcmrl" {
        let dir = args
            .model
            .as_ref()
            .context("--method pcmrl needs --model DIR")?;
        Box::new(
            crate::learn::stage2::Pcmrl::load(dir)?.with_mirror_average(!args.no_mirror_average),
        )
    } else {
        baseline(&args.method).ok_or_else(|| {
            anyhow::anyhow!(
                "unknown method `{}` (expected lerp, cubic or pcmrl)",
                args.method
            )
        })?
    };
    let motion = load_motion(&args.skeleton_or_clip, &args.load.to_options()?)?;
    let (keys, fps, name) = if let Some(path) = &args.keys {
        let file = read_keys(path, &motion.skeleton)?;
        (file.keys, file.fps, "interpolated".to_string())
    } else {
        let every = args.every.unwrap_or(1);
        let named = motion
            .selected_clip(args.load.animation.as_deref())
            .with_context(|| {
                format!(
                    "--every needs motion in {}",
                    args.skeleton_or_clip.display()
                )
            })?;
        let mut clip = named.clip.clone();
        if let Some(fps) = args.resample {
            anyhow::ensure!(
                fps.is_finite() && fps > 0.0,
                "--resample {fps}: expected > 0"
            );
            clip = clip.resampled(fps);
        }
        if let Some(w) = &args.window {
            anyhow::ensure!(w.len() == 2, "--window: expected START,LEN");
            clip = clip
                .window(w[0], w[1])
                .with_context(|| format!("--window {},{}", w[0], w[1]))?;
        }
        let frames = key_frames_every(every, clip.frames())?;
        (
            Keyframes::from_clip(&clip, &frames)?,
            clip.fps(),
            format!("{} (keyed every {every})", named.name),
        )
    };
    let frames = args.frames.unwrap_or(keys.frames());
    let clip = method.fill(&motion.skeleton, &keys, frames, fps)?;
    save_motion(&args.output, &motion.skeleton, &clip, &name, Some(&motion))?;
    eprintln!(
        "{} keys, {} frames at {} fps filled by {} → {}",
        keys.len(),
        clip.frames(),
        super::fmt_fps(fps),
        method.name(),
        args.output.display()
    );
    Ok(())
}
