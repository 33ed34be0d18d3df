//! File dialogs: the native one where it answers (rfd, through the XDG desktop portal on Linux),
//! else the in-app dialog ([`InAppDialog`], the `egui_file` crate), so that Open, Save and Export
//! work on every desktop. Behind a trait, so that tests never open a native one.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use eframe::egui;
use inbetween_io::Format;
use inbetween_io::project::PROJECT_EXTENSION;

/// What a dialog is for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DialogKind {
    /// A motion file or a project to open.
    OpenMotion,
    /// Where to save a file with this extension (without the dot), suggesting this name,
    /// starting in this folder.
    Save {
        extension: String,
        suggested: String,
        folder: PathBuf,
    },
    /// A folder of source clips.
    Folder,
}

/// A dialog's answer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Answer {
    Chosen(PathBuf),
    Cancelled,
    /// No native dialog answered: ask with the in-app one.
    Unavailable,
}

/// Asks the user for files.
pub trait FileDialogs {
    /// Shows the native dialog for `kind` and waits for it.
    fn ask(&mut self, kind: &DialogKind) -> Answer;
}

/// The names of the formats read (`BVH`, `GLB`, …).
fn read_names() -> Vec<&'static str> {
    Format::readable().map(Format::name).collect()
}

/// The extensions Open offers: every format read, and projects (`*.inbetween.json`, offered by
/// the last extension: dialogs filter by that alone).
fn opened_extensions() -> Vec<&'static str> {
    let project = PROJECT_EXTENSION
        .rsplit('.')
        .next()
        .unwrap_or(PROJECT_EXTENSION);
    Format::readable()
        .flat_map(|f| f.extensions().iter().copied())
        .chain([project])
        .collect()
}

/// A native dialog that comes back empty sooner than this did not open: nobody cancels that fast.
const NOT_A_PERSON: Duration = Duration::from_millis(400);

/// The native dialogs (rfd: the XDG desktop portal on Linux, the system's own elsewhere).
///
/// `INBETWEEN_FILE_DIALOG=builtin` always uses the in-app dialog, `native` never does. Otherwise
/// the in-app one is used from the first time the native one is missing: no session bus on Linux,
/// or an empty answer faster than a person could give one (rfd says nothing else when no portal
/// answers).
#[derive(Debug, Default)]
pub struct RfdDialogs {
    unavailable: bool,
}

impl RfdDialogs {
    #[must_use]
    pub fn new() -> Self {
        let forced = std::env::var("INBETWEEN_FILE_DIALOG").ok();
        let unavailable = match forced.as_deref() {
            Some("builtin") => true,
            Some("native") => false,
            _ => cfg!(target_os = "linux") && !session_bus(),
        };
        Self { unavailable }
    }
}

/// Whether a D-Bus session bus (which the portal needs) can be found.
fn session_bus() -> bool {
    std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some()
        || std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| Path::new(&d).join("bus").exists())
}

impl FileDialogs for RfdDialogs {
    fn ask(&mut self, kind: &DialogKind) -> Answer {
        if self.unavailable {
            return Answer::Unavailable;
        }
        let start = Instant::now();
        let chosen = match kind {
            DialogKind::OpenMotion => rfd::FileDialog::new()
                .set_title("Open a character, motion or project")
                .add_filter(
                    format!("Motion ({}) or project", read_names().join(", ")),
                    &opened_extensions(),
                )
                .add_filter("All files", &["*"])
                .pick_file(),
            DialogKind::Save {
                extension,
                suggested,
                folder,
            } => rfd::FileDialog::new()
                .set_title("Save")
                .set_directory(folder)
                .add_filter(extension.to_uppercase(), &[extension.as_str()])
                .set_file_name(format!("{suggested}.{extension}"))
                .save_file(),
            DialogKind::Folder => rfd::FileDialog::new()
                .set_title("Choose a folder of source clips (BVH, glTF, AMC)")
                .pick_folder(),
        };
        match chosen {
            Some(path) => Answer::Chosen(path),
            None if start.elapsed() < NOT_A_PERSON => {
                self.unavailable = true;
                Answer::Unavailable
            }
            None => Answer::Cancelled,
        }
    }
}

/// Scripted answers, for tests: the last of each list first; `native: false` plays a desktop
/// without a native dialog (every question goes to the in-app dialog).
#[derive(Debug)]
pub struct ScriptedDialogs {
    pub open: Vec<PathBuf>,
    pub save: Vec<PathBuf>,
    pub folders: Vec<PathBuf>,
    pub native: bool,
}

impl Default for ScriptedDialogs {
    fn default() -> Self {
        Self {
            open: Vec::new(),
            save: Vec::new(),
            folders: Vec::new(),
            native: true,
        }
    }
}

impl FileDialogs for ScriptedDialogs {
    fn ask(&mut self, kind: &DialogKind) -> Answer {
        if !self.native {
            return Answer::Unavailable;
        }
        let answer = match kind {
            DialogKind::OpenMotion => self.open.pop(),
            DialogKind::Save { .. } => self.save.pop(),
            DialogKind::Folder => self.folders.pop(),
        };
        answer.map_or(Answer::Cancelled, Answer::Chosen)
    }
}

/// The in-app dialog: a window of the editor, answered over several frames.
pub struct InAppDialog {
    dialog: egui_file::FileDialog,
}

impl InAppDialog {
    /// Opens one for `kind`, starting in `folder` (a save starts in the folder it names).
    #[must_use]
    pub fn new(kind: &DialogKind, folder: &Path) -> Self {
        let folder = match kind {
            DialogKind::Save { folder, .. } => folder.as_path(),
            _ => folder,
        };
        let mut dialog = match kind {
            DialogKind::OpenMotion => egui_file::FileDialog::open_file()
                .title("Open a character, motion or project")
                .show_files_filter(Box::new(|path: &Path| {
                    let name = path.to_string_lossy().to_ascii_lowercase();
                    opened_extensions()
                        .iter()
                        .any(|ext| name.ends_with(&format!(".{ext}")))
                })),
            DialogKind::Save {
                extension,
                suggested,
                ..
            } => egui_file::FileDialog::save_file()
                .title(&format!("Save as .{extension}"))
                .default_filename(format!("{suggested}.{extension}")),
            DialogKind::Folder => {
                egui_file::FileDialog::select_folder().title("Choose a folder of source clips")
            }
        }
        .initial_path(folder.to_path_buf())
        .default_size([560.0, 380.0])
        .show_new_folder(true)
        .show_rename(false);
        dialog.open();
        Self { dialog }
    }

    /// Shows it; the answer once the user has given one.
    pub fn show(&mut self, ctx: &egui::Context) -> Option<Answer> {
        self.dialog.show(ctx);
        match self.dialog.state() {
            egui_file::State::Open => None,
            egui_file::State::Selected => Some(
                self.dialog
                    .path()
                    .map_or(Answer::Cancelled, |p| Answer::Chosen(p.to_path_buf())),
            ),
            egui_file::State::Cancelled | egui_file::State::Closed => Some(Answer::Cancelled),
        }
    }

    /// The folder it shows.
    #[must_use]
    pub fn folder(&self) -> &Path {
        self.dialog.directory()
    }

    /// Goes to `folder`, as the user would by typing it (tests).
    pub fn set_folder(&mut self, folder: impl Into<PathBuf>) {
        self.dialog.set_path(folder);
    }
}
