//! The keyframe JSON format: poses (whole or partial) at frames of a clip, joints by name, so that
//! keys can be written by hand or by other tools and filled by any interpolator.
//!
//! Text → [`parse_keys`] (checked against a [`Skeleton`]) → [`KeysFile`] ([`Keyframes`] + fps);
//! [`keys_to_json`] / [`write_keys`] go back. The format:
//!
//! ```json
//! {
//!   "fps": 30,
//!   "frames": 128,
//!   "joints": ["Hips", "Spine", "LeftUpLeg"],
//!   "keys": [
//!     {
//!       "frame": 0,
//!       "root_position": [0.0, 0.93, 0.0],
//!       "rotations": {
//!         "Hips": [1.0, 0.0, 0.0, 0.0],
//!         "Spine": [0.9962, 0.0872, 0.0, 0.0]
//!       },
//!       "method_to_next": "hold"
//!     },
//!     {
//!       "frame": 12,
//!       "partial": true,
//!       "kind": "breakdown",
//!       "rotations": { "LeftUpLeg": [0.9659, 0.2588, 0.0, 0.0] }
//!     }
//!   ]
//! }
//! ```
//!
//! - `fps` (required): frame rate of the clip the keys belong to, > 0.
//! - `frames` (required): length of that clip; every key frame must be below it.
//! - `joints` (optional): the skeleton's joint names, any order. When present it must name
//!   exactly the skeleton's joints, which catches keys written for another skeleton. Files written
//!   here always carry it, in skeleton order.
//! - `keys` (required, at least one): `frame` is a 0-based frame index, each frame at most once,
//!   any order. `root_position` is the root joint's world position in metres, Y up, the character
//!   facing +Z. `rotations` maps joint names to **local** rotations (relative to the parent
//!   joint) as unit quaternions written **w first**: `[w, x, y, z]`. Non-unit quaternions are
//!   normalised; zero-length or non-finite ones are refused. A name the skeleton does not have
//!   is an error that lists every such name.
//! - A **whole** key (the default) holds every joint: `root_position` is required, and a joint
//!   left out of `rotations` is keyed at its rest rotation (the identity for BVH skeletons).
//! - A **partial** key (`"partial": true`) holds exactly the joints named in `rotations`: a
//!   joint left out is *not keyed at that frame* and takes the value its own keys give there
//!   (see `Keyframes::completed_with` in the core). The root joint carries `root_position`:
//!   give it exactly when the root joint is in `rotations`. A joint that no key holds keeps its
//!   rest pose.
//! - `kind` (optional): `"key"` (the default) or `"breakdown"`; both fill alike.
//! - `method_to_next` (optional): the fill method of the interval from this key to the next,
//!   `lerp`, `cubic`, `pcmrl` or `hold`; left out, the interval takes the method given on the
//!   command line or in the project. A name that is not a method is an error.
//! - `tangent` (optional): how the cubic fill passes through the key, `auto` (the default, the
//!   finite-difference tangent), `auto-clamped` (flat at an extreme, no overshoot) or `flat`.
//! - `free_tangents` (optional): joint name → `[x, y, z]`, the angular velocity the cubic fill
//!   passes the key with, in radians per frame in the joint's local frame at the key (wins over
//!   `tangent` for that joint); `root_free_tangent` (optional): `[x, y, z]`, the root position's
//!   velocity in metres per frame. Only for joints the key holds; numbers must be finite.
//!   LERP, hold and PC-MRL ignore tangents.
//!
//! Unknown fields are refused, so that a misspelt field name is not silently ignored.

use std::fmt::Write as _;
use std::path::Path;

use glam::{Quat, Vec3};
use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Deserializer};
use thiserror::Error;

use inbetween_core::interp::{
    FillMethod, FreeTangent, KeyError, KeyKind, KeyMeta, Keyframes, TangentChannel, TangentMode,
};
use inbetween_core::math::{is_finite_quat, is_finite_vec};
use inbetween_core::{Pose, Skeleton};

/// A keyframe file's contents.
#[derive(Clone, Debug, PartialEq)]
pub struct KeysFile {
    /// Frame rate of the clip the keys belong to.
    pub fps: f32,
    pub keys: Keyframes,
}

