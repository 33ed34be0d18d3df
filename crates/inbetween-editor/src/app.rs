//! The app shell: the document and its view, the fill worker, the panels' own state, and the
//! places where the panels' commands are carried out: edits and view changes ([`Command`]) in
//! [`EditorApp::apply_all`], file and app actions ([`AppCommand`]) in [`EditorApp::carry_out`].
//! Exports run on a thread of their own.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use eframe::egui;

use crate::adapt;
use crate::backend::{self, Clip, Pose};
use crate::bodymap;
use crate::clipboard::Clipboard;
use crate::command::{AppCommand, Command, Framing};
use crate::dialogs::{Answer, DialogKind, FileDialogs, InAppDialog};
use crate::document::{Document, EditCommand, FramePose, Message};
use crate::dopesheet;
use crate::fill::{FillRequest, FillResult, FillWorker, ModelStatus};
use crate::graph;
use crate::import::{self, document_from_import};
use crate::inspector;
use crate::menus;
use crate::outliner;
use crate::points;
use crate::project;
use crate::recent::{RecentFiles, recent_store};
use crate::recovery::{Autosave, RecoveryChoice, recovery_window};
use crate::render;
use crate::timeline::{self, TimelineState};
use crate::view::{View, ViewCommand};
use crate::viewport::{self, ViewportState};

/// What a file dialog's answer is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Purpose {
    Open,
    SaveProject { then: Option<Leaving> },
    Export,
    AdaptFolder,
}

/// What asks first when there are unsaved changes: closing the window, or File ▸ New.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Leaving {
    Close,
    New,
}

/// An export waiting for the fill to catch up with the keys.
struct PendingExport {
    path: PathBuf,
    name: String,
}

/// The whole app: the document and its view, the fill worker and the panels' own state.
pub struct EditorApp {
    doc: Document,
    /// How the document is looked at: replaced with the document, never undone.
    view: View,
    clipboard: Clipboard,
    worker: FillWorker,
    requested_revision: u64,
    pub viewport: ViewportState,
    pub timeline: TimelineState,
    outliner: outliner::OutlinerState,
    pub graph: graph::GraphState,
    pub body_map_panel: bodymap::BodyMapPanel,
    /// Where body maps are kept per skeleton (the user's model store; tests use their own).
    pub body_map_store: Option<PathBuf>,
    /// What the panel between the viewport and the timeline shows.
    pub sheet: Sheet,
    pub dope_sheet: dopesheet::DopeSheetState,
    /// The status line's text: what the part under the pointer does.
    status_hint: &'static str,
    dialogs: Box<dyn FileDialogs>,
    /// Whether the viewport renders with wgpu (false in tests without a renderer).
    gpu: bool,
    last_frame: Option<Instant>,
    points: points::PointCache,
    /// The opened file, kept so that exports of the same skeleton write it back faithfully.
    motion: Option<Arc<backend::Motion>>,
    /// "Adapt to this character": training a model for the open skeleton.
    pub adapt: adapt::AdaptPanel,
    /// The import panel of a file being opened.
    pub import: Option<import::ImportPanel>,
    /// Where the autosave goes (`None`: no autosave).
    pub recovery: Option<PathBuf>,
    autosave: Autosave,
    /// A recovery file found at start, offered back until taken or discarded.
    pub offer_recovery: Option<PathBuf>,
    pending_export: Option<PendingExport>,
    /// The export running on its thread: its message when done.
    export_job: Option<Receiver<Message>>,
    /// The in-app file dialog, where no native one answers, and what it is for.
    in_app_dialog: Option<(InAppDialog, Purpose)>,
    /// The project file the document was opened from or last saved to (Ctrl+S writes it).
    pub project_path: Option<PathBuf>,
    /// The document's revision when it was last saved or opened (unsaved changes: another one).
    saved_revision: u64,
    /// Recent files (File ▸ Open recent).
    pub recent: RecentFiles,
    /// The unsaved-changes question is showing, before closing or before File ▸ New.
    close_prompt: Option<Leaving>,
    /// Closing was confirmed (or nothing was unsaved): the window may close.
    allow_close: bool,
    /// The window title last sent.
    title: String,
    /// The notification on screen and when it came: notes fade after [`NOTE_SECS`].
    note_since: Option<(String, Instant)>,
}

/// The window title's first part.
pub const APP_NAME: &str = "Inbetween";

/// Seconds a notification stays (errors stay until dismissed).
const NOTE_SECS: f32 = 6.0;

impl EditorApp {
    /// The app on the bundled character; `dialogs` answers File ▸ Open and the exports.
    #[must_use]
    pub fn new(cc: &eframe::CreationContext<'_>, dialogs: Box<dyn FileDialogs>) -> Self {
        let gpu = if let Some(rs) = cc.wgpu_render_state.as_ref() {
            render::ViewportResources::install(rs);
            true
        } else {
            false
        };
        Self::with_context(&cc.egui_ctx, dialogs, gpu)
    }

    /// The app without a window (benchmarks): `gpu_scene` builds the viewport's GPU scene every
    /// frame as with a renderer (the paint callbacks are then never run).
    #[must_use]
    pub fn headless(ctx: &egui::Context, dialogs: Box<dyn FileDialogs>, gpu_scene: bool) -> Self {
        Self::with_context(ctx, dialogs, gpu_scene)
    }

