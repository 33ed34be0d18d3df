//! The skeleton: joints in parent-before-child order with their rest offsets (METHOD §0–1).
//!
//! A skeleton is immutable once built; [`Skeleton::new`] checks every invariant the rest of the
//! core relies on (parents before children, unique names, finite offsets), so nothing downstream
//! has to.

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::math::{is_finite_quat, is_finite_vec};

/// One joint of a skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The name from the file (unique within a skeleton).
    pub name: String,
    /// Index of the parent joint; `None` only for the root (index 0).
    pub parent: Option<usize>,
    /// Head of this joint relative to the head of its parent, in the parent's frame, metres (`H_n`).
    pub offset: Vec3,
    /// For a leaf: the bone tip in this joint's frame (a BVH End Site), metres; `None` if unknown.
    pub end_site: Option<Vec3>,
}

/// Why a list of joints is not a skeleton.
#[derive(Debug, Error, PartialEq)]
pub enum SkeletonError {
    #[error("a skeleton needs at least one joint")]
    Empty,
    #[error("joint {index} (`{name}`) must be the root but has a parent")]
    RootHasParent { index: usize, name: String },
    #[error("joint {index} (`{name}`) has no parent, but only joint 0 may be the root")]
    SecondRoot { index: usize, name: String },
    #[error("joint {index} (`{name}`) has parent {parent}, which does not come before it")]
    ParentAfterChild {
        index: usize,
        name: String,
        parent: usize,
    },
    #[error("joint name `{name}` is used twice (joints {first} and {second})")]
    DuplicateName {
        name: String,
        first: usize,
        second: usize,
    },
    #[error("joint `{name}` has a non-finite offset, end site or rest rotation")]
    NonFinite { name: String },
    #[error("{what}: expected {expected} values, got {got}")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// Boxed: errors travel inside others, and the limit's words are long.
    #[error(transparent)]
    TooLarge(Box<crate::limits::LimitError>),
}

impl From<crate::limits::LimitError> for SkeletonError {
    fn from(e: crate::limits::LimitError) -> Self {
        Self::TooLarge(Box::new(e))
    }
}

/// A validated skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    joints: Vec<Joint>,
    children: Vec<Vec<usize>>,
    /// Local rotations of the rest (bind) pose: identity for BVH, the node rotations for glTF.
    rest_rot_local: Vec<Quat>,
}

impl Skeleton {
    /// Builds a skeleton whose rest pose has identity local rotations (the BVH convention).
    pub fn new(joints: Vec<Joint>) -> Result<Self, SkeletonError> {
        let rest = vec![Quat::IDENTITY; joints.len()];
        Self::with_rest_pose(joints, rest)
    }

    /// Builds a skeleton with explicit rest local rotations (the glTF convention).
    pub fn with_rest_pose(
        joints: Vec<Joint>,
        rest_rot_local: Vec<Quat>,
    ) -> Result<Self, SkeletonError> {
        if joints.is_empty() {
            return Err(SkeletonError::Empty);
        }
        if rest_rot_local.len() != joints.len() {
            return Err(SkeletonError::WrongLength {
                what: "rest rotations",
                expected: joints.len(),
                got: rest_rot_local.len(),
            });
        }
        crate::limits::check_joints(joints.len())?;
        let mut children = vec![Vec::new(); joints.len()];
        let mut depth = vec![0usize; joints.len()];
        let mut names = std::collections::HashMap::with_capacity(joints.len());
        for (index, joint) in joints.iter().enumerate() {
            if let Some(parent) = joint.parent
                && parent < index
            {
                depth[index] = depth[parent] + 1;
                crate::limits::check_depth(depth[index])?;
            }
            let name = joint.name.clone();
            match (index, joint.parent) {
                (0, Some(_)) => return Err(SkeletonError::RootHasParent { index, name }),
                (0, None) => {}
                (_, None) => return Err(SkeletonError::SecondRoot { index, name }),
                (_, Some(parent)) if parent >= index => {
                    return Err(SkeletonError::ParentAfterChild {
                        index,
                        name,
                        parent,
                    });
                }
                (_, Some(parent)) => children[parent].push(index),
            }
            if let Some(first) = names.insert(joint.name.as_str(), index) {
                return Err(SkeletonError::DuplicateName {
                    name,
                    first,
                    second: index,
                });
            }
            let finite = is_finite_vec(joint.offset)
                && joint.end_site.is_none_or(is_finite_vec)
                && is_finite_quat(rest_rot_local[index]);
            if !finite {
                return Err(SkeletonError::NonFinite { name });
            }
        }
        let rest_rot_local = rest_rot_local
            .into_iter()
            .map(super::math::normalize_or_identity)
            .collect();
        Ok(Self {
            joints,
            children,
            rest_rot_local,
        })
    }