/// Why a keyframe file could not be read or written.
#[derive(Debug, Error)]
pub enum KeysError {
    #[error("{file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}:{line}:{column}: {reason}")]
    Json {
        file: String,
        line: usize,
        column: usize,
        reason: String,
    },
    #[error("{file}: `fps` must be finite and positive, got {fps}")]
    BadFps { file: String, fps: f32 },
    #[error(
        "{file}: the `joints` list does not match the skeleton (not in the skeleton: [{}]; not in the file: [{}])",
        .not_in_skeleton.join(", "),
        .not_in_file.join(", ")
    )]
    JointList {
        file: String,
        not_in_skeleton: Vec<String>,
        not_in_file: Vec<String>,
    },
    #[error("{file}: `joints` lists `{name}` twice")]
    DuplicateListedJoint { file: String, name: String },
    #[error(
        "{file}: the key at frame {frame} rotates joints the skeleton does not have: {}",
        .names.join(", ")
    )]
    UnknownJoints {
        file: String,
        frame: usize,
        names: Vec<String>,
    },
    #[error("{file}: the key at frame {frame} rotates `{joint}` twice")]
    DuplicateJoint {
        file: String,
        frame: usize,
        joint: String,
    },
    #[error(
        "{file}: the key at frame {frame} has a {reason} rotation for `{joint}` (expected [w, x, y, z], unit length)"
    )]
    BadRotation {
        file: String,
        frame: usize,
        joint: String,
        reason: &'static str,
    },
    #[error("{file}: the key at frame {frame} has a non-finite `root_position`")]
    BadRootPosition { file: String, frame: usize },
    #[error(
        "{file}: the key at frame {frame} holds the root joint `{root}` but has no `root_position`"
    )]
    MissingRootPosition {
        file: String,
        frame: usize,
        root: String,
    },
    #[error(
        "{file}: the partial key at frame {frame} has a `root_position` but does not rotate the root joint `{root}` (the root position belongs to it)"
    )]
    RootPositionWithoutRoot {
        file: String,
        frame: usize,
        root: String,
    },
    #[error(
        "{file}: the key at frame {frame} has `method_to_next` `{name}`, which is not a fill method (expected lerp, cubic, pcmrl or hold)"
    )]
    UnknownMethod {
        file: String,
        frame: usize,
        name: String,
    },
    #[error("{file}: the key at frame {frame} has `kind` `{name}` (expected `key` or `breakdown`)")]
    UnknownKind {
        file: String,
        frame: usize,
        name: String,
    },
    #[error(
        "{file}: the key at frame {frame} has free tangents for joints the skeleton does not have: {}",
        .names.join(", ")
    )]
    UnknownTangentJoints {
        file: String,
        frame: usize,
        names: Vec<String>,
    },
    #[error("{file}: the key at frame {frame} gives `{joint}` two free tangents")]
    DuplicateTangentJoint {
        file: String,
        frame: usize,
        joint: String,
    },
    #[error(
        "{file}: the key at frame {frame} has a non-finite free tangent for `{channel}` (expected [x, y, z], finite)"
    )]
    BadTangent {
        file: String,
        frame: usize,
        channel: String,
    },
    #[error("{file}: {source}")]
    Keys { file: String, source: KeyError },
    #[error("cannot write keys with {keys} joints for a skeleton of {skeleton} joints")]
    SkeletonMismatch { keys: usize, skeleton: usize },
    #[error("cannot write keys at {fps} fps: the frame rate must be finite and positive")]
    BadOutputFps { fps: f32 },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileJson {
    fps: f32,
    frames: usize,
    #[serde(default)]
    joints: Option<Vec<String>>,
    keys: Vec<KeyJson>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyJson {
    frame: usize,
    #[serde(default)]
    root_position: Option<[f32; 3]>,
    #[serde(default)]
    rotations: RotationMap,
    /// Holds only the joints in `rotations`.
    #[serde(default)]
    partial: bool,
    #[serde(default)]
    kind: Option<String>,
    #[serde(default)]
    method_to_next: Option<String>,
    #[serde(default)]
    tangent: Option<TangentMode>,
    /// Joint name → angular velocity `[x, y, z]` (radians per frame, the key's local frame).
    #[serde(default)]
    free_tangents: NamedMap<[f32; 3]>,
    /// The root position's velocity, metres per frame.
    #[serde(default)]
    root_free_tangent: Option<[f32; 3]>,
}

/// A JSON object of joint name → `[w, x, y, z]`, kept in file order with repeats, so that a
/// name given twice is reported instead of the last one silently winning.
type RotationMap = NamedMap<[f32; 4]>;

/// A JSON object of joint name → value, kept in file order with repeats.
struct NamedMap<T>(Vec<(String, T)>);

impl<T> Default for NamedMap<T> {
    fn default() -> Self {
        Self(Vec::new())
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for NamedMap<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct MapVisitor<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for MapVisitor<T> {
            type Value = NamedMap<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("an object of joint name → [numbers]")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<NamedMap<T>, A::Error> {
                let mut out = Vec::with_capacity(map.size_hint().unwrap_or(0));
                while let Some(entry) = map.next_entry::<String, T>()? {
                    out.push(entry);
                }
                Ok(NamedMap(out))
            }
        }
        deserializer.deserialize_map(MapVisitor(std::marker::PhantomData))
    }
}

/// Reads a keyframe file for `skeleton`.
pub fn read_keys(path: &Path, skeleton: &Skeleton) -> Result<KeysFile, KeysError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| KeysError::Io {
        file: file.clone(),
        source,
    })?;
    parse_keys(&text, skeleton, &file)
}

/// Parses keyframe JSON for `skeleton`; `file` names the source in errors.
pub fn parse_keys(text: &str, skeleton: &Skeleton, file: &str) -> Result<KeysFile, KeysError> {
    let parsed: FileJson = serde_json::from_str(text).map_err(|e| json_error(file, &e))?;
    let file = file.to_string();
    if !(parsed.fps.is_finite() && parsed.fps > 0.0) {
        return Err(KeysError::BadFps {
            file,
            fps: parsed.fps,
        });
    }
    if let Some(listed) = &parsed.joints {
        check_joint_list(listed, skeleton, &file)?;
    }
    let mut keys = Vec::with_capacity(parsed.keys.len());
    for key in parsed.keys {
        let frame = key.frame;
        let meta = key_meta(&key, skeleton, &file)?;
        keys.push((frame, key_pose(key, skeleton, &file)?, meta));
    }
    let keys = Keyframes::with_meta(parsed.frames, skeleton.len(), keys)
        .map_err(|source| KeysError::Keys { file, source })?;
    Ok(KeysFile {
        fps: parsed.fps,
        keys,
    })
}

