//! File formats. Every importer converts into the core's conventions (Y up, +Z forward, metres)
//! once, at the boundary; every exporter converts back.

pub mod bvh;
pub mod gltf;
pub mod keys;