    /// Number of joints.
    #[must_use]
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Always false: a skeleton has a root. Here for clippy's `len_without_is_empty`.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    #[must_use]
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    #[must_use]
    pub fn joint(&self, index: usize) -> &Joint {
        &self.joints[index]
    }

    #[must_use]
    pub fn parent(&self, index: usize) -> Option<usize> {
        self.joints[index].parent
    }

    /// Children of a joint, in file order.
    #[must_use]
    pub fn children(&self, index: usize) -> &[usize] {
        &self.children[index]
    }

    /// Index of the joint called `name` (exact match).
    #[must_use]
    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Rest pose local rotations.
    #[must_use]
    pub fn rest_rot_local(&self) -> &[Quat] {
        &self.rest_rot_local
    }

    /// Offsets of all joints, in order.
    pub fn offsets(&self) -> impl ExactSizeIterator<Item = Vec3> + '_ {
        self.joints.iter().map(|j| j.offset)
    }

    /// Depth of each joint (root = 0).
    #[must_use]
    pub fn depths(&self) -> Vec<usize> {
        let mut depth = vec![0; self.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent {
                depth[i] = depth[p] + 1;
            }
        }
        depth
    }

    /// Whether `ancestor` is `joint` or one of its ancestors.
    #[must_use]
    pub fn is_ancestor_or_self(&self, ancestor: usize, joint: usize) -> bool {
        let mut cur = Some(joint);
        while let Some(c) = cur {
            if c == ancestor {
                return true;
            }
            cur = self.joints[c].parent;
        }
        false
    }

    /// The same skeleton with every offset, end site and rest rotation expressed in a world
    /// rotated by `world_from_file` (used once at import to convert axis conventions).
    #[must_use]
    pub fn rotated(&self, world_from_file: Quat) -> Self {
        let inv = world_from_file.inverse();
        let joints = self
            .joints
            .iter()
            .map(|j| Joint {
                name: j.name.clone(),
                parent: j.parent,
                offset: world_from_file * j.offset,
                end_site: j.end_site.map(|e| world_from_file * e),
            })
            .collect();
        let rest = self
            .rest_rot_local
            .iter()
            .map(|&q| world_from_file * q * inv)
            .collect();
        Self {
            joints,
            children: self.children.clone(),
            rest_rot_local: rest,
        }
    }

    /// The same skeleton with every length multiplied by `scale` (file units → metres).
    #[must_use]
    pub fn scaled(&self, scale: f32) -> Self {
        let mut out = self.clone();
        for j in &mut out.joints {
            j.offset *= scale;
            j.end_site = j.end_site.map(|e| e * scale);
        }
        out
    }

    /// Height of the rest pose along Y (the skeleton's length units): the standing height of a
    /// skeleton whose rest pose stands upright.
    #[must_use]
    pub fn standing_height(&self) -> f32 {
        let rest = crate::kinematics::rest_positions(self);
        let (lo, hi) = rest
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.y), hi.max(p.y))
            });
        if hi >= lo { hi - lo } else { 0.0 }
    }

    /// A hash of joint names and hierarchy only (not offsets): skeletons that share it have the
    /// same joints in the same order, e.g. one rig on subjects of different sizes.
    #[must_use]
    pub fn topology_fingerprint(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for j in &self.joints {
            for &b in j
                .name
                .as_bytes()
                .iter()
                .chain(&[0])
                .chain(&j.parent.map_or(u64::MAX, |p| p as u64).to_le_bytes())
            {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
        format!("{h:016x}")
    }

    /// A stable fingerprint of joint names, hierarchy and offsets (to 0.01 mm): models trained
    /// for one skeleton record it, and refuse to load for another.
    #[must_use]
    pub fn fingerprint(&self) -> String {
        const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
        const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;
        let mut h = FNV_OFFSET;
        let mut feed = |bytes: &[u8]| {
            for &b in bytes {
                h ^= u64::from(b);
                h = h.wrapping_mul(FNV_PRIME);
            }
        };
        for j in &self.joints {
            feed(j.name.as_bytes());
            feed(&[0]);
            feed(&j.parent.map_or(u64::MAX, |p| p as u64).to_le_bytes());
            for c in j.offset.to_array() {
                let q = (f64::from(c) * 1e5).round() as i64;
                feed(&q.to_le_bytes());
            }
        }
        format!("{h:016x}")
    }
}

/// Units a length in a file can be in, with the factor to metres.
pub const KNOWN_UNITS: [(&str, f32); 5] = [
    ("m", 1.0),
    ("cm", 0.01),
    ("mm", 0.001),
    ("in", 0.0254),
    ("cmu", 0.056_444),
];

/// Guesses the unit of a skeleton from its standing height in file units: the known unit that
/// makes it closest (in ratio) to a 1.7 m person. Returns (name, metres per unit).
#[must_use]
pub fn guess_units(standing_height: f32) -> (&'static str, f32) {
    if !(standing_height.is_finite() && standing_height > 0.0) {
        return KNOWN_UNITS[0];
    }
    let mut best = KNOWN_UNITS[0];
    let mut best_err = f32::INFINITY;
    for unit in KNOWN_UNITS {
        let err = (standing_height * unit.1 / 1.7).ln().abs();
        if err < best_err {
            best = unit;
            best_err = err;
        }
    }
    best
}

/// Looks a unit up by name (`m`, `cm`, `mm`, `in`, `cmu`) or parses a number of metres per unit.
#[must_use]
pub fn parse_units(text: &str) -> Option<f32> {
    KNOWN_UNITS
        .iter()
        .find(|(name, _)| name.eq_ignore_ascii_case(text))
        .map(|u| u.1)
        .or_else(|| {
            text.parse::<f32>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
        })
}

/// One joint as JSON: name, parent, offset (m), end site (m).
pub type JointRecord = (String, Option<usize>, [f32; 3], Option<[f32; 3]>);

/// A skeleton as JSON (names, hierarchy, offsets, end sites, rest rotations).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SkeletonRecord {
    pub joints: Vec<JointRecord>,
    pub rest_rot_local: Vec<[f32; 4]>,
}

