//! The editor: an eframe (wgpu) shell over the motion core.
//!
//! Data flow, once per UI frame: results from the [`fill`] worker and keyboard shortcuts become
//! [`EditCommand`]s; the panels ([`timeline`], [`viewport`], the inspector and menus here) read the
//! [`Document`] and push more; [`EditorApp::apply_all`] hands them to [`Document::apply`], and
//! if the document's revision moved, a new fill is requested from the worker.

pub mod adapt;
pub mod backend;
pub mod camera;
pub mod character;
pub mod dialogs;
pub mod document;
pub mod fill;
pub mod gizmo;
pub mod import;
pub mod points;
pub mod project;
pub mod render;
pub mod timeline;
pub mod viewport;

use std::path::Path;
use std::time::{Duration, Instant};

use eframe::egui::{self, Color32, Key, KeyboardShortcut, Modifiers};

pub use dialogs::{FileDialogs, RfdDialogs, ScriptedDialogs};
pub use document::{CharacterDisplay, CompareWith, Document, EditCommand, Message};

use backend::Pose;
use fill::{FillRequest, FillWorker};
use timeline::TimelineState;
use viewport::ViewportState;

/// The window title's first part.
pub const APP_NAME: &str = "Inbetween";

/// Opens the editor window on the bundled character.
pub fn run(open: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(APP_NAME)
            .with_inner_size([1440.0, 900.0])
            .with_min_inner_size([800.0, 500.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        APP_NAME,
        options,
        Box::new(move |cc| {
            let mut app = EditorApp::new(cc, Box::new(RfdDialogs));
            if let Some(path) = &open {
                app.begin_import(path);
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("could not open the editor window: {e}"))
}

/// The whole app: the document, the fill worker and the panels' own state.
pub struct EditorApp {
    pub doc: Document,
    worker: FillWorker,
    requested_revision: u64,
    pub viewport: ViewportState,
    timeline: TimelineState,
    dialogs: Box<dyn FileDialogs>,
    /// Whether the viewport renders with wgpu (false in tests without a renderer).
    gpu: bool,
    last_frame: Option<Instant>,
    points: points::PointCache,
    /// The opened file, kept so that exports of the same skeleton write it back faithfully.
    motion: Option<std::sync::Arc<backend::Motion>>,
    /// "Adapt to this character": training a model for the open skeleton.
    pub adapt: adapt::AdaptPanel,
    /// The import panel of a file being opened.
    pub import: Option<import::ImportPanel>,
    /// Where the autosave goes (`None`: no autosave), the revision it last saved and when.
    pub recovery: Option<std::path::PathBuf>,
    autosaved: (u64, Instant),
    /// A recovery file found at start, offered back until taken or discarded.
    pub offer_recovery: Option<std::path::PathBuf>,
}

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
        let doc = match character::default_character() {
            Ok(c) => Document::from_character(c),
            Err(e) => {
                // The bundled file is compiled in and tested, so this is a build mistake; still,
                // show it rather than panic.
                let mut d = empty_document();
                d.message = Some(Message {
                    is_error: true,
                    text: format!("the bundled character is broken: {e}"),
                });
                d
            }
        };
        let mut app = Self {
            doc,
            worker: FillWorker::spawn(ctx.clone()),
            requested_revision: 0,
            viewport: ViewportState::default(),
            timeline: TimelineState::default(),
            dialogs,
            gpu,
            last_frame: None,
            points: points::PointCache::default(),
            motion: None,
            adapt: adapt::AdaptPanel::default(),
            import: None,
            recovery: project::recovery_path(),
            autosaved: (0, Instant::now()),
            offer_recovery: None,
        };
        app.offer_recovery = app.recovery.clone().filter(|p| p.exists());
        app.request_fill_if_needed();
        app
    }

    /// Applies commands in order, then asks for a new fill if the keys changed.
    pub fn apply_all(&mut self, commands: Vec<EditCommand>) {
        for c in commands {
            self.doc.apply(c);
        }
        self.request_fill_if_needed();
    }

    fn request_fill_if_needed(&mut self) {
        if self.doc.revision() != self.requested_revision {
            self.requested_revision = self.doc.revision();
            self.worker.request(FillRequest {
                revision: self.doc.revision(),
                method: self.doc.interpolator.clone(),
                skeleton: self.doc.skeleton.clone(),
                keys: self.doc.keys.clone(),
                fps: self.doc.fps,
                learned: self.doc.model.model().cloned(),
            });
        }
    }

    /// The adapt window, and the new model when a run finishes.
    fn adapt_ui(&mut self, ctx: &egui::Context) {
        let target = self
            .doc
            .source
            .as_ref()
            .map_or_else(|| "default".to_owned(), |p| p.display().to_string());
        let skeleton = self.doc.skeleton.clone();
        if self.adapt.open || self.adapt.running() {
            self.adapt
                .ui(ctx, &skeleton, &target, self.dialogs.as_mut());
        }
        if self.adapt.poll() == Some(adapt::AdaptEvent::Finished) {
            let stores: Vec<std::path::PathBuf> = self
                .adapt
                .store
                .iter()
                .cloned()
                .chain(backend::model_store::stores())
                .collect();
            self.doc
                .set_model(document::ModelStatus::find_in(&skeleton, &stores));
            self.request_fill_if_needed();
        }
    }

    /// Takes finished fills from the worker.
    fn poll_fill(&mut self) {
        if let Some(result) = self.worker.poll() {
            self.doc.apply(EditCommand::FillFinished(Box::new(result)));
        }
    }

    /// Blocks until the fill on screen matches the keys (tests and benchmarks); false on timeout.
    pub fn wait_for_fill(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while self.doc.fill_is_stale() && Instant::now() < deadline {
            self.poll_fill();
            std::thread::sleep(Duration::from_millis(1));
        }
        !self.doc.fill_is_stale()
    }

    /// Opens a motion file; on failure the current document stays and a message says why.
    pub fn open_path(&mut self, path: &Path) {
        match import::ImportPanel::open(path) {
            Ok(panel) => self.finish_import(&panel),
            Err(text) => self.doc.apply(EditCommand::ShowMessage(Message {
                is_error: true,
                text,
            })),
        }
    }

    /// Shows the import panel for a file (File ▸ Open, drag and drop); on failure the current
    /// document stays and a message says why.
    pub fn begin_import(&mut self, path: &Path) {
        if project::is_project(path) {
            self.open_project(path);
            return;
        }
        match import::ImportPanel::open(path) {
            Ok(panel) => self.import = Some(panel),
            Err(text) => self.doc.apply(EditCommand::ShowMessage(Message {
                is_error: true,
                text,
            })),
        }
    }

    /// Opens a project file; on failure the current document stays and a message says why.
    pub fn open_project(&mut self, path: &Path) {
        match project::load_project(path) {
            Ok(doc) => {
                self.doc = doc;
                self.motion = None;
                self.viewport.frame_requested = true;
                self.requested_revision = 0;
                self.request_fill_if_needed();
            }
            Err(text) => self.doc.apply(EditCommand::ShowMessage(Message {
                is_error: true,
                text,
            })),
        }
    }

    /// Saves the document as a project file; the result is a message for the user.
    pub fn save_project(&mut self) -> Option<Message> {
        let stem = self
            .doc
            .name
            .split(['·', '.'])
            .next()
            .unwrap_or("project")
            .trim()
            .replace(' ', "_");
        let path = self
            .dialogs
            .save_export(project::PROJECT_EXTENSION, &stem)?;
        Some(match project::save_project(&self.doc, &path) {
            Ok(()) => Message {
                is_error: false,
                text: format!("saved {}", path.display()),
            },
            Err(text) => Message {
                is_error: true,
                text,
            },
        })
    }

    /// Writes the recovery file when the document changed and 20 s have passed since the last.
    fn autosave(&mut self) {
        let Some(path) = &self.recovery else { return };
        let revision = self.doc.revision();
        if revision == self.autosaved.0 || self.autosaved.1.elapsed() < Duration::from_secs(20) {
            return;
        }
        if let Some(dir) = path.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        // A failed autosave must not disturb the user's work; the next change retries.
        if project::save_project(&self.doc, path).is_ok() {
            self.autosaved = (revision, Instant::now());
        }
    }

    fn recovery_ui(&mut self, ctx: &egui::Context) {
        let Some(path) = self.offer_recovery.clone() else {
            return;
        };
        let mut take = None;
        egui::Window::new("Recover unsaved work?")
            .collapsible(false)
            .anchor(egui::Align2::CENTER_TOP, egui::vec2(0.0, 60.0))
            .show(ctx, |ui| {
                ui.label("The editor did not close normally last time. Its autosave is here:");
                ui.monospace(path.display().to_string());
                ui.horizontal(|ui| {
                    if ui.button("Recover").clicked() {
                        take = Some(true);
                    }
                    if ui.button("Discard").clicked() {
                        take = Some(false);
                    }
                });
            });
        match take {
            Some(true) => {
                self.open_project(&path);
                self.offer_recovery = None;
            }
            Some(false) => {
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
                self.doc = doc;
                self.motion = Some(std::sync::Arc::new(panel.motion.clone()));
                self.viewport.frame_requested = true;
                self.requested_revision = 0;
                self.request_fill_if_needed();
            }
            Err(text) => self.doc.apply(EditCommand::ShowMessage(Message {
                is_error: true,
                text: format!("{}: {text}", panel.path.display()),
            })),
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

    /// Exports the filled clip through `io`; the result is a message for the user.
    pub fn export(&mut self, extension: &str) -> Message {
        let stem = self
            .doc
            .name
            .split(['·', '.'])
            .next()
            .unwrap_or("clip")
            .trim()
            .replace(' ', "_");
        let Some(path) = self.dialogs.save_export(extension, &stem) else {
            return Message {
                is_error: false,
                text: "export cancelled".into(),
            };
        };
        self.wait_for_fill(Duration::from_secs(5));
        let Some(clip) = self.doc.fill.clip.clone() else {
            return Message {
                is_error: true,
                text: "nothing to export yet: the in-betweens have not been filled".into(),
            };
        };
        match backend::save_motion(
            &path,
            &self.doc.skeleton,
            &clip,
            &stem,
            self.motion.as_deref(),
        ) {
            Ok(()) => Message {
                is_error: false,
                text: format!("exported {} frames to {}", clip.frames(), path.display()),
            },
            Err(e) => Message {
                is_error: true,
                text: format!("could not export to {}: {e}", path.display()),
            },
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context, commands: &mut Vec<EditCommand>) {
        let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        let redo_y = KeyboardShortcut::new(Modifiers::COMMAND, Key::Y);
        let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
        ctx.input_mut(|i| {
            if i.consume_shortcut(&redo) || i.consume_shortcut(&redo_y) {
                commands.push(EditCommand::Redo);
            } else if i.consume_shortcut(&undo) {
                commands.push(EditCommand::Undo);
            }
        });
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        // Ctrl+C / Ctrl+V copy the selected key's pose and key it at the playhead (the window
        // system may deliver them as copy/paste events rather than keys).
        let copy = KeyboardShortcut::new(Modifiers::COMMAND, Key::C);
        let paste = KeyboardShortcut::new(Modifiers::COMMAND, Key::V);
        ctx.input_mut(|i| {
            let copied = i.consume_shortcut(&copy)
                || i.events.iter().any(|e| matches!(e, egui::Event::Copy));
            let pasted = i.consume_shortcut(&paste)
                || i.events.iter().any(|e| matches!(e, egui::Event::Paste(_)));
            if copied {
                commands.push(EditCommand::CopyPose);
            }
            if pasted {
                commands.push(EditCommand::PastePose);
            }
        });
        let doc = &self.doc;
        let mut frame_character = false;
        ctx.input_mut(|i| {
            let mut key = |k| i.consume_key(Modifiers::NONE, k);
            if key(Key::Space) {
                commands.push(EditCommand::SetPlaying(!doc.view.playing));
            }
            if key(Key::ArrowLeft) {
                commands.push(EditCommand::Step(-1));
            }
            if key(Key::ArrowRight) {
                commands.push(EditCommand::Step(1));
            }
            if key(Key::Home) {
                commands.push(EditCommand::SetPlayhead(0));
            }
            if key(Key::End) {
                commands.push(EditCommand::SetPlayhead(doc.frames() - 1));
            }
            if key(Key::K) {
                commands.push(EditCommand::AddKeyAtPlayhead);
            }
            if key(Key::F) {
                frame_character = true;
            }
            if (key(Key::Delete) || key(Key::Backspace))
                && let Some(frame) = doc.view.selected_key
            {
                commands.push(EditCommand::DeleteKey { frame });
            }
        });
        if frame_character {
            self.viewport.frame_requested = true;
        }
    }

    fn menu_ui(&mut self, ui: &mut egui::Ui, commands: &mut Vec<EditCommand>) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("Open…").clicked() {
                    ui.close();
                    if let Some(path) = self.dialogs.pick_motion() {
                        self.begin_import(&path);
                    }
                }
                if ui.button("Save project…").clicked() {
                    ui.close();
                    if let Some(message) = self.save_project() {
                        commands.push(EditCommand::ShowMessage(message));
                    }
                }
                ui.menu_button("Export", |ui| {
                    for ext in ["bvh", "glb"] {
                        if ui.button(format!("{}…", ext.to_uppercase())).clicked() {
                            ui.close();
                            let message = self.export(ext);
                            commands.push(EditCommand::ShowMessage(message));
                        }
                    }
                });
                ui.separator();
                if ui.button("Quit").clicked() {
                    ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
                }
            });
            ui.menu_button("Edit", |ui| {
                let undo = self
                    .doc
                    .undo_label()
                    .map_or("Undo".to_owned(), |l| format!("Undo {l}"));
                if ui
                    .add_enabled(
                        self.doc.can_undo(),
                        egui::Button::new(undo).shortcut_text("Ctrl+Z"),
                    )
                    .clicked()
                {
                    commands.push(EditCommand::Undo);
                }
                let redo = self
                    .doc
                    .redo_label()
                    .map_or("Redo".to_owned(), |l| format!("Redo {l}"));
                if ui
                    .add_enabled(
                        self.doc.can_redo(),
                        egui::Button::new(redo).shortcut_text("Ctrl+Shift+Z"),
                    )
                    .clicked()
                {
                    commands.push(EditCommand::Redo);
                }
            });
            ui.menu_button("View", |ui| {
                if ui.button("Frame character").clicked() {
                    self.viewport.frame_requested = true;
                }
                let mut onion = self.doc.view.onion_skin;
                if ui
                    .checkbox(&mut onion, "Onion skin (previous and next key)")
                    .changed()
                {
                    commands.push(EditCommand::SetOnionSkin(onion));
                }
                ui.add_enabled_ui(onion, |ui| {
                    ui.horizontal(|ui| {
                        let mut every = self.doc.view.onion_every;
                        ui.label("   and every");
                        if ui
                            .add(
                                egui::DragValue::new(&mut every)
                                    .range(0..=60)
                                    .suffix(" frames"),
                            )
                            .on_hover_text("Ghosts of the in-betweens between those keys (0: none)")
                            .changed()
                        {
                            commands.push(EditCommand::SetOnionEvery(every));
                        }
                    });
                });
                let mut trail = self.doc.view.motion_trail;
                if ui
                    .checkbox(&mut trail, "Motion trail of the selected joint")
                    .changed()
                {
                    commands.push(EditCommand::SetMotionTrail(trail));
                }
                let mut ab = self.doc.view.compare_lerp;
                if ui
                    .checkbox(&mut ab, "Compare with LERP (A/B overlay)")
                    .changed()
                {
                    commands.push(EditCommand::SetCompareLerp(ab));
                }
                ui.menu_button("A/B side by side", |ui| {
                    let current = self.doc.view.side_by_side;
                    if ui.radio(current.is_none(), "Off").clicked() {
                        commands.push(EditCommand::SetSideBySide(None));
                    }
                    if ui
                        .radio(current == Some(CompareWith::Lerp), "Fill | LERP")
                        .clicked()
                    {
                        commands.push(EditCommand::SetSideBySide(Some(CompareWith::Lerp)));
                    }
                    if ui
                        .add_enabled(
                            self.doc.ground_truth.is_some(),
                            egui::RadioButton::new(
                                current == Some(CompareWith::GroundTruth),
                                "Fill | ground truth",
                            ),
                        )
                        .clicked()
                    {
                        commands.push(EditCommand::SetSideBySide(Some(CompareWith::GroundTruth)));
                    }
                });
                if self.doc.mesh.is_some() {
                    ui.separator();
                    for display in CharacterDisplay::ALL {
                        if ui
                            .radio(self.doc.view.display == display, display.label())
                            .clicked()
                        {
                            commands.push(EditCommand::SetDisplay(display));
                        }
                    }
                }
                let mut ghost = self.doc.view.show_ground_truth;
                if ui
                    .add_enabled(
                        self.doc.ground_truth.is_some(),
                        egui::Checkbox::new(&mut ghost, "Ground-truth ghost"),
                    )
                    .changed()
                {
                    commands.push(EditCommand::SetShowGroundTruth(ghost));
                }
            });
            ui.menu_button("Model", |ui| {
                if ui.button("Adapt to this character…").clicked() {
                    ui.close();
                    self.adapt.open = true;
                }
            });
            ui.separator();
            ui.label(egui::RichText::new(&self.doc.name).strong());
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                // Undo/redo as visible buttons too (and AccessKit handles for tests).
                if ui
                    .add_enabled(self.doc.can_redo(), egui::Button::new("Redo"))
                    .clicked()
                {
                    commands.push(EditCommand::Redo);
                }
                if ui
                    .add_enabled(self.doc.can_undo(), egui::Button::new("Undo"))
                    .clicked()
                {
                    commands.push(EditCommand::Undo);
                }
            });
        });
    }

    fn inspector_ui(&self, ui: &mut egui::Ui, commands: &mut Vec<EditCommand>) {
        let doc = &self.doc;
        ui.heading("Character");
        egui::Grid::new("character").num_columns(2).show(ui, |ui| {
            ui.label("Joints");
            ui.label(doc.skeleton.len().to_string());
            ui.end_row();
            ui.label("Keys");
            ui.label(doc.keys.len().to_string());
            ui.end_row();
            ui.label("Length");
            #[allow(clippy::cast_precision_loss)]
            let secs = doc.frames() as f32 / doc.fps;
            ui.label(format!("{} frames · {secs:.2} s", doc.frames()));
            ui.end_row();
            ui.label("Source");
            ui.label(
                doc.source
                    .as_ref()
                    .map_or("bundled".to_owned(), |p| p.display().to_string()),
            );
            ui.end_row();
        });
        ui.separator();
        ui.heading("Selection");
        match doc.view.selected_joint {
            Some(j) => {
                let joint = doc.skeleton.joint(j);
                ui.label(
                    egui::RichText::new(&joint.name)
                        .strong()
                        .color(Color32::from_rgb(255, 220, 64)),
                );
                pose_fields_ui(ui, doc, j, commands);
                if let Some(group) = doc.anatomy.as_ref().and_then(|a| a.group[j]) {
                    ui.label(format!("body group: {group:?}"));
                }
                if ui.button("Clear selection").clicked() {
                    commands.push(EditCommand::SelectJoint(None));
                }
            }
            None => {
                ui.weak("Click a joint in the viewport.");
            }
        }
        ui.separator();
        points::point_cloud_ui(ui, doc, &self.points, commands);
        ui.separator();
        ui.heading("Keys");
        egui::ScrollArea::vertical()
            .max_height(220.0)
            .show(ui, |ui| {
                for (f, _) in doc.keys.iter() {
                    let selected = doc.view.selected_key == Some(f);
                    if ui
                        .selectable_label(selected, format!("Frame {f}"))
                        .clicked()
                    {
                        commands.push(EditCommand::SelectKey(Some(f)));
                        commands.push(EditCommand::SetPlayhead(f));
                    }
                }
            });
    }

    fn message_ui(&self, ui: &mut egui::Ui, commands: &mut Vec<EditCommand>) {
        let Some(m) = &self.doc.message else {
            return;
        };
        let (fill, text) = if m.is_error {
            (
                Color32::from_rgb(90, 30, 32),
                Color32::from_rgb(255, 200, 196),
            )
        } else {
            (
                Color32::from_rgb(30, 60, 80),
                Color32::from_rgb(210, 235, 255),
            )
        };
        egui::Frame::new()
            .fill(fill)
            .inner_margin(8.0)
            .corner_radius(4.0)
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.colored_label(text, &m.text);
                    if ui.button("Dismiss").clicked() {
                        commands.push(EditCommand::DismissMessage);
                    }
                });
            });
    }
}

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

