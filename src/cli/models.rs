//! `inbetween models`: the in-betweeners this program can use, from the user's store and the
//! bundled set, in the order the editor and `interpolate --method pcmrl` search them.

use std::path::Path;

use clap::Args;
use inbetween_learn::stage2::store::{Listed, bundled_store, list_models, stores, user_store};

#[derive(Debug, Args)]
pub struct ModelsArgs {}

/// The last folder name of each training source, joined (`cmu_mb, cmu_daz`): where the data
/// came from without the paths of the machine it was trained on.
fn data_names(sources: &[String]) -> String {
    let names: Vec<String> = sources
        .iter()
        .map(|s| {
            Path::new(s)
                .file_name()
                .map_or_else(|| s.clone(), |n| n.to_string_lossy().into_owned())
        })
        .collect();
    if names.is_empty() {
        "-".into()
    } else {
        names.join(", ")
    }
}

fn row(m: &Listed) -> [String; 6] {
    let skeleton = &m.meta.run.target_skeleton;
    let root = skeleton.joints.first().map_or("?", |j| j.0.as_str());
    let presets: Vec<&str> = std::iter::once(m.meta.config.preset.as_str())
        .chain(m.members.iter().map(|x| x.config.preset.as_str()))
        .collect();
    let steps: Vec<String> = std::iter::once(&m.meta)
        .chain(&m.members)
        .map(|x| {
            if x.run.step < x.run.total_steps {
                format!("{}/{}", x.run.step, x.run.total_steps)
            } else {
                x.run.step.to_string()
            }
        })
        .collect();
    [
        m.meta.run.target_fingerprint.clone(),
        format!("{} joints, root {root}", skeleton.joints.len()),
        presets.join(" + "),
        steps.join(" + "),
        format!(
            "{} ({} clips)",
            data_names(&m.meta.run.sources),
            m.meta.run.source_clips
        ),
        if m.bundled {
            "bundled".into()
        } else {
            m.dir.display().to_string()
        },
    ]
}

pub fn run(_: &ModelsArgs) -> anyhow::Result<()> {
    match user_store() {
        Some(dir) => println!(
            "user store: {}{}",
            dir.display(),
            if dir.is_dir() { "" } else { " (empty)" }
        ),
        None => println!("user store: none (set INBETWEEN_MODELS or HOME)"),
    }
    println!(
        "bundled:    {}",
        if bundled_store().is_some() {
            "embedded in the program"
        } else {
            "none"
        }
    );
    let models = list_models(&stores());
    if models.is_empty() {
        println!("no models: train one with `inbetween train all --target FILE`");
        return Ok(());
    }
    let header = ["TARGET", "SKELETON", "PRESET", "STEPS", "DATA", "WHERE"].map(String::from);
    let rows: Vec<[String; 6]> = std::iter::once(header)
        .chain(models.iter().map(row))
        .collect();
    let widths: Vec<usize> = (0..6)
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    for r in &rows {
        let cells: Vec<String> = r
            .iter()
            .zip(&widths)
            .map(|(cell, w)| format!("{cell:<w$}"))
            .collect();
        println!("{}", cells.join("  ").trim_end());
    }
    Ok(())
}