fn json_error(file: &str, e: &serde_json::Error) -> KeysError {
    // serde_json appends the position to its message; it is in the fields already.
    let message = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    KeysError::Json {
        file: file.to_string(),
        line: e.line(),
        column: e.column(),
        reason: message
            .strip_suffix(&suffix)
            .unwrap_or(&message)
            .to_string(),
    }
}

fn check_joint_list(listed: &[String], skeleton: &Skeleton, file: &str) -> Result<(), KeysError> {
    let mut sorted: Vec<&str> = listed.iter().map(String::as_str).collect();
    sorted.sort_unstable();
    if let Some(pair) = sorted.windows(2).find(|p| p[0] == p[1]) {
        return Err(KeysError::DuplicateListedJoint {
            file: file.to_string(),
            name: pair[0].to_string(),
        });
    }
    let not_in_skeleton: Vec<String> = listed
        .iter()
        .filter(|name| skeleton.find(name).is_none())
        .cloned()
        .collect();
    let not_in_file: Vec<String> = skeleton
        .joints()
        .iter()
        .filter(|j| sorted.binary_search(&j.name.as_str()).is_err())
        .map(|j| j.name.clone())
        .collect();
    if not_in_skeleton.is_empty() && not_in_file.is_empty() {
        Ok(())
    } else {
        Err(KeysError::JointList {
            file: file.to_string(),
            not_in_skeleton,
            not_in_file,
        })
    }
}

/// A key's kind, interval method and joints (the joints of `rotations` for a partial key).
fn key_meta(key: &KeyJson, skeleton: &Skeleton, file: &str) -> Result<KeyMeta, KeysError> {
    let frame = key.frame;
    let kind = match key.kind.as_deref() {
        None | Some("key") => KeyKind::Key,
        Some("breakdown") => KeyKind::Breakdown,
        Some(other) => {
            return Err(KeysError::UnknownKind {
                file: file.to_string(),
                frame,
                name: other.to_string(),
            });
        }
    };
    let method_to_next = key
        .method_to_next
        .as_deref()
        .map(|name| {
            name.parse::<FillMethod>()
                .map_err(|_| KeysError::UnknownMethod {
                    file: file.to_string(),
                    frame,
                    name: name.to_string(),
                })
        })
        .transpose()?;
    // Unknown names are reported by `key_pose`; here they are left out.
    let joints = key.partial.then(|| {
        key.rotations
            .0
            .iter()
            .filter_map(|(name, _)| skeleton.find(name))
            .collect()
    });
    Ok(KeyMeta {
        joints,
        kind,
        method_to_next,
        tangent: key.tangent.unwrap_or_default(),
        free_tangents: free_tangents(key, skeleton, file)?,
    })
}

/// A key's free tangents, by channel: checked here for names and finite numbers (the core
/// checks that the key holds their joints).
fn free_tangents(
    key: &KeyJson,
    skeleton: &Skeleton,
    file: &str,
) -> Result<Vec<FreeTangent>, KeysError> {
    let frame = key.frame;
    let unknown: Vec<String> = key
        .free_tangents
        .0
        .iter()
        .filter(|(name, _)| skeleton.find(name).is_none())
        .map(|(name, _)| name.clone())
        .collect();
    if !unknown.is_empty() {
        return Err(KeysError::UnknownTangentJoints {
            file: file.to_string(),
            frame,
            names: unknown,
        });
    }
    let bad = |channel: String| KeysError::BadTangent {
        file: file.to_string(),
        frame,
        channel,
    };
    let mut out = Vec::with_capacity(key.free_tangents.0.len() + 1);
    if let Some(v) = key.root_free_tangent {
        let velocity = Vec3::from_array(v);
        if !is_finite_vec(velocity) {
            return Err(bad("root_free_tangent".into()));
        }
        out.push(FreeTangent {
            channel: TangentChannel::RootPosition,
            velocity,
        });
    }
    for (name, v) in &key.free_tangents.0 {
        let j = skeleton.find(name).unwrap_or_default();
        let velocity = Vec3::from_array(*v);
        if !is_finite_vec(velocity) {
            return Err(bad(name.clone()));
        }
        if out.iter().any(|t| t.channel == TangentChannel::Rotation(j)) {
            return Err(KeysError::DuplicateTangentJoint {
                file: file.to_string(),
                frame,
                joint: name.clone(),
            });
        }
        out.push(FreeTangent {
            channel: TangentChannel::Rotation(j),
            velocity,
        });
    }
    Ok(out)
}

