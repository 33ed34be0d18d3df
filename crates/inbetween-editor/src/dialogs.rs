//! File dialogs behind a trait, so that tests never open a real one.

use std::path::PathBuf;

/// Asks the user for files.
pub trait FileDialogs {
    /// A motion file to open (`.bvh`, `.glb`, `.gltf`); `None` when cancelled.
    fn pick_motion(&mut self) -> Option<PathBuf>;
    /// Where to save an export with the given extension (`bvh` or `glb`); `None` when cancelled.
    fn save_export(&mut self, extension: &str, suggested_name: &str) -> Option<PathBuf>;
    /// A folder of source clips (for adapting a model); `None` when cancelled.
    fn pick_folder(&mut self) -> Option<PathBuf>;
}

/// The real dialogs (rfd: XDG portal or zenity on Linux).
#[derive(Debug, Default)]
pub struct RfdDialogs;

impl FileDialogs for RfdDialogs {
    fn pick_motion(&mut self) -> Option<PathBuf> {
        rfd::FileDialog::new()
            .set_title("Open a character or motion")
            .add_filter(
                "Motion (BVH, glTF) or project",
                &["bvh", "glb", "gltf", "json"],
            )
            .add_filter("All files", &["*"])
            .pick_file()
    }

    fn save_export(&mut self, extension: &str, suggested_name: &str) -> Option<PathBuf> {
        rfd::FileDialog::new()
            .set_title("Export the filled clip")
            .add_filter(extension.to_uppercase(), &[extension])
            .set_file_name(format!("{suggested_name}.{extension}"))
            .save_file()
    }

    fn pick_folder(&mut self) -> Option<PathBuf> {
        rfd::FileDialog::new()
            .set_title("Choose a folder of source clips (BVH, glTF)")
            .pick_folder()
    }
}

/// Scripted answers, for tests.
#[derive(Debug, Default)]
pub struct ScriptedDialogs {
    pub open: Vec<PathBuf>,
    pub save: Vec<PathBuf>,
    pub folders: Vec<PathBuf>,
}

impl FileDialogs for ScriptedDialogs {
    fn pick_motion(&mut self) -> Option<PathBuf> {
        self.open.pop()
    }

    fn save_export(&mut self, _extension: &str, _suggested_name: &str) -> Option<PathBuf> {
        self.save.pop()
    }

    fn pick_folder(&mut self) -> Option<PathBuf> {
        self.folders.pop()
    }
}
