//! Model folders, once for both stages: the file names, the [`RunMeta`] both stages' metadata
//! embed, the typed training log, and saving, resuming and loading weights, optimizer state and
//! metadata.
//!
//! A model folder holds `model.json` (the stage's metadata: its config, [`RunMeta`]'s fields,
//! and a few of its own), the weights (`decoder.safetensors` for stage I,
//! `inbetweener.safetensors` for stage II), `optimizer.bpk` while it can be resumed, and
//! `log.csv`, one [`LogRow`] per step.

use std::path::{Path, PathBuf};

use burn::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamWConfig, ModuleOptimizer};
use burn::store::{ModuleSnapshot, SafetensorsStore};
use inbetween_core::Skeleton;
use inbetween_core::body_map::BodyMap;
use inbetween_core::skeleton::SkeletonRecord;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The metadata file of a model folder.
pub const META_FILE: &str = "model.json";
/// The optimizer state, for `--resume`.
pub const OPTIMIZER_FILE: &str = "optimizer.bpk";
/// The training log, one [`LogRow`] per step.
pub const LOG_FILE: &str = "log.csv";

/// Why a model could not be saved, loaded or used.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error(
        "{dir}: this model was trained for skeleton {trained} ({trained_joints} joints), not for the given one ({given}, {given_joints} joints)"
    )]
    WrongSkeleton {
        dir: PathBuf,
        trained: String,
        trained_joints: usize,
        given: String,
        given_joints: usize,
    },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a model metadata file of this kind: {source}")]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: not a model metadata file of this kind: {what}")]
    BadMetadata { path: PathBuf, what: String },
    #[error("{path}: could not read or write the weights: {source}")]
    Weights {
        path: PathBuf,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error(transparent)]
    Familiar(#[from] FamiliarError),
}

impl ModelError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    fn weights(path: &Path, source: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Self::Weights {
            path: path.to_path_buf(),
            source: source.into(),
        }
    }
}

/// What both stages record of a training run (embedded, flattened, in each stage's metadata).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunMeta {
    /// The stage's format tag (`inbetween-stage1-v1`, `inbetween-stage2-v1`).
    pub format: String,
    /// [`Skeleton::fingerprint`] of the target.
    pub target_fingerprint: String,
    pub target_skeleton: SkeletonRecord,
    /// Source files and folders, and what they held.
    pub sources: Vec<String>,
    pub source_clips: usize,
    pub source_frames: usize,
    pub step: usize,
    pub total_steps: usize,
    pub seed: u64,
    pub train_secs: f64,
    pub last_loss: Option<f32>,
    /// The body map the target was read with, where the anatomy's guess was not used (inference
    /// reads the skeleton with it again).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_map: Option<BodyMap>,
}

impl RunMeta {
    /// A new run's record: step 0 of `total_steps`, nothing trained yet.
    #[must_use]
    pub fn new(
        format: &str,
        target: &Skeleton,
        sources: &[PathBuf],
        (source_clips, source_frames): (usize, usize),
        total_steps: usize,
        seed: u64,
    ) -> Self {
        Self {
            format: format.into(),
            target_fingerprint: target.fingerprint(),
            target_skeleton: SkeletonRecord::of(target),
            sources: sources.iter().map(|p| p.display().to_string()).collect(),
            source_clips,
            source_frames,
            step: 0,
            total_steps,
            seed,
            train_secs: 0.0,
            last_loss: None,
            body_map: None,
        }
    }

    /// The same record for a target read with `body_map` (`None`: the anatomy's guess).
    #[must_use]
    pub fn with_body_map(self, body_map: Option<BodyMap>) -> Self {
        Self { body_map, ..self }
    }

    /// The record after `step` steps, `train_secs` seconds and the last loss.
    #[must_use]
    pub fn at(&self, step: usize, train_secs: f64, last_loss: Option<f32>) -> Self {
        Self {
            step,
            train_secs,
            last_loss,
            ..self.clone()
        }
    }

    /// Refuses another skeleton than the one trained for (same fingerprint).
    pub fn check_target(&self, dir: &Path, skeleton: &Skeleton) -> Result<(), ModelError> {
        let given = skeleton.fingerprint();
        if self.target_fingerprint == given {
            Ok(())
        } else {
            Err(self.wrong_skeleton(dir, skeleton))
        }
    }

