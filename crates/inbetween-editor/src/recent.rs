//! Recent files: the last files opened or saved, newest first, kept between sessions in
//! `$INBETWEEN_RECENT`, else `recent.json` in the user's data folder.

use std::path::{Path, PathBuf};

/// How many recent files are kept.
const KEEP: usize = 10;

/// The recent files and where they are kept (`None`: nowhere, as in tests).
#[derive(Clone, Debug, Default)]
pub struct RecentFiles {
    pub store: Option<PathBuf>,
    files: Vec<PathBuf>,
}

/// Where the list is kept by default.
#[must_use]
pub fn recent_store() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("INBETWEEN_RECENT") {
        return Some(PathBuf::from(p));
    }
    let data = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))?;
    Some(data.join("inbetween").join("recent.json"))
}

impl RecentFiles {
    /// The list kept in `store`, without files that are gone (empty when the list is missing or
    /// unreadable).
    #[must_use]
    pub fn load(store: Option<PathBuf>) -> Self {
        let files = store
            .as_ref()
            .and_then(|p| std::fs::read_to_string(p).ok())
            .and_then(|text| serde_json::from_str::<Vec<PathBuf>>(&text).ok())
            .unwrap_or_default()
            .into_iter()
            .filter(|p| p.exists())
            .collect();
        Self { store, files }
    }

    /// Newest first.
    #[must_use]
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Puts `path` first and keeps the list (a failed write only loses the list).
    pub fn push(&mut self, path: &Path) {
        let path = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        self.files.retain(|p| *p != path);
        self.files.insert(0, path);
        self.files.truncate(KEEP);
        if let Some(store) = &self.store {
            if let Some(dir) = store.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            if let Ok(text) = serde_json::to_string_pretty(&self.files) {
                let _ = inbetween_io::write_atomic(store, text.as_bytes());
            }
        }
    }

    /// The folder of the newest file, else the working folder: where dialogs start.
    #[must_use]
    pub fn folder(&self) -> PathBuf {
        self.files
            .first()
            .and_then(|p| p.parent())
            .map(Path::to_path_buf)
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_else(|| PathBuf::from("."))
    }
}

impl RecentFiles {
    /// Where a save starts: the folder of the newest project among the recent files, else the
    /// working folder. Never the folder of a motion that was only read: that is often a data
    /// set's, where nothing of the user's belongs.
    #[must_use]
    pub fn save_folder(&self) -> PathBuf {
        self.files
            .iter()
            .find(|p| inbetween_io::project::is_project(p))
            .and_then(|p| p.parent())
            .map(Path::to_path_buf)
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_else(|| PathBuf::from("."))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newest_first_without_repeats_and_kept_between_sessions() {
        let dir = std::env::temp_dir().join(format!("inbetween-recent-{}", std::process::id()));
        let store = dir.join("recent.json");
        let mut recent = RecentFiles::load(Some(store.clone()));
        assert!(recent.files().is_empty());
        std::fs::create_dir_all(&dir).expect("dir");
        for name in ["a.bvh", "b.glb", "a.bvh"] {
            std::fs::write(dir.join(name), "").expect("file");
            recent.push(&dir.join(name));
        }
        assert_eq!(recent.files(), &[dir.join("a.bvh"), dir.join("b.glb")]);
        assert_eq!(recent.folder(), dir);
        let again = RecentFiles::load(Some(store.clone()));
        assert_eq!(again.files(), recent.files());
        std::fs::remove_file(dir.join("b.glb")).expect("remove");
        assert_eq!(RecentFiles::load(Some(store)).files(), &[dir.join("a.bvh")]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
