//! The editor: an eframe (wgpu) shell over the motion core.
//!
//! Data flow, once per UI frame: the [`fill`] worker's finished fills and found models go to the
//! [`Document`] (neither is an edit); the panels ([`timeline`], [`viewport`], [`inspector`],
//! [`menus`] and the others) read the document and the [`View`] it is looked at with and push
//! [`Command`]s (edits, view changes, the clipboard) and [`AppCommand`]s (files and the app's
//! windows), both from [`command`], the one module besides the document and the view that the
//! panels share. [`EditorApp::apply_all`] hands the edits to [`Document::apply`] (undoable; a new
//! fill is requested from the worker if the document's revision moved) and the view changes to
//! [`View::apply`] (never undone); [`EditorApp::carry_out`] does the rest, exports on a thread of
//! their own. Only this file names the [`app`] module: no panel imports it, and the benchmarks,
//! which drive the whole app as the window does, take [`EditorApp`] from here.

pub mod adapt;
pub mod app;
pub mod backend;
pub mod bench;
pub mod bodymap;
pub mod camera;
pub mod clipboard;
pub mod command;
pub mod dialogs;
pub mod document;
pub mod dopesheet;
pub mod error;
pub mod fill;
pub mod gizmo;
pub mod graph;
pub mod ik;
pub mod import;
pub mod inspector;
pub mod menus;
pub mod outliner;
pub mod points;
pub mod project;
pub mod recent;
pub mod recovery;
pub mod render;
pub mod timeline;
pub mod view;
pub mod viewport;

use eframe::egui;

pub use app::{APP_NAME, EditorApp};
pub use command::{AppCommand, Command};
pub use dialogs::{Answer, DialogKind, FileDialogs, InAppDialog, RfdDialogs, ScriptedDialogs};
pub use document::{Document, EditCommand, Message};
pub use error::EditorError;
pub use import::{EDIT_FPS, document_from_import, document_from_motion};
pub use view::{CharacterDisplay, CompareWith, View, ViewCommand};

/// The window's options. Ctrl+C, Ctrl+X and Ctrl+V arrive as plain keys
/// (`clipboard_shortcuts: false`): the window system would turn Ctrl+V into a paste of the
/// system clipboard's text, and send nothing at all while that clipboard holds no text, yet key
/// and pose paste use the editor's own clipboard. [`menus::shortcuts`] hands the three keys back
/// to the system clipboard while a text field has the keyboard.
#[must_use]
pub fn native_options() -> eframe::NativeOptions {
    eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(APP_NAME)
            .with_inner_size([1440.0, 900.0])
            .with_min_inner_size([800.0, 500.0])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        clipboard_shortcuts: false,
        ..Default::default()
    }
}

/// Opens the editor window on the bundled character.
pub fn run(open: Option<std::path::PathBuf>) -> anyhow::Result<()> {
    let options = native_options();
    eframe::run_native(
        APP_NAME,
        options,
        Box::new(move |cc| {
            let mut app = EditorApp::new(cc, Box::new(RfdDialogs::new()));
            if let Some(path) = &open {
                app.begin_import(path);
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("could not open the editor window: {e}"))
}
