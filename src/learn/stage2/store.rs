//! Where trained in-betweeners live, one folder per target skeleton: `STORE/<fingerprint>/`
//! holds a stage-II model, or (as `inbetween train all` writes it) `stage1/` and `stage2/`
//! (with its ensemble members in `stage2/members/`).
//!
//! Stores, searched in order: `$INBETWEEN_MODELS`, the user's data folder
//! (`$XDG_DATA_HOME/inbetween/models` or `~/.local/share/inbetween/models`), then the models
//! bundled in the source tree's `assets/models`.

use std::path::{Path, PathBuf};

use super::train::{Stage2Meta, read_meta};
use crate::core::Skeleton;

/// Where `inbetween train all` trains the blend-base member of a stage-II ensemble, beside the
/// first model, until it is finished and moves to `stage2/members/blend`.
pub const BLEND_WORK_DIR: &str = "stage2-blend";

/// The user's store, where new models are written.
#[must_use]
pub fn user_store() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("INBETWEEN_MODELS") {
        return Some(PathBuf::from(dir));
    }
    let data = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))?;
    Some(data.join("inbetween").join("models"))
}

/// The models that ship with the program.
#[must_use]
pub fn bundled_store() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join("models")
}

/// Every store, in search order.
#[must_use]
pub fn stores() -> Vec<PathBuf> {
    user_store().into_iter().chain([bundled_store()]).collect()
}

/// A model found for a skeleton.
#[derive(Clone, Debug)]
pub struct Found {
    pub dir: PathBuf,
    pub meta: Stage2Meta,
    /// Same fingerprint (bone lengths too), not only the same joints and hierarchy.
    pub exact: bool,
}

/// The best stage-II model for `skeleton` in `stores`: the first with the same fingerprint,
/// else the first with the same joints and hierarchy.
#[must_use]
pub fn find_model(skeleton: &Skeleton, stores: &[PathBuf]) -> Option<Found> {
    let fingerprint = skeleton.fingerprint();
    let topology = skeleton.topology_fingerprint();
    let mut fallback = None;
    for store in stores {
        let Ok(entries) = std::fs::read_dir(store) else {
            continue;
        };
        let mut dirs: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
        dirs.sort();
        // A model folder, or one written by `train all` (its stage II in `stage2/`).
        for dir in dirs.into_iter().flat_map(|d| [d.join("stage2"), d]) {
            let Ok(meta) = read_meta(&dir) else {
                continue;
            };
            if meta.target_fingerprint == fingerprint {
                return Some(Found {
                    dir,
                    meta,
                    exact: true,
                });
            }
            if fallback.is_none() && meta.target_topology == topology {
                fallback = Some(Found {
                    dir,
                    meta,
                    exact: false,
                });
            }
        }
    }
    fallback
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::skeleton::tests::test_humanoid;
    use crate::learn::stage2::train::META_FORMAT;
    use crate::learn::stage2::{InbetweenConfig, Stage2Trainer};
    use crate::learn::train::{SkeletonRecord, Target};

    #[test]
    fn finds_the_exact_skeleton_first_and_a_resized_one_by_topology() {
        let root = std::env::temp_dir().join(format!("inbetween-store-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let skeleton = test_humanoid();
        let target = Target::new(skeleton.clone()).expect("target");
        let trainer = Stage2Trainer::new(
            InbetweenConfig::tiny(),
            target,
            1,
            &burn::tensor::Device::flex(),
        );
        let meta = Stage2Meta {
            format: META_FORMAT.into(),
            config: trainer.config.clone(),
            target_fingerprint: skeleton.fingerprint(),
            target_topology: skeleton.topology_fingerprint(),
            target_skeleton: SkeletonRecord::of(&skeleton),
            stage1: "none".into(),
            sources: vec![],
            source_clips: 0,
            source_frames: 0,
            step: 0,
            total_steps: 1,
            seed: 0,
            train_secs: 0.0,
            last_loss: None,
        };
        let dir = root.join(skeleton.fingerprint());
        trainer.save(&dir, &meta).expect("save");
        let stores = vec![root.clone()];
        let found = find_model(&skeleton, &stores).expect("found");
        assert!(found.exact && found.dir == dir);
        let resized = find_model(&skeleton.scaled(1.1), &stores).expect("same joints");
        assert!(!resized.exact);
        let model = super::super::Pcmrl::load(&found.dir).expect("loads");
        assert!(model.check(&skeleton.scaled(1.1)).is_ok());
        let _ = std::fs::remove_dir_all(&root);
    }
}
