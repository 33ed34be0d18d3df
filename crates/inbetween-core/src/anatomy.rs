//! Skeleton preparation for sampling and learning (METHOD §1): the spine chain, body groups,
//! left/right pairs, end effectors, bone tails, and which joints are valid.

use glam::{Quat, Vec3};
use thiserror::Error;

use super::kinematics::{fk_local, rest_positions};
use super::math::EPS_LEN;
use super::{Clip, Skeleton};

/// Length of the tails of hands and feet after preparation (METHOD §1).
pub const END_EFFECTOR_TAIL_M: f32 = 0.1;
/// Length given to a leaf bone whose tip no file tells (glTF leaves).
pub const MADE_UP_TAIL_M: f32 = 0.1;

/// The five body groups of METHOD §1, in one-hot order.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum BodyGroup {
    SpineHead = 0,
    LeftArm = 1,
    RightArm = 2,
    LeftLeg = 3,
    RightLeg = 4,
}

impl BodyGroup {
    pub const ALL: [Self; 5] = [
        Self::SpineHead,
        Self::LeftArm,
        Self::RightArm,
        Self::LeftLeg,
        Self::RightLeg,
    ];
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
    /// The ankles: the foot effector, or the joint a toe effector hangs from. The same place
    /// on skeletons with and without toes (CMU MotionBuilder and Bandai end their legs in toes,
    /// the Daz-friendly CMU skeleton in the foot), so landmarks that compare across skeletons.
    pub left_ankle: usize,
    pub right_ankle: usize,
}

impl EndEffectors {
    /// The hands (the arms' ends), feet (the legs' toes, else ankles) and ankles of `limbs`.
    fn of(limbs: &Limbs) -> Self {
        let foot = |l: Limb| l.tip.unwrap_or(l.end);
        Self {
            left_hand: limbs.left_arm.end,
            right_hand: limbs.right_arm.end,
            left_foot: foot(limbs.left_leg),
            right_foot: foot(limbs.right_leg),
            left_ankle: limbs.left_leg.end,
            right_ankle: limbs.right_leg.end,
        }
    }

    #[must_use]
    pub fn all(&self) -> [usize; 4] {
        [
            self.left_hand,
            self.right_hand,
            self.left_foot,
            self.right_foot,
        ]
    }

    /// Hands and ankles: the landmarks to compare between two skeletons.
    #[must_use]
    pub fn landmarks(&self) -> [usize; 4] {
        [
            self.left_hand,
            self.right_hand,
            self.left_ankle,
            self.right_ankle,
        ]
    }
}

/// Why a skeleton could not be read as a human body.
#[derive(Debug, Error, PartialEq)]
pub enum AnatomyError {
    /// `role` is the body-map role that could not be found (`hips`, `left.upper_arm`, …): a
    /// body map that names it makes the skeleton readable.
    #[error("could not find {what} (body-map role `{role}`): {why}")]
    NotHuman {
        what: &'static str,
        role: &'static str,
        why: String,
    },
}

/// One limb's joints from the body outward.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Limb {
    /// Clavicle / shoulder for an arm, a hip helper for a leg, when the rig has one.
    pub root: Option<usize>,
    /// Upper arm or thigh.
    pub upper: usize,
    /// Forearm or shin.
    pub lower: usize,
    /// Hand or foot (ankle).
    pub end: usize,
    /// Toe (legs) when the rig has one.
    pub tip: Option<usize>,
}

impl Limb {
    /// The joint the limb's subtree starts at (its root, else the upper bone).
    #[must_use]
    pub fn first(&self) -> usize {
        self.root.unwrap_or(self.upper)
    }

    /// Root, upper, lower, end and tip, from the body outward (`None` where the rig has none).
    #[must_use]
    pub fn joints(&self) -> [Option<usize>; 5] {
        [
            self.root,
            Some(self.upper),
            Some(self.lower),
            Some(self.end),
            self.tip,
        ]
    }
}

/// The four limbs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Limbs {
    pub left_arm: Limb,
    pub right_arm: Limb,
    pub left_leg: Limb,
    pub right_leg: Limb,
}

impl Limbs {
    /// The limbs in body-group order (left arm, right arm, left leg, right leg).
    #[must_use]
    pub fn all(&self) -> [(BodyGroup, Limb); 4] {
        [
            (BodyGroup::LeftArm, self.left_arm),
            (BodyGroup::RightArm, self.right_arm),
            (BodyGroup::LeftLeg, self.left_leg),
            (BodyGroup::RightLeg, self.right_leg),
        ]
    }
}

/// A skeleton prepared as METHOD §1 describes.
#[derive(Clone, Debug, PartialEq)]
pub struct Anatomy {
    /// Body group of each joint; `None` for helper joints outside the body (e.g. a ground-level
    /// reference root above the pelvis, IK targets, twist and share bones).
    pub group: Vec<Option<BodyGroup>>,
    /// Symmetric (left, right) joint pairs.
    pub pairs: Vec<(usize, usize)>,
    pub end_effectors: EndEffectors,
    /// Root-to-head chain of joints.
    pub spine_chain: Vec<usize>,
    pub pelvis: usize,
    pub head: usize,
    /// The four limbs, from the body outward: the joints a two-bone IK solver rotates.
    pub limbs: Limbs,
    /// The first joint of the spine chain named like a neck (else the one above the arms).
    pub neck: Option<usize>,
    /// Joints carried along in motion but outside the body (twist/roll/share/helper/corrective/IK/pole bones, face, fingers, toes beyond the first, a ground-level rig root).
    pub outside: Vec<usize>,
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

/// What the search (or a body map) decided; everything else follows from it.
pub(crate) struct Roles {
    pub spine_chain: Vec<usize>,
    pub pelvis: usize,
    pub head: usize,
    pub neck: Option<usize>,
    pub limbs: Limbs,
    /// Guesses made while finding hands and feet (reported after the joints left out).
    pub effector_warnings: Vec<String>,
    pub names: Names,
}

impl Anatomy {
    /// Prepares a skeleton: finds the spine chain (root to head), the limbs that branch off it,
    /// their end effectors, and from those the groups, pairs, tails and valid joints. Sides told
    /// by position come from the rest pose; when it does not stand, `warnings` says so (see
    /// [`Anatomy::analyse_clip`] and [`Anatomy::analyse_with_pose`]).
    pub fn analyse(skeleton: &Skeleton) -> Result<Self, AnatomyError> {
        let rest = rest_positions(skeleton);
        let mut warnings = Vec::new();
        let roles = find_roles(skeleton, &rest, &mut warnings)?;
        if !stands(&rest, &roles) {
            warnings.push(
                "the rest pose does not stand upright (the head is not above the hips): sides \
                 told by position may be wrong; analyse a standing frame instead"
                    .to_string(),
            );
        }
        Ok(Self::from_roles(skeleton, roles, warnings))
    }

    /// Like [`Anatomy::analyse`], with positions (for sides told by position and the standing
    /// check) read from one frame's local rotations instead of the rest pose. `frame` is only
    /// reported in `warnings`.
    pub fn analyse_with_pose(
        skeleton: &Skeleton,
        rot_local: &[Quat],
        frame: usize,
    ) -> Result<Self, AnatomyError> {
        let pos = pose_positions(skeleton, rot_local);
        let mut warnings = Vec::new();
        let roles = find_roles(skeleton, &pos, &mut warnings)?;
        warnings.push(if stands(&pos, &roles) {
            format!("the standing pose was read from frame {frame}")
        } else {
            format!("frame {frame}, used as the standing pose, does not stand upright either")
        });
        Ok(Self::from_roles(skeleton, roles, warnings))
    }

