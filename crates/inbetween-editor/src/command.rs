//! What the panels, menus and shortcuts ask for, as values the app carries out: [`Command`]s
//! (edits of the document, changes of the view, the clipboard) and [`AppCommand`]s (files, the
//! camera's framing, the app's windows). The panels push them and read nothing else of the app,
//! so that each panel depends on the document, its view and this module only.

use std::path::PathBuf;

use inbetween_io::Format;

use crate::camera::ViewPreset;
use crate::document::{EditCommand, KeyPart};
use crate::view::ViewCommand;

/// What the viewport fits into the view ([`crate::viewport::ViewportState::frame`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Framing {
    /// The selected joint and the bones below it, or the character at the playhead.
    Selection,
    /// Every frame of the clip (the whole path of a walk).
    WholeClip,
}

/// A change the panels and shortcuts ask for, carried out in order: an edit of the document
/// (undoable), a change of the view (never undone), or the clipboard's.
#[derive(Clone, Debug)]
#[must_use]
pub enum Command {
    Edit(EditCommand),
    View(ViewCommand),
    /// Copy the selected key's pose, or the pose at the playhead.
    CopyPose,
    /// Copy parts of keys (the dope sheet's Ctrl+C).
    CopyKeys(Vec<KeyPart>),
    /// Key the copied pose at the playhead.
    PastePose,
    /// Paste the copied keys, the first at the playhead.
    PasteKeys,
    /// Paste what was copied last, keys or a pose (Ctrl+V).
    Paste,
}

impl From<EditCommand> for Command {
    fn from(edit: EditCommand) -> Self {
        Self::Edit(edit)
    }
}

impl From<ViewCommand> for Command {
    fn from(view: ViewCommand) -> Self {
        Self::View(view)
    }
}

/// A file or app action, pushed by the menus and shortcuts.
#[derive(Clone, Debug, PartialEq)]
pub enum AppCommand {
    /// Ask for a file, then open it (the import panel, or a project directly).
    Open,
    /// Open this file.
    OpenPath(PathBuf),
    /// Save the project to its file (Ctrl+S); ask where when it has none yet.
    Save,
    /// Ask where, then save the document as a project.
    SaveAs,
    /// Ask where, then export the filled clip in a format that is written (on a thread, once
    /// the fill is current).
    Export(Format),
    /// Close the window; with unsaved changes, ask first (Save / Don't save / Cancel).
    Quit,
    /// Start again on the bundled character; with unsaved changes, ask first.
    New,
    /// Frame the selection (or the character at the playhead), or the whole clip.
    Frame(Framing),
    /// Front, side, top or perspective.
    SetView(ViewPreset),
    /// Open the Adapt window.
    OpenAdapt,
    /// The Body map panel.
    OpenBodyMap,
}
