//! The default recipe, stated once: what `inbetween train all` runs with no options, what the
//! editor's Adapt runs, and what `scripts/bundle_default_model.sh` trains the bundled model with.
//!
//! Stage I: the `cpu` preset. Stage II: the `cpu-delta` preset (a correction of LERP), trained
//! twice and averaged at inference (the LERP base with log-uniform key counts, then the blend
//! base), on mirrored clips with time warp 0.8–1.25. The presets that lose to LERP (`cpu` for
//! stage II, the paper's faithful model at this size) stay available by name.

/// Stage-I preset of the default recipe.
pub const PRESET1: &str = "cpu";
/// Stage-II preset of the default recipe.
pub const PRESET2: &str = "cpu-delta";
/// Stage-I steps.
pub const STEPS1: usize = 2500;
/// Steps of each stage-II model.
pub const STEPS2: usize = 3000;
