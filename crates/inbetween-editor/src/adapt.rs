//! "Adapt to this character": trains both PC-MRL stages for the open skeleton in the background.
//!
//! The training runs as a child process (`inbetween train all`, the same code as the command
//! line) so that the editor stays responsive and a crash in training cannot take the document
//! with it. Its output goes to the user's model store under the skeleton's fingerprint, where
//! the editor finds it next time. Progress, the loss curve and the time left are read from the
//! runs' CSV logs; Cancel creates the run's stop file (the trainer saves a checkpoint and exits),
//! and Resume continues from that checkpoint.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use eframe::egui::{self, Color32, Stroke};
use thiserror::Error;

use super::backend::{Skeleton, model_store};
use inbetween_learn::checkpoint::read_log;
use inbetween_learn::recipe;

/// Seconds per step on the 2-core development machine, for the estimate shown before a run
/// starts: stage I as `train_bench` measured it on a quiet machine (docs/EXPERIMENTS.md,
/// "Training and inference on every core"); stage II the blend-base model with the encoder on
/// the key rows, 0.63 of the every-row step that was 0.8 s (`train_bench`, side by side,
/// 2026-12-24).
const SECS_PER_STEP: [f64; 2] = [0.55, 0.5];

/// One stage's progress, read from its CSV log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageProgress {
    pub step: usize,
    pub total: usize,
    /// (step, total loss) of every logged step.
    pub losses: Vec<(usize, f32)>,
    /// Training seconds so far (the log's last `secs`).
    pub secs: f64,
}

impl StageProgress {
    /// Reads the run's log in `dir` (its columns by name, through the trainer's [`read_log`]).
    #[must_use]
    pub fn read(dir: &Path, total: usize) -> Self {
        let rows = read_log(dir);
        Self {
            total,
            step: rows.last().map_or(0, |r| r.step),
            secs: rows.last().map_or(0.0, |r| r.secs),
            losses: rows.iter().map(|r| (r.step, r.total)).collect(),
        }
    }

    #[must_use]
    pub fn fraction(&self) -> f32 {
        let f = self.step as f32 / self.total.max(1) as f32;
        f.clamp(0.0, 1.0)
    }

    /// Seconds per step so far, if any step was logged.
    #[must_use]
    pub fn secs_per_step(&self) -> Option<f64> {
        (self.step > 0).then(|| self.secs / self.step as f64)
    }
}

/// A running (or finished) training child.
struct Job {
    child: Child,
    out: PathBuf,
    stop_file: PathBuf,
    steps: [usize; 2],
    last_read: Option<Instant>,
    progress: Vec<(&'static str, StageProgress)>,
}

impl Job {
    /// The runs whose logs show the progress: (label, folder, steps).
    fn runs(&self) -> Vec<(&'static str, PathBuf, usize)> {
        vec![
            ("Stage I: rebuild", self.out.join("stage1"), self.steps[0]),
            (
                "Stage II: in-betweens",
                self.out.join("stage2"),
                self.steps[1],
            ),
        ]
    }
}

/// What the panel did this frame that the app must act on.
#[derive(Debug, PartialEq, Eq)]
pub enum AdaptEvent {
    /// A run finished: look for the new model.
    Finished,
}

/// Why a training run could not be started (shown in the panel).
#[derive(Debug, Error)]
pub enum AdaptError {
    #[error("choose a folder of source clips first")]
    NoSource,
    #[error("cannot find the inbetween program")]
    NoProgram,
    #[error("no folder for models (set INBETWEEN_MODELS or HOME)")]
    NoModelFolder,
    #[error("{}: {source}", path.display())]
    Folder {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("could not start training: {0}")]
    Start(std::io::Error),
}

/// The panel and its training run.
pub struct AdaptPanel {
    pub open: bool,
    pub source: Option<PathBuf>,
    pub steps: [usize; 2],
    pub presets: [String; 2],
    /// The program to run (`inbetween`; tests point it at the built binary).
    pub exe: Option<PathBuf>,
    /// Where models go (the user's store; tests use a temporary one).
    pub store: Option<PathBuf>,
    job: Option<Job>,
    pub status: Option<String>,
    /// Choose folder… was clicked: the app asks for one (native or in-app dialog).
    pub folder_requested: bool,
}

impl Default for AdaptPanel {
    fn default() -> Self {
        Self {
            open: false,
            source: None,
            // The default recipe, as `train all` runs it with no options.
            steps: [recipe::STEPS1, recipe::STEPS2],
            presets: [recipe::PRESET1.into(), recipe::PRESET2.into()],
            exe: std::env::current_exe().ok(),
            store: model_store::user_store(),
            job: None,
            status: None,
            folder_requested: false,
        }
    }
}

impl AdaptPanel {
    /// Whether a training child is running.
    #[must_use]
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// The folder a run for `skeleton` writes to.
    #[must_use]
    pub fn out_dir(&self, skeleton: &Skeleton) -> Option<PathBuf> {
        self.store.as_ref().map(|s| model_store_dir(s, skeleton))
    }

