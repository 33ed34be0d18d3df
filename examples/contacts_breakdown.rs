//! Where the foot skate left after the contact pass comes from, on the protocol's windows
//! (64 windows, seed 1000, keys every GAP frames) of the validation or test split:
//!
//! ```sh
//! cargo run --example contacts_breakdown -- DATA validation|test GAP [STAGE1_DIR [MODEL_DIR]]
//! cargo run --example contacts_breakdown -- DIR clips GAP [STAGE1_DIR [MODEL_DIR]]
//! ```
//!
//! `clips` scores every motion file in DIR, as `eval --clips` does (a folder saved by `eval
//! --save-moved`, say), instead of a split of the data folder. A STAGE1_DIR of `-` scores every
//! clip on its own skeleton.
//!
//! For LERP, cubic and (with a model) PC-MRL, the ground truth's contact frame pairs are split
//! into those the pass holds (both frames in a detected range), those in its blend zones (within
//! 8 frames of a range) and those it misses, with the skate of the fill before and after the pass
//! in each (cm per frame, summed over the class and divided by all pairs, so the classes add up to
//! the `eval` figure), the L2P over the in-betweens before and after, and the held frames the leg
//! could not reach. It also gives the fill's ankle height on the missed pairs. Clips of another
//! skeleton than stage I's target are moved onto it, as `eval --stage1` does.
use std::path::Path;
use std::sync::Arc;

use anyhow::Context as _;
use inbetween_core::contacts::{
    ContactThresholds, DEFAULT_BLEND_FRAMES, WithContacts, apply_contacts, contact_mask,
    foot_joints,
};
use inbetween_core::eval::{EVAL_FPS, EvalClip, draw_windows};
use inbetween_core::interp::{Cubic, Interpolator, Keyframes, Lerp, key_frames_every};
use inbetween_core::kinematics::{GlobalMotion, fk_clip};
use inbetween_core::metrics::l2p;
use inbetween_core::{Anatomy, Clip};
use inbetween_io::split::{Split, split_files};

const LEN: usize = 128;

