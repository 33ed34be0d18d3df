//! Where trained in-betweeners live, one folder per target skeleton: `STORE/<fingerprint>/`
//! holds a stage-II model, or (as `inbetween train all` writes it) `stage1/` and `stage2/`
//! (with its ensemble members in `stage2/members/`).
//!
//! Stores, searched in order: `$INBETWEEN_MODELS`, the user's data folder
//! (`$XDG_DATA_HOME/inbetween/models` or `~/.local/share/inbetween/models`), then the models
//! bundled with the program (embedded from the workspace's `assets/models` at build time).

use std::path::{Path, PathBuf};

use super::train::{Stage2Meta, read_meta};
use inbetween_core::Skeleton;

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

/// The models that ship with the program, embedded at build time from the workspace's
/// `assets/models`: (path inside the store, contents).
const BUNDLED: &[(&str, &[u8])] = include!(concat!(env!("OUT_DIR"), "/bundled_models.rs"));

/// The models that ship with the program, as a store folder: the embedded files, written once
/// per build into the user's cache (`$XDG_CACHE_HOME/inbetween/bundled-<hash>` or
/// `~/.cache/...`, else the temporary folder) so that they load like any other model. `None`
/// when the program was built without bundled models or no folder can be written.
#[must_use]
pub fn bundled_store() -> Option<PathBuf> {
    static STORE: std::sync::OnceLock<Option<PathBuf>> = std::sync::OnceLock::new();
    STORE
        .get_or_init(|| {
            if BUNDLED.is_empty() {
                return None;
            }
            let cache = std::env::var_os("XDG_CACHE_HOME")
                .map(PathBuf::from)
                .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
                .unwrap_or_else(std::env::temp_dir);
            unpack(BUNDLED, &cache.join("inbetween"))
                .or_else(|_| unpack(BUNDLED, &std::env::temp_dir().join("inbetween")))
                .ok()
        })
        .clone()
}

/// Writes `files` into `parent/bundled-<hash of the contents>` unless that folder is there
/// already, and returns it. The folder appears whole or not at all (written beside, then
/// renamed), so two programs starting at once never read half a model.
fn unpack(files: &[(&str, &[u8])], parent: &Path) -> std::io::Result<PathBuf> {
    use std::hash::{Hash as _, Hasher as _};
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    for (name, bytes) in files {
        name.hash(&mut hasher);
        bytes.hash(&mut hasher);
    }
    let dir = parent.join(format!("bundled-{:016x}", hasher.finish()));
    if dir.is_dir() {
        return Ok(dir);
    }
    let work = parent.join(format!(
        ".bundled-{}-{:016x}",
        std::process::id(),
        hasher.finish()
    ));
    for (name, bytes) in files {
        let path = work.join(name);
        if let Some(folder) = path.parent() {
            std::fs::create_dir_all(folder)?;
        }
        std::fs::write(path, bytes)?;
    }
    match std::fs::rename(&work, &dir) {
        Ok(()) => Ok(dir),
        // Another process won the race: its folder is as good as ours.
        Err(_) if dir.is_dir() => {
            let _ = std::fs::remove_dir_all(&work);
            Ok(dir)
        }
        Err(e) => Err(e),
    }
}

