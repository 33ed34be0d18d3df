//! What a skeleton-or-clip argument may name: a motion file (BVH, GLB, glTF), a project
//! (`.inbetween.json`), or `default`, the bundled character. The last two carry keys, which
//! `interpolate` uses when no other keys are given; as a clip they are their keys filled with
//! the cubic baseline.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use inbetween_core::interp::{FillMethod, Keyframes};
use inbetween_io::project::{Project, is_project};
use inbetween_io::{LoadOptions, Motion, load_motion};

/// The argument that names the bundled character.
pub const DEFAULT_CHARACTER: &str = "default";

/// Keys that came with an input.
#[derive(Clone, Debug)]
pub struct InputKeys {
    pub keys: Keyframes,
    pub fps: f32,
    /// The project's fill method (cubic for the bundled character).
    pub method: FillMethod,
}

/// A loaded input.
#[derive(Clone, Debug)]
pub struct Input {
    pub motion: Motion,
    pub keys: Option<InputKeys>,
}

/// Whether `path` is the word `default`.
#[must_use]
pub fn is_default_character(path: &Path) -> bool {
    path.as_os_str() == DEFAULT_CHARACTER
}

/// Loads a motion file, a project or the bundled character.
pub fn load_input(path: &Path, opts: &LoadOptions) -> anyhow::Result<Input> {
    let (name, source, skeleton, keys) = if is_default_character(path) {
        let c = inbetween_io::character::default_character()
            .context("the bundled character is broken")?;
        let keys = InputKeys {
            keys: c.keys,
            fps: c.fps,
            method: FillMethod::Cubic,
        };
        (
            c.demo_name,
            PathBuf::from(DEFAULT_CHARACTER),
            c.skeleton,
            keys,
        )
    } else if is_project(path) {
        let p = Project::read(path)?;
        let keys = InputKeys {
            keys: p.keys,
            fps: p.fps,
            method: p.method,
        };
        (p.name, path.to_path_buf(), p.skeleton, keys)
    } else {
        return Ok(Input {
            motion: load_motion(path, opts)?,
            keys: None,
        });
    };
    let motion = Motion::from_keys(source, &name, skeleton, &keys.keys, keys.fps)
        .with_context(|| format!("filling the keys of {}", path.display()))?;
    Ok(Input {
        motion,
        keys: Some(keys),
    })
}

/// Prints what the reader warned of (on stderr, `warning: FILE: …`): a file that reads with
/// something odd in it must not read silently.
pub fn print_warnings(motion: &Motion) {
    for w in &motion.info.warnings {
        eprintln!("warning: {}: {w}", motion.source.display());
    }
}

/// [`load_input`]'s motion alone.
pub fn load_any(path: &Path, opts: &LoadOptions) -> anyhow::Result<Motion> {
    Ok(load_input(path, opts)?.motion)
}
