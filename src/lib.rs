//! Inbetween: keyframe in-betweening for any human skeleton.
//!
//! Layers, bottom to top:
//! - [`core`]: skeletons, clips, kinematics, point clouds, interpolators and metrics. No I/O, no UI.
//! - [`io`]: BVH and glTF import/export and the keyframe JSON format, converting to the core's
//!   conventions (Y up, +Z forward, metres) exactly once.
//! - [`learn`]: the neural stage I (point cloud decoder, KNN loss, training, retargeting) on
//!   burn, built on the core.
//! - [`cli`]: the batch interface behind the `inbetween` binary's subcommands.
//! - [`editor`]: the desktop editor (eframe + wgpu), a thin shell over `core` and `io`.

pub mod cli;
pub mod core;
pub mod editor;
pub mod io;
pub mod learn;