    fn with_context(ctx: &egui::Context, dialogs: Box<dyn FileDialogs>, gpu: bool) -> Self {
        style(ctx);
        let doc = match inbetween_io::character::default_character() {
            Ok(c) => Document::from_character(c),
            Err(e) => {
                // The bundled file is compiled in and tested, so this is a build mistake; still,
                // show it rather than panic.
                let mut d = empty_document();
                d.apply(EditCommand::ShowMessage(Message {
                    is_error: true,
                    text: format!("the bundled character is broken: {e}"),
                }));
                d
            }
        };
        let mut app = Self {
            doc,
            view: View::default(),
            clipboard: Clipboard::default(),
            worker: FillWorker::spawn(ctx.clone()),
            requested_revision: 0,
            viewport: ViewportState::default(),
            timeline: TimelineState::default(),
            outliner: outliner::OutlinerState::default(),
            graph: graph::GraphState::default(),
            body_map_panel: bodymap::BodyMapPanel::default(),
            body_map_store: backend::model_store::user_store(),
            sheet: Sheet::DopeSheet,
            dope_sheet: dopesheet::DopeSheetState::default(),
            status_hint: "",
            dialogs,
            gpu,
            last_frame: None,
            points: points::PointCache::default(),
            motion: None,
            adapt: adapt::AdaptPanel::default(),
            import: None,
            recovery: crate::recovery::recovery_path(),
            autosave: Autosave::default(),
            offer_recovery: None,
            pending_export: None,
            export_job: None,
            in_app_dialog: None,
            project_path: None,
            saved_revision: 0,
            recent: RecentFiles::load(recent_store()),
            close_prompt: None,
            allow_close: false,
            title: String::new(),
            note_since: None,
        };
        app.saved_revision = app.doc.revision();
        app.offer_recovery = app.recovery.clone().filter(|p| p.exists());
        app.find_model(backend::model_store::stores(), false);
        app.request_fill_if_needed();
        app
    }

    /// The open document.
    #[must_use]
    pub fn doc(&self) -> &Document {
        &self.doc
    }

    /// How the document is looked at.
    #[must_use]
    pub fn view(&self) -> &View {
        &self.view
    }

    /// Shows `doc` with `view` as they are (benchmarks: no model lookup, no new fill asked for
    /// until the next frame).
    pub(crate) fn show_for_bench(&mut self, doc: Document, view: View) {
        self.doc = doc;
        self.view = view;
    }

    /// Carries out commands in order, then asks for a new fill if the keys changed.
    pub fn apply_all(&mut self, commands: impl IntoIterator<Item = Command>) {
        for c in commands {
            self.carry_out_one(c);
        }
        self.request_fill_if_needed();
    }

    /// Carries out one command (tests and scripts), then asks for a new fill if the keys changed.
    pub fn apply(&mut self, command: impl Into<Command>) {
        self.apply_all([command.into()]);
    }

    /// Carries out one command; what is refused becomes a message. The view follows an edit
    /// (a playhead past the end of a shortened clip moves back into it).
    fn carry_out_one(&mut self, command: Command) {
        let playhead = self.view.playhead();
        let edit = match command {
            Command::Edit(edit) => edit,
            Command::View(change) => {
                if let Err(e) = self.view.apply(change, &self.doc) {
                    self.show_error(e);
                }
                return;
            }
            Command::CopyPose => {
                let frame = self.doc.selected_key().unwrap_or(playhead);
                self.clipboard.copy_pose(self.doc.pose_to_edit(frame));
                return;
            }
            Command::CopyKeys(parts) => {
                match self.doc.copy_keys(&parts) {
                    Ok(keys) => self.clipboard.copy_keys(keys),
                    Err(e) => self.show_error(e),
                }
                return;
            }
            Command::Paste if self.clipboard.keys_copied_last() => {
                return self.carry_out_one(Command::PasteKeys);
            }
            Command::PastePose | Command::Paste => match self.clipboard.pose() {
                Some(pose) => EditCommand::SetPose {
                    label: "Paste key",
                    frame: playhead,
                    pose: pose.clone(),
                },
                None => {
                    return self.show_error("nothing copied yet: select a key and press Ctrl+C");
                }
            },
            Command::PasteKeys => match self.clipboard.keys() {
                Some(keys) => EditCommand::PasteKeys {
                    at: playhead,
                    keys: keys.clone(),
                },
                None => {
                    return self
                        .show_error("no keys copied yet: select keys in the dope sheet, Ctrl+C");
                }
            },
        };
        self.doc.apply(edit);
        self.view.follow(&self.doc);
    }