    /// Reads a skeleton with the motion it comes with: the rest pose where it stands, else the
    /// first frame that stands (frame 0 first), and `warnings` says which frame was used.
    pub fn analyse_clip(skeleton: &Skeleton, clip: &Clip) -> Result<Self, AnatomyError> {
        let rest = rest_positions(skeleton);
        let mut scratch = Vec::new();
        let Ok(roles) = find_roles(skeleton, &rest, &mut scratch) else {
            return Self::first_standing_frame(skeleton, clip).map_or_else(
                || Self::analyse(skeleton),
                |f| Self::analyse_with_pose(skeleton, clip.frame_rotations(f), f),
            );
        };
        if stands(&rest, &roles) || clip.num_joints() != skeleton.len() {
            return Self::analyse(skeleton);
        }
        match Self::first_standing_frame(skeleton, clip) {
            Some(f) => Self::analyse_with_pose(skeleton, clip.frame_rotations(f), f),
            None => Self::analyse(skeleton),
        }
    }

    fn first_standing_frame(skeleton: &Skeleton, clip: &Clip) -> Option<usize> {
        if clip.num_joints() != skeleton.len() {
            return None;
        }
        (0..clip.frames()).find(|&f| {
            let pos = pose_positions(skeleton, clip.frame_rotations(f));
            let mut scratch = Vec::new();
            find_roles(skeleton, &pos, &mut scratch).is_ok_and(|r| stands(&pos, &r))
        })
    }

    /// The downstream fields (groups, pairs, end effectors, tails, valid joints) from roles.
    pub(crate) fn from_roles(skeleton: &Skeleton, roles: Roles, mut warnings: Vec<String>) -> Self {
        let n = skeleton.len();
        let Roles {
            spine_chain,
            pelvis,
            head,
            neck,
            limbs,
            effector_warnings,
            names,
        } = roles;
        let on_chain = membership(n, &spine_chain);
        let role_joint = role_joints(&on_chain, &limbs);
        let helper = body_helpers(skeleton, &names, &on_chain, head, &role_joint);
        let branches = limbs
            .all()
            .map(|(g, l)| (g, limb_branch(skeleton, &on_chain, l)));
        let mut group = body_groups(skeleton, pelvis, &branches);
        let end_effectors = EndEffectors::of(&limbs);
        let (below_effector, face_cut) =
            cut_joints(skeleton, &names, &end_effectors, &limbs, head, &on_chain);
        ungroup_helpers(skeleton, &helper, &below_effector, &role_joint, &mut group);
        let outside_names: Vec<&str> = (0..n)
            .filter(|&j| group[j].is_none())
            .map(|j| skeleton.joint(j).name.as_str())
            .collect();
        if !outside_names.is_empty() {
            warnings.push(format!(
                "outside the body (not sampled): {}",
                outside_names.join(", ")
            ));
        }
        warnings.extend(effector_warnings);

        let reaches_body = reaches_body(skeleton, &helper, &group);
        let ctx = TailContext {
            skeleton,
            on_chain: &on_chain,
            chain: &spine_chain,
            effectors: end_effectors,
            helper: &helper,
            group: &group,
            sides: &names.side,
            role_joint: &role_joint,
            reaches_body: &reaches_body,
        };
        let (offsets, tails) = ctx.offsets_and_tails(&below_effector, face_cut.then_some(head));
        let valid: Vec<bool> = tails.iter().map(|t| t.length() > EPS_LEN).collect();
        let pairs = symmetric_pairs(skeleton, &names, &group, &limbs, &branches, &valid);
        let outside = (0..n)
            .filter(|&j| group[j].is_none() || below_effector[j])
            .collect();

        Self {
            group,
            pairs,
            end_effectors,
            spine_chain,
            pelvis,
            head,
            limbs,
            neck,
            outside,
            offsets,
            tails,
            valid,
            warnings,
        }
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

/// Tail of a head whose face was cut off (metres).
pub const HEAD_TAIL_M: f32 = 0.2;

/// Whether the head is above the hips (Y up): the pose stands.
fn stands(pos: &[Vec3], roles: &Roles) -> bool {
    let up = pos[roles.head] - pos[roles.pelvis];
    up.length() > EPS_LEN && up.y > 0.5 * up.length()
}

fn pose_positions(skeleton: &Skeleton, rot_local: &[Quat]) -> Vec<Vec3> {
    let n = skeleton.len();
    if rot_local.len() != n {
        return rest_positions(skeleton);
    }
    let mut pos = vec![Vec3::ZERO; n];
    let mut rot = vec![Quat::IDENTITY; n];
    fk_local(
        skeleton,
        skeleton.joint(0).offset,
        rot_local,
        None,
        &mut pos,
        &mut rot,
    );
    pos
}

/// Finds the spine chain, the limbs and their ends from names, hierarchy and `pos` (global
/// positions of a standing pose, for sides told by position).
pub(crate) fn find_roles(
    skeleton: &Skeleton,
    pos: &[Vec3],
    warnings: &mut Vec<String>,
) -> Result<Roles, AnatomyError> {
    let n = skeleton.len();
    let names = Names::new(skeleton);
    let sums = SubtreeSums::new(skeleton, &names.side, pos);
    let spine_chain = spine_chain(skeleton, &names, &sums, pos, warnings);
    let head = *spine_chain.last().unwrap_or(&0);
    let on_chain = membership(n, &spine_chain);
    let helper = helper_joints(skeleton, &names, &on_chain);

    let levels = limb_levels(skeleton, &names, &sums, pos, &spine_chain, &on_chain);
    let Some((pelvis, leg_branches)) = levels.first().cloned() else {
        return Err(AnatomyError::NotHuman {
            what: "the legs",
            role: "hips",
            why: format!(
                "no joint on the spine chain ({}) has a left and a right limb below it",
                chain_names(skeleton, &spine_chain)
            ),
        });
    };
    let Some((arm_level, arm_branches)) = levels.get(1).cloned() else {
        return Err(AnatomyError::NotHuman {
            what: "the arms",
            role: "left.upper_arm",
            why: format!(
                "only one joint on the spine chain ({}) has a left and a right limb below it",
                chain_names(skeleton, &spine_chain)
            ),
        });
    };
    let pick = |branches: &[(usize, Side)], side: Side| -> usize {
        // The largest branch of that side: a tail or a prop joint loses against a limb.
        branches
            .iter()
            .filter(|b| b.1 == side)
            .map(|b| b.0)
            .max_by(|&a, &b| larger_branch(skeleton, &sums.size, a, b))
            .unwrap_or(0)
    };

    let limbs = LimbFinder {
        skeleton,
        names: &names,
        helper: &helper,
        size: &sums.size,
    };
    let (la, ra) = (
        pick(&arm_branches, Side::Left),
        pick(&arm_branches, Side::Right),
    );
    let (ll, rl) = (
        pick(&leg_branches, Side::Left),
        pick(&leg_branches, Side::Right),
    );
    // Feet before hands: the order today's warnings come in.
    let mut effector_warnings = Vec::new();
    let left_leg = limbs.leg(ll, &mut effector_warnings);
    let right_leg = limbs.leg(rl, &mut effector_warnings);
    let left_arm = limbs.arm(la, &mut effector_warnings);
    let right_arm = limbs.arm(ra, &mut effector_warnings);

    let neck = find_neck(&spine_chain, &names, pelvis, arm_level, head);

    Ok(Roles {
        spine_chain,
        pelvis,
        head,
        neck,
        limbs: Limbs {
            left_arm,
            right_arm,
            left_leg,
            right_leg,
        },
        effector_warnings,
        names,
    })
}

/// The joints of the spine chain with a left and a right limb below them, bottom up, each with
/// its limb branches and their sides. A branch is a child of a chain joint that is not on the
/// chain, has children of its own (eyes and IK targets are single joints) and has a side; below
/// a child without a side (a pelvis beside the spine, a chest or clavicle root), its children.
fn limb_levels(
    skeleton: &Skeleton,
    names: &Names,
    sums: &SubtreeSums,
    pos: &[Vec3],
    spine_chain: &[usize],
    on_chain: &[bool],
) -> Vec<(usize, Vec<(usize, Side)>)> {
    let sides = &names.side;
    let named_helper = &names.helper;
    let candidate = |j: usize| !on_chain[j] && !named_helper[j] && !skeleton.children(j).is_empty();
    let mut levels: Vec<(usize, Vec<(usize, Side)>)> = Vec::new();
    for &c in spine_chain {
        let mut limbs = Vec::new();
        for &child in skeleton.children(c) {
            if !candidate(child) {
                continue;
            }
            if let Some(side) = branch_side(sums, child, pos, c) {
                limbs.push((child, side));
            } else {
                for &grandchild in skeleton.children(child) {
                    if !candidate(grandchild) || sides[grandchild].is_none() {
                        continue;
                    }
                    if let Some(side) = branch_side(sums, grandchild, pos, c) {
                        limbs.push((grandchild, side));
                    }
                }
            }
        }
        if limbs.iter().any(|l| l.1 == Side::Left) && limbs.iter().any(|l| l.1 == Side::Right) {
            levels.push((c, limbs));
        }
    }
    levels
}

/// Words naming a hand.
const HAND_WORDS: &[&[&str]] = &[&["hand", "wrist", "palm"]];
/// Words naming a toe (looked for first), then a foot.
const FOOT_WORDS: &[&[&str]] = &[&["toe", "toes", "toebase", "ball"], &["foot", "ankle"]];

/// What finding a limb down its branch reads: the skeleton, its joint names, its helper joints
/// and each joint's subtree size.
struct LimbFinder<'a> {
    skeleton: &'a Skeleton,
    names: &'a Names,
    helper: &'a [bool],
    size: &'a [usize],
}

impl LimbFinder<'_> {
    /// The first joint of `chain` named by a group of `words` (the groups in order); where no
    /// name says it, the first joint where the chain fans out (fingers), else its end, with a
    /// warning that names the `what` missing.
    fn effector(
        &self,
        chain: &[usize],
        words: &[&[&str]],
        what: &str,
        warnings: &mut Vec<String>,
    ) -> usize {
        for group_words in words {
            if let Some(&j) = chain.iter().find(|&&j| self.names.has(j, group_words)) {
                return j;
            }
        }
        // No name says it: the first joint where the chain fans out (fingers), else its end.
        let j = chain
            .iter()
            .copied()
            .find(|&j| {
                self.skeleton
                    .children(j)
                    .iter()
                    .filter(|&&c| !self.helper[c])
                    .count()
                    >= 2
            })
            .unwrap_or(chain[chain.len() - 1]);
        warnings.push(format!(
            "no joint named like a {what}: using `{}`",
            self.skeleton.joint(j).name
        ));
        j
    }

