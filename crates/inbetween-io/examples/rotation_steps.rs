//! How far each joint's local rotation turns from one frame to the next (at 30 fps): the mean
//! over all joints and frames, the number of joint-frames that turn more than 30°, and the joints
//! with the largest single step. A clip whose rotations flip between frames (a decoder's twist
//! turning over, say) shows as steps near 180°.
//!
//! `cargo run -p inbetween-io --example rotation_steps -- FILE…` (BVH, glTF or AMC)

use inbetween_io::{LoadOptions, load_motion};

fn main() -> anyhow::Result<()> {
    let files: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(!files.is_empty(), "usage: rotation_steps FILE…");
    for file in files {
        let motion = load_motion(std::path::Path::new(&file), &LoadOptions::default())?;
        let named = motion
            .clips
            .first()
            .ok_or_else(|| anyhow::anyhow!("{file}: no clip"))?;
        let clip = named.clip.resampled(30.0)?;
        let (mut sum, mut steps, mut large) = (0.0_f64, 0_usize, 0_usize);
        let mut worst = Vec::new();
        for j in 0..clip.num_joints() {
            let (mut max, mut over) = (0.0_f32, 0);
            for t in 1..clip.frames() {
                let step = clip.frame_rotations(t - 1)[j]
                    .angle_between(clip.frame_rotations(t)[j])
                    .to_degrees();
                sum += f64::from(step);
                steps += 1;
                over += usize::from(step > 30.0);
                max = max.max(step);
            }
            large += over;
            worst.push((max, j, over));
        }
        worst.sort_by(|a, b| b.0.total_cmp(&a.0));
        let names: Vec<String> = worst
            .iter()
            .take(4)
            .map(|&(max, j, over)| {
                format!(
                    "{} {max:.0}° ({over} over 30°)",
                    motion.skeleton.joints()[j].name
                )
            })
            .collect();
        println!(
            "{file}: mean {:.2}° a frame, {large} joint-frames over 30°; largest: {}",
            sum / steps.max(1) as f64,
            names.join(", ")
        );
    }
    Ok(())
}
