//! The default recipe, stated once: what `inbetween train all` runs with no options, what the
//! editor's Adapt runs, and what `scripts/bundle_default_model.sh` trains the bundled model with.
//!
//! Stage I: the `cpu` preset. Stage II: one `cpu-delta` model (a learned correction) on the
//! blend base (LERP plus a learned share of the step to the cubic curves), uniform key counts, on
//! mirrored clips with time warp 0.8–1.25, with the foot-contact term at weight 5 and the FK
//! terms at weight 3, filling with the floor by doubt ([`DOUBT_FLOOR`]), trained on the
//! source clips as the role-based copy moves them onto the target (stage I is still trained: it
//! names the target and moves clips in the editor and `retarget`). Validation
//! chose it over the earlier two-model ensemble (`train all --ensemble`), which was
//! behind it at gaps 5 and 15 for twice the training and inference (docs/EXPERIMENTS.md, "One
//! model"). The presets that lose to LERP
//! (`cpu` for stage II, the paper's faithful model at this size) stay available by name.

/// Stage-I preset of the default recipe.
pub const PRESET1: &str = "cpu";
/// Stage-II preset of the default recipe.
pub const PRESET2: &str = "cpu-delta";
/// The base curve of the stage-II model (`--base` of `train stage2`).
pub const BASE2: &str = "blend";
/// How the source clips reach the target for stage II (`train stage2 --moved-by`): `copy`, the
/// role-based copy (beyond the paper; [`crate::copied_pose`]), not `stage1`, the paper's way
/// through the stage-I model. Validation chose it on both of its ground truths (the clips moved
/// by stage I, and the clips copied): L2P the same or up to 1.5 % lower, and the fill's own foot
/// skate at or below LERP's at every gap, where on stage I's output it was up to 20 % above
/// (docs/EXPERIMENTS.md, "Stage II on copied motion").
pub const MOVED_BY2: &str = "copy";
/// Stage-I steps ([`Budget::Standard`]).
pub const STEPS1: usize = 2500;
/// Steps of the stage-II model ([`Budget::Standard`]).
pub const STEPS2: usize = 3000;

/// How long a run of the recipe may take: the steps of each stage (`train all --budget`, the
/// editor's Adapt). The learning rate warms up and decays over whichever count a run has.
/// Stage II learns from the clips as the role-based copy moves them ([`MOVED_BY2`]), so stage
/// I's steps do not change the fill; they change how well stage I moves clips (`retarget`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Budget {
    /// About a quarter of [`Budget::Standard`]'s steps: to try a character.
    Quick,
    /// The default recipe's steps ([`STEPS1`], [`STEPS2`]).
    #[default]
    Standard,
    /// Four times stage II's steps and twice stage I's: overnight, resumable (`--resume`).
    Long,
}

impl Budget {
    pub const ALL: [Self; 3] = [Self::Quick, Self::Standard, Self::Long];

    /// Stage-I and stage-II steps.
    #[must_use]
    pub const fn steps(self) -> [usize; 2] {
        match self {
            Self::Quick => [500, 1200],
            Self::Standard => [STEPS1, STEPS2],
            Self::Long => [2 * STEPS1, 4 * STEPS2],
        }
    }

    /// The name `--budget` takes.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Quick => "quick",
            Self::Standard => "standard",
            Self::Long => "long",
        }
    }

    /// The budget of these steps, if they are one.
    #[must_use]
    pub fn of_steps(steps: [usize; 2]) -> Option<Self> {
        Self::ALL.into_iter().find(|b| b.steps() == steps)
    }
}

impl std::str::FromStr for Budget {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| format!("unknown budget `{s}`: expected quick, standard or long"))
    }
}

impl std::fmt::Display for Budget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
/// Weight of stage II's foot-contact term (beyond the paper; `train stage2 --skate-weight`):
/// the predicted ankles' horizontal velocity must match the truth's where the true foot is in
/// contact. Validation chose 5 over 0 (the paper's loss): foot skate 12 % / 14 % lower at gaps
/// 15 / 30 for the same L2P (docs/EXPERIMENTS.md, "Foot contacts in stage-II training").
pub const SKATE_WEIGHT2: f32 = 5.0;

/// The share of the cubic baseline in each in-between of the learned fill, by the length of its
/// interval between keys (beyond the paper; `inbetween_core::blend`): all of it at 5 frames, 0.1
/// from 15 on, linear between. The 0.1 from 15 on was chosen on the validation split with the
/// default recipe's benchmark model, on the clips as two stage-I models move them
/// (docs/EXPERIMENTS.md, "The cubic share for one model"); the whole way at 5 frames (it was
/// 0.8) because the learned fill was behind cubic there on three of four views: the validation
/// clips copied onto the Daz skeleton, and LaFAN1 and PFNN for the bundled model, which never saw
/// them (docs/EXPERIMENTS.md, "The floor at cubic"). Zero everywhere is the paper's fill
/// (`--cubic-share 0`).
pub const CUBIC_SHARE: &[(usize, f32)] = &[(5, 1.0), (15, 0.1)];

/// [`CUBIC_SHARE`] as a [`inbetween_core::blend::GapShares`].
#[must_use]
pub fn cubic_share() -> inbetween_core::blend::GapShares {
    inbetween_core::blend::GapShares::new(CUBIC_SHARE.to_vec()).expect("valid shares")
}