fn key_pose(key: KeyJson, skeleton: &Skeleton, file: &str) -> Result<Pose, KeysError> {
    let frame = key.frame;
    let root_name = || skeleton.joints()[0].name.clone();
    let holds_root = !key.partial
        || key
            .rotations
            .0
            .iter()
            .any(|(name, _)| skeleton.find(name) == Some(0));
    let root_pos = match (key.root_position, holds_root) {
        (Some(p), true) => Vec3::from_array(p),
        // Not keyed here: a placeholder, the rest position (see `Keyframes`).
        (None, false) => skeleton.joints()[0].offset,
        (None, true) => {
            return Err(KeysError::MissingRootPosition {
                file: file.to_string(),
                frame,
                root: root_name(),
            });
        }
        (Some(_), false) => {
            return Err(KeysError::RootPositionWithoutRoot {
                file: file.to_string(),
                frame,
                root: root_name(),
            });
        }
    };
    if !is_finite_vec(root_pos) {
        return Err(KeysError::BadRootPosition {
            file: file.to_string(),
            frame,
        });
    }
    let unknown: Vec<String> = key
        .rotations
        .0
        .iter()
        .filter(|(name, _)| skeleton.find(name).is_none())
        .map(|(name, _)| name.clone())
        .collect();
    if !unknown.is_empty() {
        return Err(KeysError::UnknownJoints {
            file: file.to_string(),
            frame,
            names: unknown,
        });
    }
    let mut rot_local = skeleton.rest_rot_local().to_vec();
    let mut seen = vec![false; skeleton.len()];
    for (name, [w, x, y, z]) in key.rotations.0 {
        // Every name was found above.
        let j = skeleton.find(&name).unwrap_or_default();
        if std::mem::replace(&mut seen[j], true) {
            return Err(KeysError::DuplicateJoint {
                file: file.to_string(),
                frame,
                joint: name,
            });
        }
        let q = Quat::from_xyzw(x, y, z, w);
        let reason = if !is_finite_quat(q) {
            "non-finite"
        } else if q.length_squared() < 1e-12 {
            "zero-length"
        } else {
            rot_local[j] = q;
            continue;
        };
        return Err(KeysError::BadRotation {
            file: file.to_string(),
            frame,
            joint: name,
            reason,
        });
    }
    Ok(Pose {
        root_pos,
        rot_local,
    })
}

/// A key's `tangent` (when not auto), `root_free_tangent` and `free_tangents` (when it has
/// them), each on a line.
fn write_tangents(out: &mut String, meta: &KeyMeta, names: &[String]) {
    let vec3 = |v: Vec3| format!("[{}, {}, {}]", json_f32(v.x), json_f32(v.y), json_f32(v.z));
    if meta.tangent != TangentMode::Auto {
        let _ = writeln!(
            out,
            "      \"tangent\": {},",
            json_string(meta.tangent.name())
        );
    }
    if let Some(v) = meta.free_tangent(TangentChannel::RootPosition) {
        let _ = writeln!(out, "      \"root_free_tangent\": {},", vec3(v));
    }
    let rotations: Vec<String> = meta
        .free_tangents
        .iter()
        .filter_map(|t| match t.channel {
            TangentChannel::Rotation(j) => Some(format!("{}: {}", names[j], vec3(t.velocity))),
            TangentChannel::RootPosition => None,
        })
        .collect();
    if !rotations.is_empty() {
        let _ = writeln!(
            out,
            "      \"free_tangents\": {{ {} }},",
            rotations.join(", ")
        );
    }
}

/// The JSON text of keyframes on `skeleton`: every joint a key holds, in skeleton order, one
/// joint per line (a partial key marked `"partial": true`, with `root_position` only when it
/// holds the root); `kind` when it is a breakdown, `method_to_next` when a key has one, and
/// `tangent` / `free_tangents` / `root_free_tangent` when they are not the default;
/// numbers written so that they read back to the same `f32`.
pub fn keys_to_json(keys: &Keyframes, skeleton: &Skeleton, fps: f32) -> Result<String, KeysError> {
    if keys.num_joints() != skeleton.len() {
        return Err(KeysError::SkeletonMismatch {
            keys: keys.num_joints(),
            skeleton: skeleton.len(),
        });
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(KeysError::BadOutputFps { fps });
    }
    let names: Vec<String> = skeleton
        .joints()
        .iter()
        .map(|j| json_string(&j.name))
        .collect();
    let mut out = String::new();
    // `write!` into a String cannot fail.
    let _ = writeln!(out, "{{");
    let _ = writeln!(out, "  \"fps\": {},", json_f32(fps));
    let _ = writeln!(out, "  \"frames\": {},", keys.frames());
    let _ = writeln!(out, "  \"joints\": [{}],", names.join(", "));
    let _ = writeln!(out, "  \"keys\": [");
    for (k, ((frame, pose), meta)) in keys.iter().zip(keys.metas()).enumerate() {
        let p = pose.root_pos;
        let _ = writeln!(out, "    {{");
        let _ = writeln!(out, "      \"frame\": {frame},");
        if !meta.is_whole() {
            let _ = writeln!(out, "      \"partial\": true,");
        }
        if meta.kind != KeyKind::Key {
            let _ = writeln!(out, "      \"kind\": {},", json_string(meta.kind.name()));
        }
        if let Some(method) = meta.method_to_next {
            let _ = writeln!(
                out,
                "      \"method_to_next\": {},",
                json_string(method.name())
            );
        }
        write_tangents(&mut out, meta, &names);
        if meta.holds(0) {
            let _ = writeln!(
                out,
                "      \"root_position\": [{}, {}, {}],",
                json_f32(p.x),
                json_f32(p.y),
                json_f32(p.z)
            );
        }
        let _ = writeln!(out, "      \"rotations\": {{");
        let held: Vec<(usize, &Quat)> = pose
            .rot_local
            .iter()
            .enumerate()
            .filter(|(j, _)| meta.holds(*j))
            .collect();
        for (i, &(j, q)) in held.iter().enumerate() {
            let comma = if i + 1 < held.len() { "," } else { "" };
            let _ = writeln!(
                out,
                "        {}: [{}, {}, {}, {}]{comma}",
                names[j],
                json_f32(q.w),
                json_f32(q.x),
                json_f32(q.y),
                json_f32(q.z)
            );
        }
        let _ = writeln!(out, "      }}");
        let comma = if k + 1 < keys.len() { "," } else { "" };
        let _ = writeln!(out, "    }}{comma}");
    }
    let _ = writeln!(out, "  ]");
    let _ = writeln!(out, "}}");
    Ok(out)
}

