//! The autosave: a recovery file written while the document has unsaved changes, offered back
//! after a crash and removed on a normal exit.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use eframe::egui;

use crate::document::Document;
use crate::project::{PROJECT_EXTENSION, save_project};

/// Seconds between autosaves of a changed document.
const AUTOSAVE_EVERY: Duration = Duration::from_secs(20);

/// Where the autosave goes: `$INBETWEEN_RECOVERY`, else the user's data folder.
#[must_use]
pub fn recovery_path() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("INBETWEEN_RECOVERY") {
        return Some(PathBuf::from(p));
    }
    let data = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))?;
    Some(
        data.join("inbetween")
            .join(format!("recovery.{PROJECT_EXTENSION}")),
    )
}

/// The autosave's state: the revision it last saved, and when.
#[derive(Clone, Debug)]
pub struct Autosave {
    saved: (u64, Instant),
}

impl Default for Autosave {
    fn default() -> Self {
        Self {
            saved: (0, Instant::now()),
        }
    }
}

impl Autosave {
    /// Writes `doc` to `path` when it changed and [`AUTOSAVE_EVERY`] has passed since the last
    /// save. A failed autosave must not disturb the user's work: the next change retries.
    pub fn tick(&mut self, path: &Path, doc: &Document) {
        let revision = doc.revision();
        if revision == self.saved.0 || self.saved.1.elapsed() < AUTOSAVE_EVERY {
            return;
        }
        if let Some(dir) = path.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        if save_project(doc, path).is_ok() {
            self.saved = (revision, Instant::now());
        }
    }
}

/// What the user chose in the recovery window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecoveryChoice {
    Recover,
    Discard,
}

/// The window that offers the recovery file at `path` back; `None` until the user chooses.
pub fn recovery_window(ctx: &egui::Context, path: &Path) -> Option<RecoveryChoice> {
    let mut choice = None;
    egui::Window::new("Recover unsaved work?")
        .collapsible(false)
        .anchor(egui::Align2::CENTER_TOP, egui::vec2(0.0, 60.0))
        .show(ctx, |ui| {
            ui.label("The editor did not close normally last time. Its autosave is here:");
            ui.monospace(path.display().to_string());
            ui.horizontal(|ui| {
                if ui.button("Recover").clicked() {
                    choice = Some(RecoveryChoice::Recover);
                }
                if ui.button("Discard").clicked() {
                    choice = Some(RecoveryChoice::Discard);
                }
            });
        });
    choice
}
