//! A body map: the anatomy's roles written by joint name, for when the guess fails or is wrong.
//!
//! [`BodyMap::from_anatomy`] writes what [`Anatomy::analyse`] found; a user edits it (a JSON
//! file for the CLI) and [`Anatomy::from_body_map`] reads the skeleton with those roles, computing
//! the same downstream fields (groups, pairs, end effectors, tails, valid joints) as `analyse`.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::Skeleton;
use crate::anatomy::{Anatomy, Limb, Limbs, Names, Roles, limb_branch};

/// The roles of one side of the body, by joint name; `None` where the rig has no such joint
/// (clavicle, toe) or the role is not assigned yet.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct BodySide {
    pub clavicle: Option<String>,
    pub upper_arm: Option<String>,
    pub forearm: Option<String>,
    pub hand: Option<String>,
    pub thigh: Option<String>,
    pub shin: Option<String>,
    pub foot: Option<String>,
    pub toe: Option<String>,
}

/// Which body the roles belong to, and the roles by joint name.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct BodyMap {
    /// [`Skeleton::fingerprint`] of the skeleton the map was made for.
    pub fingerprint: String,
    /// The joint both legs hang from (directly or through a joint without a side).
    pub hips: Option<String>,
    /// Joints between the hips and the neck (or the head), from the hips up.
    pub spine: Vec<String>,
    pub neck: Option<String>,
    pub head: Option<String>,
    pub left: BodySide,
    pub right: BodySide,
}

/// Why a body map does not fit a skeleton.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum BodyMapError {
    #[error(
        "the body map was made for skeleton {map} but this skeleton is {skeleton}: make a new map for it (`inspect FILE --body-map-out MAP.json`)"
    )]
    OtherSkeleton { map: String, skeleton: String },
    #[error("body-map role `{role}` names joint `{name}`, which the skeleton lacks")]
    UnknownJoint { role: String, name: String },
    #[error("body-map role `{role}` is empty: {why}")]
    MissingRole { role: String, why: &'static str },
    #[error("body-map role `{role}` (`{name}`) {why}")]
    Misplaced {
        role: String,
        name: String,
        why: String,
    },
}

impl BodyMap {
    /// The roles an anatomy found, by name.
    #[must_use]
    pub fn from_anatomy(skeleton: &Skeleton, anatomy: &Anatomy) -> Self {
        let name = |j: usize| skeleton.joint(j).name.clone();
        let start = anatomy
            .spine_chain
            .iter()
            .position(|&j| j == anatomy.pelvis)
            .map_or(0, |p| p + 1);
        let stop = anatomy.neck.unwrap_or(anatomy.head);
        let spine = anatomy.spine_chain[start..]
            .iter()
            .copied()
            .take_while(|&j| j != stop && j != anatomy.head)
            .map(name)
            .collect();
        let side = |arm: Limb, leg: Limb| BodySide {
            clavicle: arm.root.map(name),
            upper_arm: Some(name(arm.upper)),
            forearm: Some(name(arm.lower)),
            hand: Some(name(arm.end)),
            thigh: Some(name(leg.upper)),
            shin: Some(name(leg.lower)),
            foot: Some(name(leg.end)),
            toe: leg.tip.map(name),
        };
        Self {
            fingerprint: skeleton.fingerprint(),
            hips: Some(name(anatomy.pelvis)),
            spine,
            neck: anatomy.neck.map(name),
            head: Some(name(anatomy.head)),
            left: side(anatomy.limbs.left_arm, anatomy.limbs.left_leg),
            right: side(anatomy.limbs.right_arm, anatomy.limbs.right_leg),
        }
    }