    /// The leg down `branch`, to the ankle and the toe below it where there is one.
    fn leg(&self, branch: usize, warnings: &mut Vec<String>) -> Limb {
        let chain = main_chain(self.skeleton, branch, self.helper, self.size);
        let effector = self.effector(&chain, FOOT_WORDS, "foot or toe", warnings);
        let upto = &chain[..=chain.iter().position(|&j| j == effector).unwrap_or(0)];
        // The ankle: a toe effector hangs from the joint named foot or ankle (else its parent).
        let (end, tip) = if self.names.has(effector, FOOT_WORDS[0]) {
            let named = upto
                .iter()
                .rev()
                .skip(1)
                .find(|&&j| self.names.has(j, FOOT_WORDS[1]));
            match (named, self.skeleton.parent(effector)) {
                (Some(&a), _) => (a, Some(effector)),
                (None, Some(p)) if upto.contains(&p) => (p, Some(effector)),
                _ => (effector, None),
            }
        } else if self.names.has(effector, &["ankle"])
            && let Some(&next) = chain.get(upto.len())
            && self.names.has(next, &["foot"])
        {
            // SMPL's and Kinect's ankle → foot: the foot is the toe.
            (effector, Some(next))
        } else {
            (effector, None)
        };
        limb_from_chain(upto, end, tip, self.helper)
    }

