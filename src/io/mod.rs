//! File formats. Every importer converts into the core's conventions (Y up, +Z forward, metres)
//! once, at the boundary; every exporter converts back.

pub mod bvh;
pub mod gltf;
pub mod keys;

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::core::{Clip, Skeleton};

/// One animation of a loaded file.
#[derive(Clone, Debug)]
pub struct NamedClip {
    pub name: String,
    pub clip: Clip,
}

/// What an importer found out and decided, to show the user.
#[derive(Clone, Debug, Default)]
pub struct ImportInfo {
    /// `BVH`, `glTF` or `GLB`.
    pub format: &'static str,
    /// Name of the unit (`cm`, `cmu`, …) or a number.
    pub units: String,
    pub metres_per_unit: f32,
    pub units_guessed: bool,
    pub standing_height_m: f32,
    /// How the file's axes were converted, in words.
    pub axes: String,
    pub warnings: Vec<String>,
}

/// A skeleton and its motion from any supported file.
#[derive(Clone, Debug)]
pub struct Motion {
    pub source: PathBuf,
    pub skeleton: Skeleton,
    /// BVH: zero or one clip; glTF: one per animation.
    pub clips: Vec<NamedClip>,
    pub info: ImportInfo,
}

/// How to read a file.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Metres per file unit; guessed when `None`.
    pub metres_per_unit: Option<f32>,
    /// glTF: rate to sample animations at (default 30); BVH: overrides the header's frame time.
    pub fps: Option<f32>,
}

/// Why a file could not be loaded.
#[derive(Debug, Error)]
pub enum LoadError {
    #[error("{path}: unsupported file type (expected .bvh, .glb or .gltf)")]
    UnknownFormat { path: PathBuf },
}

/// Loads a BVH or glTF file by its extension.
pub fn load_motion(path: &Path, opts: &LoadOptions) -> Result<Motion, LoadError> {
    let _ = opts;
    Err(LoadError::UnknownFormat {
        path: path.to_path_buf(),
    })
}
