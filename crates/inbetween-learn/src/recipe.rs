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

/// The floor at cubic (beyond the paper; [`crate::stage2::familiar`]): an interval whose keys are
/// unlike the model's training motion moves toward the cubic fill, none of the way up to an
/// unlikeness of `FLOOR_AT_CUBIC.0`, all of it from `FLOOR_AT_CUBIC.1`, on top of
/// [`CUBIC_SHARE`]. An unlikeness of 1 is the median training interval's. Chosen for the bundled
/// model on LaFAN1 and PFNN, which it never saw: 1 to 2 takes half to two thirds off its loss to
/// cubic at 15 and 30 frames (to 1.027 / 1.001 and 1.010 / 1.002 of cubic's L2P) where the
/// floors that close it (0.5 to 1) leave almost nothing to the model even on its own training
/// motion (docs/EXPERIMENTS.md, "The floor at cubic").
pub const FLOOR_AT_CUBIC: (f32, f32) = (1.0, 2.0);

/// [`FLOOR_AT_CUBIC`] as a [`crate::stage2::familiar::FloorAtCubic`].
#[must_use]
pub fn floor_at_cubic() -> crate::stage2::familiar::FloorAtCubic {
    let (from, to) = FLOOR_AT_CUBIC;
    crate::stage2::familiar::FloorAtCubic { from, to }
}
