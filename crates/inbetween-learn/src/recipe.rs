//! The default recipe, stated once: what `inbetween train all` runs with no options, what the
//! editor's Adapt runs, and what `scripts/bundle_default_model.sh` trains the bundled model with.
//!
//! Stage I: the `cpu` preset. Stage II: one `cpu-delta` model (a learned correction) on the
//! blend base (LERP plus a learned share of the step to the cubic curves), uniform key counts, on
//! mirrored clips with time warp 0.8–1.25, with the foot-contact term at weight 5, trained on the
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
/// Stage-I steps.
pub const STEPS1: usize = 2500;
/// Steps of the stage-II model.
pub const STEPS2: usize = 3000;
/// Weight of stage II's foot-contact term (beyond the paper; `train stage2 --skate-weight`):
/// the predicted ankles' horizontal velocity must match the truth's where the true foot is in
/// contact. Validation chose 5 over 0 (the paper's loss): foot skate 12 % / 14 % lower at gaps
/// 15 / 30 for the same L2P (docs/EXPERIMENTS.md, "Foot contacts in stage-II training").
pub const SKATE_WEIGHT2: f32 = 5.0;

/// The share of the cubic baseline in each in-between of the learned fill, by the length of its
/// interval between keys (beyond the paper; `inbetween_core::blend`): 0.8 at 5 frames, 0.1 from
/// 15 on, linear between. Chosen on the validation split with the default recipe's benchmark
/// model, on the clips as two stage-I models move them (docs/EXPERIMENTS.md, "The cubic share
/// for one model"); the earlier 0.8 / 0.4 / 0.35 was chosen for the ensemble before the
/// model learned its own share of the cubic step. Zero everywhere is the paper's fill
/// (`--cubic-share 0`).
pub const CUBIC_SHARE: &[(usize, f32)] = &[(5, 0.8), (15, 0.1)];

/// [`CUBIC_SHARE`] as a [`inbetween_core::blend::GapShares`].
#[must_use]
pub fn cubic_share() -> inbetween_core::blend::GapShares {
    inbetween_core::blend::GapShares::new(CUBIC_SHARE.to_vec()).expect("valid shares")
}

/// The floor at cubic (beyond the paper; [`crate::stage2::familiar`]): an interval whose keys are
/// unlike the model's training motion moves toward the cubic fill, none of the way up to an
/// unlikeness of `FLOOR_AT_CUBIC.0`, all of it from `FLOOR_AT_CUBIC.1`, on top of
/// [`CUBIC_SHARE`].
pub const FLOOR_AT_CUBIC: (f32, f32) = (2.0, 4.0);

/// [`FLOOR_AT_CUBIC`] as a [`crate::stage2::familiar::FloorAtCubic`].
#[must_use]
pub fn floor_at_cubic() -> crate::stage2::familiar::FloorAtCubic {
    let (from, to) = FLOOR_AT_CUBIC;
    crate::stage2::familiar::FloorAtCubic { from, to }
}