    /// Starts (or resumes) training for `skeleton`, read from `target` (a file, or `default`).
    pub fn start(
        &mut self,
        skeleton: &Skeleton,
        target: &str,
        resume: bool,
    ) -> Result<(), AdaptError> {
        let source = self.source.clone().ok_or(AdaptError::NoSource)?;
        let exe = self.exe.clone().ok_or(AdaptError::NoProgram)?;
        let out = self.out_dir(skeleton).ok_or(AdaptError::NoModelFolder)?;
        std::fs::create_dir_all(&out).map_err(|source| AdaptError::Folder {
            path: out.clone(),
            source,
        })?;
        let stop_file = out.join("STOP");
        let _ = std::fs::remove_file(&stop_file);
        let log =
            std::fs::File::create(out.join("train.log")).map_err(|source| AdaptError::Folder {
                path: out.clone(),
                source,
            })?;
        let mut cmd = Command::new(exe);
        cmd.arg("train")
            .arg("all")
            .arg("--source")
            .arg(&source)
            .arg("--target")
            .arg(target)
            .arg("--out")
            .arg(&out)
            .args(["--preset1", &self.presets[0], "--preset2", &self.presets[1]])
            .args(["--steps1", &self.steps[0].to_string()])
            .args(["--steps2", &self.steps[1].to_string()])
            .arg("--stop-file")
            .arg(&stop_file)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(log);
        if resume {
            cmd.arg("--resume");
        }
        let child = cmd.spawn().map_err(AdaptError::Start)?;
        self.job = Some(Job {
            child,
            out,
            stop_file,
            steps: self.steps,
            last_read: None,
            progress: Vec::new(),
        });
        self.status = Some("training…".into());
        Ok(())
    }

    /// Asks the run to stop; it saves a checkpoint first.
    pub fn cancel(&mut self) {
        if let Some(job) = &self.job {
            let _ = std::fs::write(&job.stop_file, b"stop\n");
            self.status = Some("stopping: saving a checkpoint…".into());
        }
    }

    /// Progress of every run, labelled (re-read from the logs at most twice a second).
    pub fn progress(&mut self) -> Option<Vec<(&'static str, StageProgress)>> {
        let job = self.job.as_mut()?;
        if job
            .last_read
            .is_none_or(|t| t.elapsed() > Duration::from_millis(500))
        {
            job.last_read = Some(Instant::now());
            job.progress = job
                .runs()
                .into_iter()
                .map(|(label, dir, steps)| (label, StageProgress::read(&dir, steps)))
                .collect();
        }
        Some(job.progress.clone())
    }

    /// Checks whether the child ended; reports a finished run once.
    pub fn poll(&mut self) -> Option<AdaptEvent> {
        let job = self.job.as_mut()?;
        match job.child.try_wait() {
            Ok(None) => None,
            Ok(Some(status)) => {
                let stopped = job.stop_file.exists();
                let log = std::fs::read_to_string(job.out.join("train.log")).unwrap_or_default();
                let out = job.out.clone();
                self.job = None;
                if stopped {
                    self.status = Some("cancelled: Resume continues from the checkpoint".into());
                    None
                } else if status.success() {
                    self.status = Some(format!("done: the model is in {}", out.display()));
                    Some(AdaptEvent::Finished)
                } else {
                    let last = log
                        .lines()
                        .rev()
                        .find(|l| l.starts_with("Error") || l.contains("error"))
                        .or_else(|| log.lines().last())
                        .unwrap_or("no output");
                    self.status = Some(format!("training failed: {last}"));
                    None
                }
            }
            Err(e) => {
                self.status = Some(format!("lost the training process: {e}"));
                self.job = None;
                None
            }
        }
    }

