//! The evaluation protocol with and without the contact pass, for LERP and cubic, at chosen
//! contact settings: what the contact thresholds and blend were tuned with (on a validation
//! folder), without building the learning crate.
//!
//! `cargo run -p inbetween-io --example contacts_eval -- [--height M] [--speed M/S] [--blend N]
//! [--radius M] [--windows N] [--seed S] DIR…` (the same windows and keys as `inbetween eval --clips DIR…
//! --method lerp,cubic --contacts`).

use std::path::PathBuf;
use std::sync::Arc;

use inbetween_core::contacts::{ContactSource, ContactThresholds, WithContacts};
use inbetween_core::eval::{EVAL_FPS, EvalClip, EvalConfig, evaluate};
use inbetween_core::interp::{Cubic, Interpolator, Lerp};
use inbetween_io::{LoadOptions, load_motion, motion_files};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut thresholds = ContactThresholds::default();
    let mut blend = inbetween_core::contacts::DEFAULT_BLEND_FRAMES;
    let mut radius = inbetween_core::contacts::DEFAULT_KEY_RADIUS_M;
    let mut config = EvalConfig::default();
    let mut dirs = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--height" => thresholds.height_m = value()?.parse()?,
            "--speed" => thresholds.speed_m_per_s = value()?.parse()?,
            "--blend" => blend = value()?.parse()?,
            "--radius" => radius = value()?.parse()?,
            "--windows" => config.num_windows = value()?.parse()?,
            "--seed" => config.seed = value()?.parse()?,
            _ => dirs.push(PathBuf::from(a)),
        }
    }
    let list = motion_files(&dirs)?;
    let mut clips = Vec::new();
    for f in &list {
        let m = load_motion(f, &LoadOptions::default())?;
        for c in &m.clips {
            clips.push(EvalClip::prepare(
                f.display().to_string(),
                m.skeleton.clone(),
                &c.clip,
                m.info.metres_per_unit,
                None,
                EVAL_FPS,
            )?);
        }
    }
    let wrap = |inner: Arc<dyn Interpolator>| -> Result<WithContacts, Box<dyn std::error::Error>> {
        Ok(WithContacts::new(inner)
            .with_source(ContactSource::Auto(thresholds))?
            .with_blend_frames(blend)
            .with_key_radius(radius))
    };
    let lerp_c = wrap(Arc::new(Lerp))?;
    let cubic_c = wrap(Arc::new(Cubic))?;
    let methods: [&dyn Interpolator; 4] = [&Lerp, &lerp_c, &Cubic, &cubic_c];
    let start = std::time::Instant::now();
    let report = evaluate(&clips, &methods, &config)?;
    println!(
        "{} clips from {} files; contacts: height {} m, speed {} m/s, blend {} frames, key radius {} m ({:.1} s)",
        clips.len(),
        list.len(),
        thresholds.height_m,
        thresholds.speed_m_per_s,
        blend,
        radius,
        start.elapsed().as_secs_f64()
    );
    println!("{}", report.table().trim_end());
    Ok(())
}
