//! The batch interface: one module per subcommand of the `inbetween` binary. Each parses its
//! arguments with clap, calls the core and `io`, and reports with context (`anyhow`).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

mod bench;
mod body_map;
mod convert;
mod eval;
mod input;
mod inspect;
mod interpolate;
mod models;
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
    /// Convert between BVH and GLB (`.bvh`, `.glb`, `.gltf`; `.amc` with its `.asf` in).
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
    /// List the in-betweeners this program can use (user store, then bundled), with their
    /// target skeleton, preset, steps and training data.
    Models(models::ModelsArgs),
    /// Open the editor on a file (BVH, GLB, glTF, AMC), as File ▸ Open would.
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
    /// Frame rate to sample glTF animations at, to assume for BVH instead of its header, or of
    /// an AMC (which stores none: 120, CMU's rate, when absent).
    #[arg(long)]
    pub fps: Option<f32>,
    /// Which glTF animation to use (name or index); the first when absent.
    #[arg(long)]
    pub animation: Option<String>,
    /// The ASF skeleton of an `.amc` file (default: `NN.asf` beside `NN_MM.amc`).
    #[arg(long, value_name = "FILE")]
    pub asf: Option<PathBuf>,
    /// Where the ground goes: `feet` finds it from the feet (their lowest point over the clip)
    /// and, when it is more than 10 cm from y = 0, moves the motion to put it there; `file`
    /// keeps the file's heights.
    #[arg(long, value_name = "feet|file", default_value = "feet")]
    pub floor: inbetween_io::FloorPlacement,
    /// With `--floor feet`: put the feet's lowest point this high above y = 0 (metres), whatever
    /// the file's floor.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub floor_offset: f32,
}

/// Where the networks run (shared by the subcommands that run one).
#[derive(Debug, Args, Clone, Default)]
pub struct DeviceArgs {
    /// Where the networks run: `cpu` (every core) or `wgpu` (a GPU through Vulkan, Metal,
    /// DirectX 12 or GL; needs a build with the `wgpu` feature). Default: `INBETWEEN_DEVICE`,
    /// else `cpu`.
    #[arg(long, value_name = "cpu|wgpu")]
    pub device: Option<inbetween_learn::Compute>,
}

impl DeviceArgs {
    /// `--device`, else `INBETWEEN_DEVICE`, else the CPU.
    pub fn compute(&self) -> anyhow::Result<inbetween_learn::Compute> {
        Ok(match self.device {
            Some(c) => c,
            None => inbetween_learn::Compute::from_env()
                .map_err(|e| anyhow::anyhow!("{}: {e}", inbetween_learn::device::DEVICE_ENV))?,
        })
    }

    /// The burn device of [`Self::compute`]; an error (no GPU backend built, no adapter) says
    /// why.
    pub fn device(&self) -> anyhow::Result<burn::tensor::Device> {
        Ok(self.compute()?.device()?)
    }
}

/// Runs one command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => inbetween_editor::run(None),
        Some(Command::Edit { file }) => inbetween_editor::run(Some(file)),
        Some(Command::Inspect(args)) => inspect::run(&args),
        Some(Command::Convert(args)) => convert::run(&args),
        Some(Command::Interpolate(args)) => interpolate::run(&args),
        Some(Command::Eval(args)) => eval::run(&args),
        Some(Command::Bench(args)) => bench::run(&args),
        Some(Command::Train(args)) => train::run(&args),
        Some(Command::Retarget(args)) => retarget::run(&args),
        Some(Command::Models(args)) => models::run(&args),
    }
}

/// The data folder of the shared motion capture: `INBETWEEN_DATA`, else `../shared/data`
/// (relative to the working directory: the project root for `cargo run` and `cargo test`).
#[must_use]
pub fn data_dir() -> PathBuf {
    std::env::var_os("INBETWEEN_DATA")
        .map_or_else(|| PathBuf::from("../shared/data"), PathBuf::from)
}

impl LoadArgs {
    /// The options for `io::load_motion`.
    pub fn to_options(&self) -> anyhow::Result<inbetween_io::LoadOptions> {
        let metres_per_unit = match &self.units {
            None => None,
            Some(u) => Some(inbetween_core::skeleton::parse_units(u).ok_or_else(|| {
                anyhow::anyhow!("--units {u}: expected m, cm, mm, in, cmu or metres per unit")
            })?),
        };
        if let Some(fps) = self.fps
            && !(fps.is_finite() && fps > 0.0)
        {
            anyhow::bail!("--fps {fps}: expected a positive frame rate");
        }
        if !self.floor_offset.is_finite() {
            anyhow::bail!(
                "--floor-offset {}: expected a height in metres",
                self.floor_offset
            );
        }
        Ok(inbetween_io::LoadOptions {
            metres_per_unit,
            fps: self.fps,
            asf: self.asf.clone(),
            floor: self.floor,
            floor_offset_m: self.floor_offset,
        })
    }
}

pub use inbetween_io::motion_files;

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
