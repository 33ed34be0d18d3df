//! Renders clips as stick figures, one row of evenly spaced frames per clip, seen from the side
//! (the character's +Z to the right, Y up) and from the front: a quick picture of retargeted
//! motion without a window or a GPU.
//!
//! `cargo run -p inbetween-io --example render_sticks -- OUT.png FILE... [--frames N]`
//! Writes ImageMagick's vector format and runs `convert` (ImageMagick) on it; labels use egui's
//! Hack font from the cargo registry when it is there.

use std::fmt::Write as _;
use std::path::PathBuf;

use inbetween_core::kinematics::fk_clip;
use inbetween_core::{Anatomy, BodyGroup};
use inbetween_io::{LoadOptions, load_motion};

fn main() -> anyhow::Result<()> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut frames_per_row = 8;
    if let Some(i) = args.iter().position(|a| a == "--frames") {
        frames_per_row = args.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or(8);
        args.drain(i..(i + 2).min(args.len()));
    }
    anyhow::ensure!(
        args.len() >= 2,
        "usage: render_sticks OUT.png FILE... [--frames N]"
    );
    let out = PathBuf::from(&args[0]);
    let files: Vec<PathBuf> = args[1..].iter().map(PathBuf::from).collect();
    let (cell, scale) = (150.0_f32, 70.0_f32);
    let width = cell * (2 * frames_per_row) as f32;
    let row_h = 190.0;
    let height = row_h * files.len() as f32;
    let mut mvg = String::new();
    writeln!(mvg, "viewbox 0 0 {width} {height}")?;
    writeln!(mvg, "fill white\nrectangle 0,0 {width},{height}")?;
    let font = glob_font();
    for (r, file) in files.iter().enumerate() {
        let motion = load_motion(file, &LoadOptions::default())?;
        let clip = motion.selected_clip(None)?.clip.resampled(30.0)?;
        let skeleton = &motion.skeleton;
        let anatomy = Anatomy::analyse(skeleton)?;
        let global = fk_clip(skeleton, &clip);
        let y0 = row_h * (r as f32 + 1.0) - 25.0;
        if let Some(f) = &font {
            writeln!(mvg, "font '{f}'")?;
        }
        writeln!(
            mvg,
            "stroke none\nfill black\nfont-size 12\ntext 6,{} '{} ({} frames at 30 fps; side view | front view)'",
            row_h * r as f32 + 14.0,
            file.display(),
            clip.frames()
        )?;
        writeln!(
            mvg,
            "stroke '#bbbbbb'\nstroke-width 1\nline 0,{y0} {width},{y0}"
        )?;
        for view in 0..2 {
            for i in 0..frames_per_row {
                let t = (i * (clip.frames() - 1)) / (frames_per_row - 1).max(1);
                let pos = global.frame_pos(t);
                let root = pos[0];
                let cx = cell * (view * frames_per_row + i) as f32 + cell / 2.0;
                let px = |p: glam::Vec3| {
                    let h = if view == 0 {
                        p.z - root.z
                    } else {
                        p.x - root.x
                    };
                    (cx + h * scale, y0 - p.y * scale)
                };
                for j in 1..skeleton.len() {
                    let (Some(m), true) = (
                        skeleton.parent(j),
                        anatomy.valid[j] || anatomy.valid[skeleton.parent(j).unwrap_or(0)],
                    ) else {
                        continue;
                    };
                    if anatomy.offsets[j].length() < 1e-6 && j != 0 {
                        continue;
                    }
                    let colour = match anatomy.group[j] {
                        Some(BodyGroup::LeftArm | BodyGroup::LeftLeg) => "#d62728",
                        Some(BodyGroup::RightArm | BodyGroup::RightLeg) => "#1f77b4",
                        _ => "#222222",
                    };
                    let (a, b) = (px(pos[m]), px(pos[j]));
                    writeln!(
                        mvg,
                        "stroke '{colour}'\nstroke-width 2\nline {:.1},{:.1} {:.1},{:.1}",
                        a.0, a.1, b.0, b.1
                    )?;
                }
            }
        }
    }
    let mvg_path = out.with_extension("mvg");
    std::fs::write(&mvg_path, mvg)?;
    let status = std::process::Command::new("convert")
        .arg(format!("mvg:{}", mvg_path.display()))
        .arg(&out)
        .status()?;
    std::fs::remove_file(&mvg_path)?;
    anyhow::ensure!(status.success(), "convert failed");
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// egui's Hack font from the cargo registry, if present (this machine has no system fonts).
fn glob_font() -> Option<String> {
    let home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")))?;
    let src = home.join("registry/src");
    for index in std::fs::read_dir(src).ok()?.flatten() {
        for krate in std::fs::read_dir(index.path()).ok()?.flatten() {
            let font = krate.path().join("fonts/Hack-Regular.ttf");
            if krate
                .file_name()
                .to_string_lossy()
                .starts_with("epaint_default_fonts")
                && font.exists()
            {
                return Some(font.display().to_string());
            }
        }
    }
    None
}
