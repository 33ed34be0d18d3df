//! Where a stage-I model's self-rebuild error lies: a clip of the model's own target skeleton is
//! retargeted onto that skeleton and compared with itself frame by frame, on the head, hands and
//! ankles, both relative to the root (what `retarget --compare` reports) and in the world, and
//! the root's own offset (and its height part).
//!
//! `cargo run -p inbetween-learn --example self_rebuild -- STAGE1_DIR CLIP.bvh [REFINE_STEPS [torso]]`
//! (`torso`: the refinement holds the pelvis and head too, `retarget --refine-torso`)

use glam::Vec3;
use inbetween_core::Anatomy;
use inbetween_core::kinematics::fk_clip;
use inbetween_io::{LoadOptions, load_motion};
use inbetween_learn::compare::compared_joints;
use inbetween_learn::retarget::{RetargetOptions, Retargeter};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(
        args.len() >= 2,
        "usage: self_rebuild STAGE1_DIR CLIP.bvh [REFINE_STEPS [torso]]"
    );
    let retargeter = Retargeter::load(std::path::Path::new(&args[0]))?;
    let motion = load_motion(std::path::Path::new(&args[1]), &LoadOptions::default())?;
    let refine_steps = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let refine_torso = args.get(3).is_some_and(|a| a == "torso");
    let options = RetargetOptions {
        refine_steps,
        refine_torso,
        ..RetargetOptions::default()
    };
    let clip = motion
        .clips
        .first()
        .ok_or_else(|| anyhow::anyhow!("no clip"))?;
    let (out, _) = retargeter.retarget_mapped(&motion.skeleton, &clip.clip, &options, None)?;
    let skeleton = &retargeter.target.skeleton;
    anyhow::ensure!(
        skeleton.len() == motion.skeleton.len(),
        "the clip is not of the model's target skeleton"
    );
    let real = clip.clip.resampled(out.fps())?;
    let anatomy = Anatomy::analyse(skeleton)?;
    let joints = compared_joints(&anatomy);
    let (a, b) = (fk_clip(skeleton, &out), fk_clip(skeleton, &real));
    let frames = a.frames().min(b.frames());
    let (mut relative, mut world, mut root, mut root_y) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for t in 0..frames {
        let (p, q) = (a.frame_pos(t), b.frame_pos(t));
        let offset: Vec3 = p[0] - q[0];
        root += f64::from(offset.length());
        root_y += f64::from(offset.y);
        for &j in &joints {
            world += f64::from((p[j] - q[j]).length());
            relative += f64::from(((p[j] - p[0]) - (q[j] - q[0])).length());
        }
    }
    let per = |s: f64, n: usize| s / n as f64 * 100.0;
    let n = frames * joints.len();
    println!(
        "{frames} frames, refine {refine_steps}{}: head/hands/ankles relative to the root {:.2} cm, in the world {:.2} cm; root offset {:.2} cm (height {:+.2} cm)",
        if refine_torso { " (torso)" } else { "" },
        per(relative, n),
        per(world, n),
        per(root, frames),
        per(root_y, frames),
    );
    Ok(())
}
