//! The menu bar and the keyboard shortcuts. They only read the document and its view and push
//! commands: [`Command`]s for the document, the view and the clipboard, [`AppCommand`]s for files
//! and the app.

use std::path::PathBuf;

use eframe::egui::{self, Key, KeyboardShortcut, Modifiers};
use inbetween_io::Format;

use crate::camera::ViewPreset;
use crate::clipboard::Clipboard;
use crate::command::{AppCommand, Command, Framing};
use crate::document::{Document, EditCommand, KeyPart, PoseMirror};
use crate::view::{CharacterDisplay, CompareWith, View, ViewCommand};

/// The menu bar: edits go to `commands`, file and app actions to `app`.
#[allow(clippy::too_many_arguments)]
pub fn menu_bar(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    clipboard: &Clipboard,
    recent: &[PathBuf],
    title: &str,
    selected_keys: &[KeyPart],
    commands: &mut Vec<Command>,
    app: &mut Vec<AppCommand>,
) {
    egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| file_menu(ui, recent, app));
        ui.menu_button("Edit", |ui| {
            edit_menu(ui, doc, view, clipboard, selected_keys, commands);
        });
        ui.menu_button("View", |ui| view_menu(ui, doc, view, commands, app));
        ui.menu_button("Model", |ui| {
            if ui.button("Adapt to this character…").clicked() {
                ui.close();
                app.push(AppCommand::OpenAdapt);
            }
            if ui
                .button("Body map…")
                .on_hover_text(
                    "Which joint is the hips, the head, each hand and foot: fix the guess",
                )
                .clicked()
            {
                ui.close();
                app.push(AppCommand::OpenBodyMap);
            }
        });
        ui.separator();
        // The window's title here too: without a window manager there is no title bar.
        ui.label(egui::RichText::new(title).strong())
            .on_hover_text("* : unsaved changes");
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            // Undo/redo as visible buttons too (and AccessKit handles for tests).
            if ui
                .add_enabled(doc.can_redo(), egui::Button::new("Redo"))
                .clicked()
            {
                commands.push(EditCommand::Redo.into());
            }
            if ui
                .add_enabled(doc.can_undo(), egui::Button::new("Undo"))
                .clicked()
            {
                commands.push(EditCommand::Undo.into());
            }
        });
    });
}

fn file_menu(ui: &mut egui::Ui, recent: &[PathBuf], app: &mut Vec<AppCommand>) {
    let item = |text: &str, shortcut: &str| egui::Button::new(text).shortcut_text(shortcut);
    if ui
        .add(egui::Button::new("New"))
        .on_hover_text("Start again on the bundled character")
        .clicked()
    {
        ui.close();
        app.push(AppCommand::New);
    }
    if ui.add(item("Open…", "Ctrl+O")).clicked() {
        ui.close();
        app.push(AppCommand::Open);
    }
    ui.add_enabled_ui(!recent.is_empty(), |ui| {
        ui.menu_button("Open recent", |ui| {
            for path in recent {
                let name = path.file_name().map_or_else(
                    || path.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                );
                if ui
                    .button(name)
                    .on_hover_text(path.display().to_string())
                    .clicked()
                {
                    ui.close();
                    app.push(AppCommand::OpenPath(path.clone()));
                }
            }
        });
    });
    if ui.add(item("Save project", "Ctrl+S")).clicked() {
        ui.close();
        app.push(AppCommand::Save);
    }
    if ui.add(item("Save project as…", "Ctrl+Shift+S")).clicked() {
        ui.close();
        app.push(AppCommand::SaveAs);
    }
    ui.menu_button("Export", |ui| {
        for format in Format::writable() {
            if ui.button(format!("{}…", format.name())).clicked() {
                ui.close();
                app.push(AppCommand::Export(format));
            }
        }
    });
    ui.separator();
    if ui.button("Quit").clicked() {
        app.push(AppCommand::Quit);
    }
}