impl EditorApp {
    /// One frame of the whole UI.
    pub fn frame_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        self.poll_fill();
        let mut commands = Vec::new();

        let now = Instant::now();
        if let Some(prev) = self.last_frame.replace(now)
            && self.doc.view.playing
        {
            let dt = (now - prev).as_secs_f32().min(0.1);
            commands.push(EditCommand::Tick { dt_secs: dt });
        }
        self.shortcuts(&ctx, &mut commands);
        if let Some(path) = ctx.input(|i| {
            i.raw
                .dropped_files
                .first()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
        }) {
            self.begin_import(&path);
        }

        egui::Panel::top("menu").show(ui, |ui| self.menu_ui(ui, &mut commands));
        self.adapt_ui(&ctx);
        self.import_ui(&ctx);
        self.recovery_ui(&ctx);
        self.autosave();
        egui::Panel::bottom("timeline")
            .resizable(false)
            .frame(
                egui::Frame::side_top_panel(ui.style())
                    .inner_margin(egui::Margin::symmetric(10, 8)),
            )
            .show(ui, |ui| {
                timeline::controls_ui(ui, &self.doc, &mut commands);
                ui.add_space(4.0);
                timeline::track_ui(ui, &self.doc, &mut self.timeline, &mut commands);
            });
        egui::Panel::right("inspector")
            .default_size(260.0)
            .show(ui, |ui| self.inspector_ui(ui, &mut commands));
        let pose = viewport::FramePose::of_document(&self.doc);
        let cloud = self.points.frame_points(&self.doc, &pose);
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| {
                self.message_ui(ui, &mut commands);
                viewport::viewport_ui(
                    ui,
                    &self.doc,
                    &mut self.viewport,
                    self.gpu,
                    &pose,
                    &cloud,
                    &mut commands,
                );
            });

        self.apply_all(commands);
        if self.doc.view.playing {
            ctx.request_repaint();
        } else {
            self.last_frame = None;
        }
    }
}