    /// The panel's window. `target` is what `--target` gets for the open document.
    pub fn ui(&mut self, ctx: &egui::Context, skeleton: &Skeleton, target: &str) {
        let mut open = self.open;
        egui::Window::new("Adapt to this character")
            .open(&mut open)
            .default_width(420.0)
            .show(ctx, |ui| self.contents(ui, skeleton, target));
        self.open = open;
        if self.running() {
            ctx.request_repaint_after(Duration::from_millis(500));
        }
    }

    fn contents(&mut self, ui: &mut egui::Ui, skeleton: &Skeleton, target: &str) {
        ui.label(format!(
            "Trains PC-MRL for this skeleton ({} joints, fingerprint {}) from motion of any other \
             skeletons: stage I rebuilds it on this character from point clouds, stage II learns \
             the in-betweens.",
            skeleton.len(),
            skeleton.fingerprint()
        ));
        ui.add_space(6.0);
        let running = self.running();
        ui.add_enabled_ui(!running, |ui| {
            ui.horizontal(|ui| {
                ui.label("Source clips");
                // The folder's name; its whole path on hover.
                let (name, path) = self.source.as_ref().map_or_else(
                    || ("(none)".to_owned(), "no folder chosen yet".to_owned()),
                    |p| {
                        let name = p.file_name().map_or_else(
                            || p.display().to_string(),
                            |n| n.to_string_lossy().into_owned(),
                        );
                        (name, p.display().to_string())
                    },
                );
                ui.monospace(name).on_hover_text(path);
                if ui.button("Choose folder…").clicked() {
                    self.folder_requested = true;
                }
            });
            ui.horizontal(|ui| {
                let current = recipe::Budget::of_steps(self.steps);
                egui::ComboBox::from_label("Budget")
                    .selected_text(current.map_or("custom", budget_label))
                    .show_ui(ui, |ui| {
                        for budget in recipe::Budget::ALL {
                            if ui
                                .selectable_label(current == Some(budget), budget_label(budget))
                                .clicked()
                            {
                                self.steps = budget.steps();
                            }
                        }
                    });
            });
            ui.horizontal(|ui| {
                ui.label("Steps: stage I");
                ui.add(egui::DragValue::new(&mut self.steps[0]).range(1..=100_000));
                ui.label("stage II");
                ui.add(egui::DragValue::new(&mut self.steps[1]).range(1..=100_000));
            });
            let estimate = estimated_secs(self.steps);
            ui.label(
                egui::RichText::new(format!(
                    "about {} on a 2-core CPU, plus loading",
                    fmt_duration(estimate)
                ))
                .weak(),
            );
        });
        ui.horizontal(|ui| {
            if running {
                if ui.button("Cancel").clicked() {
                    self.cancel();
                }
            } else {
                let out = self.out_dir(skeleton);
                let can_resume = out
                    .as_ref()
                    .is_some_and(|o| o.join("stage1/model.json").exists());
                if ui.button("Start").clicked()
                    && let Err(e) = self.start(skeleton, target, false)
                {
                    self.status = Some(e.to_string());
                }
                if ui
                    .add_enabled(can_resume, egui::Button::new("Resume"))
                    .clicked()
                    && let Err(e) = self.start(skeleton, target, true)
                {
                    self.status = Some(e.to_string());
                }
            }
        });
        if let Some(status) = &self.status {
            ui.label(status.as_str());
        }
        if let Some(progress) = self.progress() {
            ui.separator();
            for (label, p) in &progress {
                let left = p
                    .secs_per_step()
                    .map(|s| {
                        let secs = s * p.total.saturating_sub(p.step) as f64;
                        format!(" · {} left", fmt_duration(secs))
                    })
                    .unwrap_or_default();
                ui.label(format!("{label}: step {}/{}{left}", p.step, p.total));
                ui.add(egui::ProgressBar::new(p.fraction()).desired_height(10.0));
            }
            // The loss of the run in progress: the last one that has logged a step.
            if let Some((_, current)) = progress.iter().rev().find(|(_, p)| p.step > 0) {
                loss_plot(ui, &current.losses);
            } else {
                loss_plot(ui, &[]);
            }
        }
    }
}

/// The training seconds of a run of `steps` (stage I, stage II) on the 2-core development
/// machine, loading left out.
#[must_use]
pub fn estimated_secs(steps: [usize; 2]) -> f64 {
    steps[0] as f64 * SECS_PER_STEP[0] + steps[1] as f64 * SECS_PER_STEP[1]
}

/// A budget's name in the panel.
fn budget_label(budget: recipe::Budget) -> &'static str {
    match budget {
        recipe::Budget::Quick => "Quick (to try a character)",
        recipe::Budget::Standard => "Standard (the default recipe)",
        recipe::Budget::Long => "Long (overnight, resumable)",
    }
}