fn edit_menu(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    clipboard: &Clipboard,
    selected_keys: &[KeyPart],
    commands: &mut Vec<Command>,
) {
    let undo = doc
        .undo_label()
        .map_or("Undo".to_owned(), |l| format!("Undo {l}"));
    if ui
        .add_enabled(
            doc.can_undo(),
            egui::Button::new(undo).shortcut_text("Ctrl+Z"),
        )
        .clicked()
    {
        commands.push(EditCommand::Undo.into());
    }
    let redo = doc
        .redo_label()
        .map_or("Redo".to_owned(), |l| format!("Redo {l}"));
    if ui
        .add_enabled(
            doc.can_redo(),
            egui::Button::new(redo).shortcut_text("Ctrl+Shift+Z"),
        )
        .clicked()
    {
        commands.push(EditCommand::Redo.into());
    }
    ui.separator();
    if ui
        .add(egui::Button::new("Copy pose").shortcut_text("Ctrl+C"))
        .on_hover_text("The selected key's pose, or the pose at the playhead")
        .clicked()
    {
        ui.close();
        commands.push(Command::CopyPose);
    }
    if ui
        .add_enabled(
            clipboard.pose().is_some(),
            egui::Button::new("Paste pose").shortcut_text("Ctrl+V"),
        )
        .on_hover_text("Keys the copied pose at the playhead")
        .clicked()
    {
        ui.close();
        commands.push(Command::PastePose);
    }
    let keys = selected_keys.len();
    if ui
        .add_enabled(
            keys > 0,
            egui::Button::new(format!("Copy {keys} selected keys")).shortcut_text("Ctrl+C"),
        )
        .on_hover_text("The keys selected in the dope sheet")
        .clicked()
    {
        ui.close();
        commands.push(Command::CopyKeys(selected_keys.to_vec()));
    }
    if ui
        .add_enabled(
            clipboard.keys().is_some(),
            egui::Button::new("Paste keys").shortcut_text("Ctrl+V"),
        )
        .on_hover_text("The copied keys, the first at the playhead")
        .clicked()
    {
        ui.close();
        commands.push(Command::PasteKeys);
    }
    if ui
        .add_enabled(
            keys > 0,
            egui::Button::new("Delete selected keys").shortcut_text("Delete"),
        )
        .clicked()
    {
        ui.close();
        commands.push(EditCommand::DeleteKeys(selected_keys.to_vec()).into());
    }
    ui.separator();
    let body = doc.anatomy().is_some();
    ui.add_enabled_ui(body, |ui| {
        ui.menu_button("Mirror pose", |ui| {
            let selected = view.selected_joint();
            for (heading, enabled, joint) in [
                ("Whole pose", true, None),
                ("Selected joint and below", selected.is_some(), selected),
            ] {
                ui.label(egui::RichText::new(heading).weak());
                for mode in PoseMirror::ALL {
                    if ui
                        .add_enabled(enabled, egui::Button::new(mode.label()))
                        .clicked()
                    {
                        ui.close();
                        commands.push(
                            EditCommand::MirrorPose {
                                frame: view.playhead(),
                                mode,
                                joint,
                            }
                            .into(),
                        );
                    }
                }
            }
        })
        .response
        .on_disabled_hover_text("Needs a body with a left and a right side");
    });
}