    /// Carries out a file or app action; what comes of it is shown as a message.
    pub fn carry_out(&mut self, ctx: &egui::Context, command: AppCommand) {
        match command {
            AppCommand::Open => self.ask(DialogKind::OpenMotion, Purpose::Open),
            AppCommand::OpenPath(path) => self.begin_import(&path),
            AppCommand::Save => match self.project_path.clone() {
                Some(path) => {
                    self.save_project_to(&path);
                }
                None => self.ask_save_project(None),
            },
            AppCommand::SaveAs => self.ask_save_project(None),
            AppCommand::Export(format) => {
                let kind = DialogKind::Save {
                    extension: format.extension().into(),
                    suggested: self.file_stem("clip"),
                    folder: self.save_folder(),
                };
                self.ask(kind, Purpose::Export);
            }
            AppCommand::Quit => {
                if self.has_unsaved_changes() {
                    self.close_prompt = Some(Leaving::Close);
                } else {
                    self.close(ctx);
                }
            }
            AppCommand::New => {
                if self.has_unsaved_changes() {
                    self.close_prompt = Some(Leaving::New);
                } else {
                    self.new_document();
                }
            }
            AppCommand::Frame(framing) => self.viewport.frame_requested = Some(framing),
            AppCommand::SetView(preset) => self.viewport.set_view(preset),
            AppCommand::OpenAdapt => self.adapt.open = true,
            AppCommand::OpenBodyMap => self.body_map_panel.open_for(&self.doc),
        }
    }

    /// Asks with the native dialog, or opens the in-app one where none answers.
    fn ask(&mut self, kind: DialogKind, purpose: Purpose) {
        match self.dialogs.ask(&kind) {
            Answer::Chosen(path) => self.answered(purpose, path),
            Answer::Cancelled => {}
            Answer::Unavailable => {
                let dialog = InAppDialog::new(&kind, &self.recent.folder());
                self.in_app_dialog = Some((dialog, purpose));
            }
        }
    }

    fn ask_save_project(&mut self, then: Option<Leaving>) {
        let kind = DialogKind::Save {
            extension: project::PROJECT_EXTENSION.into(),
            suggested: self.file_stem("project"),
            folder: self.save_folder(),
        };
        self.ask(kind, Purpose::SaveProject { then });
    }

    /// Where Save and Export start: the project's own folder once it has one, else the newest
    /// project's (see [`RecentFiles::save_folder`](crate::recent::RecentFiles::save_folder)).
    fn save_folder(&self) -> PathBuf {
        self.project_path
            .as_deref()
            .and_then(Path::parent)
            .map_or_else(|| self.recent.save_folder(), Path::to_path_buf)
    }

    /// Carries out what a dialog was for, with the path it gave.
    fn answered(&mut self, purpose: Purpose, path: PathBuf) {
        match purpose {
            Purpose::Open => self.begin_import(&path),
            Purpose::SaveProject { then } => {
                if self.save_project_to(&path) {
                    match then {
                        Some(Leaving::Close) => self.allow_close = true,
                        Some(Leaving::New) => self.new_document(),
                        None => {}
                    }
                }
            }
            Purpose::Export => self.begin_export(path),
            Purpose::AdaptFolder => self.adapt.source = Some(path),
        }
    }

    /// The in-app file dialog, when one is open.
    fn in_app_dialog_ui(&mut self, ctx: &egui::Context) {
        let Some((dialog, purpose)) = self.in_app_dialog.as_mut() else {
            return;
        };
        let purpose = *purpose;
        match dialog.show(ctx) {
            None => {}
            Some(answer) => {
                self.in_app_dialog = None;
                if let Answer::Chosen(path) = answer {
                    self.answered(purpose, path);
                }
            }
        }
    }

    /// The in-app file dialog, if one is open (tests type into it).
    pub fn in_app_dialog_mut(&mut self) -> Option<&mut InAppDialog> {
        self.in_app_dialog.as_mut().map(|(d, _)| d)
    }

    /// Whether the document changed since it was last saved or opened.
    #[must_use]
    pub fn has_unsaved_changes(&self) -> bool {
        self.doc.revision() != self.saved_revision
    }

    /// Whether closing was confirmed (the window closes on the next frame).
    #[must_use]
    pub fn closing(&self) -> bool {
        self.allow_close
    }

    fn close(&mut self, ctx: &egui::Context) {
        self.allow_close = true;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }

    /// The bundled character in a new document (File ▸ New), with no project file.
    fn new_document(&mut self) {
        let doc = match inbetween_io::character::default_character() {
            Ok(c) => Document::from_character(c),
            Err(e) => return self.show_error(format!("the bundled character is broken: {e}")),
        };
        self.replace_document(doc, None);
    }

