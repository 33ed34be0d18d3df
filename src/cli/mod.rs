//! The batch interface: one module per subcommand of the `inbetween` binary. Each parses its
//! arguments with clap, calls the core and `io`, and reports with context (`anyhow`).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

mod bench;
mod convert;
mod eval;
mod inspect;
mod interpolate;
mod retarget;
mod train;

/// Keyframe in-betweening for any human skeleton (PC-MRL).
#[derive(Debug, Parser)]
#[command(name = "inbetween", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Summarise a BVH or glTF file: joints, hierarchy, body groups, pairs, frames, units.
    Inspect(inspect::InspectArgs),
    /// Convert between BVH and GLB (`.bvh`, `.glb`, `.gltf`).
    Convert(convert::ConvertArgs),
    /// Fill the frames between keyframes with LERP, cubic or a trained PC-MRL model.
    Interpolate(interpolate::InterpolateArgs),
    /// Run the evaluation protocol (METHOD §6) on clips and print L2P, L2Q and NPSS.
    Eval(eval::EvalArgs),
    /// Measure the speed targets: import + FK of a data folder, FK, sampling, evaluation.
    Bench(bench::BenchArgs),
    /// Train PC-MRL for one target skeleton (`stage1`, `stage2`, or `all`).
    Train(train::TrainArgs),
    /// Move a clip of any skeleton onto a trained model's target skeleton.
    Retarget(retarget::RetargetArgs),
    /// Open the editor on a file (BVH, GLB, glTF), as File ▸ Open would.
    Edit {
        /// The file to open.
        file: PathBuf,
    },
}

/// How to read a motion file (shared by the subcommands that load one).
#[derive(Debug, Args, Clone, Default)]
pub struct LoadArgs {
    /// Metres per file unit (`m`, `cm`, `mm`, `in`, `cmu` or a number); guessed from the
    /// standing height when absent.
    #[arg(long)]
    pub units: Option<String>,
    /// Frame rate to sample glTF animations at, or to assume for BVH instead of its header.
    #[arg(long)]
    pub fps: Option<f32>,
    /// Which glTF animation to use (name or index); the first when absent.
    #[arg(long)]
    pub animation: Option<String>,
}

/// Runs one command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => crate::editor::run(None),
        Some(Command::Edit { file }) => crate::editor::run(Some(file)),
        Some(Command::Inspect(args)) => inspect::run(&args),
        Some(Command::Convert(args)) => convert::run(&args),
        Some(Command::Interpolate(args)) => interpolate::run(&args),
        Some(Command::Eval(args)) => eval::run(&args),
        Some(Command::Bench(args)) => bench::run(&args),
        Some(Command::Train(args)) => train::run(&args),
        Some(Command::Retarget(args)) => retarget::run(&args),
    }
}

/// The data folder of the shared motion capture: `INBETWEEN_DATA`, else `../shared/data`
/// (relative to the working directory: the project root for `cargo run` and `cargo test`).
#[must_use]
pub fn data_dir() -> PathBuf {
    std::env::var_os("INBETWEEN_DATA")
        .map_or_else(|| PathBuf::from("../shared/data"), PathBuf::from)
}

/// [`data_dir`] if it exists, else why not (tests print it and skip).
pub fn existing_data_dir() -> Result<PathBuf, String> {
    let dir = data_dir();
    if dir.is_dir() {
        Ok(dir)
    } else {
        Err(format!(
            "skipping: no shared data at {} (set INBETWEEN_DATA to the data folder)",
            dir.display()
        ))
    }
}

impl LoadArgs {
    /// The options for `io::load_motion`.
    pub fn to_options(&self) -> anyhow::Result<crate::io::LoadOptions> {
        let metres_per_unit = match &self.units {
            None => None,
            Some(u) => Some(crate::core::skeleton::parse_units(u).ok_or_else(|| {
                anyhow::anyhow!("--units {u}: expected m, cm, mm, in, cmu or metres per unit")
            })?),
        };
        if let Some(fps) = self.fps
            && !(fps.is_finite() && fps > 0.0)
        {
            anyhow::bail!("--fps {fps}: expected a positive frame rate");
        }
        Ok(crate::io::LoadOptions {
            metres_per_unit,
            fps: self.fps,
        })
    }
}

/// Every `.bvh`, `.glb` and `.gltf` file in the given files and folders (recursively), sorted.
pub fn motion_files(inputs: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    fn walk(dir: &std::path::Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
        for entry in std::fs::read_dir(dir)? {
            let path = entry?.path();
            if path.is_dir() {
                walk(&path, out)?;
            } else if crate::io::Format::of(&path).is_some() {
                out.push(path);
            }
        }
        Ok(())
    }
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            walk(input, &mut files).map_err(|e| anyhow::anyhow!("{}: {e}", input.display()))?;
        } else if input.is_file() {
            files.push(input.clone());
        } else {
            anyhow::bail!("{}: no such file or folder", input.display());
        }
    }
    files.sort();
    files.dedup();
    if files.is_empty() {
        anyhow::bail!("no .bvh, .glb or .gltf files in {inputs:?}");
    }
    Ok(files)
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
#[must_use]
pub fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:>8} [{bar:30}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// A frame rate for people: `120` rather than `120.000046`, `29.97` kept.
#[must_use]
pub fn fmt_fps(fps: f32) -> String {
    let text = format!("{fps:.3}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}