    /// Whether the body is complete: hips, head, and for each side upper arm, forearm, hand,
    /// thigh, shin and foot (what [`Anatomy::from_body_map`] needs, names not checked).
    #[must_use]
    pub fn missing_roles(&self) -> Vec<String> {
        let mut missing = Vec::new();
        if self.hips.is_none() {
            missing.push("hips".to_string());
        }
        if self.head.is_none() {
            missing.push("head".to_string());
        }
        for (side, s) in [("left", &self.left), ("right", &self.right)] {
            for (role, v) in [
                ("upper_arm", &s.upper_arm),
                ("forearm", &s.forearm),
                ("hand", &s.hand),
                ("thigh", &s.thigh),
                ("shin", &s.shin),
                ("foot", &s.foot),
            ] {
                if v.is_none() {
                    missing.push(format!("{side}.{role}"));
                }
            }
        }
        missing
    }
}

impl Anatomy {
    /// Reads a skeleton with the roles of a body map instead of guessing them. The map must
    /// have been made for this skeleton (same fingerprint), name joints it has, give both arms
    /// and legs their upper, lower and end joints, and put hips, spine, neck and head on one
    /// chain from the root.
    pub fn from_body_map(skeleton: &Skeleton, map: &BodyMap) -> Result<Self, BodyMapError> {
        let fingerprint = skeleton.fingerprint();
        if map.fingerprint != fingerprint {
            return Err(BodyMapError::OtherSkeleton {
                map: map.fingerprint.clone(),
                skeleton: fingerprint,
            });
        }
        let joints = MapJoints { skeleton };
        let hips = joints.need("hips", &map.hips, "the joint the legs hang from is needed")?;
        let head = joints.need("head", &map.head, "the top of the spine chain is needed")?;
        let neck = joints.find("neck", &map.neck)?;
        let spine_chain = joints.spine_chain(map, hips, head, neck)?;
        let mut on_chain = vec![false; skeleton.len()];
        for &j in &spine_chain {
            on_chain[j] = true;
        }
        let limb = |side, s, arm| joints.limb(side, s, arm, hips, &on_chain);
        let limbs = Limbs {
            left_arm: limb("left", &map.left, true)?,
            right_arm: limb("right", &map.right, true)?,
            left_leg: limb("left", &map.left, false)?,
            right_leg: limb("right", &map.right, false)?,
        };
        joints.check_limbs_apart(&limbs)?;
        let roles = Roles {
            spine_chain,
            pelvis: hips,
            head,
            neck,
            limbs,
            effector_warnings: Vec::new(),
            names: Names::new(skeleton),
        };
        Ok(Self::from_roles(
            skeleton,
            roles,
            vec!["roles from a body map".to_string()],
        ))
    }
}

/// The joints a body map names, looked up and checked in its skeleton.
struct MapJoints<'s> {
    skeleton: &'s Skeleton,
}

