//! The training loop both stages run, for the CLI and (through it) the editor's Adapt: steps
//! with a progress callback, one typed [`LogRow`] per step in `OUT/log.csv`, a checkpoint every
//! few minutes, on a stop request (Ctrl-C, a stop file) and at the end, and `--resume`.

use std::io::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use thiserror::Error;

use crate::checkpoint::{LOG_FILE, LogRow, META_FILE, log_header};

/// What every training run takes: length, output, resume, seed, checkpoints.
#[derive(Clone, Debug)]
pub struct RunSettings {
    /// Total optimisation steps (the learning rate decays to zero at the last).
    pub steps: usize,
    /// Output folder for weights, metadata and the log.
    pub out: PathBuf,
    /// Continue from the checkpoint in `out`.
    pub resume: bool,
    pub seed: u64,
    /// Minutes between checkpoints.
    pub checkpoint_minutes: f64,
    /// Stop after this many steps of this run (for benchmarks), still saving a checkpoint.
    pub max_run_steps: Option<usize>,
    /// Stop (saving a checkpoint) as soon as this file exists: how the editor cancels a run.
    pub stop_file: Option<PathBuf>,
}

/// Why a run could not go on.
#[derive(Debug, Error)]
pub enum RunError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{} already holds a model: pass --resume, or another --out", out.display())]
    Exists { out: PathBuf },
    #[error("the loss became {loss} at step {step}")]
    NotFinite { loss: f32, step: usize },
    #[error(transparent)]
    Step(Box<dyn std::error::Error + Send + Sync>),
}

/// What one step reports: the logged values and a line for people.
#[derive(Clone, Debug)]
pub struct StepReport {
    pub lr: f64,
    pub total: f32,
    /// The stage's loss terms, in the order of the loop's `terms`.
    pub terms: Vec<f32>,
    pub message: String,
}

/// Where a run shows its progress (a progress bar in the CLI).
pub trait Progress {
    /// The position after `step` steps of `total`, and a message.
    fn update(&mut self, step: usize, total: usize, message: &str);
    /// The run is over.
    fn finish(&mut self) {}
}

/// No progress shown (tests).
impl Progress for () {
    fn update(&mut self, _: usize, _: usize, _: &str) {}
}

/// How a run ended.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Steps done (of the whole model, earlier runs included).
    pub step: usize,
    pub stopped: bool,
    /// Seconds of this run, and per step.
    pub secs: f64,
    pub secs_per_step: f64,
    pub last_loss: Option<f32>,
}

/// One training run's loop.
pub struct RunLoop<'a> {
    settings: &'a RunSettings,
    stop: &'a AtomicBool,
    log: std::fs::File,
    /// Seconds trained before this run (from the checkpoint).
    earlier_secs: f64,
}

impl<'a> RunLoop<'a> {
    /// Opens the run's folder and log (the header names `terms`); a folder that holds a model
    /// already is refused unless resuming.
    pub fn open(
        settings: &'a RunSettings,
        terms: &[&str],
        stop: &'a AtomicBool,
        earlier_secs: f64,
    ) -> Result<Self, RunError> {
        let out = &settings.out;
        if !settings.resume && out.join(META_FILE).exists() {
            return Err(RunError::Exists { out: out.clone() });
        }
        let io = |path: &PathBuf| {
            let path = path.clone();
            move |source| RunError::Io { path, source }
        };
        std::fs::create_dir_all(out).map_err(io(out))?;
        let log_path = out.join(LOG_FILE);
        let new_log = !log_path.exists() || !settings.resume;
        let mut log = std::fs::OpenOptions::new()
            .create(true)
            .append(settings.resume)
            .write(true)
            .truncate(!settings.resume)
            .open(&log_path)
            .map_err(io(&log_path))?;
        if new_log {
            writeln!(log, "{}", log_header(terms)).map_err(io(&log_path))?;
        }
        Ok(Self {
            settings,
            stop,
            log,
            earlier_secs,
        })
    }

