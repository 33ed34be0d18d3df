//! The editor's errors: what went wrong with a file or an import, typed, shown to the user as a
//! message (their `Display`) and never as a panic.

use std::path::PathBuf;

use thiserror::Error;

/// Why a file could not be opened, imported or saved. The sources are boxed: they are large and
/// these travel through every `Result` of the file code.
#[derive(Debug, Error)]
pub enum EditorError {
    #[error("could not open {}: {source}", path.display())]
    Open {
        path: PathBuf,
        #[source]
        source: Box<inbetween_io::LoadError>,
    },
    #[error(transparent)]
    Project(Box<inbetween_io::project::ProjectError>),
    #[error("could not save {}: {source}", path.display())]
    Save {
        path: PathBuf,
        #[source]
        source: Box<inbetween_io::project::ProjectError>,
    },
    #[error("the keys of the import: {0}")]
    Keys(#[from] inbetween_core::interp::KeyError),
    #[error("the motion of the import: {0}")]
    Limit(#[from] inbetween_core::limits::LimitError),
    #[error("{} has no clip {clip} any more", path.display())]
    NoClip { path: PathBuf, clip: usize },
    #[error("{} no longer holds this skeleton", path.display())]
    OtherSkeleton { path: PathBuf },
    #[error("{} gives {found} frames, the clip has {frames}", path.display())]
    TruthLength {
        path: PathBuf,
        found: usize,
        frames: usize,
    },
}

impl From<inbetween_io::project::ProjectError> for EditorError {
    fn from(e: inbetween_io::project::ProjectError) -> Self {
        Self::Project(Box::new(e))
    }
}