    /// The arm down `branch`, to the hand.
    fn arm(&self, branch: usize, warnings: &mut Vec<String>) -> Limb {
        let chain = main_chain(self.skeleton, branch, self.helper, self.size);
        let end = self.effector(&chain, HAND_WORDS, "hand", warnings);
        let upto = &chain[..=chain.iter().position(|&j| j == end).unwrap_or(0)];
        limb_from_chain(upto, end, None, self.helper)
    }
}

/// The neck: a joint named so between the hips and the head, else the one above the arms'
/// level when that is below the head.
fn find_neck(
    spine_chain: &[usize],
    names: &Names,
    pelvis: usize,
    arm_level: usize,
    head: usize,
) -> Option<usize> {
    let head_pos = spine_chain.iter().position(|&j| j == head).unwrap_or(0);
    let arm_pos = spine_chain
        .iter()
        .position(|&j| j == arm_level)
        .unwrap_or(0);
    let pelvis_pos = spine_chain.iter().position(|&j| j == pelvis).unwrap_or(0);
    spine_chain[pelvis_pos + 1..head_pos]
        .iter()
        .copied()
        .find(|&j| names.has(j, &["neck"]))
        .or_else(|| (arm_pos + 1 < head_pos).then(|| spine_chain[arm_pos + 1]))
}

/// A limb from its main chain down to `end`: helpers (twist bones in the chain) skipped, the
/// last three joints are upper, lower and end, and a longer chain starts at its root.
fn limb_from_chain(chain: &[usize], end: usize, tip: Option<usize>, helper: &[bool]) -> Limb {
    let mut core: Vec<usize> = chain
        .iter()
        .copied()
        .filter(|&j| !helper[j] || j == chain[0] || j == end)
        .collect();
    if let Some(p) = core.iter().position(|&j| j == end) {
        core.truncate(p + 1);
    }
    let k = core.len();
    let (upper, lower) = match k {
        0 | 1 => (end, end),
        2 => (core[0], end),
        _ => (core[k - 3], core[k - 2]),
    };
    Limb {
        root: (k >= 4).then(|| core[0]),
        upper,
        lower,
        end,
        tip,
    }
}

/// The joint a limb's subtree (its body group) starts at: the limb's first joint, and above
/// it joints that still have a side, up to the spine chain (CMU's `LHipJoint` above the thigh).
pub(crate) fn limb_branch(skeleton: &Skeleton, on_chain: &[bool], limb: Limb) -> usize {
    let mut j = limb.first();
    while let Some(p) = skeleton.parent(j) {
        if on_chain[p] || side_of(&skeleton.joint(p).name).is_none() {
            break;
        }
        j = p;
    }
    j
}

/// Words of helper bones: carried in motion, outside the body.
const HELPER_WORDS: &[&str] = &[
    "twist",
    "roll",
    "share",
    "helper",
    "corrective",
    "cor",
    "pole",
    "ik",
    "mch",
    "org",
    "vb",
    "sharebone",
    "twistcor",
    "correctiveroot",
    "interaction",
    "mass",
    "prop",
    "weapon",
    "attach",
];

/// Whether a name says the joint is a helper bone (twist, roll, share, helper, corrective, IK,
/// pole, Rigify's `MCH-` and `ORG-`).
#[must_use]
pub fn is_helper_name(name: &str) -> bool {
    helper_from_words(name, &name_words(name))
}

fn helper_from_words(name: &str, words: &[String]) -> bool {
    let lower = name.to_lowercase();
    if ["ik_", "mch-", "org-", "vb "]
        .iter()
        .any(|p| lower.starts_with(p))
    {
        return true;
    }
    words.iter().any(|w| {
        HELPER_WORDS.contains(&w.as_str())
            || ["twist", "roll", "share", "helper", "corrective", "pole"]
                .iter()
                .any(|k| w.starts_with(k))
    })
}

/// The joints with a role: the spine chain and each limb's root, upper, lower, end and tip.
fn role_joints(on_chain: &[bool], limbs: &Limbs) -> Vec<bool> {
    let mut role_joint = on_chain.to_vec();
    for (_, l) in limbs.all() {
        for j in l.joints().into_iter().flatten() {
            role_joint[j] = true;
        }
    }
    role_joint
}

/// [`helper_joints`], and leaves hanging off the spine below the head with no tip to tell
/// (breast, rib and prop bones of game rigs): they are not body either.
fn body_helpers(
    skeleton: &Skeleton,
    names: &Names,
    on_chain: &[bool],
    head: usize,
    role_joint: &[bool],
) -> Vec<bool> {
    let mut helper = helper_joints(skeleton, names, role_joint);
    for j in 0..skeleton.len() {
        if let Some(p) = skeleton.parent(j)
            && on_chain[p]
            && p != head
            && !role_joint[j]
            && skeleton.children(j).is_empty()
            && skeleton.joint(j).end_site.is_none()
        {
            helper[j] = true;
        }
    }
    helper
}

/// Each joint's group: the limbs' subtrees, the rest below the pelvis spine and head, and
/// what is above the pelvis (a reference root and what hangs off it) outside the body.
fn body_groups(
    skeleton: &Skeleton,
    pelvis: usize,
    branches: &[(BodyGroup, usize)],
) -> Vec<Option<BodyGroup>> {
    let mut group: Vec<Option<BodyGroup>> = vec![None; skeleton.len()];
    for j in subtree(skeleton, pelvis) {
        group[j] = Some(BodyGroup::SpineHead);
    }
    for &(g, root) in branches {
        for j in subtree(skeleton, root) {
            group[j] = Some(g);
        }
    }
    group
}

/// The joints cut off like fingers (kept in their group, not sampled): below the effectors,
/// fingers beside the hand and toes beside the toe, a face below the head (more than two
/// joints: a pair of eyes stays), and tip markers (`_End`, `Nub`). Also whether the face was cut.
fn cut_joints(
    skeleton: &Skeleton,
    names: &Names,
    end_effectors: &EndEffectors,
    limbs: &Limbs,
    head: usize,
    on_chain: &[bool],
) -> (Vec<bool>, bool) {
    let n = skeleton.len();
    let mut cut = vec![false; n];
    let cut_below = |j: usize, cut: &mut [bool]| {
        for k in subtree(skeleton, j) {
            cut[k] = true;
        }
    };
    for e in end_effectors.all() {
        for j in subtree(skeleton, e).into_iter().skip(1) {
            cut[j] = true;
        }
    }
    // Rigs whose palm is one of several children of the forearm (RobotExpressive) carry the
    // other fingers beside the hand, not below it: they are hand too.
    for e in [end_effectors.left_hand, end_effectors.right_hand] {
        let Some(p) = skeleton.parent(e) else {
            continue;
        };
        for &sibling in skeleton.children(p) {
            if sibling != e && names.has(sibling, HAND_PART_WORDS) {
                cut_below(sibling, &mut cut);
            }
        }
    }
    // Toes beside the toe effector (MakeHuman's five toes under the foot) are foot too.
    for l in [limbs.left_leg, limbs.right_leg] {
        let Some(toe) = l.tip else {
            continue;
        };
        for &sibling in skeleton.children(l.end) {
            if sibling != toe && names.has(sibling, &["toe", "toes"]) {
                cut_below(sibling, &mut cut);
            }
        }
    }
    let face = subtree(skeleton, head);
    let face_cut = face.len() > 3;
    if face_cut {
        for &j in &face[1..] {
            cut[j] = true;
        }
    }
    for j in 0..n {
        if !on_chain[j] && skeleton.children(j).is_empty() && names.tip[j] {
            cut[j] = true;
        }
    }
    (cut, face_cut)
}

/// Helpers leave the body: one carrying no body joint takes what hangs off it along (Rigify's
/// ORG chains, a rib twist and its breast); one inside a limb (Daz's `lThighTwist` above the
/// shin) leaves the joints below it in the limb.
fn ungroup_helpers(
    skeleton: &Skeleton,
    helper: &[bool],
    cut: &[bool],
    role_joint: &[bool],
    group: &mut [Option<BodyGroup>],
) {
    let n = skeleton.len();
    let role_below = marked_in_subtree(skeleton, role_joint.to_vec());
    // From the root down (parents come first): a helper without a role below takes its whole
    // subtree out of the body, cut joints excepted.
    let mut taken_out = vec![false; n];
    for j in 0..n {
        let above = skeleton.parent(j).is_some_and(|p| taken_out[p]);
        if above {
            taken_out[j] = true;
            if !cut[j] {
                group[j] = None;
            }
            continue;
        }
        if helper[j] && !cut[j] && !role_joint[j] && group[j].is_some() {
            group[j] = None;
            taken_out[j] = !role_below[j];
        }
    }
}

/// Helper bones off the spine chain (and not given a role): by name (see [`is_helper_name`]), a
/// segment of its parent (Rigify's `DEF-upper_arm.L.001`), and leaves by geometry: zero length,
/// on top of a sibling, or along the sibling that continues the limb.
fn helper_joints(skeleton: &Skeleton, names: &Names, keep: &[bool]) -> Vec<bool> {
    let n = skeleton.len();
    let mut helper = vec![false; n];
    for j in 0..n {
        if keep[j] {
            continue;
        }
        let joint = skeleton.joint(j);
        if names.helper[j] {
            helper[j] = true;
            continue;
        }
        let Some(p) = joint.parent else {
            continue;
        };
        let parent_name = &skeleton.joint(p).name;
        if let Some(rest) = joint.name.strip_prefix(parent_name.as_str())
            && let Some(digits) = rest.strip_prefix(['.', '_'])
            && !digits.is_empty()
            && digits.chars().all(|c| c.is_ascii_digit())
        {
            helper[j] = true;
            continue;
        }
        if is_next_segment(&joint.name, parent_name) && !names.has(j, HAND_PART_WORDS) {
            helper[j] = true;
            continue;
        }
        if !skeleton.children(j).is_empty() || joint.end_site.is_some() {
            continue;
        }
        let o = joint.offset;
        let continuing = skeleton
            .children(p)
            .iter()
            .copied()
            .filter(|&c| c != j && !skeleton.children(c).is_empty());
        for c in continuing {
            let oc = skeleton.joint(c).offset;
            let on_top = (o - oc).length() < 1e-3;
            let along = o.length() > EPS_LEN
                && oc.length() > EPS_LEN
                && o.length() < oc.length()
                && o.normalize().dot(oc.normalize()) > 0.995;
            if o.length() < 1e-4 || on_top || along {
                helper[j] = true;
                break;
            }
        }
    }
    helper
}
/// Whether `name` is the second part of a long bone split in two, numbered with a leading zero
/// after its parent: MakeHuman's `upperarm02.L` under `upperarm01.L`, `lowerleg02` under
/// `lowerleg01`. (Fingers numbered the same way are not: callers leave hand parts out.)
fn is_next_segment(name: &str, parent: &str) -> bool {
    // The last run of digits, and what stands before and after it.
    fn split(s: &str) -> Option<(&str, &str, &str)> {
        let end = s.rfind(|c: char| c.is_ascii_digit())? + 1;
        let start = s[..end]
            .rfind(|c: char| !c.is_ascii_digit())
            .map_or(0, |i| i + 1);
        Some((&s[..start], &s[start..end], &s[end..]))
    }
    let (Some((a, n, x)), Some((pa, pn, px))) = (split(name), split(parent)) else {
        return false;
    };
    let padded = |d: &str| d.len() >= 2 && d.starts_with('0');
    a == pa
        && x == px
        && !a.is_empty()
        && padded(pn)
        && padded(n)
        && matches!((n.parse::<u32>(), pn.parse::<u32>()), (Ok(c), Ok(p)) if c == p + 1)
}

/// Which side of the body a name (or a position) says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

/// Body-part words that may follow a one-letter side prefix in all-lowercase names (`lfemur`).
const PART_WORDS: &[&str] = &[
    "hip", "femur", "tibia", "foot", "toe", "clavicle", "humerus", "radius", "wrist", "hand",
    "finger", "thumb", "shoulder", "arm", "leg", "knee", "ankle", "elbow", "collar", "shldr",
    "thigh", "shin", "buttock", "eye", "ear", "index", "mid", "ring", "pinky", "palm", "upleg",
    "forearm", "uparm", "calf",
];

/// Words of joints that belong to a hand (dropped with it).
const HAND_PART_WORDS: &[&str] = &[
    "thumb", "index", "middle", "mid", "ring", "pinky", "palm", "finger",
];

/// Splits a joint name into lowercase words: at separators, lower→upper case changes,
/// `ABc` → `A`,`Bc`, and letter↔digit changes (`LHipJoint` → l, hip, joint; `Palm2L` → palm, 2, l).
#[must_use]
pub fn name_words(name: &str) -> Vec<String> {
    if name.is_ascii() {
        return ascii_name_words(name.as_bytes());
    }
    let chars: Vec<char> = name.chars().collect();
    let mut words = Vec::new();
    let mut cur = String::new();
    for (i, &c) in chars.iter().enumerate() {
        if !c.is_alphanumeric() {
            if !cur.is_empty() {
                words.push(std::mem::take(&mut cur));
            }
            continue;
        }
        if !cur.is_empty() {
            // The character as written (`cur` holds it lowercased): `PELVIS` is one word.
            let prev = chars[i - 1];
            let next_lower = chars.get(i + 1).is_some_and(|n| n.is_lowercase());
            let boundary = (prev.is_lowercase() && c.is_uppercase())
                || (prev.is_uppercase() && c.is_uppercase() && next_lower)
                || (prev.is_ascii_digit() != c.is_ascii_digit());
            if boundary {
                words.push(std::mem::take(&mut cur));
            }
        }
        cur.extend(c.to_lowercase());
    }
    if !cur.is_empty() {
        words.push(cur);
    }
    words
}

/// [`name_words`] for ASCII names (nearly all of them), without Unicode case tables.
fn ascii_name_words(b: &[u8]) -> Vec<String> {
    let mut words = Vec::new();
    let mut start: Option<usize> = None;
    let push = |words: &mut Vec<String>, from: usize, to: usize| {
        words.push(String::from_utf8_lossy(&b[from..to]).to_ascii_lowercase());
    };
    for (i, &c) in b.iter().enumerate() {
        if !c.is_ascii_alphanumeric() {
            if let Some(s) = start.take() {
                push(&mut words, s, i);
            }
            continue;
        }
        if let Some(s) = start {
            let prev = b[i - 1];
            let next_lower = b.get(i + 1).is_some_and(u8::is_ascii_lowercase);
            let boundary = (prev.is_ascii_lowercase() && c.is_ascii_uppercase())
                || (prev.is_ascii_uppercase() && c.is_ascii_uppercase() && next_lower)
                || (prev.is_ascii_digit() != c.is_ascii_digit());
            if boundary {
                push(&mut words, s, i);
                start = Some(i);
            }
        } else {
            start = Some(i);
        }
    }
    if let Some(s) = start {
        push(&mut words, s, b.len());
    }
    words
}

/// The side a joint name says, if any.
#[must_use]
pub fn side_of(name: &str) -> Option<Side> {
    side_from_words(&name_words(name))
}

fn side_from_words(words: &[String]) -> Option<Side> {
    for w in words {
        match w.as_str() {
            "l" | "left" => return Some(Side::Left),
            "r" | "right" => return Some(Side::Right),
            _ if w.starts_with("left") => return Some(Side::Left),
            _ if w.starts_with("right") => return Some(Side::Right),
            _ => {}
        }
    }
    // All-lowercase names glue the side to the part: `lhipjoint`, `rtoes`.
    let first = words.first()?;
    let side = match first.chars().next()? {
        'l' => Side::Left,
        'r' => Side::Right,
        _ => return None,
    };
    let rest = &first[1..];
    PART_WORDS
        .iter()
        .any(|p| rest.starts_with(p))
        .then_some(side)
}

/// Whether any word of `name` starts with one of `words` (`LeftToeBase` has `toe`).
#[cfg(test)]
fn has_any_word(name: &str, words: &[&str]) -> bool {
    word_match(
        &name_words(name),
        &name.to_lowercase(),
        side_of(name),
        words,
    )
}

fn word_match(name_words: &[String], lower: &str, side: Option<Side>, words: &[&str]) -> bool {
    name_words.iter().any(|w| words.iter().any(|k| w.starts_with(k)))
        // Glued lowercase names (`lwrist`, `rtoes`): the part follows the side letter.
        || (side.is_some()
            && words
                .iter()
                .any(|k| lower.get(1..).is_some_and(|rest| rest.starts_with(k))))
}

/// What the names of a skeleton's joints say, worked out once per reading.
pub(crate) struct Names {
    words: Vec<Vec<String>>,
    lower: Vec<String>,
    side: Vec<Option<Side>>,
    helper: Vec<bool>,
    tip: Vec<bool>,
}

impl Names {
    pub(crate) fn new(skeleton: &Skeleton) -> Self {
        let words: Vec<Vec<String>> = skeleton
            .joints()
            .iter()
            .map(|j| name_words(&j.name))
            .collect();
        let side = words.iter().map(|w| side_from_words(w)).collect();
        let helper = skeleton
            .joints()
            .iter()
            .zip(&words)
            .map(|(j, w)| helper_from_words(&j.name, w))
            .collect();
        let tip = words
            .iter()
            .map(|w| {
                w.iter()
                    .any(|w| matches!(w.as_str(), "end" | "nub" | "tip" | "site" | "top"))
            })
            .collect();
        let lower = skeleton
            .joints()
            .iter()
            .map(|j| j.name.to_lowercase())
            .collect();
        Self {
            words,
            lower,
            side,
            helper,
            tip,
        }
    }

