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
    /// `lerp` or `cubic`.
    #[arg(long, default_value = "cubic")]
    pub method: String,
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
    let method = baseline(&args.method).ok_or_else(|| {
        anyhow::anyhow!("unknown method `{}` (expected lerp or cubic)", args.method)
    })?;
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
        let frames = key_frames_every(every, named.clip.frames())?;
        (
            Keyframes::from_clip(&named.clip, &frames)?,
            named.clip.fps(),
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
