//! Body maps on disk: a map file the user writes or edits (JSON), and the maps the editor keeps
//! per skeleton, in a `body-maps` folder of the user's model store, named by the skeleton's
//! fingerprint, where the editor finds them when it next opens the skeleton, as do fills and Adapt.

use std::path::{Path, PathBuf};

use thiserror::Error;

use inbetween_core::Skeleton;
use inbetween_core::body_map::BodyMap;

/// The folder of a model store that holds body maps.
pub const BODY_MAPS_DIR: &str = "body-maps";

/// Why a body map file could not be read or written.
#[derive(Debug, Error)]
pub enum BodyMapFileError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is not a body map: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
}

/// Reads a body map file.
pub fn read_body_map(path: &Path) -> Result<BodyMap, BodyMapFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| BodyMapFileError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| BodyMapFileError::Json {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes a body map file (pretty JSON), making its folder.
pub fn write_body_map(path: &Path, map: &BodyMap) -> Result<(), BodyMapFileError> {
    let io = |source| BodyMapFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let text = serde_json::to_string_pretty(map).map_err(|source| BodyMapFileError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    std::fs::write(path, text + "\n").map_err(io)
}

/// Where `store` keeps the map of the skeleton with `fingerprint`.
#[must_use]
pub fn stored_map_path(store: &Path, fingerprint: &str) -> PathBuf {
    let safe: String = fingerprint
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    store.join(BODY_MAPS_DIR).join(format!("{safe}.json"))
}

/// The map `store` keeps for `skeleton`, if any. A file there for another skeleton (edited by
/// hand) is not this skeleton's map and is left alone.
pub fn load_stored(store: &Path, skeleton: &Skeleton) -> Result<Option<BodyMap>, BodyMapFileError> {
    let path = stored_map_path(store, &skeleton.fingerprint());
    if !path.is_file() {
        return Ok(None);
    }
    let map = read_body_map(&path)?;
    Ok((map.fingerprint == skeleton.fingerprint()).then_some(map))
}

/// Keeps `map` in `store` for its skeleton; returns the file.
pub fn save_stored(store: &Path, map: &BodyMap) -> Result<PathBuf, BodyMapFileError> {
    let path = stored_map_path(store, &map.fingerprint);
    write_body_map(&path, map)?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_core::Anatomy;
    use inbetween_core::fixtures::test_humanoid;

    #[test]
    fn a_stored_map_comes_back_for_its_skeleton_only() {
        let dir = std::env::temp_dir().join(format!("inbetween-body-maps-{}", std::process::id()));
        let s = test_humanoid();
        let a = Anatomy::analyse(&s).expect("a body");
        let map = BodyMap::from_anatomy(&s, &a);
        assert_eq!(load_stored(&dir, &s).expect("no error"), None);
        let path = save_stored(&dir, &map).expect("saved");
        assert!(path.starts_with(dir.join(BODY_MAPS_DIR)));
        assert_eq!(load_stored(&dir, &s).expect("read"), Some(map.clone()));
        let other = s.scaled(1.1);
        assert_eq!(load_stored(&dir, &other).expect("no error"), None);
        std::fs::write(&path, "{ not json").expect("write");
        let err = load_stored(&dir, &s).expect_err("broken");
        assert!(err.to_string().contains("is not a body map"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
