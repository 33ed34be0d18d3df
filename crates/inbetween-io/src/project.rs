//! Project files (`.inbetween.json`): a character and its keys as readable JSON — the skeleton
//! embedded, the keys in the keyframe JSON of [`crate::keys`] (with their joints, kinds and
//! per-interval methods), the fill method of intervals that name none, and the file the
//! character came from. The editor saves and opens them; the CLI takes them wherever it takes a
//! skeleton or a clip.

use std::path::{Path, PathBuf};

use inbetween_core::Skeleton;
use inbetween_core::body_map::BodyMap;
use inbetween_core::contacts::ContactsFile;
use inbetween_core::interp::{FillMethod, Keyframes};
use inbetween_core::skeleton::{SkeletonError, SkeletonRecord};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::keys::{KeysError, keys_to_json, parse_keys};

/// The format tag of a project file.
pub const PROJECT_FORMAT: &str = "inbetween-project-v1";
/// The version of the project format this program writes. Files of this version or older
/// (a file without `version` is version 1) load; newer ones are refused with a message.
/// Version 3 added partial keys, key kinds and per-interval methods to the keys (version 2
/// files have none and load as whole keys with the project's method), the contact pass's pins
/// and thresholds, and the body map (older files have neither: detection on, the guessed body).
pub const PROJECT_VERSION: u32 = 3;
/// The extension of project files.
pub const PROJECT_EXTENSION: &str = "inbetween.json";

/// A project: what the editor's document keeps of the user's work.
#[derive(Clone, Debug)]
pub struct Project {
    pub name: String,
    /// The file the character came from, if any (the skeleton is what counts).
    pub source: Option<PathBuf>,
    pub skeleton: Skeleton,
    /// The method of every interval whose key names none ([`inbetween_core::interp::KeyMeta`]).
    pub method: FillMethod,
    pub keys: Keyframes,
    pub fps: f32,
    /// The pins and detection thresholds of the contact pass (`None`: none saved).
    pub contacts: Option<ContactsFile>,
    /// Whether the contact pass holds the feet it finds on the fill.
    pub contacts_auto: bool,
    /// The body map the skeleton is read with, when the user gave one.
    pub body_map: Option<BodyMap>,
    /// How `source` was read when its motion is the ground truth: reading it again so gives
    /// the ground truth back (`None`: no ground truth).
    pub ground_truth: Option<GroundTruthSource>,
}

/// How a source file was read for its motion to be the ground truth, to read it so again.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthSource {
    /// Metres per file unit chosen (`None`: as detected).
    #[serde(default)]
    pub metres_per_unit: Option<f32>,
    /// The frame rate chosen (`None`: the file's).
    #[serde(default)]
    pub fps: Option<f32>,
    /// The file's own heights kept (else the floor found from the feet, at `floor_offset_m`).
    #[serde(default)]
    pub floor_as_in_file: bool,
    #[serde(default)]
    pub floor_offset_m: f32,
    /// Which clip of the file (a glTF animation).
    #[serde(default)]
    pub clip: usize,
}

impl GroundTruthSource {
    /// The options that read the source file as it was read.
    #[must_use]
    pub fn load_options(&self) -> crate::LoadOptions {
        crate::LoadOptions {
            metres_per_unit: self.metres_per_unit,
            fps: self.fps,
            floor: if self.floor_as_in_file {
                crate::FloorPlacement::AsInFile
            } else {
                crate::FloorPlacement::FromFeet
            },
            floor_offset_m: self.floor_offset_m,
            ..crate::LoadOptions::default()
        }
    }
}

/// Why a project could not be read or written.
#[derive(Debug, Error)]
pub enum ProjectError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{origin}: not a project file: {source}")]
    Json {
        origin: String,
        source: serde_json::Error,
    },
    #[error("{origin}: format `{found}`, expected `{PROJECT_FORMAT}`")]
    Format { origin: String, found: String },
    #[error(
        "{origin}: a project of format version {found}, newer than this program reads ({PROJECT_VERSION}): open it with a newer Inbetween"
    )]
    Newer { origin: String, found: u32 },
    #[error("{origin}: skeleton: {source}")]
    Skeleton {
        origin: String,
        source: SkeletonError,
    },
    #[error(transparent)]
    Keys(#[from] KeysError),
}

#[derive(Serialize, Deserialize)]
struct ProjectFile {
    format: String,
    /// Absent in version-1 files.
    #[serde(default = "first_version")]
    version: u32,
    name: String,
    source: Option<PathBuf>,
    skeleton: SkeletonRecord,
    interpolator: FillMethod,
    /// The keys in the keyframe JSON format.
    keys: serde_json::Value,
    /// Absent before contacts were saved: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    contacts: Option<ContactsFile>,
    #[serde(default = "contacts_auto_default")]
    contacts_auto: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    body_map: Option<BodyMap>,
    /// Absent before the ground truth was kept: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ground_truth: Option<GroundTruthSource>,
}