    /// The error for a skeleton this run was not trained for.
    #[must_use]
    pub fn wrong_skeleton(&self, dir: &Path, skeleton: &Skeleton) -> ModelError {
        ModelError::WrongSkeleton {
            dir: dir.to_path_buf(),
            trained: self.target_fingerprint.clone(),
            trained_joints: self.target_skeleton.joints.len(),
            given: skeleton.fingerprint(),
            given_joints: skeleton.len(),
        }
    }
}

/// A stage's metadata: its format tag and the run it records.
pub trait StageMeta: Serialize + DeserializeOwned {
    /// The format tag this stage writes and accepts.
    const FORMAT: &'static str;
    /// The run it records.
    fn run(&self) -> &RunMeta;
}

/// The optimizer both stages train with: AdamW with gradient-norm clipping at 1.
#[must_use]
pub fn optimizer(weight_decay: f32) -> ModuleOptimizer {
    AdamWConfig::new()
        .with_weight_decay(weight_decay)
        .with_grad_clipping(Some(GradientClippingConfig::Norm(1.0)))
        .init()
}

/// Writes weights (the inference model), optimizer state and metadata into `dir`.
pub fn save<M: ModuleSnapshot, T: StageMeta>(
    dir: &Path,
    weights_file: &str,
    model: &M,
    optimizer: &ModuleOptimizer,
    meta: &T,
) -> Result<(), ModelError> {
    std::fs::create_dir_all(dir).map_err(|e| ModelError::io(dir, e))?;
    save_weights(model, &dir.join(weights_file))?;
    let opt_path = dir.join(OPTIMIZER_FILE);
    optimizer
        .save(&opt_path)
        .map_err(|e| ModelError::weights(&opt_path, e))?;
    write_meta(dir, meta)
}

/// The optimizer state saved in `dir`, if there is one, loaded into `fresh`.
pub fn resume_optimizer(dir: &Path, fresh: ModuleOptimizer) -> Result<ModuleOptimizer, ModelError> {
    let opt_path = dir.join(OPTIMIZER_FILE);
    if opt_path.exists() {
        fresh
            .load(&opt_path)
            .map_err(|e| ModelError::weights(&opt_path, e))
    } else {
        Ok(fresh)
    }
}

/// Saves a model's weights as safetensors.
pub fn save_weights<M: ModuleSnapshot>(model: &M, path: &Path) -> Result<(), ModelError> {
    let mut store = SafetensorsStore::from_file(path).overwrite(true);
    model
        .save_into(&mut store)
        .map_err(|e| ModelError::weights(path, e))
}

/// Loads safetensors weights into a model of the right shape.
pub fn load_weights<M: ModuleSnapshot>(model: &mut M, path: &Path) -> Result<(), ModelError> {
    let mut store = SafetensorsStore::from_file(path);
    let result = model
        .load_from(&mut store)
        .map_err(|e| ModelError::weights(path, e))?;
    if !result.errors.is_empty() || !result.missing.is_empty() {
        return Err(ModelError::weights(
            path,
            format!("errors {:?}, missing {:?}", result.errors, result.missing),
        ));
    }
    Ok(())
}

/// Writes a stage's metadata atomically.
pub fn write_meta<T: StageMeta>(dir: &Path, meta: &T) -> Result<(), ModelError> {
    let path = dir.join(META_FILE);
    let text = serde_json::to_string_pretty(meta).map_err(|source| ModelError::Json {
        path: path.clone(),
        source,
    })?;
    inbetween_io::write_atomic(&path, text.as_bytes()).map_err(|e| ModelError::io(&path, e))
}

/// Reads a stage's metadata (any skeleton); metadata of another stage or format is refused.
pub fn read_meta<T: StageMeta>(dir: &Path) -> Result<T, ModelError> {
    let path = dir.join(META_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| ModelError::io(&path, e))?;
    let meta: T = serde_json::from_str(&text).map_err(|source| ModelError::Json {
        path: path.clone(),
        source,
    })?;
    let format = &meta.run().format;
    if format != T::FORMAT {
        return Err(ModelError::BadMetadata {
            path,
            what: format!("format `{format}`, expected `{}`", T::FORMAT),
        });
    }
    Ok(meta)
}

