//! The target skeleton of a training run or a model, with what both stages need of it: its
//! anatomy (as guessed, or read with a body map) and the tensor rig built from it.

use inbetween_core::body_map::BodyMap;
use inbetween_core::{Anatomy, Skeleton};

use crate::checkpoint::RunMeta;
use crate::geometry::Rig;

/// The target skeleton with what stage I needs of it.
#[derive(Clone, Debug)]
pub struct Target {
    pub skeleton: Skeleton,
    pub anatomy: Anatomy,
    pub rig: Rig,
    /// The body map the anatomy was read with (`None`: the anatomy's guess).
    pub body_map: Option<BodyMap>,
}

impl Target {
    /// The target as the anatomy guesses it.
    pub fn new(skeleton: Skeleton) -> Result<Self, inbetween_core::anatomy::AnatomyError> {
        let anatomy = Anatomy::analyse(&skeleton)?;
        Ok(Self::from_anatomy(skeleton, anatomy, None))
    }

    /// The target read with a body map's roles instead of the guess.
    pub fn with_body_map(
        skeleton: Skeleton,
        map: &BodyMap,
    ) -> Result<Self, inbetween_core::body_map::BodyMapError> {
        let anatomy = Anatomy::from_body_map(&skeleton, map)?;
        Ok(Self::from_anatomy(skeleton, anatomy, Some(map.clone())))
    }

    /// The target of a trained model: read with the body map it was trained with, where it has
    /// one; `skeleton` may be another one of the same joints and hierarchy (the map's names are
    /// then read on it).
    pub fn for_run(skeleton: Skeleton, run: &RunMeta) -> Result<Self, String> {
        match &run.body_map {
            None => Self::new(skeleton).map_err(|e| e.to_string()),
            Some(map) => {
                let map = BodyMap {
                    fingerprint: skeleton.fingerprint(),
                    ..map.clone()
                };
                Self::with_body_map(skeleton, &map).map_err(|e| e.to_string())
            }
        }
    }

    fn from_anatomy(skeleton: Skeleton, anatomy: Anatomy, body_map: Option<BodyMap>) -> Self {
        let rig = Rig::new(&skeleton, &anatomy);
        Self {
            skeleton,
            anatomy,
            rig,
            body_map,
        }
    }
}
