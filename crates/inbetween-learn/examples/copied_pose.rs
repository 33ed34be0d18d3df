//! How close the copied-pose term's copy ([`inbetween_learn::copied_pose`]) comes to a real clip
//! of the same capture on the target skeleton, next to the naive copy by joint names: head, hands
//! and ankles relative to the root, as `retarget --compare` reports them. Optionally writes the
//! copy as BVH, to look at.
//!
//! `cargo run -p inbetween-learn --example copied_pose -- SOURCE.bvh TARGET.bvh [OUT.bvh]`
//! (TARGET: the same capture on the target skeleton, e.g. `cmu_mb/02_01.bvh` onto
//! `cmu_daz/02_01.bvh`)

use inbetween_core::kinematics::{fk_clip, global_to_local};
use inbetween_core::{Anatomy, Clip};
use inbetween_io::{LoadOptions, load_motion};
use inbetween_learn::compare::{effector_errors, naive_retarget};
use inbetween_learn::copied_pose::PoseCopy;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(
        args.len() >= 2,
        "usage: copied_pose SOURCE.bvh TARGET.bvh [OUT.bvh]"
    );
    let load = |p: &str| load_motion(std::path::Path::new(p), &LoadOptions::default());
    let (source, target) = (load(&args[0])?, load(&args[1])?);
    let clip_of = |m: &inbetween_io::Motion| -> anyhow::Result<Clip> {
        Ok(m.clips
            .first()
            .ok_or_else(|| anyhow::anyhow!("no clip"))?
            .clip
            .resampled(30.0))
    };
    let (source_clip, real) = (clip_of(&source)?, clip_of(&target)?);
    let (sa, ta) = (
        Anatomy::analyse(&source.skeleton)?,
        Anatomy::analyse(&target.skeleton)?,
    );
    let copy = PoseCopy::new(&source.skeleton, &sa, &target.skeleton, &ta);
    let global = copy.copy(&fk_clip(&source.skeleton, &source_clip));
    let n = target.skeleton.len();
    let mut rot = vec![glam::Quat::IDENTITY; global.rot.len()];
    for t in 0..global.frames() {
        global_to_local(
            &target.skeleton,
            global.frame_rot(t),
            &mut rot[t * n..(t + 1) * n],
        );
    }
    let root = (0..global.frames())
        .map(|t| global.frame_pos(t)[0])
        .collect();
    let copied = Clip::new(n, 30.0, root, rot)?;
    let naive = naive_retarget(&source.skeleton, &source_clip, &target.skeleton);
    if std::env::var_os("SHOW_MAP").is_some() {
        for (t, s) in copy.source_of().iter().enumerate() {
            let from = s.map_or("-", |s| source.skeleton.joint(s).name.as_str());
            println!("  {} <- {from}", target.skeleton.joint(t).name);
        }
    }
    let (axis, angle) = copy.facing().to_axis_angle();
    println!("facing turn {:.1}° about {axis}", angle.to_degrees());
    println!(
        "{} of {n} target joints take a source joint's rotation",
        copy.mapped_joints()
    );
    for (name, clip) in [("copied pose", &copied), ("naive copy", &naive)] {
        match effector_errors(&target.skeleton, &ta, clip, &real, 10) {
            Some(e) => println!(
                "{name}: mean {:.2} cm (p95 {:.2}); head {:.1}, hands {:.1} / {:.1}, ankles {:.1} / {:.1}",
                e.mean_cm,
                e.p95_cm,
                e.per_joint_mean_cm[0],
                e.per_joint_mean_cm[1],
                e.per_joint_mean_cm[2],
                e.per_joint_mean_cm[3],
                e.per_joint_mean_cm[4]
            ),
            None => println!("{name}: the clips do not overlap"),
        }
    }
    if let Some(out) = args.get(2) {
        inbetween_io::bvh::save_bvh(
            std::path::Path::new(out),
            &target.skeleton,
            Some(&copied),
            &Default::default(),
        )?;
        println!("wrote {out}");
    }
    Ok(())
}