impl SkeletonRecord {
    /// The record of `skeleton`.
    #[must_use]
    pub fn of(skeleton: &Skeleton) -> Self {
        Self {
            joints: skeleton
                .joints()
                .iter()
                .map(|j| {
                    (
                        j.name.clone(),
                        j.parent,
                        j.offset.to_array(),
                        j.end_site.map(|e| e.to_array()),
                    )
                })
                .collect(),
            rest_rot_local: skeleton
                .rest_rot_local()
                .iter()
                .map(|q| q.to_array())
                .collect(),
        }
    }

    /// The skeleton again (checked as [`Skeleton::with_rest_pose`] checks it).
    pub fn skeleton(&self) -> Result<Skeleton, SkeletonError> {
        let joints = self
            .joints
            .iter()
            .map(|(name, parent, offset, end)| Joint {
                name: name.clone(),
                parent: *parent,
                offset: Vec3::from_array(*offset),
                end_site: end.map(Vec3::from_array),
            })
            .collect();
        Skeleton::with_rest_pose(
            joints,
            self.rest_rot_local
                .iter()
                .map(|q| Quat::from_array(*q))
                .collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::test_humanoid;

    #[test]
    fn rejects_bad_hierarchies() {
        let mut joints = test_humanoid().joints().to_vec();
        joints[3].parent = Some(5);
        assert!(matches!(
            Skeleton::new(joints),
            Err(SkeletonError::ParentAfterChild { index: 3, .. })
        ));
        let mut joints = test_humanoid().joints().to_vec();
        joints[5].name = "Hips".into();
        assert!(matches!(
            Skeleton::new(joints),
            Err(SkeletonError::DuplicateName { .. })
        ));
        let mut joints = test_humanoid().joints().to_vec();
        joints[2].offset.x = f32::NAN;
        assert!(matches!(
            Skeleton::new(joints),
            Err(SkeletonError::NonFinite { .. })
        ));
        assert_eq!(Skeleton::new(vec![]), Err(SkeletonError::Empty));
    }

    #[test]
    fn fingerprint_changes_with_offsets_only_beyond_tolerance() {
        let a = test_humanoid();
        let mut joints = a.joints().to_vec();
        joints[6].offset.x += 1e-7;
        assert_eq!(
            a.fingerprint(),
            Skeleton::new(joints.clone()).unwrap().fingerprint()
        );
        joints[6].offset.x += 1e-3;
        assert_ne!(
            a.fingerprint(),
            Skeleton::new(joints).unwrap().fingerprint()
        );
    }

    #[test]
    fn units_are_guessed_from_height() {
        assert_eq!(guess_units(1.75).0, "m");
        assert_eq!(guess_units(172.0).0, "cm");
        assert_eq!(guess_units(30.5).0, "cmu");
        assert_eq!(guess_units(1720.0).0, "mm");
        assert_eq!(parse_units("CM"), Some(0.01));
        assert_eq!(parse_units("0.5"), Some(0.5));
        assert_eq!(parse_units("-1"), None);
    }
}