fn contacts_auto_default() -> bool {
    true
}

fn first_version() -> u32 {
    1
}

/// Whether `path` names a project file.
#[must_use]
pub fn is_project(path: &Path) -> bool {
    path.to_string_lossy().ends_with(PROJECT_EXTENSION)
}

impl Project {
    /// The project as JSON.
    pub fn to_json(&self) -> Result<String, ProjectError> {
        let json = |source| ProjectError::Json {
            origin: self.name.clone(),
            source,
        };
        let keys = keys_to_json(&self.keys, &self.skeleton, self.fps)?;
        let file = ProjectFile {
            format: PROJECT_FORMAT.into(),
            version: PROJECT_VERSION,
            name: self.name.clone(),
            source: self.source.clone(),
            skeleton: SkeletonRecord::of(&self.skeleton),
            interpolator: self.method,
            keys: serde_json::from_str(&keys).map_err(json)?,
            contacts: self.contacts.clone(),
            contacts_auto: self.contacts_auto,
            body_map: self.body_map.clone(),
            ground_truth: self.ground_truth.clone(),
        };
        serde_json::to_string_pretty(&file).map_err(json)
    }

    /// Reads project JSON; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ProjectError> {
        let json = |source| ProjectError::Json {
            origin: origin.to_string(),
            source,
        };
        let file: ProjectFile = serde_json::from_str(text).map_err(json)?;
        if file.format != PROJECT_FORMAT {
            return Err(ProjectError::Format {
                origin: origin.to_string(),
                found: file.format,
            });
        }
        if file.version > PROJECT_VERSION {
            return Err(ProjectError::Newer {
                origin: origin.to_string(),
                found: file.version,
            });
        }
        let skeleton = file
            .skeleton
            .skeleton()
            .map_err(|source| ProjectError::Skeleton {
                origin: origin.to_string(),
                source,
            })?;
        let keys_text = serde_json::to_string(&file.keys).map_err(json)?;
        let keys = parse_keys(&keys_text, &skeleton, origin)?;
        Ok(Self {
            name: file.name,
            source: file.source,
            skeleton,
            method: file.interpolator,
            keys: keys.keys,
            fps: keys.fps,
            contacts: file.contacts,
            contacts_auto: file.contacts_auto,
            body_map: file.body_map,
            ground_truth: file.ground_truth,
        })
    }

    /// Reads a project file.
    pub fn read(path: &Path) -> Result<Self, ProjectError> {
        let text = std::fs::read_to_string(path).map_err(|source| ProjectError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Writes the project to `path` atomically (a full disk leaves the old file whole).
    pub fn save(&self, path: &Path) -> Result<(), ProjectError> {
        let text = self.to_json()?;
        crate::write_atomic(path, text.as_bytes()).map_err(|source| ProjectError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::character::default_character;

    #[test]
    fn a_project_round_trips_and_a_broken_one_is_an_error() {
        let c = default_character().expect("bundled");
        let project = Project {
            name: c.name,
            source: None,
            skeleton: c.skeleton,
            method: FillMethod::Lerp,
            keys: c.keys,
            fps: c.fps,
            contacts: None,
            contacts_auto: true,
            body_map: None,
            ground_truth: None,
        };
        let back = Project::parse(&project.to_json().expect("json"), "test").expect("parses");
        assert_eq!(back.keys.key_frames(), project.keys.key_frames());
        assert_eq!(back.skeleton.fingerprint(), project.skeleton.fingerprint());
        assert_eq!(back.method, FillMethod::Lerp);
        assert!(
            Project::parse("{ not json", "x.inbetween.json")
                .expect_err("broken")
                .to_string()
                .contains("x.inbetween.json: not a project file")
        );
        let other = project
            .to_json()
            .expect("json")
            .replace(PROJECT_FORMAT, "inbetween-project-v9");
        assert!(matches!(
            Project::parse(&other, "x"),
            Err(ProjectError::Format { .. })
        ));
        assert!(is_project(Path::new("a/b.inbetween.json")));
        // A version-1 file (no `version`) loads; a newer version is refused, saying so.
        let v1 = project
            .to_json()
            .expect("json")
            .replace(&format!("\"version\": {PROJECT_VERSION},"), "");
        assert!(!v1.contains("version"));
        assert!(Project::parse(&v1, "old").is_ok());
        let newer = project.to_json().expect("json").replace(
            &format!("\"version\": {PROJECT_VERSION}"),
            "\"version\": 99",
        );
        let err = Project::parse(&newer, "x").expect_err("newer");
        assert!(matches!(err, ProjectError::Newer { found: 99, .. }));
        assert!(err.to_string().contains("newer Inbetween"));
    }

    #[test]
    fn a_project_keeps_partial_keys_kinds_and_interval_methods() {
        use inbetween_core::interp::KeyKind;
        let c = default_character().expect("bundled");
        let mut keys = c.keys.clone();
        let frames = keys.key_frames();
        keys.set_method_to_next(frames[0], Some(FillMethod::Hold))
            .expect("key");
        keys.set_kind(frames[1], KeyKind::Breakdown).expect("key");
        let pose = keys.get(frames[0]).expect("key").clone();
        keys.remove_joints(frames[1], &[0, 2]).expect("key");
        let free = (0..keys.frames())
            .find(|t| !keys.contains(*t))
            .expect("a free frame");
        keys.insert_joints(free, pose, &[3]).expect("in range");
        let project = Project {
            name: c.name,
            source: None,
            skeleton: c.skeleton,
            method: FillMethod::Cubic,
            keys,
            fps: c.fps,
            contacts: None,
            contacts_auto: false,
            body_map: None,
            ground_truth: None,
        };
        let text = project.to_json().expect("json");
        assert!(text.contains(&format!("\"version\": {PROJECT_VERSION}")));
        let back = Project::parse(&text, "test").expect("parses");
        assert_eq!(back.keys.metas(), project.keys.metas());
        assert_eq!(back.keys.key_frames(), project.keys.key_frames());
        assert_eq!(back.keys.key_joints(free), Some(vec![3]));
        // A version-2 file (whole keys, no per-key fields) still loads.
        let v2 = Project {
            keys: c.keys,
            ..project
        }
        .to_json()
        .expect("json")
        .replace(&format!("\"version\": {PROJECT_VERSION}"), "\"version\": 2");
        let old = Project::parse(&v2, "v2").expect("v2 loads");
        assert!(!old.keys.is_partial());
        // A keyframe method the program does not know is refused with the key's frame.
        let bad = text.replacen(
            "\"method_to_next\": \"hold\"",
            "\"method_to_next\": \"bezier\"",
            1,
        );
        let err = Project::parse(&bad, "bad").expect_err("unknown method");
        assert!(
            err.to_string()
                .contains("`bezier`, which is not a fill method"),
            "{err}"
        );
    }

    #[test]
    fn a_project_keeps_tangents_and_old_projects_load_without() {
        use inbetween_core::interp::{FreeTangent, TangentChannel, TangentMode};
        let c = default_character().expect("bundled");
        let plain = Project {
            name: c.name,
            source: None,
            skeleton: c.skeleton,
            method: FillMethod::Cubic,
            keys: c.keys,
            fps: c.fps,
            contacts: None,
            contacts_auto: false,
            body_map: None,
            ground_truth: None,
        };
        let plain_text = plain.to_json().expect("json");
        assert!(
            !plain_text.contains("tangent"),
            "written as before tangents"
        );
        let old = Project::parse(&plain_text, "old").expect("loads");
        assert!(
            old.keys
                .metas()
                .iter()
                .all(inbetween_core::interp::KeyMeta::has_default_tangents)
        );
        let mut keys = plain.keys.clone();
        let frames = keys.key_frames();
        keys.set_tangent_mode(frames[1], TangentMode::Flat)
            .expect("key");
        keys.set_free_tangent(
            frames[2],
            FreeTangent {
                channel: TangentChannel::Rotation(4),
                velocity: glam::Vec3::new(0.012_345, 0.0, -0.01),
            },
        )
        .expect("held joint");
        let project = Project { keys, ..plain };
        let text = project.to_json().expect("json");
        let back = Project::parse(&text, "test").expect("parses");
        assert_eq!(back.keys.metas(), project.keys.metas());
        // A free tangent that is not a number is refused, not a panic.
        let bad = text.replacen("0.012345,", "1e99,", 1);
        assert_ne!(bad, text);
        let err = Project::parse(&bad, "bad").expect_err("past f32");
        assert!(err.to_string().contains("out of range"), "{err}");
        // So is a tangent for a joint the skeleton does not have.
        let bad = text.replacen(
            "\"Head\": [\n            0.012345",
            "\"Tail\": [0.012345",
            1,
        );
        assert_ne!(bad, text);
        let err = Project::parse(&bad, "bad").expect_err("unknown joint");
        assert!(err.to_string().contains("Tail"), "{err}");
    }
}
