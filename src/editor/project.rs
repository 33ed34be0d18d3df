//! Project files: the document as readable JSON (the skeleton embedded, the keys in the keyframe
//! JSON of `io::keys`, the fill method and where the character came from), saved atomically;
//! and the autosave to a recovery file that is offered back after a crash.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::document::Document;
use crate::io::keys::{keys_to_json, parse_keys};
use crate::learn::train::SkeletonRecord;

/// The format tag of a project file.
pub const PROJECT_FORMAT: &str = "inbetween-project-v1";
/// The extension of project files.
pub const PROJECT_EXTENSION: &str = "inbetween.json";

#[derive(Serialize, Deserialize)]
struct ProjectFile {
    format: String,
    name: String,
    /// The file the character came from, if any (the skeleton below is what counts).
    source: Option<PathBuf>,
    skeleton: SkeletonRecord,
    interpolator: String,
    /// The keys in the keyframe JSON format (README, "Keyframe JSON").
    keys: serde_json::Value,
}

/// Whether `path` names a project file.
#[must_use]
pub fn is_project(path: &Path) -> bool {
    path.to_string_lossy().ends_with(PROJECT_EXTENSION)
}

/// The document as project JSON.
pub fn project_json(doc: &Document) -> Result<String, String> {
    let keys = keys_to_json(&doc.keys, &doc.skeleton, doc.fps).map_err(|e| e.to_string())?;
    let file = ProjectFile {
        format: PROJECT_FORMAT.into(),
        name: doc.name.clone(),
        source: doc.source.clone(),
        skeleton: SkeletonRecord::of(&doc.skeleton),
        interpolator: doc.interpolator.clone(),
        keys: serde_json::from_str(&keys).map_err(|e| e.to_string())?,
    };
    serde_json::to_string_pretty(&file).map_err(|e| e.to_string())
}

/// Writes the document to `path` atomically (a full disk leaves the old file whole).
pub fn save_project(doc: &Document, path: &Path) -> Result<(), String> {
    let text = project_json(doc)?;
    crate::io::write_atomic(path, text.as_bytes())
        .map_err(|e| format!("could not save {}: {e}", path.display()))
}

/// Reads a project file into a new document.
pub fn load_project(path: &Path) -> Result<Document, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let file: ProjectFile = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a project file: {e}", path.display()))?;
    if file.format != PROJECT_FORMAT {
        return Err(format!(
            "{}: format `{}`, expected `{PROJECT_FORMAT}`",
            path.display(),
            file.format
        ));
    }
    let skeleton = file
        .skeleton
        .skeleton()
        .map_err(|e| format!("{}: skeleton: {e}", path.display()))?;
    let keys_text = serde_json::to_string(&file.keys).map_err(|e| e.to_string())?;
    let keys = parse_keys(&keys_text, &skeleton, &path.display().to_string())
        .map_err(|e| e.to_string())?;
    let mut doc = Document::new(file.name, skeleton, keys.keys, keys.fps);
    doc.source = file.source;
    if doc.methods().contains(&file.interpolator.as_str()) {
        doc.interpolator = file.interpolator;
    }
    Ok(doc)
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::editor::character::default_character;
    use crate::editor::document::EditCommand;

    #[test]
    fn a_project_round_trips_and_a_broken_one_is_an_error() {
        let dir = std::env::temp_dir().join(format!("inbetween-project-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let mut doc = Document::from_character(default_character().expect("bundled"));
        doc.apply(EditCommand::SetPlayhead(3));
        doc.apply(EditCommand::AddKeyAtPlayhead);
        let path = dir.join(format!("wave.{PROJECT_EXTENSION}"));
        save_project(&doc, &path).expect("save");
        assert!(is_project(&path));
        let back = load_project(&path).expect("load");
        assert_eq!(back.keys.key_frames(), doc.keys.key_frames());
        assert_eq!(back.skeleton.fingerprint(), doc.skeleton.fingerprint());
        assert_eq!(back.interpolator, doc.interpolator);
        for (t, pose) in doc.keys.iter() {
            let other = back.keys.get(t).expect("same key");
            assert!((other.root_pos - pose.root_pos).length() < 1e-5);
        }
        std::fs::write(&path, "{ not json").expect("write");
        assert!(
            load_project(&path)
                .expect_err("broken")
                .contains("not a project file")
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