    /// Asks Save / Don't save / Cancel before a window with unsaved changes closes, or before
    /// File ▸ New replaces them.
    fn close_prompt_ui(&mut self, ctx: &egui::Context) {
        if ctx.input(|i| i.viewport().close_requested()) && !self.allow_close {
            if self.has_unsaved_changes() {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.close_prompt = Some(Leaving::Close);
            } else {
                self.allow_close = true;
            }
        }
        if self.allow_close && self.close_prompt.is_none() {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        let Some(leaving) = self.close_prompt else {
            return;
        };
        let before = match leaving {
            Leaving::Close => "before closing",
            Leaving::New => "before starting a new one",
        };
        let question = match &self.project_path {
            Some(path) => format!(
                "Save the changes to the project “{}” {before}?",
                path.file_name().map_or_else(
                    || path.display().to_string(),
                    |n| n.to_string_lossy().into()
                )
            ),
            None => format!(
                "Save “{}” as a project {before}? Saving writes a new project file ({}); the \
                 file it was opened from is not changed.",
                self.doc.name(),
                project::PROJECT_EXTENSION
            ),
        };
        let mut choice = None;
        egui::Modal::new(egui::Id::unique("unsaved changes")).show(ctx, |ui| {
            ui.heading("Unsaved changes");
            ui.label(question);
            ui.horizontal(|ui| {
                for (label, c) in [("Save", 0), ("Don't save", 1), ("Cancel", 2)] {
                    if ui.button(label).clicked() {
                        choice = Some(c);
                    }
                }
            });
        });
        let go_on = |app: &mut Self| match leaving {
            Leaving::Close => app.close(ctx),
            Leaving::New => app.new_document(),
        };
        match choice {
            Some(0) => {
                self.close_prompt = None;
                match self.project_path.clone() {
                    Some(path) => {
                        if self.save_project_to(&path) {
                            go_on(self);
                        }
                    }
                    None => self.ask_save_project(Some(leaving)),
                }
            }
            Some(1) => {
                self.close_prompt = None;
                go_on(self);
            }
            Some(_) => self.close_prompt = None,
            None => {}
        }
    }

    /// Dismisses a notification (not an error) after [`NOTE_SECS`].
    fn fade_notes(&mut self, ctx: &egui::Context, commands: &mut Vec<Command>) {
        let Some(message) = self.doc.message() else {
            self.note_since = None;
            return;
        };
        if message.is_error {
            return;
        }
        let since = match &self.note_since {
            Some((text, since)) if *text == message.text => *since,
            _ => {
                let now = Instant::now();
                self.note_since = Some((message.text.clone(), now));
                now
            }
        };
        let left = NOTE_SECS - since.elapsed().as_secs_f32();
        if left <= 0.0 {
            commands.push(EditCommand::DismissMessage.into());
        } else {
            ctx.request_repaint_after(Duration::from_secs_f32(left));
        }
    }

    /// The document's title: the project file's name (and the document's, when it differs),
    /// else the document's name; marked * while it has unsaved changes.
    #[must_use]
    pub fn document_title(&self) -> String {
        let marker = if self.has_unsaved_changes() { "* " } else { "" };
        let project = self
            .project_path
            .as_deref()
            .and_then(Path::file_name)
            .map(|n| n.to_string_lossy().into_owned());
        match project {
            Some(p) if p != self.doc.name() => format!("{marker}{p} · {}", self.doc.name()),
            _ => format!("{marker}{}", self.doc.name()),
        }
    }

    /// The window title: the document's title, then the app's name.
    fn update_title(&mut self, ctx: &egui::Context) {
        let title = format!("{} · {}", self.document_title(), APP_NAME);
        if title != self.title {
            ctx.send_viewport_cmd(egui::ViewportCommand::Title(title.clone()));
            self.title = title;
        }
    }

    fn request_fill_if_needed(&mut self) {
        if self.doc.revision() != self.requested_revision {
            self.requested_revision = self.doc.revision();
            self.worker.request(FillRequest {
                revision: self.doc.revision(),
                method: self.doc.interpolator(),
                skeleton: self.doc.skeleton().clone(),
                keys: self.doc.keys().clone(),
                fps: self.doc.fps(),
                learned: self.doc.model().model().cloned(),
                contacts: self.doc.contact_pass(),
            });
        }
    }

    /// A new document replaces the open one, with a new view and an empty clipboard (its fill is
    /// requested at once, its model looked up on the worker).
    fn replace_document(&mut self, doc: Document, motion: Option<Arc<backend::Motion>>) {
        self.doc = doc;
        self.view = View::default();
        self.clipboard = Clipboard::default();
        self.saved_revision = self.doc.revision();
        self.project_path = None;
        self.motion = motion;
        self.viewport.frame_requested = Some(Framing::WholeClip);
        self.requested_revision = 0;
        self.find_model(backend::model_store::stores(), false);
        self.request_fill_if_needed();
        // A skeleton the guess cannot read as a body: ask for its roles rather than refuse it.
        if self.doc.anatomy().is_none() {
            self.body_map_panel.open_for(&self.doc);
        } else {
            self.body_map_panel.open = false;
        }
    }

    /// Carries out what the Body map panel asked for; a map that reads is kept for the skeleton.
    fn body_map_action(&mut self, action: bodymap::BodyMapAction) {
        match action {
            bodymap::BodyMapAction::Apply(map) => {
                self.doc.apply(EditCommand::SetBodyMap(Some(map.clone())));
                if self.doc.body_map() != Some(&*map) {
                    return;
                }
                let kept = self
                    .body_map_store
                    .as_deref()
                    .map(|store| inbetween_io::body_maps::save_stored(store, &map));
                let text = match kept {
                    Some(Ok(path)) => {
                        format!("body map kept for this skeleton in {}", path.display())
                    }
                    Some(Err(e)) => format!("the body map is in use but could not be kept: {e}"),
                    None => "the body map is in use (no model store to keep it in)".to_string(),
                };
                self.doc.apply(EditCommand::ShowMessage(Message {
                    is_error: false,
                    text,
                }));
            }
            bodymap::BodyMapAction::UseGuess => {
                self.doc.apply(EditCommand::SetBodyMap(None));
                if self.doc.body_map().is_none()
                    && let Some(store) = self.body_map_store.as_deref()
                {
                    let path = inbetween_io::body_maps::stored_map_path(
                        store,
                        &self.doc.skeleton().fingerprint(),
                    );
                    let _ = std::fs::remove_file(path);
                }
                self.body_map_panel.open_for(&self.doc);
            }
        }
        self.request_fill_if_needed();
    }

    /// Asks the worker for the open document's model in `stores`; with `choose_it`, it is
    /// chosen when it comes.
    fn find_model(&mut self, stores: Vec<PathBuf>, choose_it: bool) {
        self.doc.look_for_model(choose_it);
        self.worker
            .find_model(self.doc.id(), self.doc.skeleton().clone(), stores);
    }

    fn show_error(&mut self, error: impl std::fmt::Display) {
        self.doc.apply(EditCommand::ShowMessage(Message {
            is_error: true,
            text: error.to_string(),
        }));
    }

    /// The adapt window, and the new model when a run finishes.
    fn adapt_ui(&mut self, ctx: &egui::Context) {
        let target = self
            .doc
            .source()
            .map_or_else(|| "default".to_owned(), |p| p.display().to_string());
        let skeleton = self.doc.skeleton().clone();
        if self.adapt.open || self.adapt.running() {
            self.adapt.ui(ctx, &skeleton, &target);
        }
        if std::mem::take(&mut self.adapt.folder_requested) {
            self.ask(DialogKind::Folder, Purpose::AdaptFolder);
        }
        if self.adapt.poll() == Some(adapt::AdaptEvent::Finished) {
            let stores: Vec<PathBuf> = self
                .adapt
                .store
                .iter()
                .cloned()
                .chain(backend::model_store::stores())
                .collect();
            self.find_model(stores, true);
        }
    }

    /// Takes finished fills and found models from the worker.
    fn poll_fill(&mut self) {
        for found in self.worker.poll_models() {
            if found.document == self.doc.id() {
                // Finding the model is not an edit: a saved document stays saved.
                let saved = !self.has_unsaved_changes();
                self.doc.set_model(found.status);
                if saved {
                    self.saved_revision = self.doc.revision();
                }
                self.request_fill_if_needed();
            }
        }
        if let Some(result) = self.worker.poll() {
            self.doc.accept_fill(result);
        }
    }

    /// Shows a finished fill as if the worker had sent it (tests: a fill of known timing).
    pub fn accept_fill(&mut self, result: FillResult) {
        self.doc.accept_fill(result);
    }

    /// Whether the model is still being looked up or the fill on screen is behind the keys.
    fn busy(&self) -> bool {
        self.doc.fill_is_stale() || matches!(self.doc.model(), ModelStatus::Loading)
    }

    /// Blocks until the model lookup is done and the fill on screen matches the keys (tests and
    /// benchmarks); false on timeout.
    pub fn wait_for_fill(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while self.busy() && Instant::now() < deadline {
            self.poll_fill();
            std::thread::sleep(Duration::from_millis(1));
        }
        !self.busy()
    }

    /// Blocks until a pending or running export is done and its message shown (tests); false
    /// on timeout.
    pub fn wait_for_export(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while (self.pending_export.is_some() || self.export_job.is_some())
            && Instant::now() < deadline
        {
            self.poll_fill();
            self.run_export();
            std::thread::sleep(Duration::from_millis(1));
        }
        self.pending_export.is_none() && self.export_job.is_none()
    }

    /// Shows the import panel for a file (File ▸ Open, drag and drop), or opens a project; on
    /// failure the current document stays and a message says why.
    pub fn begin_import(&mut self, path: &Path) {
        if project::is_project(path) {
            self.open_project(path);
            return;
        }
        match import::ImportPanel::open(path) {
            Ok(panel) => self.import = Some(panel),
            Err(e) => self.show_error(e),
        }
    }

    /// Opens a project file; on failure the current document stays and a message says why.
    pub fn open_project(&mut self, path: &Path) {
        if self.load_project(path) {
            self.project_path = Some(path.to_path_buf());
            self.recent.push(path);
        }
    }

    /// Replaces the document by the project at `path`; false (and a message) when it cannot.
    fn load_project(&mut self, path: &Path) -> bool {
        match project::load_project(path) {
            Ok(doc) => {
                self.replace_document(doc, None);
                true
            }
            Err(e) => {
                self.show_error(e);
                false
            }
        }
    }

    /// A file name for the document (its name up to the first `·` or `.`, spaces as `_`).
    fn file_stem(&self, fallback: &str) -> String {
        self.doc
            .name()
            .split(['·', '.'])
            .next()
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .unwrap_or(fallback)
            .replace(' ', "_")
    }

    /// Saves the document as a project at `path`; says how it went. True when saved.
    pub fn save_project_to(&mut self, path: &Path) -> bool {
        let message = match project::save_project(&self.doc, path) {
            Ok(()) => {
                self.project_path = Some(path.to_path_buf());
                self.saved_revision = self.doc.revision();
                self.recent.push(path);
                Message {
                    is_error: false,
                    text: format!("saved {}", path.display()),
                }
            }
            Err(e) => Message {
                is_error: true,
                text: e.to_string(),
            },
        };
        let saved = !message.is_error;
        self.doc.apply(EditCommand::ShowMessage(message));
        saved
    }

    /// Exports to `path` once the fill matches the keys.
    fn begin_export(&mut self, path: PathBuf) {
        let name = self.file_stem("clip");
        self.pending_export = Some(PendingExport { path, name });
    }

    /// Starts a pending export when the fill is current, and shows a finished one's message.
    fn run_export(&mut self) {
        if self.pending_export.is_some()
            && !self.doc.fill_is_stale()
            && self.export_job.is_none()
            && let Some(job) = self.pending_export.take()
        {
            match self.doc.fill().clip.clone() {
                Some(clip) => self.export_job = Some(self.spawn_export(job, clip)),
                None => {
                    self.show_error("nothing to export yet: the in-betweens have not been filled")
                }
            }
        }
        if let Some(rx) = &self.export_job
            && let Ok(message) = rx.try_recv()
        {
            self.export_job = None;
            self.doc.apply(EditCommand::ShowMessage(message));
        }
    }

    /// Writes `clip` on a thread of its own; the receiver gets the message for the user.
    fn spawn_export(&self, job: PendingExport, clip: Arc<Clip>) -> Receiver<Message> {
        let (tx, rx) = channel();
        let skeleton = self.doc.skeleton().clone();
        let motion = self.motion.clone();
        std::thread::spawn(move || {
            let message = match backend::save_motion(
                &job.path,
                &skeleton,
                &clip,
                &job.name,
                motion.as_deref(),
            ) {
                Ok(()) => Message {
                    is_error: false,
                    text: format!(
                        "exported {} frames to {}",
                        clip.frames(),
                        job.path.display()
                    ),
                },
                Err(e) => Message {
                    is_error: true,
                    text: format!("could not export to {}: {e}", job.path.display()),
                },
            };
            let _ = tx.send(message);
        });
        rx
    }

    fn recovery_ui(&mut self, ctx: &egui::Context) {
        let Some(path) = self.offer_recovery.clone() else {
            return;
        };
        match recovery_window(ctx, &path) {
            Some(RecoveryChoice::Recover) => {
                // The autosave is not the user's file: Save asks where, the work counts as
                // unsaved, and the recovery file is not a recent file.
                if self.load_project(&path) {
                    self.saved_revision = 0;
                }
                self.offer_recovery = None;
            }
            Some(RecoveryChoice::Discard) => {
                let _ = std::fs::remove_file(&path);
                self.offer_recovery = None;
            }
            None => {}
        }
    }

    /// Makes the document from an import panel's file and choices.
    fn finish_import(&mut self, panel: &import::ImportPanel) {
        match document_from_import(&panel.motion, &panel.choice) {
            Ok(doc) => {
                let doc = if doc.ground_truth().is_some() {
                    doc.with_truth_source(panel.truth_source())
                } else {
                    doc
                };
                self.replace_document(doc, Some(Arc::new(panel.motion.clone())));
                self.recent.push(&panel.path);
            }
            Err(e) => self.show_error(format!("{}: {e}", panel.path.display())),
        }
    }

    fn import_ui(&mut self, ctx: &egui::Context) {
        let Some(panel) = self.import.as_mut() else {
            return;
        };
        match panel.ui(ctx) {
            import::ImportAction::None => {}
            import::ImportAction::Cancel => self.import = None,
            import::ImportAction::Import => {
                if let Some(panel) = self.import.take() {
                    self.finish_import(&panel);
                }
            }
        }
    }

    /// One frame of the whole UI.
    pub fn frame_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.poll_fill();
        self.run_export();
        let mut commands = Vec::new();
        let mut app_commands = Vec::new();

        self.tick_playback(&mut commands);
        let selected_keys = self.dope_sheet.parts(&self.doc);
        if self.sheet == Sheet::Graph {
            self.graph.take_framing_keys(&ctx);
        }
        menus::shortcuts(
            &ctx,
            &self.doc,
            &self.view,
            &selected_keys,
            &mut commands,
            &mut app_commands,
        );
        self.fade_notes(&ctx, &mut commands);
        if let Some(path) = dropped_file(&ctx) {
            app_commands.push(AppCommand::OpenPath(path));
        }
        egui::Panel::top("menu").show(ui, |ui| {
            menus::menu_bar(
                ui,
                &self.doc,
                &self.view,
                &self.clipboard,
                self.recent.files(),
                &self.document_title(),
                &selected_keys,
                &mut commands,
                &mut app_commands,
            );
        });
        // Before the windows below, so that a window an action opens is drawn this frame.
        for command in app_commands {
            self.carry_out(&ctx, command);
        }
        self.windows_ui(&ctx, &mut commands);
        if let Some(path) = &self.recovery {
            self.autosave.tick(path, &self.doc);
        }
        // The panels, each naming what the part under the pointer does (the last one wins).
        self.status_line_ui(ui);
        let mut hint = "";
        hint = self.timeline_panel_ui(ui, &mut commands).unwrap_or(hint);
        hint = self.sheet_panel_ui(ui, &mut commands).unwrap_or(hint);
        self.side_panels_ui(ui, &mut commands);
        hint = self.viewport_panel_ui(ui, &mut commands).unwrap_or(hint);

        if hint != self.status_hint {
            self.status_hint = hint;
            ctx.request_repaint();
        }
        self.apply_all(commands);
        if self.view.playing() || self.pending_export.is_some() || self.export_job.is_some() {
            ctx.request_repaint();
        }
        if !self.view.playing() {
            self.last_frame = None;
        }
    }