fn view_menu(
    ui: &mut egui::Ui,
    doc: &Document,
    view: &View,
    commands: &mut Vec<Command>,
    app: &mut Vec<AppCommand>,
) {
    if ui
        .add(egui::Button::new("Frame selection").shortcut_text("F"))
        .on_hover_text("The selected joint, or the character where it stands now")
        .clicked()
    {
        app.push(AppCommand::Frame(Framing::Selection));
    }
    if ui
        .add(egui::Button::new("Frame whole clip").shortcut_text("Shift+F"))
        .clicked()
    {
        app.push(AppCommand::Frame(Framing::WholeClip));
    }
    ui.menu_button("Camera", |ui| {
        for (preset, key) in [
            (ViewPreset::Perspective, "5"),
            (ViewPreset::Front, "1"),
            (ViewPreset::Side, "3"),
            (ViewPreset::Top, "7"),
        ] {
            if ui
                .add(egui::Button::new(preset.label()).shortcut_text(key))
                .clicked()
            {
                app.push(AppCommand::SetView(preset));
            }
        }
    });
    ui.separator();
    let mut onion = view.onion_skin();
    if ui
        .checkbox(&mut onion, "Onion skin (previous and next key)")
        .changed()
    {
        commands.push(ViewCommand::SetOnionSkin(onion).into());
    }
    ui.add_enabled_ui(onion, |ui| {
        ui.horizontal(|ui| {
            let mut every = view.onion_every();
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
                commands.push(ViewCommand::SetOnionEvery(every).into());
            }
        });
    });
    let mut trail = view.motion_trail();
    if ui
        .checkbox(&mut trail, "Motion trail of the selected joint")
        .changed()
    {
        commands.push(ViewCommand::SetMotionTrail(trail).into());
    }
    let mut ab = view.compare_lerp();
    if ui
        .checkbox(&mut ab, "Compare with LERP (A/B overlay)")
        .changed()
    {
        commands.push(ViewCommand::SetCompareLerp(ab).into());
    }
    ui.menu_button("A/B side by side", |ui| {
        let current = view.side_by_side();
        if ui.radio(current.is_none(), "Off").clicked() {
            commands.push(ViewCommand::SetSideBySide(None).into());
        }
        if ui
            .radio(current == Some(CompareWith::Lerp), "Fill | LERP")
            .clicked()
        {
            commands.push(ViewCommand::SetSideBySide(Some(CompareWith::Lerp)).into());
        }
        if ui
            .add_enabled(
                doc.ground_truth().is_some(),
                egui::RadioButton::new(
                    current == Some(CompareWith::GroundTruth),
                    "Fill | ground truth",
                ),
            )
            .clicked()
        {
            commands.push(ViewCommand::SetSideBySide(Some(CompareWith::GroundTruth)).into());
        }
    });
    if doc.mesh().is_some() {
        ui.separator();
        for display in CharacterDisplay::ALL {
            if ui
                .radio(view.display() == display, display.label())
                .clicked()
            {
                commands.push(ViewCommand::SetDisplay(display).into());
            }
        }
    }
    let mut ghost = view.show_ground_truth();
    if ui
        .add_enabled(
            doc.ground_truth().is_some(),
            egui::Checkbox::new(&mut ghost, "Ground-truth ghost"),
        )
        .changed()
    {
        commands.push(ViewCommand::SetShowGroundTruth(ghost).into());
    }
}

/// The keyboard shortcuts: edits go to `commands`, app actions to `app`.
pub fn shortcuts(
    ctx: &egui::Context,
    doc: &Document,
    view: &View,
    selected_keys: &[KeyPart],
    commands: &mut Vec<Command>,
    app: &mut Vec<AppCommand>,
) {
    file_and_history_shortcuts(ctx, commands, app);
    if ctx.egui_wants_keyboard_input() {
        text_field_clipboard(ctx);
        return;
    }
    editor_clipboard(ctx, selected_keys, commands);
    plain_key_shortcuts(ctx, doc, view, selected_keys, commands, app);
}

/// Save, save as and open; undo and redo.
fn file_and_history_shortcuts(
    ctx: &egui::Context,
    commands: &mut Vec<Command>,
    app: &mut Vec<AppCommand>,
) {
    let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    let redo_y = KeyboardShortcut::new(Modifiers::COMMAND, Key::Y);
    let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
    let save_as = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::S);
    let save = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
    let open = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
    ctx.input_mut(|i| {
        if i.consume_shortcut(&save_as) {
            app.push(AppCommand::SaveAs);
        } else if i.consume_shortcut(&save) {
            app.push(AppCommand::Save);
        }
        if i.consume_shortcut(&open) {
            app.push(AppCommand::Open);
        }
    });
    ctx.input_mut(|i| {
        if i.consume_shortcut(&redo) || i.consume_shortcut(&redo_y) {
            commands.push(EditCommand::Redo.into());
        } else if i.consume_shortcut(&undo) {
            commands.push(EditCommand::Undo.into());
        }
    });
}