    fn has(&self, j: usize, keys: &[&str]) -> bool {
        word_match(&self.words[j], &self.lower[j], self.side[j], keys)
    }
}

fn membership(n: usize, joints: &[usize]) -> Vec<bool> {
    let mut m = vec![false; n];
    for &j in joints {
        m[j] = true;
    }
    m
}

/// Sums over every joint's subtree, made in one pass from the leaves up (parents come before
/// children), so that searches over branches stay linear in the skeleton's size.
struct SubtreeSums {
    size: Vec<usize>,
    left: Vec<usize>,
    right: Vec<usize>,
    /// Sum of x over the subtree's joints in the pose the roles are read from.
    x: Vec<f32>,
}

impl SubtreeSums {
    fn new(skeleton: &Skeleton, sides: &[Option<Side>], pos: &[Vec3]) -> Self {
        let n = skeleton.len();
        let mut size = vec![1; n];
        let mut left: Vec<usize> = sides
            .iter()
            .map(|s| usize::from(*s == Some(Side::Left)))
            .collect();
        let mut right: Vec<usize> = sides
            .iter()
            .map(|s| usize::from(*s == Some(Side::Right)))
            .collect();
        let mut x: Vec<f32> = (0..n).map(|j| pos.get(j).map_or(0.0, |p| p.x)).collect();
        for j in (1..n).rev() {
            if let Some(p) = skeleton.parent(j) {
                size[p] += size[j];
                left[p] += left[j];
                right[p] += right[j];
                x[p] += x[j];
            }
        }
        Self {
            size,
            left,
            right,
            x,
        }
    }
}

/// A deterministic choice among joints that does not depend on the order of children in the
/// file: the largest subtree first, then the name.
fn larger_branch(skeleton: &Skeleton, size: &[usize], a: usize, b: usize) -> std::cmp::Ordering {
    size[a]
        .cmp(&size[b])
        .then_with(|| skeleton.joint(b).name.cmp(&skeleton.joint(a).name))
}

/// A joint and all its descendants, in skeleton order.
#[must_use]
pub fn subtree(skeleton: &Skeleton, root: usize) -> Vec<usize> {
    let mut out = vec![root];
    let mut i = 0;
    while i < out.len() {
        out.extend_from_slice(skeleton.children(out[i]));
        i += 1;
    }
    out.sort_unstable();
    out
}

/// From `root` down to a leaf: the main chain of a limb. It follows the largest child that is
/// not a helper, else (a twist bone inside the chain) the largest helper that has children;
/// ties go by name, so the order of children in the file does not matter.
fn main_chain(skeleton: &Skeleton, root: usize, helper: &[bool], size: &[usize]) -> Vec<usize> {
    let mut chain = vec![root];
    let mut cur = root;
    loop {
        let children = skeleton.children(cur);
        let largest = |keep: &dyn Fn(usize) -> bool| {
            children
                .iter()
                .copied()
                .filter(|&c| keep(c))
                .max_by(|&a, &b| larger_branch(skeleton, size, a, b))
        };
        let next =
            largest(&|c| !helper[c]).or_else(|| largest(&|c| !skeleton.children(c).is_empty()));
        match next {
            Some(c) => {
                chain.push(c);
                cur = c;
            }
            None => return chain,
        }
    }
}

fn chain_names(skeleton: &Skeleton, chain: &[usize]) -> String {
    chain
        .iter()
        .map(|&j| skeleton.joint(j).name.as_str())
        .collect::<Vec<_>>()
        .join(" → ")
}

/// Root-to-head chain: to the joint named "head" if there is one, else down through the child
/// without a side that carries the most joints.
fn spine_chain(
    skeleton: &Skeleton,
    names: &Names,
    sums: &SubtreeSums,
    rest_pos: &[Vec3],
    warnings: &mut Vec<String>,
) -> Vec<usize> {
    let sides = &names.side;
    let named_helper = &names.helper;
    let named_head = (0..skeleton.len()).find(|&j| {
        sides[j].is_none() && !named_helper[j] && names.words[j].iter().any(|w| w == "head")
    });
    if let Some(h) = named_head {
        let mut chain = vec![h];
        let mut cur = h;
        while let Some(p) = skeleton.parent(cur) {
            chain.push(p);
            cur = p;
        }
        chain.reverse();
        return chain;
    }
    let mut chain = vec![0];
    let mut cur = 0;
    loop {
        // Limbs have a side (by name or by x); the spine continues through the central child.
        let best = skeleton
            .children(cur)
            .iter()
            .copied()
            .filter(|&c| !named_helper[c] && branch_side(sums, c, rest_pos, cur).is_none())
            .max_by(|&a, &b| larger_branch(skeleton, &sums.size, a, b));
        match best {
            Some(c) => {
                chain.push(c);
                cur = c;
            }
            None => break,
        }
    }
    warnings.push(format!(
        "no joint named `head`: the spine chain ends at `{}`",
        skeleton.joint(cur).name
    ));
    chain
}

/// The side of a branch: the majority of the sides its names say, else the sign of x of its
/// joints in the rest pose relative to where it attaches (left is +x).
fn branch_side(sums: &SubtreeSums, root: usize, rest_pos: &[Vec3], attach: usize) -> Option<Side> {
    match sums.left[root].cmp(&sums.right[root]) {
        std::cmp::Ordering::Greater => return Some(Side::Left),
        std::cmp::Ordering::Less => return Some(Side::Right),
        std::cmp::Ordering::Equal => {}
    }
    let mean_x = sums.x[root] / sums.size[root] as f32 - rest_pos[attach].x;
    if mean_x > 0.01 {
        Some(Side::Left)
    } else if mean_x < -0.01 {
        Some(Side::Right)
    } else {
        None
    }
}

/// Direction of the bone that ends at `joint`, in `joint`'s own frame.
fn parent_direction(skeleton: &Skeleton, joint: usize) -> Vec3 {
    let rest = skeleton.rest_rot_local()[joint];
    (rest.inverse() * skeleton.joint(joint).offset)
        .try_normalize()
        .unwrap_or(Vec3::Y)
}

struct TailContext<'a> {
    skeleton: &'a Skeleton,
    on_chain: &'a [bool],
    chain: &'a [usize],
    effectors: EndEffectors,
    helper: &'a [bool],
    group: &'a [Option<BodyGroup>],
    sides: &'a [Option<Side>],
    role_joint: &'a [bool],
    reaches_body: &'a [bool],
}