/// Every store, in search order.
#[must_use]
pub fn stores() -> Vec<PathBuf> {
    user_store().into_iter().chain(bundled_store()).collect()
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
    for (_, dir, meta) in model_folders(stores) {
        if meta.run.target_fingerprint == fingerprint {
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
    fallback
}

/// Every stage-II model folder of `stores` with its metadata, in search order: (store, folder,
/// metadata). An entry of a store is a model folder, or one written by `train all` (its stage II
/// in `stage2/`); unreadable ones are passed over.
fn model_folders(stores: &[PathBuf]) -> impl Iterator<Item = (PathBuf, PathBuf, Stage2Meta)> + '_ {
    stores.iter().flat_map(|store| {
        let mut dirs: Vec<PathBuf> = std::fs::read_dir(store)
            .into_iter()
            .flatten()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        dirs.sort();
        dirs.into_iter()
            .flat_map(|d| [d.join("stage2"), d])
            .filter_map(move |dir| read_meta(&dir).ok().map(|meta| (store.clone(), dir, meta)))
    })
}

/// A model of a store, for listing.
#[derive(Clone, Debug)]
pub struct Listed {
    /// The store it is in.
    pub store: PathBuf,
    pub dir: PathBuf,
    pub meta: Stage2Meta,
    /// The ensemble members' metadata (empty: a single model).
    pub members: Vec<Stage2Meta>,
    /// Whether it came with the program.
    pub bundled: bool,
}

/// Every stage-II model in `stores`, in search order (unreadable folders are left out).
#[must_use]
pub fn list_models(stores: &[PathBuf]) -> Vec<Listed> {
    let bundled = bundled_store();
    model_folders(stores)
        .map(|(store, dir, meta)| Listed {
            members: super::infer::member_dirs(&dir)
                .iter()
                .filter_map(|d| read_meta(d).ok())
                .collect(),
            bundled: bundled.as_ref() == Some(&store),
            store,
            dir,
            meta,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stage2::train::META_FORMAT;
    use crate::stage2::{InbetweenConfig, Stage2Trainer};
    use crate::train::Target;
    use inbetween_core::fixtures::test_humanoid;
    use inbetween_core::skeleton::SkeletonRecord;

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
            config: trainer.config.clone(),
            target_topology: skeleton.topology_fingerprint(),
            stage1: "none".into(),
            floor_at_cubic: None,
            doubt_floor: None,
            held_out: None,
            run: crate::checkpoint::RunMeta {
                format: META_FORMAT.into(),
                target_fingerprint: skeleton.fingerprint(),
                target_skeleton: SkeletonRecord::of(&skeleton),
                sources: vec![],
                source_clips: 0,
                source_frames: 0,
                step: 0,
                total_steps: 1,
                seed: 0,
                train_secs: 0.0,
                last_loss: None,
                body_map: None,
            },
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
        // A folder that records no floor fills as the recipe of its day did.
        assert_eq!(
            model.floor(),
            Some(crate::recipe::floor_at_cubic_unrecorded())
        );
        assert_eq!(model.doubt_floor, None);
        // A folder may keep its own floor; one out of order is refused when read.
        let json = dir.join(crate::checkpoint::META_FILE);
        let text = std::fs::read_to_string(&json).expect("model.json");
        let with =
            |floor: &str| text.replacen('{', &format!("{{\"floor_at_cubic\": \"{floor}\","), 1);
        std::fs::write(&json, with("0.5:1")).expect("write");
        let own = super::super::Pcmrl::load(&dir).expect("loads");
        let half = crate::stage2::familiar::FloorAtCubic { from: 0.5, to: 1.0 };
        assert_eq!(own.floor(), Some(half));
        std::fs::write(&json, with("off")).expect("write");
        assert_eq!(
            super::super::Pcmrl::load(&dir).expect("loads").floor(),
            None
        );
        let doubt = text.replacen('{', "{\"doubt_floor\": \"0.9:1.1\",", 1);
        std::fs::write(&json, doubt).expect("write");
        let doubting = super::super::Pcmrl::load(&dir).expect("loads");
        assert_eq!(doubting.doubt_floor, Some(crate::recipe::doubt_floor()));
        // Absent, the keys held out are the recipe's; a folder may record its own.
        assert_eq!(doubting.held_out, crate::recipe::HELD_OUT);
        let every = text.replacen('{', "{\"held_out\": \"every-key\",", 1);
        std::fs::write(&json, every).expect("write");
        let every = super::super::Pcmrl::load(&dir).expect("loads");
        assert_eq!(every.held_out, crate::stage2::HeldOut::EveryKey);
        let wrong = text.replacen('{', "{\"held_out\": \"some-keys\",", 1);
        std::fs::write(&json, wrong).expect("write");
        assert!(
            super::super::Pcmrl::load(&dir).is_err(),
            "an unknown held-out setting"
        );
        std::fs::write(&json, with("3:1")).expect("write");
        let err = super::super::Pcmrl::load(&dir)
            .expect_err("3:1 is out of order")
            .to_string();
        assert!(err.contains("FROM:TO"), "{err}");
        let _ = std::fs::remove_dir_all(&root);
    }
}