/// A text field has the keyboard: the clipboard keys arrive as plain keys (see
/// `native_options`), so they are handed to the system clipboard for that field.
fn text_field_clipboard(ctx: &egui::Context) {
    let copy = KeyboardShortcut::new(Modifiers::COMMAND, Key::C);
    let cut = KeyboardShortcut::new(Modifiers::COMMAND, Key::X);
    let paste = KeyboardShortcut::new(Modifiers::COMMAND, Key::V);
    let requests = ctx.input_mut(|i| {
        [
            (
                i.consume_shortcut(&copy),
                egui::ViewportCommand::RequestCopy,
            ),
            (i.consume_shortcut(&cut), egui::ViewportCommand::RequestCut),
            (
                i.consume_shortcut(&paste),
                egui::ViewportCommand::RequestPaste,
            ),
        ]
    });
    for (pressed, request) in requests {
        if pressed {
            ctx.send_viewport_cmd(request);
        }
    }
}

/// Ctrl+C / Ctrl+V copy and paste through the editor's own clipboard, whatever the system
/// clipboard holds. With keys selected in the dope sheet, Ctrl+C copies those keys; Ctrl+V
/// pastes whatever was copied last.
fn editor_clipboard(ctx: &egui::Context, selected_keys: &[KeyPart], commands: &mut Vec<Command>) {
    let copy = KeyboardShortcut::new(Modifiers::COMMAND, Key::C);
    let paste = KeyboardShortcut::new(Modifiers::COMMAND, Key::V);
    ctx.input_mut(|i| {
        if i.consume_shortcut(&copy) {
            commands.push(if selected_keys.is_empty() {
                Command::CopyPose
            } else {
                Command::CopyKeys(selected_keys.to_vec())
            });
        }
        if i.consume_shortcut(&paste) {
            commands.push(Command::Paste);
        }
    });
}

/// Playback, keys, the play range, framing and view presets on keys without modifiers (and
/// Shift+F).
fn plain_key_shortcuts(
    ctx: &egui::Context,
    doc: &Document,
    view: &View,
    selected_keys: &[KeyPart],
    commands: &mut Vec<Command>,
    app: &mut Vec<AppCommand>,
) {
    ctx.input_mut(|i| {
        if i.consume_key(Modifiers::SHIFT, Key::F) {
            app.push(AppCommand::Frame(Framing::WholeClip));
        }
        let mut key = |k| i.consume_key(Modifiers::NONE, k);
        if key(Key::Space) {
            commands.push(ViewCommand::SetPlaying(!view.playing()).into());
        }
        if key(Key::ArrowLeft) {
            commands.push(ViewCommand::Step(-1).into());
        }
        if key(Key::ArrowRight) {
            commands.push(ViewCommand::Step(1).into());
        }
        if key(Key::Home) {
            commands.push(ViewCommand::SetPlayhead(0).into());
        }
        if key(Key::End) {
            commands.push(ViewCommand::SetPlayhead(doc.frames() - 1).into());
        }
        let at = view.playhead();
        if key(Key::K) {
            commands.push(EditCommand::AddKey { frame: at }.into());
        }
        // I and O: the play range's in and out at the playhead.
        let (a, b) = view.play_range(doc.frames());
        if key(Key::I) {
            commands.push(ViewCommand::SetPlayRange(Some((at, b.max(at)))).into());
        }
        if key(Key::O) {
            commands.push(ViewCommand::SetPlayRange(Some((a.min(at), at))).into());
        }
        if key(Key::F) {
            app.push(AppCommand::Frame(Framing::Selection));
        }
        for (k, preset) in [
            (Key::Num1, ViewPreset::Front),
            (Key::Num3, ViewPreset::Side),
            (Key::Num7, ViewPreset::Top),
            (Key::Num5, ViewPreset::Perspective),
        ] {
            if key(k) {
                app.push(AppCommand::SetView(preset));
            }
        }
        if key(Key::Delete) || key(Key::Backspace) {
            if !selected_keys.is_empty() {
                commands.push(EditCommand::DeleteKeys(selected_keys.to_vec()).into());
            } else if let Some(frame) = doc.selected_key() {
                commands.push(EditCommand::DeleteKey { frame }.into());
            }
        }
    });
}