/// Whether a body joint (not a helper, in a group) is in each joint's subtree: a twist bone
/// that carries the shin (Daz's `lThighTwist`) leads on through the body, a chain of twist
/// bones beside the limb (CC_Base's `ThighTwist01` → `ThighTwist02`) does not.
fn reaches_body(skeleton: &Skeleton, helper: &[bool], group: &[Option<BodyGroup>]) -> Vec<bool> {
    let body = (0..skeleton.len())
        .map(|j| !helper[j] && group[j].is_some())
        .collect();
    marked_in_subtree(skeleton, body)
}

/// Whether each joint's subtree (the joint included) holds a marked joint, in one pass from the
/// leaves up (parents come before children).
fn marked_in_subtree(skeleton: &Skeleton, mut marked: Vec<bool>) -> Vec<bool> {
    for j in (1..skeleton.len()).rev() {
        if let Some(p) = skeleton.parent(j) {
            marked[p] |= marked[j];
        }
    }
    marked
}

impl TailContext<'_> {
    /// Rest offsets and tails `T_n` (METHOD §1): zero for joints outside the body and for the
    /// `cut` ones (offsets too), the end effectors' rescaled to [`END_EFFECTOR_TAIL_M`], and
    /// with the face cut (`cut_face` is then the head) the head's along its neck.
    fn offsets_and_tails(&self, cut: &[bool], cut_face: Option<usize>) -> (Vec<Vec3>, Vec<Vec3>) {
        let skeleton = self.skeleton;
        let n = skeleton.len();
        let mut offsets: Vec<Vec3> = skeleton.offsets().collect();
        let mut tails = vec![Vec3::ZERO; n];
        for j in 0..n {
            if self.group[j].is_some() && !cut[j] {
                tails[j] = self.raw_tail(j);
            }
        }
        if let Some(head) = cut_face {
            // The face is cut: the head points along its neck, like a hand along its forearm.
            let dir = skeleton
                .joint(head)
                .end_site
                .and_then(Vec3::try_normalize)
                .unwrap_or_else(|| parent_direction(skeleton, head));
            tails[head] = dir * HEAD_TAIL_M;
        }
        for e in self.effectors.all() {
            let dir = tails[e]
                .try_normalize()
                .unwrap_or_else(|| parent_direction(skeleton, e));
            tails[e] = dir * END_EFFECTOR_TAIL_M;
        }
        for j in 0..n {
            if cut[j] {
                offsets[j] = Vec3::ZERO;
                tails[j] = Vec3::ZERO;
            }
        }
        (offsets, tails)
    }

    /// Where a body child `c` of a joint leads, in that joint's frame: its offset, or through a
    /// helper inside the chain (Daz's `lThighTwist`) to the next body joint below it.
    fn reach(&self, c: usize) -> Vec3 {
        let s = self.skeleton;
        let (mut total, mut frame, mut cur) = (Vec3::ZERO, Quat::IDENTITY, c);
        loop {
            total += frame * s.joint(cur).offset;
            if !self.helper[cur] || self.group[cur].is_some() {
                return total;
            }
            match self.body_children(cur).first() {
                Some(&g) => {
                    frame *= s.rest_rot_local()[cur];
                    cur = g;
                }
                None => return total,
            }
        }
    }

    /// Children that lead on through the body (not helpers that carry no body joint), the next
    /// joint of a limb first, then other body joints, then helpers inside the chain, each in
    /// file order: a twist bone listed before the shin is never the thigh's tail.
    fn body_children(&self, j: usize) -> Vec<usize> {
        let mut children: Vec<usize> = self
            .skeleton
            .children(j)
            .iter()
            .copied()
            .filter(|&c| !self.helper[c] || self.group[c].is_some() || self.reaches_body[c])
            .collect();
        children.sort_by_key(|&c| {
            (
                !self.role_joint[c],
                self.helper[c] && self.group[c].is_none(),
            )
        });
        children
    }

    /// `T_n` before end-effector rescaling (METHOD §1): spine joints point at the next spine
    /// joint; a hand or head with several children points at their mean (METHOD's "first child"
    /// points a CMU hand at its thumb and a head at one eye); a joint without a side that carries
    /// both legs (CC's pelvis) at the mean of its children; other joints at their first child;
    /// leaves at their end site, or along their parent's direction when no file gives one.
    /// Helper bones do not count as children.
    fn raw_tail(&self, j: usize) -> Vec3 {
        let s = self.skeleton;
        if self.on_chain[j]
            && let Some(pos) = self.chain.iter().position(|&c| c == j)
            && let Some(&next) = self.chain.get(pos + 1)
        {
            return s.joint(next).offset;
        }
        let children = self.body_children(j);
        let carrier = !self.on_chain[j]
            && self.sides[j].is_none()
            && children.len() >= 2
            && children
                .iter()
                .any(|&c| self.group[c] == Some(BodyGroup::LeftLeg))
            && children
                .iter()
                .any(|&c| self.group[c] == Some(BodyGroup::RightLeg));
        let is_end = self.on_chain[j] || self.effectors.all().contains(&j) || carrier;
        match children.as_slice() {
            [] => s
                .joint(j)
                .end_site
                .unwrap_or_else(|| parent_direction(s, j) * MADE_UP_TAIL_M),
            [first, ..] if !is_end || children.len() == 1 => self.reach(*first),
            _ => {
                let mean =
                    children.iter().map(|&c| self.reach(c)).sum::<Vec3>() / children.len() as f32;
                if mean.length() > EPS_LEN {
                    mean
                } else {
                    self.reach(children[0])
                }
            }
        }
    }
}