#[derive(Default)]
struct Class {
    pairs: usize,
    before: f64,
    after: f64,
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(
        args.len() >= 3,
        "usage: contacts_breakdown DATA validation|test|clips GAP [STAGE1_DIR [MODEL_DIR]]"
    );
    let files = match args[1].as_str() {
        "test" => split_files(Path::new(&args[0]), Split::Test)?.files,
        "validation" => split_files(Path::new(&args[0]), Split::Validation)?.files,
        "clips" => inbetween_io::motion_files(&[args[0].clone().into()])?,
        other => anyhow::bail!("{other}: expected validation, test or clips"),
    };
    let gap: usize = args[2].parse().context("GAP")?;
    let stage1 = match args.get(3) {
        Some(d) if d != "-" => Some(inbetween_learn::Retargeter::load(Path::new(d))?),
        _ => None,
    };
    let mut methods: Vec<Arc<dyn Interpolator>> = vec![Arc::new(Lerp), Arc::new(Cubic)];
    if let Some(d) = args.get(4) {
        methods.push(Arc::new(inbetween_learn::stage2::Pcmrl::load(Path::new(
            d,
        ))?));
    }
    let mut clips = Vec::new();
    for file in files {
        let m = inbetween_io::load_motion(&file, &Default::default())?;
        let name = file.display().to_string();
        for n in &m.clips {
            clips.push(match &stage1 {
                Some(r) if r.target.skeleton.fingerprint() != m.skeleton.fingerprint() => {
                    let moved = r.retarget(&m.skeleton, &n.clip)?;
                    let s = r.target.skeleton.clone();
                    EvalClip::prepare(&name, s, &moved, 1.0, None, EVAL_FPS)?
                }
                _ => {
                    let s = m.skeleton.clone();
                    let mpu = m.info.metres_per_unit;
                    EvalClip::prepare(&name, s, &n.clip, mpu, None, EVAL_FPS)?
                }
            });
        }
    }
    let frames: Vec<usize> = clips.iter().map(|c| c.clip.frames()).collect();
    let windows = draw_windows(&frames, LEN, 64, 1000);
    let detector = ContactThresholds::default();
    let key_frames = key_frames_every(gap, LEN)?;
    let scored: Vec<usize> = (0..LEN)
        .filter(|t| key_frames.binary_search(t).is_err())
        .collect();
    for inner in methods {
        let with = WithContacts::new(Arc::clone(&inner));
        let (mut held, mut blend, mut missed) =
            (Class::default(), Class::default(), Class::default());
        let (mut l2p_before, mut l2p_after, mut unreached) = (0.0, 0.0, 0);
        let mut missed_heights = Vec::new();
        for w in &windows {
            let c = &clips[w.clip];
            let win = c.clip.window(w.start_frame, LEN)?;
            let rot = win.rotations().to_vec();
            let mut gt_clip = Clip::new(
                win.num_joints(),
                win.fps(),
                win.root_positions().to_vec(),
                rot,
            )?;
            gt_clip.make_sign_continuous();
            let gt = fk_clip(&c.skeleton, &gt_clip);
            let anatomy = Anatomy::analyse(&c.skeleton)?;
            let keys = Keyframes::from_clip(&gt_clip, &key_frames)?;
            let raw = inner.fill(&c.skeleton, &keys, LEN, EVAL_FPS)?;
            let ranges = with.ranges(&c.skeleton, &anatomy, &raw, Some(&keys));
            let mut fixed = raw.clone();
            let report = apply_contacts(
                &c.skeleton,
                &anatomy,
                &mut fixed,
                &ranges,
                Some(&keys),
                DEFAULT_BLEND_FRAMES,
            )?;
            unreached += report.unreached;
            let (before, after) = (fk_clip(&c.skeleton, &raw), fk_clip(&c.skeleton, &fixed));
            l2p_before += l2p(&before, &gt, &scored);
            l2p_after += l2p(&after, &gt, &scored);
            for j in foot_joints(&anatomy) {
                let truth = contact_mask(&gt, EVAL_FPS, j, &detector);
                let within = |f: usize, pad: usize| {
                    ranges
                        .iter()
                        .any(|r| r.joint == j && r.start <= f + pad && f <= r.end + pad)
                };
                let slide = |m: &GlobalMotion, f: usize| {
                    let d = m.frame_pos(f + 1)[j] - m.frame_pos(f)[j];
                    f64::from(d.x.hypot(d.z)) * 100.0
                };
                for f in 0..LEN - 1 {
                    if !(truth[f] && truth[f + 1]) {
                        continue;
                    }
                    let class = if within(f, 0) && within(f + 1, 0) {
                        &mut held
                    } else if within(f, DEFAULT_BLEND_FRAMES) || within(f + 1, DEFAULT_BLEND_FRAMES)
                    {
                        &mut blend
                    } else {
                        missed_heights.push(before.frame_pos(f)[j].y);
                        &mut missed
                    };
                    class.pairs += 1;
                    class.before += slide(&before, f);
                    class.after += slide(&after, f);
                }
            }
        }
        let all = (held.pairs + blend.pairs + missed.pairs).max(1) as f64;
        let total = |pick: fn(&Class) -> f64| (pick(&held) + pick(&blend) + pick(&missed)) / all;
        println!(
            "{} gap {gap}: {} truth contact pairs; skate {:.3} → {:.3} cm/frame; L2P of the in-betweens {:.4} → {:.4} ({:+.1} %); held frames out of reach {unreached}",
            inner.name(),
            all,
            total(|c| c.before),
            total(|c| c.after),
            l2p_before / windows.len() as f64,
            l2p_after / windows.len() as f64,
            100.0 * (l2p_after / l2p_before - 1.0),
        );
        for (name, c) in [("held", &held), ("blend", &blend), ("missed", &missed)] {
            println!(
                "  {name:6} {:5} pairs: {:.3} → {:.3}",
                c.pairs,
                c.before / all,
                c.after / all
            );
        }
        missed_heights.sort_by(f32::total_cmp);
        if let (Some(lo), Some(hi)) = (missed_heights.first(), missed_heights.last()) {
            let mid = missed_heights[missed_heights.len() / 2];
            println!(
                "  the fill's ankle on missed pairs: {lo:.3} / {mid:.3} / {hi:.3} m (min / median / max)"
            );
        }
    }
    Ok(())
}
