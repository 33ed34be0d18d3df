//! glTF 2.0 import and export: a skinned character's skeleton and animations in, our clips out.
//! Import: bytes → `container` (GLB chunks, JSON, buffers, checked accessor reads) → `import`
//! (skin → [`Skeleton`], each animation → [`Clip`]); `export` writes a clip back as a GLB animation.

mod container;
mod export;
mod import;
mod mesh;
mod nodes;

use std::path::{Path, PathBuf};

use glam::{DMat4, DVec3, Vec3};
use thiserror::Error;

use inbetween_core::clip::ClipError;
use inbetween_core::skeleton::SkeletonError;
use inbetween_core::{Clip, Skeleton};

pub use export::{save_glb, write_glb};
pub use mesh::{CharacterMesh, MAX_SKIN_JOINTS, MeshPrimitive, skin_positions, skinning_matrices};

/// Frame rate at which animations are sampled unless told otherwise.
pub const DEFAULT_SAMPLE_FPS: f32 = 30.0;

/// How to read a glTF file.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfImportOptions {
    /// Frames per second at which every animation is sampled.
    pub fps: f32,
    /// The skin whose joints make the skeleton; `None` takes the first skin.
    pub skin: Option<usize>,
    /// Animations to sample, each by exact name or by index (`"3"`); `None` samples all of them.
    pub animations: Option<Vec<String>>,
    /// Skip (with a warning) an animation whose data cannot be read instead of failing the load.
    pub skip_broken_animations: bool,
    /// Where the node transforms disagree with the inverse bind matrices, take the rest pose from
    /// the inverse bind matrices (the pose the mesh was bound in).
    pub prefer_inverse_bind_matrices: bool,
}

impl Default for GltfImportOptions {
    fn default() -> Self {
        Self {
            fps: DEFAULT_SAMPLE_FPS,
            skin: None,
            animations: None,
            skip_broken_animations: false,
            prefer_inverse_bind_matrices: true,
        }
    }
}

/// How to write a GLB.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfExportOptions {
    /// With a source file: keep its own animations next to the new one.
    pub keep_source_animations: bool,
    /// With a source file: drop its animations that have the new animation's name.
    pub replace_same_name: bool,
}

impl Default for GltfExportOptions {
    fn default() -> Self {
        Self {
            keep_source_animations: true,
            replace_same_name: false,
        }
    }
}

/// One sampled animation.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfClip {
    /// Index of the animation in the file.
    pub animation: usize,
    /// Its name (`"Animation N"` when the file gives none).
    pub name: String,
    /// The motion on [`GltfFile::skeleton`], frame 0 at [`Self::start_secs`].
    pub clip: Clip,
    /// File time of frame 0, seconds.
    pub start_secs: f32,
    /// File time from the first to the last key, seconds.
    pub duration_secs: f32,
}

/// What a skin of the file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinInfo {
    pub index: usize,
    pub name: Option<String>,
    pub joint_count: usize,
    /// The lowest-numbered earlier skin with exactly the same joints, if any.
    pub same_joints_as: Option<usize>,
}

/// What an animation of the file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct AnimationInfo {
    pub index: usize,
    pub name: String,
    pub channels: usize,
    /// Channels that move the skeleton (or the nodes above its root).
    pub skeleton_channels: usize,
    /// File time of the first and last key over all readable channels, seconds.
    pub start_secs: f32,
    pub duration_secs: f32,
    /// Frames of the sampled clip; `None` when it was not selected or could not be read.
    pub frames: Option<usize>,
}

/// A summary of the file, for people and for the CLI's `info`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GltfInfo {
    pub joint_count: usize,
    /// The skin the skeleton came from (`None`: the file has no skin, animated nodes were used).
    pub skin_used: Option<usize>,
    pub skins: Vec<SkinInfo>,
    pub nodes: usize,
    pub meshes: usize,
    pub materials: usize,
    pub animations: Vec<AnimationInfo>,
    /// Everything the importer had to guess, approximate or ignore.
    pub warnings: Vec<String>,
}

/// How the skeleton sits in the file's node tree: what the exporter needs to write motion back
/// into the original nodes' own spaces.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct NodeBinding {
    /// glTF node of each joint.
    pub joint_nodes: Vec<usize>,
    /// Rest world transform of the root joint's parent node (identity when the root is a top node).
    pub world_from_root_parent: DMat4,
    /// World scale of each joint's parent node at rest (the root: of `world_from_root_parent`):
    /// node translations are in these units.
    pub parent_world_scale: Vec<DVec3>,
    /// The node translation of each joint at rest, in its parent's units.
    pub node_translation: Vec<Vec3>,
}

