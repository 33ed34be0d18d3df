//! Learned stage I of PC-MRL (METHOD §3–4) on burn: a layer on the core, no UI.
//!
//! [`geometry`] (quaternions, FK and point sampling on tensors) → [`model`] (the point cloud
//! decoder and its presets) → [`loss`] (the temporal point-wise KNN loss) → [`train`] (batches
//! from source clips, the optimiser, checkpoints) and [`retarget`] (inference: any clip onto the
//! trained target skeleton).

pub mod checkpoint;
pub mod compare;
pub mod copied_pose;
pub mod device;
pub mod geometry;
pub mod loss;
pub mod model;
pub mod parallel;
pub mod point_transformer;
pub mod recipe;
pub mod retarget;
pub mod run_loop;
pub mod stage2;
pub mod target;
pub mod train;
pub mod trainer;

pub use checkpoint::ModelError;
pub use device::{Compute, DeviceError};
pub use model::{DecoderConfig, PointActivation, PointDecoder, PointEncoder};
pub use retarget::{RetargetOptions, Retargeter};
pub use train::{Target, Trainer};