    /// While playing, moves the playhead by the time since the last frame.
    fn tick_playback(&mut self, commands: &mut Vec<Command>) {
        let now = Instant::now();
        if let Some(prev) = self.last_frame.replace(now)
            && self.view.playing()
        {
            // The wall clock, even when drawing is slow (frames are dropped, never slowed);
            // only a stall of seconds (a suspended machine) is not caught up.
            let dt = (now - prev).as_secs_f32().min(2.0);
            commands.push(ViewCommand::Tick { dt_secs: dt }.into());
        }
    }

    /// The windows over the panels (adapting, the body map, import, recovery, the in-app file
    /// dialog, the close prompt) and the window's title.
    fn windows_ui(&mut self, ctx: &egui::Context, commands: &mut Vec<Command>) {
        self.adapt_ui(ctx);
        if let Some(action) = self.body_map_panel.ui(ctx, &self.doc, &self.view, commands) {
            self.body_map_action(action);
        }
        self.import_ui(ctx);
        self.recovery_ui(ctx);
        self.in_app_dialog_ui(ctx);
        self.close_prompt_ui(ctx);
        self.update_title(ctx);
    }

    /// The status line, under everything: what the part under the pointer does (last frame's:
    /// the parts are drawn after it).
    fn status_line_ui(&self, ui: &mut egui::Ui) {
        egui::Panel::bottom("status")
            .exact_size(22.0)
            .show(ui, |ui| {
                ui.horizontal_centered(|ui| {
                    ui.label(egui::RichText::new(self.status_hint).weak().size(12.0));
                });
            });
    }