/// Left/right joint pairs among valid joints: the limbs' joints role by role (root, upper,
/// lower, end, tip, and the joints above a limb's root), then joints whose names differ only in
/// their side, then, below every pair found, children matched by their mirrored rest offsets.
/// Nothing here depends on the order of children in the file.
fn symmetric_pairs(
    skeleton: &Skeleton,
    names: &Names,
    group: &[Option<BodyGroup>],
    limbs: &Limbs,
    branches: &[(BodyGroup, usize); 4],
    valid: &[bool],
) -> Vec<(usize, usize)> {
    let mut pairing = Pairing {
        pairs: Vec::new(),
        paired: vec![false; skeleton.len()],
    };
    pairing.limbs(skeleton, limbs, branches);
    pairing.by_name(skeleton, names, group);
    pairing.children_by_offset(skeleton, group);
    let mut pairs = pairing.pairs;
    pairs.retain(|&(a, b)| valid[a] && valid[b]);
    pairs.sort_unstable();
    pairs
}

/// The left/right pairs found so far, and which joints they hold.
struct Pairing {
    pairs: Vec<(usize, usize)>,
    paired: Vec<bool>,
}

impl Pairing {
    /// Pairs `a` with `b` unless either is paired already.
    fn pair(&mut self, a: usize, b: usize) {
        if a != b && !self.paired[a] && !self.paired[b] {
            self.pairs.push((a, b));
            self.paired[a] = true;
            self.paired[b] = true;
        }
    }

    /// The arms' and the legs' joints level by level, and the joints between the spine and
    /// each limb's root (CMU's `LHipJoint`).
    fn limbs(&mut self, skeleton: &Skeleton, limbs: &Limbs, branches: &[(BodyGroup, usize); 4]) {
        for ((l, r), (bl, br)) in [
            (
                (limbs.left_arm, limbs.right_arm),
                (branches[0].1, branches[1].1),
            ),
            (
                (limbs.left_leg, limbs.right_leg),
                (branches[2].1, branches[3].1),
            ),
        ] {
            for (a, b) in l.joints().into_iter().zip(r.joints()) {
                if let (Some(a), Some(b)) = (a, b) {
                    self.pair(a, b);
                }
            }
            let above = |branch: usize, first: usize| {
                let mut up = Vec::new();
                let mut j = first;
                while j != branch {
                    match skeleton.parent(j) {
                        Some(p) => {
                            up.push(p);
                            j = p;
                        }
                        None => break,
                    }
                }
                up
            };
            for (&a, &b) in above(bl, l.first()).iter().zip(&above(br, r.first())) {
                self.pair(a, b);
            }
        }
    }

    /// By name: a left joint pairs with the first unpaired right joint of the same key (its
    /// words without the side word).
    fn by_name(&mut self, skeleton: &Skeleton, names: &Names, group: &[Option<BodyGroup>]) {
        let n = skeleton.len();
        let sides = &names.side;
        let key = |j: usize| side_free_key(&skeleton.joint(j).name, &names.words[j]);
        let mut right_by_key: std::collections::HashMap<String, Vec<usize>> =
            std::collections::HashMap::new();
        for b in 0..n {
            if !self.paired[b] && sides[b] == Some(Side::Right) && group[b].is_some() {
                right_by_key.entry(key(b)).or_default().push(b);
            }
        }
        for a in 0..n {
            if self.paired[a] || sides[a] != Some(Side::Left) || group[a].is_none() {
                continue;
            }
            if let Some(b) = right_by_key
                .get(&key(a))
                .and_then(|bs| bs.iter().copied().find(|&b| !self.paired[b]))
            {
                self.pair(a, b);
            }
        }
    }

    /// Below each pair, unpaired children by mirrored offset (x → −x), nearest first: unnamed
    /// rigs and names that do not pair.
    fn children_by_offset(&mut self, skeleton: &Skeleton, group: &[Option<BodyGroup>]) {
        let mut queue = self.pairs.clone();
        while let Some((a, b)) = queue.pop() {
            let open = |j: usize| -> Vec<usize> {
                skeleton
                    .children(j)
                    .iter()
                    .copied()
                    .filter(|&c| !self.paired[c] && group[c].is_some())
                    .collect()
            };
            let (ca, cb) = (open(a), open(b));
            // Past a few dozen children a side (no body has them) the match would cost their
            // product.
            if ca.is_empty() || cb.is_empty() || ca.len() * cb.len() > 1024 {
                continue;
            }
            let mirrored = |c: usize| {
                let o = skeleton.joint(c).offset;
                Vec3::new(-o.x, o.y, o.z)
            };
            let mut options: Vec<(f32, usize, usize)> = ca
                .iter()
                .flat_map(|&x| {
                    cb.iter()
                        .map(move |&y| (mirrored(x).distance(skeleton.joint(y).offset), x, y))
                })
                .collect();
            options.sort_by(|p, q| p.0.total_cmp(&q.0).then((p.1, p.2).cmp(&(q.1, q.2))));
            for (_, x, y) in options {
                if !self.paired[x] && !self.paired[y] {
                    self.pair(x, y);
                    queue.push((x, y));
                }
            }
        }
    }
}

