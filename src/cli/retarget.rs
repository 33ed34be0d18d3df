//! `inbetween retarget --model DIR CLIP -o OUT`: moves a clip of any skeleton onto the model's
//! target skeleton through point clouds (no bone mapping).

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;

use super::LoadArgs;
use inbetween_io::save_motion;
use inbetween_learn::{RetargetOptions, Retargeter};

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
    /// A real clip of the same capture on the target skeleton: print the head, hand and foot
    /// errors of the retargeted clip and of the naive baseline (rotations copied by joint name).
    #[arg(long)]
    pub compare: Option<PathBuf>,
    /// Leave out this many first frames (at 30 fps) of the `--compare` clip (cgspeed's
    /// Daz-friendly CMU files start with a T-pose frame).
    #[arg(long, default_value_t = 0)]
    pub compare_skip: usize,
    /// Refine the decoder's poses for this clip: this many Adam steps against the clip's own
    /// point cloud with the training loss (beyond the paper; 0 = the decoder alone).
    #[arg(long, default_value_t = 0)]
    pub refine: usize,
    /// Scale the source to the target's standing height first (beyond the paper).
    #[arg(long)]
    pub match_height: bool,
    /// Step size of the refinement.
    #[arg(long, default_value_t = RetargetOptions::default().refine_learning_rate)]
    pub refine_lr: f64,
    /// The refinement also holds the pelvis and the head where the source's are (beyond the
    /// paper), not only the hands and feet, so that the root does not drift between them.
    #[arg(long)]
    pub refine_torso: bool,
    /// Write the naive baseline instead of the decoder's output: local rotations copied by
    /// joint name, root copied (keeps the source's own timing and detail; a validation set of
    /// real motion for stage II, docs/EXPERIMENTS.md, "Stage II: the learned in-betweener").
    #[arg(long, conflicts_with_all = ["refine", "match_height", "compare", "copy"])]
    pub naive: bool,
    /// Write the role-based copy instead of the decoder's output (beyond the paper; no learned
    /// step): each bone of the pelvis, spine, neck, head and limbs aimed where the source's
    /// bone points, the pelvis path scaled by the legs (`inbetween_learn::copied_pose`).
    #[arg(long, conflicts_with_all = ["refine", "match_height"])]
    pub copy: bool,
    /// A body map of the source clip's skeleton, read instead of the anatomy's guess.
    #[command(flatten)]
    pub body_map: super::body_map::BodyMapArgs,
    #[command(flatten)]
    pub device: super::DeviceArgs,
    #[command(flatten)]
    pub load: LoadArgs,
}

pub fn run(args: &RetargetArgs) -> anyhow::Result<()> {
    let retargeter = Retargeter::load_on(&args.model, &args.device.device()?)?;
    let motion = super::input::load_any(&args.input, &args.load.to_options()?)?;
    let named = motion.selected_clip(args.load.animation.as_deref())?;
    let started = Instant::now();
    anyhow::ensure!(
        args.refine_lr.is_finite() && args.refine_lr > 0.0,
        "--refine-lr {}: expected > 0",
        args.refine_lr
    );
    anyhow::ensure!(
        !args.refine_torso || args.refine > 0,
        "--refine-torso changes the refinement: give it steps with --refine N"
    );
    let options = RetargetOptions {
        refine_steps: args.refine,
        refine_learning_rate: args.refine_lr,
        match_height: args.match_height,
        refine_torso: args.refine_torso,
    };
    let map = args.body_map.read()?;
    let copied = || -> anyhow::Result<inbetween_core::Clip> {
        let source_anatomy = match &map {
            Some(map) => inbetween_core::Anatomy::from_body_map(&motion.skeleton, map)?,
            None => inbetween_core::Anatomy::analyse(&motion.skeleton)?,
        };
        let target = &retargeter.target;
        Ok(inbetween_learn::copied_pose::copy_clip(
            &motion.skeleton,
            &source_anatomy,
            &named.clip,
            &target.skeleton,
            &target.anatomy,
        )?)
    };
    let (clip, terms) = if args.copy {
        (copied()?, None)
    } else if args.naive {
        let target = &retargeter.target.skeleton;
        let copy = inbetween_learn::compare::naive_retarget(&motion.skeleton, &named.clip, target);
        (copy.resampled(30.0)?, None)
    } else {
        retargeter.retarget_mapped(&motion.skeleton, &named.clip, &options, map.as_ref())?
    };
    let secs = started.elapsed().as_secs_f64();
    if let Some([first, last]) = terms {
        eprintln!(
            "refined {} steps: loss {:.4} → {:.4} (global {:.4} → {:.4} m, velocity {:.4} → {:.4} m, end effectors {:.4} → {:.4} m)",
            args.refine,
            first.total,
            last.total,
            first.global,
            last.global,
            first.velocity,
            last.velocity,
            first.end_effector,
            last.end_effector
        );
    }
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
    if let Some(real_path) = &args.compare {
        // With `--copy` the clip written is the copy: no second row for it.
        let (what, copied) = if args.copy {
            ("copy", None)
        } else {
            ("decoder", Some(copied()?))
        };
        compare(
            &retargeter,
            &motion,
            &named.clip,
            (what, &clip),
            copied.as_ref(),
            real_path,
            args.compare_skip,
        )?;
    }
    Ok(())
}

