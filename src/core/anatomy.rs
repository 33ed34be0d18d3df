//! Skeleton preparation for sampling and learning (METHOD §1): the spine chain, body groups,
//! left/right pairs, end effectors, bone tails, and which joints are valid.

use glam::Vec3;
use thiserror::Error;

use super::Skeleton;

/// The five body groups of METHOD §1, in one-hot order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub enum BodyGroup {
    SpineHead = 0,
    LeftArm = 1,
    RightArm = 2,
    LeftLeg = 3,
    RightLeg = 4,
}

impl BodyGroup {
    pub const ALL: [Self; 5] = [Self::SpineHead, Self::LeftArm, Self::RightArm, Self::LeftLeg, Self::RightLeg];
    pub const COUNT: usize = 5;

    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }
}

/// The two hands and two feet (toes where the skeleton has them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EndEffectors {
    pub left_hand: usize,
    pub right_hand: usize,
    pub left_foot: usize,
    pub right_foot: usize,
}

impl EndEffectors {
    #[must_use]
    pub fn all(&self) -> [usize; 4] {
        [self.left_hand, self.right_hand, self.left_foot, self.right_foot]
    }
}

/// Why a skeleton could not be read as a human body.
#[derive(Debug, Error, PartialEq)]
pub enum AnatomyError {
    #[error("could not find {what}: {why}")]
    NotHuman { what: &'static str, why: String },
}

/// A skeleton prepared as METHOD §1 describes.
#[derive(Clone, Debug, PartialEq)]
pub struct Anatomy {
    /// Body group of each joint; `None` for helper joints outside the body (e.g. a ground-level
    /// reference root above the pelvis, IK targets).
    pub group: Vec<Option<BodyGroup>>,
    /// Symmetric (left, right) joint pairs.
    pub pairs: Vec<(usize, usize)>,
    pub end_effectors: EndEffectors,
    /// Root-to-head chain of joints.
    pub spine_chain: Vec<usize>,
    pub pelvis: usize,
    pub head: usize,
    /// Prepared offsets `H_n` (zero below the end effectors), metres.
    pub offsets: Vec<Vec3>,
    /// Prepared tails `T_n` in each joint's frame (end effectors rescaled to 0.1 m, zero below
    /// them and for helpers), metres.
    pub tails: Vec<Vec3>,
    /// Joints with `|T_n| > 1e-6`: the ones sampled and predicted.
    pub valid: Vec<bool>,
    /// Things a user should know about the result (guesses, fallbacks).
    pub warnings: Vec<String>,
}

impl Anatomy {
    /// Prepares a skeleton.
    pub fn analyse(skeleton: &Skeleton) -> Result<Self, AnatomyError> {
        let _ = skeleton;
        Err(AnatomyError::NotHuman { what: "anything", why: "not written yet".into() })
    }

    /// Bone length `|T_n|` of a joint.
    #[must_use]
    pub fn bone_length(&self, joint: usize) -> f32 {
        self.tails[joint].length()
    }

    /// Indices of valid joints, in skeleton order.
    #[must_use]
    pub fn valid_joints(&self) -> Vec<usize> {
        (0..self.valid.len()).filter(|&j| self.valid[j]).collect()
    }

    /// Number of valid joints per body group.
    #[must_use]
    pub fn group_counts(&self) -> [usize; BodyGroup::COUNT] {
        let mut counts = [0; BodyGroup::COUNT];
        for (j, g) in self.group.iter().enumerate() {
            if let (Some(g), true) = (g, self.valid[j]) {
                counts[g.index()] += 1;
            }
        }
        counts
    }
}