    /// The timeline panel: controls, track and pins. Returns the hint of the part hovered.
    fn timeline_panel_ui(
        &mut self,
        ui: &mut egui::Ui,
        commands: &mut Vec<Command>,
    ) -> Option<&'static str> {
        let mut hint = None;
        egui::Panel::bottom("timeline")
            .resizable(false)
            .frame(
                egui::Frame::side_top_panel(ui.style())
                    .inner_margin(egui::Margin::symmetric(10, 8)),
            )
            .show(ui, |ui| {
                let (doc, view) = (&self.doc, &self.view);
                timeline::controls_ui(ui, doc, view, &mut self.timeline, commands);
                ui.add_space(4.0);
                if timeline::track_ui(ui, doc, view, &mut self.timeline, commands) {
                    hint = Some(timeline::TRACK_HINT);
                }
                if timeline::pins_ui(ui, doc, view, &mut self.timeline, commands) {
                    hint = Some(timeline::PINS_HINT);
                }
            });
        hint
    }

    /// The panel above the timeline: the dope sheet or the graph. Returns its hint when hovered.
    fn sheet_panel_ui(
        &mut self,
        ui: &mut egui::Ui,
        commands: &mut Vec<Command>,
    ) -> Option<&'static str> {
        let mut hint = None;
        egui::Panel::bottom("sheet")
            .resizable(true)
            // The timeline's margins: a frame is at the same x in the sheet and the track.
            .frame(
                egui::Frame::side_top_panel(ui.style())
                    .inner_margin(egui::Margin::symmetric(10, 8)),
            )
            .default_size(190.0)
            .size_range(90.0..=600.0)
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    for sheet in Sheet::ALL {
                        if ui
                            .selectable_label(self.sheet == sheet, sheet.label())
                            .clicked()
                        {
                            self.sheet = sheet;
                        }
                    }
                });
                let (doc, view, timeline) = (&self.doc, &self.view, &self.timeline);
                let hovered = match self.sheet {
                    Sheet::DopeSheet => dopesheet::dope_sheet_ui(
                        ui,
                        doc,
                        view,
                        timeline,
                        &mut self.dope_sheet,
                        commands,
                    ),
                    Sheet::Graph => {
                        graph::graph_ui(ui, doc, view, timeline, &mut self.graph, commands)
                    }
                };
                if let Some(zoom) = self.graph.take_zoom_request() {
                    self.timeline.set_view(self.doc.frames(), zoom);
                }
                hint = hovered.then_some(self.sheet.hint());
            });
        hint
    }

    /// The outliner on the left, the inspector on the right.
    fn side_panels_ui(&mut self, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
        egui::Panel::left("outliner")
            .default_size(190.0)
            .resizable(true)
            .show(ui, |ui| {
                outliner::outliner_ui(ui, &self.doc, &self.view, &mut self.outliner, commands);
            });
        egui::Panel::right("inspector")
            .exact_size(290.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .auto_shrink([false, false])
                    .show(ui, |ui| {
                        inspector::inspector_ui(ui, &self.doc, &self.view, &self.points, commands);
                    });
            });
    }

    /// The viewport in the space left, under the message line. Returns its hint when hovered.
    fn viewport_panel_ui(
        &mut self,
        ui: &mut egui::Ui,
        commands: &mut Vec<Command>,
    ) -> Option<&'static str> {
        let pose = FramePose::at(&self.doc, self.view.playhead());
        let cloud = self.points.frame_points(&self.doc, &self.view, &pose);
        let mut hint = None;
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| {
                let area = ui.max_rect();
                if viewport::viewport_ui(
                    ui,
                    &self.doc,
                    &self.view,
                    &mut self.viewport,
                    self.gpu,
                    &pose,
                    &cloud,
                    commands,
                ) {
                    hint = Some(viewport::VIEWPORT_HINT);
                }
                // The message floats over the viewport's foot, above the frame readout: shown
                // or gone, it moves nothing (a line above would push the toolbar down under
                // the pointer).
                egui::Area::new(egui::Id::unique("viewport message"))
                    .pivot(egui::Align2::LEFT_BOTTOM)
                    .fixed_pos(area.left_bottom() + egui::vec2(8.0, -34.0))
                    .constrain_to(area)
                    .show(ui.ctx(), |ui| {
                        ui.set_max_width((area.width() - 16.0).max(100.0));
                        inspector::message_ui(ui, &self.doc, commands);
                    });
            });
        hint
    }
}