/// A loaded glTF file: the skeleton, its sampled animations, and what is needed to write the
/// character back.
#[derive(Clone, Debug)]
pub struct GltfFile {
    /// The file name (or whatever name the bytes were given), for messages.
    pub source_name: String,
    pub skeleton: Skeleton,
    /// Names of all animations in the file, in file order.
    pub animation_names: Vec<String>,
    /// The sampled animations (all, or those selected).
    pub clips: Vec<GltfClip>,
    pub info: GltfInfo,
    /// The meshes the skeleton moves, in its rest pose (empty when the file has none).
    pub mesh: CharacterMesh,
    pub(crate) binding: NodeBinding,
    /// The original JSON, unchanged: the exporter appends to it, so whatever this importer does
    /// not understand (extensions, extras) survives.
    pub(crate) json: serde_json::Value,
    /// Buffer data by buffer index; `None` where the buffer could not be loaded.
    pub(crate) buffers: Vec<Option<Vec<u8>>>,
    /// Folder of the source file, for external images on export.
    pub(crate) base_dir: Option<PathBuf>,
}

impl GltfFile {
    /// The first sampled animation called `name`.
    #[must_use]
    pub fn clip(&self, name: &str) -> Option<&GltfClip> {
        self.clips.iter().find(|c| c.name == name)
    }

    /// glTF node index of each skeleton joint.
    #[must_use]
    pub fn joint_nodes(&self) -> &[usize] {
        &self.binding.joint_nodes
    }
}

/// Why a glTF file could not be read or written.
#[derive(Debug, Error)]
pub enum GltfError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: not a glTF file: {detail}")]
    NotGltf { file: String, detail: String },
    #[error("{file}: invalid GLB container: {detail}")]
    Glb { file: String, detail: String },
    #[error("{file}: invalid glTF JSON: {source}")]
    Json {
        file: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("{file}: buffer {buffer} is missing: {detail}")]
    MissingBuffer {
        file: String,
        buffer: usize,
        detail: String,
    },
    #[error("{file}: {what} {index} does not exist (the file has {count})")]
    BadIndex {
        file: String,
        what: &'static str,
        index: usize,
        count: usize,
    },
    #[error("{file}: accessor {accessor} ({purpose}): {detail}")]
    BadAccessor {
        file: String,
        accessor: usize,
        purpose: String,
        detail: String,
    },
    #[error("{file}: no skin, and no animated nodes to build a skeleton from")]
    NoSkin { file: String },
    #[error("{file}: skin {skin} has no joints")]
    EmptySkin { file: String, skin: usize },
    #[error("{file}: the node hierarchy has a cycle through node {node}")]
    NodeCycle { file: String, node: usize },
    #[error("{file}: {what} holds a non-finite value")]
    NonFinite { file: String, what: String },
    #[error("{file}: animation `{animation}`, channel {channel}: {detail}")]
    UnsupportedSampler {
        file: String,
        animation: String,
        channel: usize,
        detail: String,
    },
    #[error("{file}: no animation `{name}` (the file has: {available})")]
    AnimationNotFound {
        file: String,
        name: String,
        available: String,
    },
    #[error(
        "{file}: animation `{animation}` needs {frames} frames at {fps} fps, more than the {limit} allowed"
    )]
    AnimationTooLong {
        file: String,
        animation: String,
        frames: u64,
        fps: f32,
        limit: u64,
    },
    #[error("{file}: {source}")]
    Skeleton {
        file: String,
        #[source]
        source: SkeletonError,
    },
    #[error("{file}: animation `{animation}`: {source}")]
    Clip {
        file: String,
        animation: String,
        #[source]
        source: ClipError,
    },
    #[error("invalid options: {detail}")]
    BadOptions { detail: String },
    #[error("cannot export onto `{file}`: {detail}")]
    SkeletonMismatch { file: String, detail: String },
    #[error("cannot export: {detail}")]
    Export { detail: String },
}

/// Reads a `.glb` or `.gltf` file (external buffers are found relative to it).
pub fn load_gltf(path: impl AsRef<Path>, opts: &GltfImportOptions) -> Result<GltfFile, GltfError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| GltfError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let base_dir = path.parent().map(|p| {
        if p.as_os_str().is_empty() {
            Path::new(".")
        } else {
            p
        }
    });
    parse_gltf(&bytes, &path.display().to_string(), base_dir, opts)
}

/// Reads glTF from bytes (GLB or JSON). `source_name` names the data in messages; `base_dir`
/// is where external buffers and images are looked up (`None`: only GLB and `data:` buffers).
pub fn parse_gltf(
    bytes: &[u8],
    source_name: &str,
    base_dir: Option<&Path>,
    opts: &GltfImportOptions,
) -> Result<GltfFile, GltfError> {
    if !(opts.fps.is_finite() && opts.fps > 0.0 && opts.fps <= 10_000.0) {
        return Err(GltfError::BadOptions {
            detail: format!("sampling rate must be in (0, 10000] fps, got {}", opts.fps),
        });
    }
    let mut warnings = Vec::new();
    let container = container::Container::parse(bytes, source_name, base_dir, &mut warnings)?;
    import::import(container, source_name, base_dir, opts, warnings)
}