/// Numeric pose editing of joint `j` at the playhead: its local rotation as Z·Y·X Euler angles
/// and, for the root, its position. A change keys the pose there; dragging a value is one undo
/// step.
fn pose_fields_ui(ui: &mut egui::Ui, doc: &Document, j: usize, commands: &mut Vec<EditCommand>) {
    let frame = doc.view.playhead;
    let pose = doc
        .keys
        .get(frame)
        .cloned()
        .unwrap_or_else(|| doc.pose_at(frame));
    let Some(&q) = pose.rot_local.get(j) else {
        return;
    };
    let (z, y, x) = q.to_euler(glam::EulerRot::ZYX);
    let mut angles = [x, y, z].map(f32::to_degrees);
    let mut root = pose.root_pos.to_array();
    let mut changed = false;
    let mut field = |ui: &mut egui::Ui, value: &mut f32, label: &str, speed: f64, suffix: &str| {
        let name = ui.label(label);
        let response = ui
            .add(
                egui::DragValue::new(value)
                    .speed(speed)
                    .max_decimals(3)
                    .suffix(suffix),
            )
            .labelled_by(name.id);
        if response.drag_started() {
            commands.push(EditCommand::BeginGroup);
        }
        changed |= response.changed();
        response.drag_stopped()
    };
    let mut ended = false;
    ui.label(if doc.keys.contains(frame) {
        "Pose at this key"
    } else {
        "Pose here (editing makes a key)"
    });
    egui::Grid::new("pose fields")
        .num_columns(6)
        .show(ui, |ui| {
            for (i, axis) in ["rot x", "rot y", "rot z"].iter().enumerate() {
                ended |= field(ui, &mut angles[i], axis, 0.5, "°");
            }
            ui.end_row();
            if j == 0 {
                for (i, axis) in ["pos x", "pos y", "pos z"].iter().enumerate() {
                    ended |= field(ui, &mut root[i], axis, 0.005, " m");
                }
                ui.end_row();
            }
        });
    if changed {
        let [x, y, z] = angles.map(f32::to_radians);
        commands.push(EditCommand::PoseJoint {
            joint: j,
            rot_local: glam::Quat::from_euler(glam::EulerRot::ZYX, z, y, x),
            root_pos: (j == 0).then(|| glam::Vec3::from_array(root)),
        });
    }
    if ended {
        commands.push(EditCommand::EndGroup);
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
    let joint = crate::core::Joint {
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

/// A document for an imported file with the default choices: its first clip keyed every 10
/// frames (see [`document_from_import`]).
pub fn document_from_motion(motion: &backend::Motion) -> Result<Document, String> {
    document_from_import(motion, &import::ImportChoice::default())
}

/// A document for an imported file: the chosen clip (resampled to 30 fps when faster, the rate
/// the learned in-betweener works at) keyed every N frames with the clip kept as ground truth,
/// or the rest pose when N is 0 or the file has no motion.
pub fn document_from_import(
    motion: &backend::Motion,
    choice: &import::ImportChoice,
) -> Result<Document, String> {
    let skeleton = motion.skeleton.clone();
    let n = skeleton.len();
    let name = motion
        .source
        .file_name()
        .map_or("imported".to_owned(), |f| f.to_string_lossy().into_owned());
    let mut truth = None;
    let mut note = None;
    let chosen = motion
        .clips
        .get(choice.clip)
        .filter(|_| choice.key_every > 0);
    let (keys, fps) = if let Some(first) = chosen {
        let mut clip = first.clip.clone();
        if clip.fps() > EDIT_FPS + 0.5 {
            note = Some(format!(
                "{name}: resampled from {} to {} fps",
                crate::cli::fmt_fps(clip.fps()),
                crate::cli::fmt_fps(EDIT_FPS)
            ));
            clip = clip.resampled(EDIT_FPS);
        }
        let clip = &clip;
        truth = Some(std::sync::Arc::new(backend::fk_clip(&skeleton, clip)));
        let frames = clip.frames().max(2);
        let mut at: Vec<usize> = (0..clip.frames()).step_by(choice.key_every).collect();
        if clip.frames() > 1 && at.last() != Some(&(clip.frames() - 1)) {
            at.push(clip.frames() - 1);
        }
        let keys = at
            .into_iter()
            .map(|f| {
                (
                    f,
                    Pose {
                        root_pos: clip.root_positions()[f],
                        rot_local: clip.frame_rotations(f).to_vec(),
                    },
                )
            })
            .collect();
        (
            backend::Keyframes::new(frames, n, keys).map_err(|e| e.to_string())?,
            clip.fps(),
        )
    } else {
        let pose = Pose {
            root_pos: skeleton.joint(0).offset,
            rot_local: skeleton.rest_rot_local().to_vec(),
        };
        (
            backend::Keyframes::new(60, n, vec![(0, pose)]).map_err(|e| e.to_string())?,
            30.0,
        )
    };
    let mut doc = Document::new(name, skeleton, keys, fps);
    doc.source = Some(motion.source.clone());
    if let backend::Origin::Gltf(file) = &motion.origin
        && !file.mesh.is_empty()
    {
        doc.mesh = Some(std::sync::Arc::new(file.mesh.clone()));
    }
    doc.ground_truth = truth.filter(|t| t.frames() == doc.frames());
    if let Some(text) = note {
        doc.message = Some(Message {
            is_error: false,
            text,
        });
    }
    Ok(doc)
}

/// Frame rate imported clips faster than this are resampled to.
pub const EDIT_FPS: f32 = 30.0;
