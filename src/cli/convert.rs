//! `inbetween convert IN OUT`: BVH ↔ GLB through the core's conventions.

use std::path::PathBuf;

use clap::Args;

use super::LoadArgs;
use inbetween_io::save_motion;

#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// A `.bvh`, `.glb`, `.gltf` or `.amc` file (an `.amc` with its `.asf`: see `--asf`).
    pub input: PathBuf,
    /// A `.bvh` or `.glb` file.
    pub output: PathBuf,
    /// Resample the output to this frame rate.
    #[arg(long)]
    pub resample: Option<f32>,
    #[command(flatten)]
    pub load: LoadArgs,
}

pub fn run(args: &ConvertArgs) -> anyhow::Result<()> {
    let motion = super::input::load_any(&args.input, &args.load.to_options()?)?;
    super::input::print_warnings(&motion);
    let named = motion.selected_clip(args.load.animation.as_deref());
    let (clip, name) = match named {
        Ok(c) => (c.clip.clone(), c.name.clone()),
        Err(_) if motion.clips.is_empty() => {
            // Skeleton only: write its rest pose as a one-frame clip.
            let rest = inbetween_core::Pose {
                root_pos: motion.skeleton.joint(0).offset,
                rot_local: motion.skeleton.rest_rot_local().to_vec(),
            };
            (
                inbetween_core::Clip::from_pose(&rest, 1, args.load.fps.unwrap_or(30.0))?,
                "rest pose".to_string(),
            )
        }
        Err(e) => return Err(e.into()),
    };
    let clip = match args.resample {
        Some(fps) if fps.is_finite() && fps > 0.0 => clip.resampled(fps)?,
        Some(fps) => anyhow::bail!("--resample {fps}: expected a positive frame rate"),
        None => clip,
    };
    save_motion(&args.output, &motion.skeleton, &clip, &name, Some(&motion))?;
    eprintln!(
        "{}: `{name}`, {} joints, {} frames at {} fps → {}",
        args.input.display(),
        motion.skeleton.len(),
        clip.frames(),
        inbetween_core::clip::fmt_fps(clip.fps()),
        args.output.display()
    );
    Ok(())
}
