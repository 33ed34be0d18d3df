//! How long completion and the mixed fill take: a 43-joint chain, 128 frames, a key every 8
//! frames; the cubic fill of whole keys (today's fill), the same with every other key partial
//! (completion first), and a mixed fill of LERP, cubic and hold intervals.
//!
//! `cargo run --release -p inbetween-core --example fill_keys_bench`

use std::time::Instant;

use glam::{Quat, Vec3};
use inbetween_core::interp::{
    Cubic, FillMethod, Interpolator, KeyMeta, Keyframes, fill_mixed, key_frames_every,
};
use inbetween_core::{Joint, Pose, Skeleton};

const JOINTS: usize = 43;
const FRAMES: usize = 128;
const RUNS: usize = 200;

fn main() {
    let joints: Vec<Joint> = (0..JOINTS)
        .map(|j| Joint {
            name: format!("J{j}"),
            parent: j.checked_sub(1),
            offset: Vec3::new(0.0, 0.1, 0.0),
            end_site: None,
        })
        .collect();
    let skeleton = Skeleton::new(joints).expect("a chain");
    let frames = key_frames_every(8, FRAMES).expect("gap");
    let pose = |t: usize| Pose {
        root_pos: Vec3::new(t as f32 * 0.01, 0.9, 0.0),
        rot_local: (0..JOINTS)
            .map(|j| Quat::from_rotation_x((t as f32 * 0.05 + j as f32 * 0.1).sin()))
            .collect(),
    };
    let whole = Keyframes::new(
        FRAMES,
        JOINTS,
        frames.iter().map(|&t| (t, pose(t))).collect(),
    )
    .expect("keys");
    let partial = Keyframes::with_meta(
        FRAMES,
        JOINTS,
        frames
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let joints = (i % 2 == 1).then(|| (0..JOINTS).step_by(3).collect());
                (
                    t,
                    pose(t),
                    KeyMeta {
                        joints,
                        ..KeyMeta::default()
                    },
                )
            })
            .collect(),
    )
    .expect("keys");
    let mut mixed = whole.clone();
    for (i, &t) in frames.iter().enumerate() {
        let method = [FillMethod::Lerp, FillMethod::Cubic, FillMethod::Hold][i % 3];
        mixed.set_method_to_next(t, Some(method)).expect("key");
    }
    let time = |label: &str, f: &dyn Fn()| {
        f();
        let start = Instant::now();
        for _ in 0..RUNS {
            f();
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / RUNS as f64;
        println!("{label:<44} {ms:.3} ms");
    };
    println!(
        "{JOINTS} joints, {FRAMES} frames, {} keys, mean of {RUNS} runs",
        frames.len()
    );
    time("cubic fill, whole keys", &|| {
        Cubic.fill(&skeleton, &whole, FRAMES, 30.0).expect("fill");
    });
    time("completion alone, every other key partial", &|| {
        let _ = partial.completed();
    });
    time("cubic fill, every other key partial", &|| {
        Cubic.fill(&skeleton, &partial, FRAMES, 30.0).expect("fill");
    });
    time("fill_mixed, LERP + cubic + hold intervals", &|| {
        fill_mixed(&skeleton, &mixed, FRAMES, 30.0, FillMethod::Cubic, |m| {
            m.interpolator()
        })
        .expect("fill");
    });
}
