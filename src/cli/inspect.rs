//! `inbetween inspect FILE`: what a user needs to know about a file before using it.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;

use super::LoadArgs;
use inbetween_core::anatomy::{Anatomy, BodyGroup};
use inbetween_core::{Skeleton, kinematics};
use inbetween_io::Motion;

#[derive(Debug, Args)]
pub struct InspectArgs {
    /// A `.bvh`, `.glb`, `.gltf` or `.amc` file (an `.amc` with its `.asf`: see `--asf`).
    pub file: PathBuf,
    #[command(flatten)]
    pub load: LoadArgs,
    #[command(flatten)]
    pub body_map: super::body_map::BodyMapArgs,
    /// Write the body's roles (the guess, or those of `--body-map`) as a body map to edit
    /// and pass back with `--body-map`; an empty map with the skeleton's fingerprint when the
    /// skeleton could not be read.
    #[arg(long, value_name = "MAP.json")]
    pub body_map_out: Option<PathBuf>,
}

pub fn run(args: &InspectArgs) -> anyhow::Result<()> {
    let motion = super::input::load_any(&args.file, &args.load.to_options()?)?;
    let map = args.body_map.read()?;
    let clip = motion.clips.first().map(|c| &c.clip);
    let anatomy = super::body_map::anatomy(&motion.skeleton, clip, map.as_ref(), &args.file);
    if map.is_some() {
        // A map that does not fit is an error, not a description.
        anatomy.as_ref().map_err(|e| anyhow::anyhow!("{e:#}"))?;
    }
    print!(
        "{}",
        report_with(&motion, &anatomy).context("could not describe the skeleton")?
    );
    if let Some(out) = &args.body_map_out {
        let written = super::body_map::map_for(&motion.skeleton, anatomy.as_ref().ok());
        super::body_map::write_map(out, &written)?;
        let missing = written.missing_roles();
        if missing.is_empty() {
            println!(
                "body map:    {} (edit it and pass it back with --body-map)",
                out.display()
            );
        } else {
            println!(
                "body map:    {} with empty roles to fill in: {}",
                out.display(),
                missing.join(", ")
            );
        }
    }
    Ok(())
}

/// Human-readable name of a group.
#[must_use]
pub fn group_label(group: Option<BodyGroup>) -> &'static str {
    match group {
        Some(BodyGroup::SpineHead) => "spine+head",
        Some(BodyGroup::LeftArm) => "left arm",
        Some(BodyGroup::RightArm) => "right arm",
        Some(BodyGroup::LeftLeg) => "left leg",
        Some(BodyGroup::RightLeg) => "right leg",
        None => "outside body",
    }
}

/// The full report with a given anatomy (or why there is none).
pub fn report_with(motion: &Motion, anatomy: &anyhow::Result<Anatomy>) -> anyhow::Result<String> {
    let mut out = String::new();
    let info = &motion.info;
    let s = &motion.skeleton;
    writeln!(
        out,
        "file:        {} ({})",
        motion.source.display(),
        info.format
    )?;
    writeln!(
        out,
        "units:       {} = {} m per file unit ({}); standing height {:.2} m",
        info.units,
        info.metres_per_unit,
        if info.units_guessed {
            "guessed from the standing height"
        } else {
            "given"
        },
        info.standing_height_m
    )?;
    writeln!(out, "axes:        {}", info.axes)?;
    if motion.clips.is_empty() {
        writeln!(out, "motion:      none (skeleton only)")?;
    }
    for c in &motion.clips {
        let secs = c.clip.frames() as f32 / c.clip.fps();
        writeln!(
            out,
            "motion:      `{}`: {} frames at {} fps ({secs:.2} s)",
            c.name,
            c.clip.frames(),
            inbetween_core::clip::fmt_fps(c.clip.fps())
        )?;
    }
    writeln!(out, "fingerprint: {}", s.fingerprint())?;
    match anatomy {
        Ok(a) => write_anatomy(&mut out, s, a)?,
        Err(e) => {
            writeln!(out, "joints:      {}", s.len())?;
            writeln!(
                out,
                "anatomy:     not a human body as far as this tool can tell: {e:#}"
            )?;
            write_hierarchy(&mut out, s, None)?;
        }
    }
    if !info.warnings.is_empty() {
        writeln!(out, "warnings:")?;
        for w in &info.warnings {
            writeln!(out, "  - {w}")?;
        }
    }
    Ok(out)
}

fn write_anatomy(out: &mut String, s: &Skeleton, a: &Anatomy) -> anyhow::Result<()> {
    let name = |j: usize| s.joint(j).name.as_str();
    let counts = a.group_counts();
    writeln!(
        out,
        "joints:      {} ({} valid)",
        s.len(),
        a.valid_joints().len()
    )?;
    writeln!(
        out,
        "groups:      {}",
        BodyGroup::ALL
            .iter()
            .map(|&g| format!("{} {}", group_label(Some(g)), counts[g.index()]))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    let e = a.end_effectors;
    writeln!(
        out,
        "effectors:   hands {} / {}, feet {} / {}",
        name(e.left_hand),
        name(e.right_hand),
        name(e.left_foot),
        name(e.right_foot)
    )?;
    writeln!(
        out,
        "spine:       {}",
        a.spine_chain
            .iter()
            .map(|&j| name(j))
            .collect::<Vec<_>>()
            .join(" → ")
    )?;
    writeln!(
        out,
        "pairs ({}):   {}",
        a.pairs.len(),
        a.pairs
            .iter()
            .map(|&(l, r)| format!("{}/{}", name(l), name(r)))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    let or_dash = |j: Option<usize>| j.map_or("-", name);
    for (label, l) in [
        ("left arm", a.limbs.left_arm),
        ("right arm", a.limbs.right_arm),
        ("left leg", a.limbs.left_leg),
        ("right leg", a.limbs.right_leg),
    ] {
        writeln!(
            out,
            "{label:<9}    {} | {} → {} → {} | {}",
            or_dash(l.root),
            name(l.upper),
            name(l.lower),
            name(l.end),
            or_dash(l.tip)
        )?;
    }
    writeln!(
        out,
        "neck:        {}; left out: {} joint(s)",
        or_dash(a.neck),
        a.outside.len()
    )?;
    write_hierarchy(out, s, Some(a))?;
    for w in &a.warnings {
        writeln!(out, "note:        {w}")?;
    }
    Ok(())
}

fn write_hierarchy(out: &mut String, s: &Skeleton, a: Option<&Anatomy>) -> anyhow::Result<()> {
    writeln!(
        out,
        "hierarchy:   (bone length in m, group; `-` = not sampled)"
    )?;
    let depth = s.depths();
    let rest = kinematics::rest_positions(s);
    for j in 0..s.len() {
        let indent = "  ".repeat(depth[j] + 1);
        let p = rest[j];
        match a {
            Some(a) => {
                let mark = if a.valid[j] {
                    format!("{:.3}", a.bone_length(j))
                } else {
                    "-".into()
                };
                writeln!(
                    out,
                    "{indent}{} [{mark}, {}]",
                    s.joint(j).name,
                    group_label(a.group[j])
                )?;
            }
            None => writeln!(
                out,
                "{indent}{} at ({:.2}, {:.2}, {:.2})",
                s.joint(j).name,
                p.x,
                p.y,
                p.z
            )?,
        }
    }
    Ok(())
}