/// The file dropped on the window this frame (the first, when several are).
fn dropped_file(ctx: &egui::Context) -> Option<std::path::PathBuf> {
    ctx.input(|i| {
        i.raw
            .dropped_files
            .first()
            .map(|f| f.path().to_path_buf())
            .filter(|p| !p.as_os_str().is_empty())
    })
}

/// What the panel between the viewport and the timeline shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sheet {
    /// Keys per body group and joint.
    DopeSheet,
    /// The selected joint's channels as curves.
    Graph,
}

impl Sheet {
    pub const ALL: [Self; 2] = [Self::DopeSheet, Self::Graph];

    #[must_use]
    pub const fn label(self) -> &'static str {
        match self {
            Self::DopeSheet => "Dope sheet",
            Self::Graph => "Graph",
        }
    }

    /// What the sheet does, for the status line.
    const fn hint(self) -> &'static str {
        match self {
            Self::DopeSheet => dopesheet::SHEET_HINT,
            Self::Graph => GRAPH_HINT,
        }
    }
}

const GRAPH_HINT: &str =
    "Drag a key point up or down: change that channel of the key · sideways: move the key in time";

impl eframe::App for EditorApp {
    /// A normal exit leaves no recovery file behind.
    fn on_exit(&mut self) {
        if let Some(path) = &self.recovery
            && self.offer_recovery.is_none()
        {
            let _ = std::fs::remove_file(path);
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame_ui(ui);
    }
}

/// The app's look: dark, with a little more room than egui's default.
fn style(ctx: &egui::Context) {
    ctx.set_visuals(egui::Visuals::dark());
    ctx.global_style_mut(|s| {
        s.spacing.item_spacing = egui::vec2(8.0, 6.0);
        s.spacing.button_padding = egui::vec2(8.0, 3.0);
    });
}

fn empty_document() -> Document {
    let joint = inbetween_core::Joint {
        name: "Root".into(),
        parent: None,
        offset: glam::Vec3::ZERO,
        end_site: Some(glam::Vec3::Y * 0.1),
    };
    #[allow(clippy::expect_used)]
    let skeleton = backend::Skeleton::new(vec![joint]).expect("one root joint is a skeleton");
    let pose = Pose {
        root_pos: glam::Vec3::ZERO,
        rot_local: vec![glam::Quat::IDENTITY],
    };
    #[allow(clippy::expect_used)]
    let keys = backend::Keyframes::new(60, 1, vec![(0, pose)]).expect("one key in range");
    Document::new("empty".into(), skeleton, keys, 30.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn app() -> EditorApp {
        let mut app = EditorApp::headless(
            &egui::Context::default(),
            Box::new(crate::dialogs::ScriptedDialogs::default()),
            false,
        );
        app.recovery = None;
        app.recent = RecentFiles::default();
        app
    }

    #[test]
    fn view_changes_are_not_edits_and_a_new_document_gets_a_new_view() {
        let mut app = app();
        let revision = app.doc().revision();
        app.apply_all([
            ViewCommand::SetPlayhead(30).into(),
            ViewCommand::SelectJoint(Some(1)).into(),
            ViewCommand::SetCompareLerp(true).into(),
            Command::CopyPose,
        ]);
        assert_eq!(app.doc().revision(), revision, "no new fill");
        assert!(!app.doc().can_undo(), "no undo step");
        assert!(!app.has_unsaved_changes());
        assert_eq!(app.view().playhead(), 30);
        // A refused view change is a message, and still no edit.
        let past = app.doc().frames() + 5;
        app.apply(ViewCommand::SetPlayRange(Some((1, past))));
        assert!(app.doc().message().is_some_and(|m| m.is_error));
        assert_eq!(app.doc().revision(), revision);
        // Pasting keys the copied pose at the playhead: an edit, undone as one.
        app.apply_all([ViewCommand::SetPlayhead(31).into(), Command::Paste]);
        assert!(app.doc().keys().contains(31) && app.doc().can_undo());
        assert_eq!(app.doc().selected_key(), Some(31));

        // Opening a document: a new view, nothing to paste.
        let dir = std::env::temp_dir().join(format!("inbetween-app-view-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join(format!("view.{}", project::PROJECT_EXTENSION));
        assert!(app.save_project_to(&path));
        app.open_project(&path);
        assert!(app.doc().keys().contains(31), "the project's keys");
        assert_eq!(app.view(), &View::default());
        app.apply(Command::Paste);
        assert!(
            app.doc()
                .message()
                .is_some_and(|m| m.text.contains("nothing copied yet"))
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
