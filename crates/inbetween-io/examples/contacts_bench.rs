//! The speed of an IK drag and of the contact pass, as `inbetween bench --contacts-only` times
//! them, without building the learning and editor crates (medians).
//!
//! `cargo run -p inbetween-io --example contacts_bench -- [CLIP.bvh] [REPEATS]` (default:
//! `$INBETWEEN_DATA/cmu_daz/07_05.bvh`, or `../shared/data/…`; 200 repeats).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use glam::{Quat, Vec3};
use inbetween_core::anatomy::Anatomy;
use inbetween_core::contacts::{DEFAULT_BLEND_FRAMES, WithContacts, apply_contacts};
use inbetween_core::interp::{Cubic, Interpolator, Keyframes};
use inbetween_core::kinematics::fk_local;
use inbetween_core::limb_ik::{LimbChain, solve_limb};
use inbetween_io::{LoadOptions, load_motion};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let data = std::env::var_os("INBETWEEN_DATA")
        .map_or_else(|| PathBuf::from("../shared/data"), PathBuf::from);
    let path = std::env::args()
        .nth(1)
        .map_or_else(|| data.join("cmu_daz/07_05.bvh"), PathBuf::from);
    let repeats: usize = std::env::args().nth(2).map_or(Ok(200), |r| r.parse())?;
    let m = load_motion(&path, &LoadOptions::default())?;
    let s = &m.skeleton;
    let anatomy = Anatomy::analyse(s)?;
    let clip = m.clips.first().ok_or("no motion")?.clip.resampled(30.0)?;
    let clip = clip.window(0, 128.min(clip.frames()))?;
    let n = s.len();
    let foot = anatomy.end_effectors.left_ankle;
    let chain = LimbChain::find(s, foot).ok_or("no left leg")?;
    let pose = clip.pose(40.min(clip.frames() - 1));
    let (mut pos, mut rot) = (vec![Vec3::ZERO; n], vec![Quat::IDENTITY; n]);
    fk_local(s, pose.root_pos, &pose.rot_local, None, &mut pos, &mut rot);
    let start = pos[foot];
    let mut times = Vec::new();
    for step in 0..repeats {
        let t0 = Instant::now();
        let mut p = pose.clone();
        let target = start + Vec3::new(0.002 * (step % 50) as f32, 0.05, 0.03);
        solve_limb(s, &mut p, chain, target, None);
        fk_local(s, p.root_pos, &p.rot_local, None, &mut pos, &mut rot);
        std::hint::black_box(pos[foot]);
        times.push(t0.elapsed().as_secs_f64());
    }
    println!(
        "IK drag of a foot ({n} joints): {:.4} ms (two-bone solve + FK of the pose; target < 2 ms)",
        median(times) * 1e3
    );
    let keys = Keyframes::from_clip_every(&clip, 15)?;
    let filled = Cubic.fill(s, &keys, clip.frames(), clip.fps())?;
    let pass = WithContacts::new(Arc::new(Cubic));
    let mut times = Vec::new();
    let mut count = 0;
    for _ in 0..repeats.div_ceil(10) {
        let t0 = Instant::now();
        let mut c = filled.clone();
        let ranges = pass.ranges(s, &anatomy, &c, Some(&keys));
        apply_contacts(
            s,
            &anatomy,
            &mut c,
            &ranges,
            Some(&keys),
            DEFAULT_BLEND_FRAMES,
        )?;
        std::hint::black_box(&c);
        times.push(t0.elapsed().as_secs_f64());
        count = ranges.len();
    }
    println!(
        "contact pass, {} frames: {:.3} ms (detection + pass on a cubic fill keyed every 15 frames, {count} ranges; target < 3 ms) {}",
        clip.frames(),
        median(times) * 1e3,
        path.display()
    );
    Ok(())
}