fn compare(
    retargeter: &Retargeter,
    source: &inbetween_io::Motion,
    source_clip: &inbetween_core::Clip,
    (what, retargeted): (&str, &inbetween_core::Clip),
    copied: Option<&inbetween_core::Clip>,
    real_path: &std::path::Path,
    skip: usize,
) -> anyhow::Result<()> {
    use inbetween_learn::compare::{effector_tracks, naive_matches, naive_retarget, track_errors};
    let real = super::input::load_any(real_path, &inbetween_io::LoadOptions::default())?;
    let target = &retargeter.target;
    anyhow::ensure!(
        real.skeleton.len() == target.skeleton.len(),
        "{}: {} joints, but the model's target has {}",
        real_path.display(),
        real.skeleton.len(),
        target.skeleton.len()
    );
    let real_clip = real.selected_clip(None)?.clip.resampled(30.0)?;
    anyhow::ensure!(
        skip < real_clip.frames(),
        "--compare-skip {skip}: the clip has {} frames",
        real_clip.frames()
    );
    let real_clip = real_clip.window(skip, real_clip.frames() - skip)?;
    let naive = naive_retarget(
        &source.skeleton,
        &source_clip.resampled(30.0)?,
        &target.skeleton,
    );
    let max_shift = 8;
    let real_tracks = effector_tracks(&target.skeleton, &target.anatomy, &real_clip);
    let on_target = |clip| effector_tracks(&target.skeleton, &target.anatomy, clip);
    // The source's own head, hands and feet: what matching the point cloud aims at, so its
    // distance to the real clip is about as close as a retarget by positions can come.
    let source_anatomy = inbetween_core::Anatomy::analyse(&source.skeleton)?;
    let mut rows = vec![(what, on_target(retargeted))];
    if let Some(copied) = copied {
        rows.push(("copy", on_target(copied)));
    }
    rows.extend([
        ("naive", on_target(&naive)),
        (
            "source",
            effector_tracks(
                &source.skeleton,
                &source_anatomy,
                &source_clip.resampled(30.0)?,
            ),
        ),
    ]);
    for (what, tracks) in rows {
        let e = track_errors(&tracks, &real_tracks, max_shift)
            .ok_or_else(|| anyhow::anyhow!("the clips do not overlap"))?;
        let [h, lh, rh, lf, rf] = e.per_joint_mean_cm;
        println!(
            "{what:>8}: mean {:.2} cm, p95 {:.2} cm over {} frames (shift {}); head {h:.1}, hands {lh:.1}/{rh:.1}, feet {lf:.1}/{rf:.1} cm",
            e.mean_cm, e.p95_cm, e.frames, e.shift_frames
        );
    }
    println!(
        "   naive: {} of {} target joints matched by name; copy: bones aimed by body roles; source: the source clip's own joints",
        naive_matches(&source.skeleton, &target.skeleton),
        target.skeleton.len()
    );
    Ok(())
}
