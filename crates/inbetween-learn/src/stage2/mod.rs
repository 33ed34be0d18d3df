//! Learned stage II of PC-MRL (METHOD §5): the keyframe in-betweener on the target skeleton.
//!
//! [`config`] (the presets) → [`window`] (plain Rust: target-skeleton windows → FOQ inputs and targets, RPA, random keys) →
//! [`model`] (the CITL-style transformer with relative position attention, and its presets) →
//! [`train`] (loss, optimiser, checkpoints) and [`infer`] (the `pcmrl` [`Interpolator`]: keys in,
//! a filled clip out, for any clip length).
//!
//! [`Interpolator`]: inbetween_core::interp::Interpolator

pub mod config;
pub mod familiar;
pub mod infer;
pub mod model;
pub mod store;
pub mod train;
pub mod window;

pub use config::{BaseCurve, InbetweenConfig, KeyCount, KeyLayout};
pub use infer::{HeldOut, IntervalReport, MEMBERS_DIR, Pcmrl};
pub use model::Inbetweener;
pub use train::Stage2Trainer;