/// Writes keyframes to `path` (see [`keys_to_json`]).
pub fn write_keys(
    path: &Path,
    keys: &Keyframes,
    skeleton: &Skeleton,
    fps: f32,
) -> Result<(), KeysError> {
    let text = keys_to_json(keys, skeleton, fps)?;
    std::fs::write(path, text).map_err(|source| KeysError::Io {
        file: path.display().to_string(),
        source,
    })
}

/// A finite `f32` as the shortest JSON number that reads back to it.
fn json_f32(v: f32) -> String {
    serde_json::to_string(&v).unwrap_or_else(|_| "0".to_string())
}

/// A JSON string literal (quoted, escaped).
fn json_string(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_core::Joint;
    use inbetween_core::fixtures::test_humanoid;

    fn sample_keys(skeleton: &Skeleton) -> Keyframes {
        let n = skeleton.len();
        let pose = |t: usize| Pose {
            root_pos: Vec3::new(0.1 * t as f32 + 1.0 / 3.0, 0.93, -2.0 / 7.0),
            rot_local: (0..n)
                .map(|j| {
                    let axis = Vec3::new(1.0, j as f32, 0.3).normalize();
                    Quat::from_axis_angle(axis, 0.123_456_7 * (j + t) as f32)
                })
                .collect(),
        };
        Keyframes::new(64, n, vec![(0, pose(0)), (17, pose(17)), (63, pose(63))]).unwrap()
    }

    fn parse(text: &str) -> Result<KeysFile, KeysError> {
        parse_keys(text, &test_humanoid(), "keys.json")
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let s = test_humanoid();
        let keys = sample_keys(&s);
        let text = keys_to_json(&keys, &s, 29.97).unwrap();
        let back = parse_keys(&text, &s, "mem").unwrap();
        assert_eq!(back.fps, 29.97);
        assert_eq!(back.keys, keys, "{text}");

        let dir = std::env::temp_dir().join(format!("inbetween-keys-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("keys.json");
        write_keys(&path, &keys, &s, 30.0).unwrap();
        assert_eq!(read_keys(&path, &s).unwrap().keys, keys);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn quaternions_are_w_first_and_missing_joints_rest() {
        let text = r#"{"fps": 30, "frames": 10, "keys": [
            {"frame": 3, "root_position": [1, 2, 3], "rotations": {"Spine": [0, 1, 0, 0], "Neck": [2, 0, 0, 0]}}
        ]}"#;
        let file = parse(text).unwrap();
        assert_eq!(file.keys.frames(), 10);
        let pose = file.keys.get(3).unwrap();
        assert_eq!(pose.root_pos, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(
            pose.rot_local[1],
            Quat::from_xyzw(1.0, 0.0, 0.0, 0.0),
            "[w, x, y, z]"
        );
        assert_eq!(pose.rot_local[3], Quat::IDENTITY, "normalised");
        assert_eq!(pose.rot_local[0], Quat::IDENTITY, "left out: rest");

        // A skeleton with a non-identity rest pose (glTF-like) fills in its rest rotations.
        let joints = vec![
            Joint {
                name: "Root".into(),
                parent: None,
                offset: Vec3::ZERO,
                end_site: None,
            },
            Joint {
                name: "Arm".into(),
                parent: Some(0),
                offset: Vec3::X,
                end_site: None,
            },
        ];
        let rest = vec![Quat::IDENTITY, Quat::from_rotation_z(0.5)];
        let s = Skeleton::with_rest_pose(joints, rest.clone()).unwrap();
        let text =
            r#"{"fps": 30, "frames": 2, "keys": [{"frame": 0, "root_position": [0, 0, 0]}]}"#;
        let file = parse_keys(text, &s, "rest.json").unwrap();
        assert_eq!(file.keys.get(0).unwrap().rot_local, rest);
    }

    #[test]
    fn unknown_and_mismatched_joints_are_listed() {
        let text = r#"{"fps": 30, "frames": 10, "keys": [
            {"frame": 0, "root_position": [0, 0, 0], "rotations": {"Tail": [1, 0, 0, 0], "Hips": [1, 0, 0, 0], "Wing": [1, 0, 0, 0]}}
        ]}"#;
        let err = parse(text).unwrap_err();
        assert!(
            matches!(&err, KeysError::UnknownJoints { frame: 0, names, .. } if names == &["Tail", "Wing"])
        );
        assert!(err.to_string().contains("Tail, Wing"), "{err}");

        let text = r#"{"fps": 30, "frames": 10, "joints": ["Hips", "Tail"], "keys": [{"frame": 0, "root_position": [0, 0, 0]}]}"#;
        let err = parse(text).unwrap_err();
        let KeysError::JointList {
            not_in_skeleton,
            not_in_file,
            ..
        } = &err
        else {
            panic!("{err}");
        };
        assert_eq!(not_in_skeleton, &["Tail"]);
        assert_eq!(not_in_file.len(), test_humanoid().len() - 1);
        assert_eq!(not_in_file[0], "Spine", "skeleton order");

        let text = r#"{"fps": 30, "frames": 10, "joints": ["Hips", "Hips"], "keys": [{"frame": 0, "root_position": [0, 0, 0]}]}"#;
        assert!(
            matches!(parse(text), Err(KeysError::DuplicateListedJoint { name, .. }) if name == "Hips")
        );

        let text = r#"{"fps": 30, "frames": 10, "keys": [
            {"frame": 0, "root_position": [0, 0, 0], "rotations": {"Hips": [1, 0, 0, 0], "Hips": [0, 1, 0, 0]}}
        ]}"#;
        assert!(
            matches!(parse(text), Err(KeysError::DuplicateJoint { joint, .. }) if joint == "Hips")
        );
    }

    #[test]
    fn bad_json_is_an_error_with_a_position() {
        for (text, line) in [
            ("{\"fps\": 30,\n \"frames\": 10,\n \"keys\": [", 3),
            ("{\"fps\": 30, \"frames\": -1, \"keys\": []}", 1),
            (
                "{\"fps\": 30, \"frames\": 10,\n \"keys\": [{\"frame\": 0, \"root_position\": [0, 0]}]}",
                2,
            ),
            (
                "{\"fps\": 30, \"frames\": 10, \"keys\": [{\"frame\": 0, \"root_position\": [0, 0, 0], \"rotation\": {}}]}",
                1,
            ),
            (
                "{\"fps\": 30, \"frames\": 10, \"keys\": [{\"frame\": 0, \"root_position\": [0, 0, 0], \"rotations\": {\"Hips\": [1, 0, 0]}}]}",
                1,
            ),
            ("{\"fps\": \"30\", \"frames\": 10, \"keys\": []}", 1),
            ("", 1),
            ("[1, 2]", 1),
        ] {
            match parse(text) {
                Err(KeysError::Json {
                    line: got,
                    reason,
                    file,
                    ..
                }) => {
                    assert_eq!(got, line, "{text}: {reason}");
                    assert_eq!(file, "keys.json");
                    assert!(!reason.contains(" at line "), "{reason}");
                }
                other => panic!("{text}: {other:?}"),
            }
        }
    }

    #[test]
    fn bad_values_are_typed_errors() {
        let key = |k: &str| format!(r#"{{"fps": 30, "frames": 10, "keys": [{k}]}}"#);
        assert!(matches!(
            parse(r#"{"fps": 0, "frames": 10, "keys": []}"#),
            Err(KeysError::BadFps { .. })
        ));
        assert!(matches!(
            parse(&key("")),
            Err(KeysError::Keys {
                source: KeyError::Empty,
                ..
            })
        ));
        let k0 = r#"{"frame": 4, "root_position": [0, 0, 0]}"#;
        assert!(matches!(
            parse(&key(&format!("{k0}, {k0}"))),
            Err(KeysError::Keys {
                source: KeyError::Duplicate { frame: 4 },
                ..
            })
        ));
        assert!(matches!(
            parse(&key(r#"{"frame": 10, "root_position": [0, 0, 0]}"#)),
            Err(KeysError::Keys {
                source: KeyError::OutOfRange {
                    frame: 10,
                    frames: 10
                },
                ..
            })
        ));
        assert!(matches!(
            parse(&key(
                r#"{"frame": 1, "root_position": [0, 0, 0], "rotations": {"Neck": [0, 0, 0, 0]}}"#
            )),
            Err(KeysError::BadRotation { frame: 1, joint, reason: "zero-length", .. }) if joint == "Neck"
        ));
        // JSON has no infinities or NaN, and a number beyond f32 is refused while parsing.
        assert!(matches!(
            parse(&key(
                r#"{"frame": 1, "root_position": [0, 0, 0], "rotations": {"Neck": [1e39, 0, 0, 0]}}"#
            )),
            Err(KeysError::Json { reason, .. }) if reason.contains("out of range")
        ));
        let err = read_keys(Path::new("/nonexistent/keys.json"), &test_humanoid()).unwrap_err();
        assert!(
            matches!(&err, KeysError::Io { file, .. } if file == "/nonexistent/keys.json"),
            "{err}"
        );
    }

    #[test]
    fn tangents_round_trip_and_are_left_out_when_default() {
        let s = test_humanoid();
        let mut keys = sample_keys(&s);
        let plain = keys_to_json(&keys, &s, 30.0).unwrap();
        assert!(!plain.contains("tangent"), "no tangent fields by default");
        keys.set_tangent_mode(17, TangentMode::AutoClamped).unwrap();
        keys.set_tangent_mode(63, TangentMode::Flat).unwrap();
        let omega = Vec3::new(0.01, -1.0 / 3.0, 2e-7);
        keys.set_free_tangent(
            17,
            FreeTangent {
                channel: TangentChannel::Rotation(3),
                velocity: omega,
            },
        )
        .unwrap();
        keys.set_free_tangent(
            17,
            FreeTangent {
                channel: TangentChannel::RootPosition,
                velocity: Vec3::new(0.0, 0.5, -0.25),
            },
        )
        .unwrap();
        let text = keys_to_json(&keys, &s, 30.0).unwrap();
        assert!(text.contains("\"tangent\": \"auto-clamped\""), "{text}");
        assert!(text.contains("\"tangent\": \"flat\""));
        assert!(
            text.contains("\"root_free_tangent\": [0.0, 0.5, -0.25]"),
            "{text}"
        );
        let back = parse(&text).unwrap();
        assert_eq!(back.keys, keys);
        assert_eq!(
            back.keys
                .meta(17)
                .unwrap()
                .free_tangent(TangentChannel::Rotation(3)),
            Some(omega)
        );
    }

    #[test]
    fn bad_tangents_are_clear_errors() {
        let key = |extra: &str| {
            format!(
                r#"{{"fps": 30, "frames": 10, "keys": [{{"frame": 0, "root_position": [0, 1, 0]{extra}}}]}}"#
            )
        };
        let s = test_humanoid();
        let joint = &s.joints()[2].name;
        assert!(parse(&key(r#", "tangent": "flat""#)).is_ok());
        let e = parse(&key(r#", "tangent": "bezier""#))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bezier") && e.contains("auto-clamped"), "{e}");
        let e = parse(&key(r#", "free_tangents": {"Tail": [0, 0, 0]}"#))
            .unwrap_err()
            .to_string();
        assert!(e.contains("Tail") && e.contains("free tangents"), "{e}");
        let e = parse(&key(&format!(
            r#", "free_tangents": {{"{joint}": [1e40, 0, 0]}}"#
        )))
        .unwrap_err()
        .to_string();
        // Numbers past f32 (JSON has no infinities) are refused where they stand.
        assert!(
            e.contains("keys.json:1:") && e.contains("out of range"),
            "{e}"
        );
        let e = parse(&key(r#", "root_free_tangent": [0, 1e39, 0]"#))
            .unwrap_err()
            .to_string();
        assert!(e.contains("out of range"), "{e}");
        let e = parse(&key(&format!(
            r#", "free_tangents": {{"{joint}": [0, 0, 0], "{joint}": [1, 0, 0]}}"#
        )))
        .unwrap_err()
        .to_string();
        assert!(e.contains("two free tangents"), "{e}");
        // A partial key cannot shape a joint it does not hold.
        let text = format!(
            r#"{{"fps": 30, "frames": 10, "keys": [{{"frame": 0, "root_position": [0, 1, 0]}},
            {{"frame": 4, "partial": true, "rotations": {{"{joint}": [1, 0, 0, 0]}},
              "free_tangents": {{"{}": [0, 0, 0]}}}}]}}"#,
            s.joints()[3].name
        );
        let e = parse(&text).unwrap_err().to_string();
        assert!(e.contains("does not hold"), "{e}");
    }

    #[test]
    fn partial_keys_kinds_and_methods_round_trip() {
        let s = test_humanoid();
        let whole = sample_keys(&s);
        let rest = s.rest_rot_local();
        let rest_root = s.joints()[0].offset;
        // Placeholders as a file reads them back: rest rotations, the rest root position.
        let partial = |t: usize, joints: &[usize]| {
            let mut pose = whole.get(0).unwrap().clone();
            pose.root_pos += Vec3::splat(t as f32 * 0.01);
            for (j, (q, r)) in pose.rot_local.iter_mut().zip(rest).enumerate() {
                if !joints.contains(&j) {
                    *q = *r;
                }
            }
            if !joints.contains(&0) {
                pose.root_pos = rest_root;
            }
            pose
        };
        let mut keys: Vec<(usize, Pose, KeyMeta)> = whole
            .iter()
            .map(|(t, p)| (t, p.clone(), KeyMeta::default()))
            .collect();
        keys[0].2.method_to_next = Some(FillMethod::Hold);
        keys[1].2.kind = KeyKind::Breakdown;
        keys[1].2.method_to_next = Some(FillMethod::Pcmrl);
        keys.push((
            5,
            partial(5, &[0, 3]),
            KeyMeta {
                joints: Some(vec![0, 3]),
                kind: KeyKind::Breakdown,
                method_to_next: Some(FillMethod::Lerp),
                ..KeyMeta::default()
            },
        ));
        keys.push((
            40,
            partial(40, &[6]),
            KeyMeta {
                joints: Some(vec![6]),
                ..KeyMeta::default()
            },
        ));
        let keys = Keyframes::with_meta(64, s.len(), keys).unwrap();
        let text = keys_to_json(&keys, &s, 30.0).unwrap();
        let back = parse_keys(&text, &s, "mem").unwrap();
        assert_eq!(back.keys, keys, "{text}");
        assert_eq!(back.keys.metas()[1].method_to_next, Some(FillMethod::Lerp));
        assert_eq!(back.keys.key_joints(40), Some(vec![6]));
        for needle in [
            "\"partial\": true",
            "\"kind\": \"breakdown\"",
            "\"method_to_next\": \"hold\"",
            "\"method_to_next\": \"pcmrl\"",
        ] {
            assert!(text.contains(needle), "{needle} in {text}");
        }
        assert_eq!(text.matches("root_position").count(), 4, "not for key 40");
        // Whole keys write no new field: files of whole keys read as before.
        let plain = keys_to_json(&whole, &s, 30.0).unwrap();
        assert!(!plain.contains("partial") && !plain.contains("kind") && !plain.contains("method"));
    }

    #[test]
    fn a_partial_key_holds_only_the_joints_it_names() {
        let text = r#"{"fps": 30, "frames": 21, "keys": [
            {"frame": 0, "root_position": [0, 1, 0], "method_to_next": "lerp"},
            {"frame": 10, "partial": true, "kind": "breakdown", "rotations": {"Neck": [0, 1, 0, 0]}},
            {"frame": 20, "root_position": [2, 1, 0], "rotations": {"Spine": [0, 0, 1, 0]}}
        ]}"#;
        let file = parse(text).unwrap();
        let keys = &file.keys;
        let neck = test_humanoid().find("Neck").unwrap();
        assert_eq!(keys.key_joints(10), Some(vec![neck]));
        assert_eq!(keys.meta(10).unwrap().kind, KeyKind::Breakdown);
        assert_eq!(keys.meta(0).unwrap().method_to_next, Some(FillMethod::Lerp));
        assert!(keys.meta(20).unwrap().is_whole());
        // Frame 10's other joints are not keyed there: completion puts them on their own tracks.
        let done = keys.completed();
        let key = done.get(10).unwrap();
        assert_eq!(key.rot_local[neck], Quat::from_xyzw(1.0, 0.0, 0.0, 0.0));
        assert!(
            (key.root_pos - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6,
            "LERP interval"
        );
        let spine = key.rot_local[1];
        let half = Quat::IDENTITY.slerp(Quat::from_xyzw(0.0, 1.0, 0.0, 0.0), 0.5);
        assert!(spine.abs_diff_eq(half, 1e-6), "{spine:?} vs {half:?}");
    }

    #[test]
    fn bad_partial_keys_and_method_names_are_typed_errors() {
        let key = |k: &str| format!(r#"{{"fps": 30, "frames": 10, "keys": [{k}]}}"#);
        let err = parse(&key(
            r#"{"frame": 2, "root_position": [0, 0, 0], "method_to_next": "spline"}"#,
        ))
        .unwrap_err();
        assert!(
            matches!(&err, KeysError::UnknownMethod { frame: 2, name, .. } if name == "spline"),
            "{err}"
        );
        assert!(
            err.to_string().contains("lerp, cubic, pcmrl or hold"),
            "{err}"
        );
        assert!(matches!(
            parse(&key(r#"{"frame": 0, "root_position": [0, 0, 0], "kind": "extreme"}"#)),
            Err(KeysError::UnknownKind { name, .. }) if name == "extreme"
        ));
        assert!(matches!(
            parse(&key(r#"{"frame": 0}"#)),
            Err(KeysError::MissingRootPosition { frame: 0, root, .. }) if root == "Hips"
        ));
        assert!(matches!(
            parse(&key(
                r#"{"frame": 0, "partial": true, "rotations": {"Hips": [1, 0, 0, 0]}}"#
            )),
            Err(KeysError::MissingRootPosition { .. })
        ));
        assert!(matches!(
            parse(&key(
                r#"{"frame": 0, "partial": true, "root_position": [0, 0, 0], "rotations": {"Neck": [1, 0, 0, 0]}}"#
            )),
            Err(KeysError::RootPositionWithoutRoot { .. })
        ));
        assert!(matches!(
            parse(&key(r#"{"frame": 0, "partial": true}"#)),
            Err(KeysError::Keys {
                source: KeyError::NoJoints { frame: 0 },
                ..
            })
        ));
        assert!(matches!(
            parse(&key(r#"{"frame": 0, "partial": true, "rotations": {"Tail": [1, 0, 0, 0]}}"#)),
            Err(KeysError::UnknownJoints { names, .. }) if names == ["Tail"]
        ));
        assert!(matches!(
            parse(&key(
                r#"{"frame": 12, "partial": true, "rotations": {"Neck": [1, 0, 0, 0]}}"#
            )),
            Err(KeysError::Keys {
                source: KeyError::OutOfRange {
                    frame: 12,
                    frames: 10
                },
                ..
            })
        ));
        assert!(matches!(
            parse(&key(
                r#"{"frame": 0, "root_position": [0, 0, 0], "partial": 1}"#
            )),
            Err(KeysError::Json { .. })
        ));
    }

    #[test]
    fn writing_checks_its_inputs() {
        let s = test_humanoid();
        let keys = sample_keys(&s);
        assert!(matches!(
            keys_to_json(&keys, &s, f32::NAN),
            Err(KeysError::BadOutputFps { .. })
        ));
        let other = Skeleton::new(s.joints()[..1].to_vec()).unwrap();
        assert!(matches!(
            keys_to_json(&keys, &other, 30.0),
            Err(KeysError::SkeletonMismatch { .. })
        ));
        // Names that need escaping survive.
        let joints = vec![Joint {
            name: "Root \"main\"".into(),
            parent: None,
            offset: Vec3::ZERO,
            end_site: None,
        }];
        let s = Skeleton::new(joints).unwrap();
        let keys = Keyframes::new(
            1,
            1,
            vec![(
                0,
                Pose {
                    root_pos: Vec3::ZERO,
                    rot_local: vec![Quat::IDENTITY],
                },
            )],
        )
        .unwrap();
        let text = keys_to_json(&keys, &s, 30.0).unwrap();
        assert_eq!(parse_keys(&text, &s, "esc").unwrap().keys, keys);
    }
}