/// Weight of stage II's FK terms (`train stage2 --fk-weight`; METHOD's 0.1 is the presets'):
/// the L1 on joint positions and global rotations beside the main L1 on the features the model
/// outputs. Chosen on the validation split: at 0.1 the model stays close to its base curve on
/// motion it never saw, and no floor gets it clearly past cubic there (the held-out doubt leaves
/// it at 1.006 of cubic at gap 15 on the copied clips unlike the training motion); at 3 it
/// learns, and with [`DOUBT_FLOOR`] it is never behind cubic on the four views at gaps 15 and 30
/// and ahead of it at 30 on all of them (docs/EXPERIMENTS.md, "The held-out keys as a doubt").
pub const FK_WEIGHT2: f32 = 3.0;

/// The floor by doubt (beyond the paper; [`crate::stage2::Pcmrl::doubt_floor`]): each interval
/// moves toward the cubic fill as the model predicts the animator's own keys at its ends, held
/// out ([`HELD_OUT`]), worse than cubic does: none of the way up to a doubt of `DOUBT_FLOOR.0`,
/// all of it from `DOUBT_FLOOR.1`, on top of [`CUBIC_SHARE`]. Chosen on the validation split with
/// the recipe's model ([`FK_WEIGHT2`]) over 0.8:1, 1:1.2 and the familiarity floor: never behind
/// cubic on the four views at gaps 15 and 30 (0.984–1.000 on the copied clips, 0.834–0.900 on the
/// clips as stage I moves them), where the familiarity floor is behind it on the copied clips
/// unlike the training motion at gap 30 (docs/EXPERIMENTS.md, "The held-out keys as a doubt"
/// and "The FK weight and the held-out doubt as the recipe").
/// Training writes it into the model folder's `model.json` (`doubt_floor`).
pub const DOUBT_FLOOR: (f32, f32) = (0.9, 1.1);

/// Which keys the doubt holds out ([`crate::stage2::HeldOut`]): every other key, in one more
/// fill of the model, an interval judged at the one end held out. Holding out every key (two
/// more fills, each interval judged at both ends) was within 0.2 % of it on all four validation
/// views at gaps 15 and 30 with [`DOUBT_FLOOR`], and the editor's fill takes 1.5 times the
/// model's own fill with it, where holding out every key takes 2 to 2.1 times
/// (docs/EXPERIMENTS.md, "The FK weight and the held-out doubt as the recipe").
pub const HELD_OUT: crate::stage2::HeldOut = crate::stage2::HeldOut::EveryOtherKey;

/// [`DOUBT_FLOOR`] as a [`crate::stage2::familiar::FloorAtCubic`].
#[must_use]
pub fn doubt_floor() -> crate::stage2::familiar::FloorAtCubic {
    let (from, to) = DOUBT_FLOOR;
    crate::stage2::familiar::FloorAtCubic { from, to }
}

/// The floor at cubic by familiarity (beyond the paper; [`crate::stage2::familiar`]) that the
/// recipe's models fill with: off, since [`DOUBT_FLOOR`] replaced it. Training writes it into
/// the model folder's `model.json` (`floor_at_cubic: "off"`).
pub const FLOOR_AT_CUBIC: Option<(f32, f32)> = None;

/// The floor at cubic of a model folder that records none (trained before the recipe recorded
/// its floors, with the FK weight at 0.1): an interval whose keys are unlike the model's
/// training motion moves toward the cubic fill, none of the way up to an unlikeness of 1.5, all
/// of it from 3, on top of [`CUBIC_SHARE`]. An unlikeness of 1 is the median training
/// interval's. Chosen on the validation split with that recipe's benchmark model: never worse
/// than cubic there at any gap (docs/EXPERIMENTS.md, "The floor at cubic").
pub const FLOOR_AT_CUBIC_UNRECORDED: (f32, f32) = (1.5, 3.0);

/// The familiarity floor a model folder fills with when its `model.json` records none.
#[must_use]
pub fn floor_at_cubic_unrecorded() -> crate::stage2::familiar::FloorAtCubic {
    let (from, to) = FLOOR_AT_CUBIC_UNRECORDED;
    crate::stage2::familiar::FloorAtCubic { from, to }
}

/// [`FLOOR_AT_CUBIC`] as a [`crate::stage2::familiar::FloorAtCubic`] (`None`: off).
#[must_use]
pub fn floor_at_cubic() -> Option<crate::stage2::familiar::FloorAtCubic> {
    FLOOR_AT_CUBIC.map(|(from, to)| crate::stage2::familiar::FloorAtCubic { from, to })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budgets_grow_name_themselves_and_standard_is_the_recipe() {
        let steps = Budget::ALL.map(Budget::steps);
        assert!(
            steps
                .windows(2)
                .all(|w| w[0][0] < w[1][0] && w[0][1] < w[1][1]),
            "{steps:?}"
        );
        assert_eq!(Budget::default().steps(), [STEPS1, STEPS2]);
        for budget in Budget::ALL {
            assert_eq!(budget.name().parse::<Budget>(), Ok(budget));
            assert_eq!(Budget::of_steps(budget.steps()), Some(budget));
        }
        assert!("weekend".parse::<Budget>().is_err());
        assert_eq!(Budget::of_steps([1, 2]), None);
    }
}