/// One logged training step: the columns every run has (`step`, `lr`, `total`, `secs`) and the
/// stage's own loss terms between `total` and `secs`.
#[derive(Clone, Debug, PartialEq)]
pub struct LogRow {
    /// Steps done after this one.
    pub step: usize,
    pub lr: f64,
    pub total: f32,
    /// The stage's loss terms, in the order of [`log_header`]'s `terms`.
    pub terms: Vec<f32>,
    /// Training seconds so far (earlier runs of a resumed model included).
    pub secs: f64,
}

/// The log's header line for a stage whose loss terms are `terms`.
#[must_use]
pub fn log_header(terms: &[&str]) -> String {
    let mut columns = vec!["step", "lr", "total"];
    columns.extend_from_slice(terms);
    columns.push("secs");
    columns.join(",")
}

impl LogRow {
    /// The row as a CSV line (no newline).
    #[must_use]
    pub fn csv(&self) -> String {
        let mut fields = vec![
            self.step.to_string(),
            format!("{:.3e}", self.lr),
            self.total.to_string(),
        ];
        fields.extend(self.terms.iter().map(ToString::to_string));
        fields.push(format!("{:.1}", self.secs));
        fields.join(",")
    }
}

/// The rows of a log (`dir/log.csv`), columns found by name; lines that do not parse (a row cut
/// short by a crash) are skipped. An absent log is no rows.
#[must_use]
pub fn read_log(dir: &Path) -> Vec<LogRow> {
    let Ok(text) = std::fs::read_to_string(dir.join(LOG_FILE)) else {
        return Vec::new();
    };
    let mut lines = text.lines();
    let Some(header) = lines.next() else {
        return Vec::new();
    };
    let columns: Vec<&str> = header.split(',').map(str::trim).collect();
    let at = |name: &str| columns.iter().position(|c| *c == name);
    let (Some(step), Some(lr), Some(total), Some(secs)) =
        (at("step"), at("lr"), at("total"), at("secs"))
    else {
        return Vec::new();
    };
    let terms: Vec<usize> = (total + 1..secs).collect();
    lines
        .filter_map(|line| {
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != columns.len() {
                return None;
            }
            Some(LogRow {
                step: fields[step].parse().ok()?,
                lr: fields[lr].parse().ok()?,
                total: fields[total].parse().ok()?,
                terms: terms
                    .iter()
                    .map(|&i| fields[i].parse().ok())
                    .collect::<Option<_>>()?,
                secs: fields[secs].parse().ok()?,
            })
        })
        .collect()
}

/// Why a familiarity file was refused.
#[derive(Debug, thiserror::Error)]
pub enum FamiliarError {
    #[error("{0}: not a familiarity file of this version")]
    Format(String),
    #[error("{path}: holds {found}-wide features, the model's skeleton needs {expected}")]
    Width {
        path: String,
        found: usize,
        expected: usize,
    },
    #[error("{0}: no training intervals to compare with")]
    Empty(String),
    #[error("{path}: {why}")]
    Io { path: String, why: std::io::Error },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_rows_round_trip_by_column_name() {
        let dir = std::env::temp_dir().join(format!("inbetween-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let rows = [
            LogRow {
                step: 1,
                lr: 1e-4,
                total: 0.5,
                terms: vec![0.4, 0.1],
                secs: 0.5,
            },
            LogRow {
                step: 2,
                lr: 2e-4,
                total: 0.25,
                terms: vec![0.2, 0.05],
                secs: 1.0,
            },
        ];
        let mut text = log_header(&["main", "fk"]) + "\n";
        for r in &rows {
            text.push_str(&r.csv());
            text.push('\n');
        }
        text.push_str("3,broken\n");
        std::fs::write(dir.join(LOG_FILE), text).expect("log");
        assert_eq!(read_log(&dir), rows);
        assert!(read_log(&dir.join("missing")).is_empty());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
