//! The motion core: everything about skeletons and motion that has no file format and no UI in it.
//!
//! Data flows `Skeleton` + `Clip` (local rotations) → [`kinematics`] (global rotations and
//! positions) → [`pointcloud`] / [`metrics`]; [`anatomy`] prepares a skeleton for sampling and
//! learning (body groups, pairs, end effectors, valid joints); [`ik`] turns bone directions back
//! into rotations, which [`rpa`] uses to augment motion; [`interp`] fills keyframes.

pub mod anatomy;
pub mod blend;
pub mod body_map;
pub mod clip;
pub mod contacts;
pub mod eval;
pub mod fixtures;
pub mod floor;
pub mod ik;
pub mod interp;
pub mod kinematics;
pub mod limb_ik;
pub mod limits;
pub mod math;
pub mod metrics;
pub mod mirror;
pub mod pointcloud;
pub mod rpa;
pub mod skeleton;

pub use anatomy::{Anatomy, BodyGroup};
pub use clip::{Clip, Pose};
pub use skeleton::{Joint, Skeleton};