/// `store/<fingerprint>`.
#[must_use]
pub fn model_store_dir(store: &Path, skeleton: &Skeleton) -> PathBuf {
    inbetween_learn::stage2::train::store_dir(store, skeleton)
}

/// "12 min", "1 h 05 min", "40 s".
#[must_use]
pub fn fmt_duration(secs: f64) -> String {
    let s = secs.max(0.0).round() as u64;
    if s < 60 {
        format!("{s} s")
    } else if s < 3600 {
        format!("{} min", s.div_ceil(60))
    } else {
        format!("{} h {:02} min", s / 3600, (s % 3600) / 60)
    }
}

/// The loss over steps, log scale.
fn loss_plot(ui: &mut egui::Ui, losses: &[(usize, f32)]) {
    let (rect, _) =
        ui.allocate_exact_size(egui::vec2(ui.available_width(), 90.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 3.0, ui.visuals().extreme_bg_color);
    let points: Vec<(f32, f32)> = losses
        .iter()
        .filter(|(_, l)| l.is_finite() && *l > 0.0)
        .map(|&(s, l)| (s as f32, l.log10()))
        .collect();
    if points.len() < 2 {
        painter.text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            "loss curve: waiting for steps",
            egui::FontId::proportional(12.0),
            ui.visuals().weak_text_color(),
        );
        return;
    }
    let (x0, x1) = (
        points[0].0,
        points[points.len() - 1].0.max(points[0].0 + 1.0),
    );
    let (lo, hi) = points.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
        (lo.min(p.1), hi.max(p.1))
    });
    let hi = hi.max(lo + 1e-3);
    let to_screen = |(x, y): (f32, f32)| {
        egui::pos2(
            rect.left() + 4.0 + (x - x0) / (x1 - x0) * (rect.width() - 8.0),
            rect.bottom() - 4.0 - (y - lo) / (hi - lo) * (rect.height() - 18.0),
        )
    };
    // At most ~400 segments on screen: every step faintly, and its moving average on top.
    let stride = (points.len() / 400).max(1);
    let raw: Vec<egui::Pos2> = points
        .iter()
        .step_by(stride)
        .map(|&p| to_screen(p))
        .collect();
    painter.add(egui::Shape::line(
        raw,
        Stroke::new(1.0, Color32::from_rgba_unmultiplied(120, 190, 255, 70)),
    ));
    let mut average = points[0].1;
    let smooth: Vec<egui::Pos2> = points
        .iter()
        .map(|&(x, y)| {
            average = 0.95 * average + 0.05 * y;
            (x, average)
        })
        .step_by(stride)
        .map(to_screen)
        .collect();
    painter.add(egui::Shape::line(
        smooth,
        Stroke::new(2.0, Color32::from_rgb(120, 190, 255)),
    ));
    painter.text(
        rect.left_top() + egui::vec2(6.0, 3.0),
        egui::Align2::LEFT_TOP,
        format!(
            "loss {:.4} (moving average; log scale, {:.4} to {:.4})",
            10f32.powf(average),
            10f32.powf(lo),
            10f32.powf(hi)
        ),
        egui::FontId::proportional(11.0),
        ui.visuals().text_color(),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_comes_from_the_log() {
        let dir = std::env::temp_dir().join(format!("inbetween-adapt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        std::fs::write(
            dir.join("log.csv"),
            "step,lr,total,main,fk_pos,fk_rot,secs\n1,1e-4,0.5,0.4,0.1,0.1,0.5\n2,2e-4,0.25,0.2,0.1,0.1,1.0\nbroken\n",
        )
        .expect("log");
        let p = StageProgress::read(&dir, 10);
        assert_eq!(p.step, 2);
        assert_eq!(p.losses, vec![(1, 0.5), (2, 0.25)]);
        assert!((p.fraction() - 0.2).abs() < 1e-6);
        assert!((p.secs_per_step().expect("steps") - 0.5).abs() < 1e-9);
        assert_eq!(StageProgress::read(&dir.join("missing"), 5).step, 0);
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(fmt_duration(40.0), "40 s");
        assert_eq!(fmt_duration(61.0), "2 min");
        assert_eq!(fmt_duration(3900.0), "1 h 05 min");
    }
}
