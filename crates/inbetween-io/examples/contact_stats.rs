//! Ground and foot statistics of motion folders, the figures behind the contact thresholds
//! (`docs/CONTACTS.md`): where the floor is, how high and how fast the ankles are.
//!
//! `cargo run -p inbetween-io --example contact_stats -- DIR…`

use std::path::PathBuf;

use inbetween_core::anatomy::Anatomy;
use inbetween_core::kinematics::fk_clip;
use inbetween_io::{LoadOptions, load_motion, motion_files};

fn pct(v: &mut [f32], q: f32) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f32 * q).round() as usize]
}

fn main() {
    for dir in std::env::args().skip(1) {
        let list = match motion_files(&[PathBuf::from(&dir)]) {
            Ok(list) => list,
            Err(e) => {
                eprintln!("{e}");
                continue;
            }
        };
        let mut floors = Vec::new();
        let mut ankle_low = Vec::new();
        let mut speeds = Vec::new();
        let mut clips = 0;
        for f in &list {
            let Ok(m) = load_motion(f, &LoadOptions::default()) else {
                continue;
            };
            let Ok(a) = Anatomy::analyse(&m.skeleton) else {
                continue;
            };
            let Some(named) = m.clips.first() else {
                continue;
            };
            let clip = named
                .clip
                .resampled(30.0)
                .expect("a clip within the limits");
            let g = fk_clip(&m.skeleton, &clip);
            let e = a.end_effectors;
            let mut lowest = Vec::new();
            for t in 0..g.frames() {
                let p = g.frame_pos(t);
                let r = g.frame_rot(t);
                let mut low = f32::INFINITY;
                for j in [e.left_ankle, e.right_ankle, e.left_foot, e.right_foot] {
                    low = low.min(p[j].y);
                    low = low.min((p[j] + r[j] * a.tails[j]).y);
                }
                lowest.push(low);
            }
            let floor = pct(&mut lowest.clone(), 0.02);
            floors.push(floor);
            clips += 1;
            for t in 1..g.frames() {
                for j in [e.left_ankle, e.right_ankle] {
                    let h = g.frame_pos(t)[j].y - floor;
                    let v = (g.frame_pos(t)[j] - g.frame_pos(t - 1)[j]).length() * 30.0;
                    if v < 0.3 {
                        ankle_low.push(h);
                    }
                    if h < 0.12 {
                        speeds.push(v);
                    }
                }
            }
        }
        let mut fl = floors.clone();
        println!(
            "{dir}: {clips} clips; floor (2nd percentile of the lowest foot point per clip) min {:.3} median {:.3} max {:.3} m",
            pct(&mut fl, 0.0),
            pct(&mut fl.clone(), 0.5),
            pct(&mut fl.clone(), 1.0)
        );
        println!(
            "  ankle height above that floor while slower than 0.3 m/s: p10 {:.3} p50 {:.3} p90 {:.3} m",
            pct(&mut ankle_low, 0.1),
            pct(&mut ankle_low, 0.5),
            pct(&mut ankle_low, 0.9)
        );
        println!(
            "  ankle speed while lower than 0.12 m: p25 {:.3} p50 {:.3} p75 {:.3} m/s",
            pct(&mut speeds, 0.25),
            pct(&mut speeds, 0.5),
            pct(&mut speeds, 0.75)
        );
    }
}
