//! `inbetween retarget --model DIR CLIP -o OUT`: moves a clip of any skeleton onto the model's
//! target skeleton through point clouds (no bone mapping).

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;

use super::LoadArgs;
use crate::io::{load_motion, save_motion};
use crate::learn::Retargeter;

#[derive(Debug, Args)]
pub struct RetargetArgs {
    /// A model folder written by `inbetween train stage1`.
    #[arg(long)]
    pub model: PathBuf,
    /// The clip to retarget (BVH or glTF, any skeleton).
    pub input: PathBuf,
    /// Output `.bvh` or `.glb` on the model's target skeleton, 30 fps.
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub load: LoadArgs,
}

pub fn run(args: &RetargetArgs) -> anyhow::Result<()> {
    let retargeter = Retargeter::load(&args.model)?;
    let motion = load_motion(&args.input, &args.load.to_options()?)?;
    let named = motion.selected_clip(args.load.animation.as_deref())?;
    let started = Instant::now();
    let clip = retargeter.retarget(&motion.skeleton, &named.clip)?;
    let secs = started.elapsed().as_secs_f64();
    save_motion(
        &args.output,
        &retargeter.target.skeleton,
        &clip,
        &named.name,
        None,
    )?;
    eprintln!(
        "{}: `{}` ({} joints) → {} ({} joints), {} frames at 30 fps in {:.1} ms",
        args.input.display(),
        named.name,
        motion.skeleton.len(),
        args.output.display(),
        retargeter.target.skeleton.len(),
        clip.frames(),
        secs * 1e3
    );
    Ok(())
}