impl MapJoints<'_> {
    /// The joint `name` (for `role`), if the map names one; a name the skeleton lacks is refused.
    fn find(&self, role: &str, name: &Option<String>) -> Result<Option<usize>, BodyMapError> {
        name.as_ref()
            .map(|n| {
                self.skeleton
                    .find(n)
                    .ok_or_else(|| BodyMapError::UnknownJoint {
                        role: role.to_string(),
                        name: n.clone(),
                    })
            })
            .transpose()
    }

    /// [`Self::find`] for a role the map must give (`why` says why).
    fn need(
        &self,
        role: &str,
        name: &Option<String>,
        why: &'static str,
    ) -> Result<usize, BodyMapError> {
        self.find(role, name)?
            .ok_or_else(|| BodyMapError::MissingRole {
                role: role.to_string(),
                why,
            })
    }

    /// The error for joint `j`, given as `role`, where it cannot be (`why`).
    fn misplaced(&self, role: &str, j: usize, why: String) -> BodyMapError {
        BodyMapError::Misplaced {
            role: role.to_string(),
            name: self.skeleton.joint(j).name.clone(),
            why,
        }
    }

    /// The spine chain: root to head, with the hips, the map's spine joints and the neck on it,
    /// in that order.
    fn spine_chain(
        &self,
        map: &BodyMap,
        hips: usize,
        head: usize,
        neck: Option<usize>,
    ) -> Result<Vec<usize>, BodyMapError> {
        let skeleton = self.skeleton;
        let mut spine_chain = vec![head];
        let mut cur = head;
        while let Some(p) = skeleton.parent(cur) {
            spine_chain.push(p);
            cur = p;
        }
        spine_chain.reverse();
        let at = |j: usize| spine_chain.iter().position(|&c| c == j);
        let head_name = &skeleton.joint(head).name;
        let hips_at = at(hips).ok_or_else(|| {
            self.misplaced(
                "hips",
                hips,
                format!("is not above the head `{head_name}` in the hierarchy"),
            )
        })?;
        if hips == head {
            return Err(self.misplaced("hips", hips, "is also the head".to_string()));
        }
        let mut last = hips_at;
        let mut spine_roles: Vec<(String, usize)> = Vec::new();
        for (i, name) in map.spine.iter().enumerate() {
            let role = format!("spine[{i}]");
            let j = self.need(&role, &Some(name.clone()), "")?;
            spine_roles.push((role, j));
        }
        if let Some(n) = neck {
            spine_roles.push(("neck".to_string(), n));
        }
        for (role, j) in spine_roles {
            match at(j) {
                Some(p) if p > last && j != head => last = p,
                _ => {
                    return Err(self.misplaced(
                        &role,
                        j,
                        format!(
                            "is not on the chain from the hips up to the head `{head_name}`, above the joints before it"
                        ),
                    ));
                }
            }
        }
        Ok(spine_chain)
    }

    /// One arm or leg of `side`: each joint below the one before it, all off the spine chain
    /// (`on_chain`), hanging below the hips.
    fn limb(
        &self,
        side: &str,
        s: &BodySide,
        arm: bool,
        hips: usize,
        on_chain: &[bool],
    ) -> Result<Limb, BodyMapError> {
        let skeleton = self.skeleton;
        let r = |role: &str| format!("{side}.{role}");
        let (root, upper, lower, end, tip) = if arm {
            (
                self.find(&r("clavicle"), &s.clavicle)?,
                self.need(&r("upper_arm"), &s.upper_arm, "an arm needs its upper arm")?,
                self.need(&r("forearm"), &s.forearm, "an arm needs its forearm")?,
                self.need(&r("hand"), &s.hand, "an arm needs its hand")?,
                None,
            )
        } else {
            (
                None,
                self.need(&r("thigh"), &s.thigh, "a leg needs its thigh")?,
                self.need(&r("shin"), &s.shin, "a leg needs its shin")?,
                self.need(&r("foot"), &s.foot, "a leg needs its foot")?,
                self.find(&r("toe"), &s.toe)?,
            )
        };
        // Each joint below the one before it, all off the spine chain.
        let names = if arm {
            ["clavicle", "upper_arm", "forearm", "hand", ""]
        } else {
            ["", "thigh", "shin", "foot", "toe"]
        };
        let chain = [root, Some(upper), Some(lower), Some(end), tip];
        // A limb of two bones (RobotExpressive's legs) may name its end as its lower joint.
        let mut above: Option<usize> = None;
        for (i, (j, role)) in chain.iter().zip(names).enumerate() {
            let Some(j) = *j else { continue };
            if on_chain[j] {
                return Err(self.misplaced(&r(role), j, "is on the spine chain".to_string()));
            }
            let two_bones = i == 3 && j == lower;
            if let Some(a) = above
                && ((a == j && !two_bones) || !skeleton.is_ancestor_or_self(a, j))
            {
                return Err(self.misplaced(
                    &r(role),
                    j,
                    format!("is not below `{}`", skeleton.joint(a).name),
                ));
            }
            above = Some(j);
        }
        let mut limb = Limb {
            root,
            upper,
            lower,
            end,
            tip,
        };
        let branch = limb_branch(skeleton, on_chain, limb);
        if !arm && branch != upper {
            limb.root = Some(branch);
        }
        let attach = skeleton.parent(branch).unwrap_or(branch);
        if !skeleton.is_ancestor_or_self(hips, attach) {
            return Err(self.misplaced(
                &r(names[1]),
                upper,
                format!(
                    "does not hang below the hips `{}`",
                    skeleton.joint(hips).name
                ),
            ));
        }
        Ok(limb)
    }

    /// The four limbs are four: no joint of one in another, no limb inside another.
    fn check_limbs_apart(&self, limbs: &Limbs) -> Result<(), BodyMapError> {
        let skeleton = self.skeleton;
        let limb_roles = [
            ("left", "upper_arm", limbs.left_arm),
            ("right", "upper_arm", limbs.right_arm),
            ("left", "thigh", limbs.left_leg),
            ("right", "thigh", limbs.right_leg),
        ];
        for (i, &(side_a, role_a, a)) in limb_roles.iter().enumerate() {
            for &(side_b, role_b, b) in &limb_roles[i + 1..] {
                let inside = skeleton.is_ancestor_or_self(a.first(), b.first())
                    || skeleton.is_ancestor_or_self(b.first(), a.first());
                if inside {
                    return Err(self.misplaced(
                        &format!("{side_b}.{role_b}"),
                        b.upper,
                        format!(
                            "shares its limb with {side_a}.{role_a} (`{}`): each side needs its own joints",
                            skeleton.joint(a.upper).name
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::test_humanoid;

    fn humanoid_map() -> (Skeleton, Anatomy, BodyMap) {
        let s = test_humanoid();
        let a = Anatomy::analyse(&s).unwrap();
        let m = BodyMap::from_anatomy(&s, &a);
        (s, a, m)
    }

    /// Everything but the warnings: what a map must reproduce.
    fn same_reading(a: &Anatomy, b: &Anatomy) {
        assert_eq!(a.group, b.group);
        assert_eq!(a.pairs, b.pairs);
        assert_eq!(a.end_effectors, b.end_effectors);
        assert_eq!(a.spine_chain, b.spine_chain);
        assert_eq!((a.pelvis, a.head, a.neck), (b.pelvis, b.head, b.neck));
        assert_eq!(a.limbs, b.limbs);
        assert_eq!(a.outside, b.outside);
        assert_eq!(a.offsets, b.offsets);
        assert_eq!(a.tails, b.tails);
        assert_eq!(a.valid, b.valid);
    }

    #[test]
    fn a_map_of_the_guess_reads_the_same_and_survives_json() {
        let (s, a, m) = humanoid_map();
        assert_eq!(m.hips.as_deref(), Some("Hips"));
        assert_eq!(m.spine, ["Spine", "Chest"]);
        assert_eq!(m.neck.as_deref(), Some("Neck"));
        assert_eq!(m.left.hand.as_deref(), Some("LeftHand"));
        assert_eq!(m.right.thigh.as_deref(), Some("RightUpLeg"));
        assert!(m.missing_roles().is_empty());
        let json = serde_json::to_string_pretty(&m).unwrap();
        let back: BodyMap = serde_json::from_str(&json).unwrap();
        assert_eq!(back, m);
        let b = Anatomy::from_body_map(&s, &back).unwrap();
        same_reading(&a, &b);
    }

    #[test]
    fn a_map_overrides_the_guess() {
        // Swap the arms' hands for their forearms: the map wins over the names.
        let (s, _, mut m) = humanoid_map();
        m.left.hand = Some("LeftForeArm".into());
        m.left.forearm = Some("LeftArm".into());
        m.left.upper_arm = None;
        let err = Anatomy::from_body_map(&s, &m).unwrap_err();
        assert_eq!(
            err,
            BodyMapError::MissingRole {
                role: "left.upper_arm".into(),
                why: "an arm needs its upper arm"
            }
        );
        assert_eq!(m.missing_roles(), ["left.upper_arm"]);
        m.left.upper_arm = Some("LeftForeArm".into());
        m.left.forearm = Some("LeftHand".into());
        m.left.hand = Some("LeftArm".into());
        assert!(matches!(
            Anatomy::from_body_map(&s, &m),
            Err(BodyMapError::Misplaced { ref role, .. }) if role == "left.hand"
        ));
    }

    #[test]
    fn a_side_that_names_the_other_sides_joints_is_refused() {
        let (s, _, mut m) = humanoid_map();
        m.right = m.left.clone();
        let err = Anatomy::from_body_map(&s, &m).unwrap_err().to_string();
        assert!(
            err.contains("right.upper_arm") && err.contains("LeftArm"),
            "{err}"
        );
    }

    #[test]
    fn bad_maps_are_clear_errors() {
        let (s, _, m) = humanoid_map();
        let mut other = m.clone();
        other.fingerprint = "0123456789abcdef".into();
        let err = Anatomy::from_body_map(&s, &other).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("0123456789abcdef") && text.contains(&s.fingerprint()),
            "{text}"
        );

        let mut unknown = m.clone();
        unknown.right.foot = Some("RightPaw".into());
        assert_eq!(
            Anatomy::from_body_map(&s, &unknown).unwrap_err(),
            BodyMapError::UnknownJoint {
                role: "right.foot".into(),
                name: "RightPaw".into()
            }
        );

        let mut no_hips = m.clone();
        no_hips.hips = None;
        assert!(matches!(
            Anatomy::from_body_map(&s, &no_hips),
            Err(BodyMapError::MissingRole { ref role, .. }) if role == "hips"
        ));

        let mut off_chain = m.clone();
        off_chain.spine = vec!["LeftArm".into()];
        assert!(matches!(
            Anatomy::from_body_map(&s, &off_chain),
            Err(BodyMapError::Misplaced { ref role, .. }) if role == "spine[0]"
        ));

        let mut arm_on_spine = m.clone();
        arm_on_spine.left.upper_arm = Some("Chest".into());
        assert!(matches!(
            Anatomy::from_body_map(&s, &arm_on_spine),
            Err(BodyMapError::Misplaced { ref role, .. }) if role == "left.upper_arm"
        ));

        let mut crossed = m;
        crossed.left.shin = Some("RightLeg".into());
        assert!(matches!(
            Anatomy::from_body_map(&s, &crossed),
            Err(BodyMapError::Misplaced { ref role, .. }) if role == "left.shin"
        ));
    }

    /// A skeleton whose names say nothing is read wrongly or not at all; a map fixes it.
    #[test]
    fn a_map_reads_what_the_guess_cannot() {
        let named = test_humanoid();
        let unnamed: Vec<crate::Joint> = named
            .joints()
            .iter()
            .enumerate()
            .map(|(i, j)| crate::Joint {
                name: format!("bone{i}"),
                ..j.clone()
            })
            .collect();
        let s = Skeleton::new(unnamed).unwrap();
        let rename = |n: &str| format!("bone{}", named.find(n).unwrap());
        let (_, truth, m) = humanoid_map();
        let side = |b: &BodySide| BodySide {
            clavicle: None,
            upper_arm: b.upper_arm.as_deref().map(rename),
            forearm: b.forearm.as_deref().map(rename),
            hand: b.hand.as_deref().map(rename),
            thigh: b.thigh.as_deref().map(rename),
            shin: b.shin.as_deref().map(rename),
            foot: b.foot.as_deref().map(rename),
            toe: None,
        };
        let map = BodyMap {
            fingerprint: s.fingerprint(),
            hips: Some(rename("Hips")),
            spine: m.spine.iter().map(|n| rename(n)).collect(),
            neck: Some(rename("Neck")),
            head: Some(rename("Head")),
            left: side(&m.left),
            right: side(&m.right),
        };
        let a = Anatomy::from_body_map(&s, &map).unwrap();
        assert_eq!(a.group, truth.group);
        assert_eq!(a.end_effectors, truth.end_effectors);
        assert_eq!(a.valid, truth.valid);
        assert_eq!(a.warnings, ["roles from a body map"]);
    }
}
