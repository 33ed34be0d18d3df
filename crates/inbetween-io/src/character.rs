//! The bundled default character and its demo (`assets/default_character.json`), compiled into
//! the binary so that the editor opens on something to play with from any folder.
//!
//! The file is this project's own small description of a skeleton and a few keys; it is read
//! into the core's [`Skeleton`] and [`Keyframes`] here and nowhere else.

use std::collections::BTreeMap;

use glam::{Quat, Vec3};
use serde::Deserialize;
use thiserror::Error;

use inbetween_core::interp::{KeyError, Keyframes};
use inbetween_core::skeleton::SkeletonError;
use inbetween_core::{Joint, Pose, Skeleton};

/// The bundled file's text.
pub const DEFAULT_CHARACTER_JSON: &str = include_str!("../../../assets/default_character.json");

/// A character with a demo: what the editor opens on.
#[derive(Clone, Debug)]
pub struct Character {
    pub name: String,
    pub skeleton: Skeleton,
    pub demo_name: String,
    pub fps: f32,
    pub keys: Keyframes,
}

/// Why a character file could not be read.
#[derive(Debug, Error)]
pub enum CharacterError {
    #[error("not a character file: {source}")]
    Json {
        #[from]
        source: serde_json::Error,
    },
    #[error("joint `{joint}` names the parent `{parent}`, which does not come before it")]
    UnknownParent { joint: String, parent: String },
    #[error("the key at frame {frame} rotates `{joint}`, which the skeleton does not have")]
    UnknownJoint { frame: usize, joint: String },
    #[error(transparent)]
    Skeleton(#[from] SkeletonError),
    #[error(transparent)]
    Keys(#[from] KeyError),
}

#[derive(Deserialize)]
struct File {
    name: String,
    joints: Vec<JointDesc>,
    demo: Demo,
}

#[derive(Deserialize)]
struct JointDesc {
    name: String,
    parent: Option<String>,
    offset: [f32; 3],
    #[serde(default)]
    end_site: Option<[f32; 3]>,
}

#[derive(Deserialize)]
struct Demo {
    name: String,
    fps: f32,
    frames: usize,
    keys: Vec<KeyDesc>,
}

#[derive(Deserialize)]
struct KeyDesc {
    frame: usize,
    root_pos: [f32; 3],
    /// Euler angles in degrees, X then Y then Z about the parent's axes (`q = Rz·Ry·Rx`).
    rot_deg: BTreeMap<String, [f32; 3]>,
}

/// Reads a character file in the bundled format.
pub fn parse(text: &str) -> Result<Character, CharacterError> {
    let file: File = serde_json::from_str(text)?;
    let mut joints: Vec<Joint> = Vec::with_capacity(file.joints.len());
    for j in &file.joints {
        let parent = match &j.parent {
            None => None,
            Some(p) => Some(joints.iter().position(|q| &q.name == p).ok_or_else(|| {
                CharacterError::UnknownParent {
                    joint: j.name.clone(),
                    parent: p.clone(),
                }
            })?),
        };
        joints.push(Joint {
            name: j.name.clone(),
            parent,
            offset: Vec3::from_array(j.offset),
            end_site: j.end_site.map(Vec3::from_array),
        });
    }
    let skeleton = Skeleton::new(joints)?;
    let mut keys = Vec::with_capacity(file.demo.keys.len());
    for k in &file.demo.keys {
        let mut rot_local = vec![Quat::IDENTITY; skeleton.len()];
        for (name, deg) in &k.rot_deg {
            let joint = skeleton
                .find(name)
                .ok_or_else(|| CharacterError::UnknownJoint {
                    frame: k.frame,
                    joint: name.clone(),
                })?;
            rot_local[joint] = euler_xyz_deg(*deg);
        }
        keys.push((
            k.frame,
            Pose {
                root_pos: Vec3::from_array(k.root_pos),
                rot_local,
            },
        ));
    }
    let keys = Keyframes::new(file.demo.frames, skeleton.len(), keys)?;
    Ok(Character {
        name: file.name,
        skeleton,
        demo_name: file.demo.name,
        fps: file.demo.fps,
        keys,
    })
}

/// The bundled default character.
pub fn default_character() -> Result<Character, CharacterError> {
    parse(DEFAULT_CHARACTER_JSON)
}

/// `Rz·Ry·Rx` from degrees: X is applied first.
fn euler_xyz_deg([x, y, z]: [f32; 3]) -> Quat {
    Quat::from_rotation_z(z.to_radians())
        * Quat::from_rotation_y(y.to_radians())
        * Quat::from_rotation_x(x.to_radians())
}

#[cfg(test)]
mod tests {
    use super::*;
    use inbetween_core::Anatomy;
    use inbetween_core::kinematics::rest_positions;

    #[test]
    fn default_character_loads_and_reads_as_a_human() {
        let c = default_character().expect("the bundled character parses");
        assert_eq!(c.skeleton.len(), 21);
        assert!(c.keys.len() >= 4, "the demo has a few keys");
        let anatomy = Anatomy::analyse(&c.skeleton).expect("anatomy finds limbs and groups");
        assert!(anatomy.warnings.is_empty(), "{:?}", anatomy.warnings);
        // Left/right symmetric, so PC-MRL's mirror averaging applies to it.
        let exact = inbetween_core::mirror::mirror_partners(&c.skeleton).expect("symmetric");
        let body = inbetween_core::mirror::body_mirror_partners(
            &c.skeleton,
            &anatomy.valid,
            &anatomy.tails,
        )
        .expect("the body mirrors");
        assert_eq!(exact, body);
        let rest = rest_positions(&c.skeleton);
        let left_hand = c.skeleton.find("LeftHand").expect("LeftHand");
        assert!(rest[left_hand].x > 0.5, "left is +X: {:?}", rest[left_hand]);
        let head = c.skeleton.find("Head").expect("Head");
        assert!((1.4..1.7).contains(&rest[head].y), "{:?}", rest[head]);
        let toe = c.skeleton.find("LeftToe").expect("LeftToe");
        assert!(
            rest[toe].z > 0.0 && rest[toe].y > 0.0,
            "toes point +Z above ground"
        );
    }

    #[test]
    fn broken_files_give_readable_errors() {
        let err = parse("{").expect_err("truncated JSON");
        assert!(err.to_string().starts_with("not a character file"), "{err}");
        let bad_parent =
            DEFAULT_CHARACTER_JSON.replace("\"parent\": \"Spine\"", "\"parent\": \"Nope\"");
        assert!(matches!(
            parse(&bad_parent),
            Err(CharacterError::UnknownParent { .. })
        ));
    }

    #[test]
    fn left_arm_hangs_down_in_the_first_key() {
        let c = default_character().expect("parses");
        let pose = c.keys.get(0).expect("key at 0");
        let arm = c.skeleton.find("LeftArm").expect("LeftArm");
        let dir = pose.rot_local[arm] * Vec3::X;
        assert!(dir.y < -0.9, "{dir:?}");
    }
}
