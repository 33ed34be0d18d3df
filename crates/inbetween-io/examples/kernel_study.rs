//! How far a fixed curve between keys gets past the cubic spline: the evaluation protocol for
//! LERP, cubic and mixes of three Hermite curves through the same keys (cubic, its flat-tangent
//! twin that eases in and out of every key, and LERP), each mix one fixed set of weights at every
//! gap. A learned fill that only chose such a mix (as the blend base does, per frame) could reach
//! no further than the best of them; the table says how far that is, and whether the mix chosen
//! on one set of motion is the best on another.
//!
//! `cargo run --release -p inbetween-io --example kernel_study -- [--windows N] [--seed S] DIR…`

use std::path::PathBuf;

use glam::{Quat, Vec3, Vec4};
use inbetween_core::eval::{EVAL_FPS, EvalClip, EvalConfig, evaluate};
use inbetween_core::interp::{Cubic, InterpError, Interpolator, Keyframes, Lerp, TangentMode};
use inbetween_core::math::align_sign;
use inbetween_core::{Clip, Skeleton};
use inbetween_io::{LoadOptions, load_motion, motion_files};

/// `cubic·C + flat·F + (1 − cubic − flat)·L`, component-wise on sign-aligned quaternions
/// (renormalised) and on root positions.
struct Mix {
    name: String,
    cubic: f32,
    flat: f32,
}

impl Interpolator for Mix {
    fn name(&self) -> &str {
        &self.name
    }

    fn fill(
        &self,
        skeleton: &Skeleton,
        keys: &Keyframes,
        frames: usize,
        fps: f32,
    ) -> Result<Clip, InterpError> {
        let c = Cubic.fill(skeleton, keys, frames, fps)?;
        let l = Lerp.fill(skeleton, keys, frames, fps)?;
        let mut flat_keys = keys.clone();
        for t in keys.key_frames() {
            flat_keys
                .set_tangent_mode(t, TangentMode::Flat)
                .expect("a key");
        }
        let f = Cubic.fill(skeleton, &flat_keys, frames, fps)?;
        let lw = 1.0 - self.cubic - self.flat;
        let root: Vec<Vec3> = (0..frames)
            .map(|t| {
                c.root_positions()[t] * self.cubic
                    + f.root_positions()[t] * self.flat
                    + l.root_positions()[t] * lw
            })
            .collect();
        let rot: Vec<Quat> = c
            .rotations()
            .iter()
            .zip(f.rotations())
            .zip(l.rotations())
            .map(|((&qc, &qf), &ql)| {
                let (qf, ql) = (align_sign(qf, qc), align_sign(ql, qc));
                let v =
                    Vec4::from(qc) * self.cubic + Vec4::from(qf) * self.flat + Vec4::from(ql) * lw;
                if v.length_squared() > 1e-12 {
                    Quat::from_vec4(v.normalize())
                } else {
                    qc
                }
            })
            .collect();
        Ok(Clip::new(skeleton.len(), fps, root, rot)?)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut config = EvalConfig::default();
    let mut paths = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--windows" => config.num_windows = value()?.parse()?,
            "--seed" => config.seed = value()?.parse()?,
            _ => paths.push(PathBuf::from(a)),
        }
    }
    let list = motion_files(&paths)?;
    let mut clips = Vec::new();
    for f in &list {
        let Ok(m) = load_motion(f, &LoadOptions::default()) else {
            eprintln!("skipping {}", f.display());
            continue;
        };
        for c in &m.clips {
            let prepared = EvalClip::prepare(
                f.display().to_string(),
                m.skeleton.clone(),
                &c.clip,
                m.info.metres_per_unit,
                None,
                EVAL_FPS,
            );
            match prepared {
                Ok(clip) if clip.clip.frames() >= config.window_len => clips.push(clip),
                Ok(_) => {}
                Err(e) => eprintln!("skipping {}: {e}", f.display()),
            }
        }
    }
    let mut mixes = Vec::new();
    for cubic in [0.7_f32, 0.85, 1.15, 1.3] {
        mixes.push(Mix {
            name: format!("tension{cubic}"),
            cubic,
            flat: 1.0 - cubic,
        });
        mixes.push(Mix {
            name: format!("lerpmix{cubic}"),
            cubic,
            flat: 0.0,
        });
    }
    for (cubic, flat) in [(0.5_f32, 0.5_f32), (0.0, 1.0), (0.5, 0.25), (0.7, 0.15)] {
        mixes.push(Mix {
            name: format!("c{cubic}f{flat}"),
            cubic,
            flat,
        });
    }
    let mut methods: Vec<&dyn Interpolator> = vec![&Lerp, &Cubic];
    methods.extend(mixes.iter().map(|m| m as &dyn Interpolator));
    let report = evaluate(&clips, &methods, &config)?;
    println!("{} clips from {} files", clips.len(), list.len());
    for gap in &config.gaps {
        let cubic = report.row("cubic", *gap).map_or(f64::NAN, |r| r.l2p);
        let mut line = format!("gap {gap:>2} L2P÷cubic:");
        for m in &methods {
            if let Some(r) = report.row(m.name(), *gap) {
                line.push_str(&format!(" {} {:.3}", m.name(), r.l2p / cubic));
            }
        }
        println!("{line}");
    }
    Ok(())
}