/// A joint's name without its side: its words less the side word (`l`, `left`, a `left` prefix),
/// or, for a glued lowercase side letter (`lfemur`), the name without its first letter.
fn side_free_key(name: &str, words: &[String]) -> String {
    let kept: Vec<String> = words
        .iter()
        .filter(|&w| !matches!(w.as_str(), "l" | "r" | "left" | "right"))
        .map(|w| {
            w.strip_prefix("left")
                .or_else(|| w.strip_prefix("right"))
                .map_or_else(|| w.clone(), str::to_string)
        })
        .collect();
    let joined = kept.join("_");
    if joined.is_empty() || kept.len() == words.len() {
        name.to_lowercase().chars().skip(1).collect()
    } else {
        joined
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Joint;
    use crate::fixtures::test_humanoid;

    #[test]
    fn name_words_split_the_usual_conventions() {
        assert_eq!(name_words("LHipJoint"), ["l", "hip", "joint"]);
        assert_eq!(name_words("Palm2L"), ["palm", "2", "l"]);
        assert_eq!(name_words("Shoulder_L"), ["shoulder", "l"]);
        assert_eq!(
            name_words("mixamorig:LeftArm"),
            ["mixamorig", "left", "arm"]
        );
        assert_eq!(name_words("rShldr"), ["r", "shldr"]);
        assert_eq!(name_words("SHOULDER_LEFT"), ["shoulder", "left"]);
        assert_eq!(name_words("CC_Base_L_Thigh"), ["cc", "base", "l", "thigh"]);
        assert_eq!(name_words("LUArm"), ["lu", "arm"]);
    }

    #[test]
    fn sides_from_names() {
        for (name, side) in [
            ("LeftUpLeg", Some(Side::Left)),
            ("rShldr", Some(Side::Right)),
            ("lhipjoint", Some(Side::Left)),
            ("rtoes", Some(Side::Right)),
            ("lowerback", None),
            ("Shoulder_R", Some(Side::Right)),
            ("UpperLegL", Some(Side::Left)),
            ("Skeleton_arm_joint_L__4_", Some(Side::Left)),
            ("leftEye", Some(Side::Left)),
            ("rRing1", Some(Side::Right)),
            ("Head", None),
            ("RThumb", Some(Side::Right)),
        ] {
            assert_eq!(side_of(name), side, "{name}");
        }
    }

    #[test]
    fn test_humanoid_is_classified() {
        let s = test_humanoid();
        let a = Anatomy::analyse(&s).unwrap();
        let name = |j: usize| s.joint(j).name.as_str();
        assert_eq!(name(a.pelvis), "Hips");
        assert_eq!(name(a.head), "Head");
        assert_eq!(name(a.end_effectors.left_hand), "LeftHand");
        assert_eq!(name(a.end_effectors.right_foot), "RightFoot");
        assert_eq!(a.group_counts(), [5, 3, 3, 3, 3]);
        assert_eq!(a.pairs.len(), 6);
        assert!((a.bone_length(a.end_effectors.left_hand) - END_EFFECTOR_TAIL_M).abs() < 1e-6);
        // The hips point at the spine.
        assert!((a.tails[0] - Vec3::new(0.0, 0.1, 0.0)).length() < 1e-6);
    }

    /// Joints below the hands are dropped, helper roots above the pelvis are outside the body,
    /// and unnamed limbs are found by topology and side of x.
    #[test]
    fn fingers_helpers_and_unnamed_limbs() {
        let mut joints = vec![Joint {
            name: "Reference".into(),
            parent: None,
            offset: Vec3::ZERO,
            end_site: None,
        }];
        for mut j in test_humanoid().joints().iter().cloned() {
            j.parent = Some(j.parent.map_or(0, |p| p + 1));
            joints.push(j);
        }
        let hand = joints.iter().position(|j| j.name == "LeftHand").unwrap();
        joints[hand].end_site = None;
        joints.push(Joint {
            name: "LeftIndex1".into(),
            parent: Some(hand),
            offset: Vec3::new(0.08, 0.0, 0.0),
            end_site: None,
        });
        joints.push(Joint {
            name: "LeftThumb1".into(),
            parent: Some(hand),
            offset: Vec3::new(0.03, 0.0, 0.03),
            end_site: None,
        });
        let s = Skeleton::new(joints).unwrap();
        let a = Anatomy::analyse(&s).unwrap();
        assert_eq!(a.group[0], None, "the reference root is outside the body");
        assert!(!a.valid[0]);
        let idx = s.find("LeftIndex1").unwrap();
        assert!(!a.valid[idx] && a.offsets[idx] == Vec3::ZERO);
        assert_eq!(a.group[idx], Some(BodyGroup::LeftArm));
        assert_eq!(
            a.pairs.len(),
            6,
            "the extra fingers break the shape: pairs come from names"
        );

        // Strip every name: topology and x alone must find the same body.
        let unnamed: Vec<Joint> = test_humanoid()
            .joints()
            .iter()
            .enumerate()
            .map(|(i, j)| Joint {
                name: format!("joint{i}"),
                ..j.clone()
            })
            .collect();
        let a = Anatomy::analyse(&Skeleton::new(unnamed).unwrap()).unwrap();
        assert_eq!(a.head, 4);
        assert_eq!(a.group_counts(), [5, 3, 3, 3, 3]);
        assert_eq!(a.group[6], Some(BodyGroup::LeftArm));
        assert_eq!(a.group[15], Some(BodyGroup::RightLeg));
        assert_eq!(a.pairs.len(), 6);
    }

    #[test]
    fn ascii_names_split_as_unicode_ones_do() {
        for name in [
            "LHipJoint",
            "CC_Base_L_ThighTwist01",
            "SHOULDER_LEFT",
            "Palm2L",
            "mixamorig:LeftHandIndex4",
            "DEF-upper_arm.L.001",
            "Bip01 L Finger0Nub",
            "LUArm",
            "x",
            "",
        ] {
            // The same name with one non-ASCII letter appended takes the general path.
            let mut general = name_words(&format!("{name}_é"));
            general.pop();
            assert_eq!(name_words(name), general, "{name}");
        }
    }

    #[test]
    fn names_in_any_script_do_not_panic() {
        for name in ["ébaule", "左手", "l", "", "_", "Ärm_L", "r🙂hand"] {
            let _ = side_of(name);
            let _ = has_any_word(name, HAND_PART_WORDS);
            let _ = name_words(name);
        }
    }

    proptest::proptest! {
        /// Any hierarchy with any names is either a body or a clear error, never a panic, and a
        /// body's tails and groups are consistent.
        #[test]
        fn any_skeleton_is_analysed_without_panic(
            parents in proptest::collection::vec(0usize..1000, 1..40),
            names in proptest::collection::vec("(Left|Right|l|r|L_|R_|)(Hand|Foot|Head|Arm|Leg|Toe|Spine|x)[0-9]?", 40),
            offsets in proptest::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 40),
        ) {
            let joints: Vec<Joint> = parents
                .iter()
                .enumerate()
                .map(|(i, &p)| Joint {
                    name: format!("{}_{i}", names[i]),
                    parent: (i > 0).then(|| p % i),
                    offset: Vec3::new(offsets[i].0, offsets[i].1, offsets[i].2),
                    end_site: None,
                })
                .collect();
            let s = Skeleton::new(joints).unwrap();
            if let Ok(a) = Anatomy::analyse(&s) {
                for j in 0..s.len() {
                    proptest::prop_assert!(a.tails[j].is_finite());
                    proptest::prop_assert_eq!(a.valid[j], a.tails[j].length() > EPS_LEN);
                }
                for e in a.end_effectors.all() {
                    proptest::prop_assert!(a.group[e].is_some());
                }
            }
        }
    }

    #[test]
    fn a_chain_is_not_human() {
        let joints = (0..4usize)
            .map(|i| Joint {
                name: format!("j{i}"),
                parent: i.checked_sub(1),
                offset: Vec3::Y,
                end_site: None,
            })
            .collect();
        assert!(Anatomy::analyse(&Skeleton::new(joints).unwrap()).is_err());
    }
}