    /// Steps from `start` to the settings' `steps`. `step(step)` trains once; `save(step, secs,
    /// last_loss)` writes a checkpoint.
    pub fn run<E>(
        mut self,
        start: usize,
        progress: &mut dyn Progress,
        mut step: impl FnMut(usize) -> Result<StepReport, E>,
        mut save: impl FnMut(usize, f64, Option<f32>) -> Result<(), E>,
    ) -> Result<RunSummary, RunError>
    where
        E: Into<Box<dyn std::error::Error + Send + Sync>>,
    {
        let total = self.settings.steps;
        let log_path = self.settings.out.join(LOG_FILE);
        let io = |source| RunError::Io {
            path: log_path.clone(),
            source,
        };
        let failed = |e: E| RunError::Step(e.into());
        progress.update(start, total, "");
        let started = Instant::now();
        let mut last_checkpoint = Instant::now();
        let (mut last, mut run_steps, mut rate, mut current) = (None, 0, 0.0_f64, start);
        let stop_file = self.settings.stop_file.clone();
        let stopped =
            || self.stop.load(Ordering::SeqCst) || stop_file.as_ref().is_some_and(|f| f.exists());
        while current < total && !stopped() {
            if self.settings.max_run_steps.is_some_and(|m| run_steps >= m) {
                break;
            }
            let t0 = Instant::now();
            let report = step(current).map_err(failed)?;
            let dt = t0.elapsed().as_secs_f64();
            rate = if run_steps == 0 {
                1.0 / dt
            } else {
                0.9 * rate + 0.1 / dt
            };
            run_steps += 1;
            current += 1;
            last = Some(report.total);
            let secs = self.earlier_secs + started.elapsed().as_secs_f64();
            let row = LogRow {
                step: current,
                lr: report.lr,
                total: report.total,
                terms: report.terms,
                secs,
            };
            writeln!(self.log, "{}", row.csv()).map_err(io)?;
            progress.update(
                current,
                total,
                &format!("{} {rate:.2} steps/s", report.message),
            );
            if !report.total.is_finite() {
                return Err(RunError::NotFinite {
                    loss: report.total,
                    step: current,
                });
            }
            if last_checkpoint.elapsed()
                > Duration::from_secs_f64(self.settings.checkpoint_minutes * 60.0)
            {
                self.log.flush().map_err(io)?;
                save(current, secs, last).map_err(failed)?;
                last_checkpoint = Instant::now();
            }
        }
        progress.finish();
        self.log.flush().map_err(io)?;
        let secs = self.earlier_secs + started.elapsed().as_secs_f64();
        save(current, secs, last).map_err(failed)?;
        let secs_per_step = started.elapsed().as_secs_f64() / run_steps.max(1) as f64;
        Ok(RunSummary {
            step: current,
            stopped: stopped(),
            secs: started.elapsed().as_secs_f64(),
            secs_per_step,
            last_loss: last,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::checkpoint::read_log;

    #[test]
    fn a_run_logs_every_step_saves_and_refuses_to_overwrite() {
        let out = std::env::temp_dir().join(format!("inbetween-run-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let settings = RunSettings {
            steps: 5,
            out: out.clone(),
            resume: false,
            seed: 0,
            checkpoint_minutes: 60.0,
            max_run_steps: Some(3),
            stop_file: None,
        };
        let stop = AtomicBool::new(false);
        let mut saves = Vec::new();
        let run = RunLoop::open(&settings, &["a"], &stop, 0.0).expect("opens");
        let summary = run
            .run(
                0,
                &mut (),
                |step| {
                    Ok::<_, std::io::Error>(StepReport {
                        lr: 1e-3,
                        total: 1.0 / (step + 1) as f32,
                        terms: vec![0.5],
                        message: String::new(),
                    })
                },
                |step, _, last| {
                    saves.push((step, last));
                    std::fs::write(out.join(META_FILE), "{}")
                },
            )
            .expect("runs");
        assert_eq!(summary.step, 3, "max_run_steps ends the run");
        assert_eq!(saves, vec![(3, Some(1.0 / 3.0))]);
        let rows = read_log(&out);
        assert_eq!(
            rows.iter().map(|r| r.step).collect::<Vec<_>>(),
            vec![1, 2, 3]
        );
        assert!((rows[2].total - 1.0 / 3.0).abs() < 1e-6 && rows[0].terms == vec![0.5]);
        assert!(matches!(
            RunLoop::open(&settings, &["a"], &stop, 0.0),
            Err(RunError::Exists { .. })
        ));
        let _ = std::fs::remove_dir_all(&out);
    }
}
