//! The benchmark's data split, fixed in code: which public motion trains benchmark
//! models, which chooses recipes, step counts and checkpoints, and which is scored once per final
//! recipe.
//!
//! The folder names are those of the development data folder (`$INBETWEEN_DATA`); each holds one
//! public release (README, "Where to get motion data"):
//! - **train**: `bandai`, `pfnn`, `fair_animated_drawings`: no CMU motion at all, so the test
//!   set's captures cannot leak in;
//! - **validation**: CMU trials that are not test captures: `cmu_mb`, `cmu_asfnames` and CMU's own
//!   ASF/AMC files `cmu_asfamc` (ballet, basketball, stretches, dance), minus every trial whose
//!   CMU id (`SS_TT`) is also in the test folder, each trial once (a BVH release before the AMC);
//! - **test**: `cmu_daz`, the windows of METHOD's protocol.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// One part of the split.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    Train,
    Validation,
    Test,
}

impl Split {
    pub const ALL: [Self; 3] = [Self::Train, Self::Validation, Self::Test];

    /// The data folders of this part, in the order their trials are taken.
    #[must_use]
    pub fn folders(self) -> &'static [&'static str] {
        match self {
            Self::Train => &["bandai", "pfnn", "fair_animated_drawings"],
            Self::Validation => &["cmu_mb", "cmu_asfnames", "cmu_asfamc"],
            Self::Test => &["cmu_daz"],
        }
    }

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Train => "train",
            Self::Validation => "validation",
            Self::Test => "test",
        }
    }
}

impl std::str::FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown split `{s}`: expected train, validation or test"))
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The files of a part, and the ones left out with why.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SplitFiles {
    pub files: Vec<PathBuf>,
    pub left_out: Vec<(PathBuf, String)>,
}

/// Why a split could not be listed.
#[derive(Debug, thiserror::Error)]
pub enum SplitError {
    #[error(
        "{}: none of the {split} folders ({}) is there: pass the data folder that holds them",
        data.display(),
        folders.join(", ")
    )]
    Missing {
        data: PathBuf,
        split: Split,
        folders: Vec<&'static str>,
    },
    #[error(transparent)]
    Files(#[from] crate::FilesError),
}

/// A CMU trial id (`02_01`) from a file name such as `02_01.bvh` or `02_01.amc`.
#[must_use]
pub fn cmu_trial(path: &Path) -> Option<String> {
    let stem = path.file_stem()?.to_str()?;
    let (subject, trial) = stem.split_once('_')?;
    let digits = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_digit());
    (digits(subject) && digits(trial)).then(|| format!("{subject}_{trial}"))
}

/// The motion files of `split` under `data` (folders that are absent are skipped; at least one
/// must be there).
pub fn split_files(data: &Path, split: Split) -> Result<SplitFiles, SplitError> {
    let folders: Vec<PathBuf> = split
        .folders()
        .iter()
        .map(|f| data.join(f))
        .filter(|p| p.is_dir())
        .collect();
    if folders.is_empty() {
        return Err(SplitError::Missing {
            data: data.to_path_buf(),
            split,
            folders: split.folders().to_vec(),
        });
    }
    let mut out = SplitFiles::default();
    if split != Split::Validation {
        for folder in &folders {
            out.files
                .extend(crate::motion_files(std::slice::from_ref(folder))?);
        }
        return Ok(out);
    }
    let test_folders: Vec<PathBuf> = Split::Test
        .folders()
        .iter()
        .map(|f| data.join(f))
        .filter(|p| p.is_dir())
        .collect();
    let test: BTreeSet<String> = crate::motion_files(&test_folders)?
        .iter()
        .filter_map(|p| cmu_trial(p))
        .collect();
    let mut seen = BTreeSet::new();
    for folder in &folders {
        for file in crate::motion_files(std::slice::from_ref(folder))? {
            match cmu_trial(&file) {
                Some(t) if test.contains(&t) => out
                    .left_out
                    .push((file, format!("trial {t} is a test capture"))),
                Some(t) if !seen.insert(t.clone()) => out.left_out.push((
                    file,
                    format!("trial {t} is already in from another release"),
                )),
                _ => out.files.push(file),
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(dir: &Path, names: &[&str]) {
        std::fs::create_dir_all(dir).expect("dir");
        for n in names {
            std::fs::write(dir.join(n), "").expect("file");
        }
    }

    #[test]
    fn validation_leaves_out_test_captures_and_repeats_and_the_parts_are_disjoint() {
        let data = std::env::temp_dir().join(format!("inbetween-split-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&data);
        touch(&data.join("cmu_daz"), &["02_01.bvh", "09_11.bvh"]);
        touch(
            &data.join("cmu_mb"),
            &["01_01.bvh", "02_01.bvh", "05_06.bvh"],
        );
        touch(
            &data.join("cmu_asfamc"),
            &["05.asf", "05_06.amc", "05_07.amc", "09_11.amc"],
        );
        touch(
            &data.join("bandai/dataset1"),
            &["dataset-1_walk_normal_001.bvh"],
        );
        let files = |s| split_files(&data, s).expect("split");
        let names = |v: &[PathBuf]| -> Vec<String> {
            v.iter()
                .map(|p| {
                    p.strip_prefix(&data)
                        .expect("under data")
                        .display()
                        .to_string()
                })
                .collect()
        };
        let validation = files(Split::Validation);
        assert_eq!(
            names(&validation.files),
            [
                "cmu_mb/01_01.bvh",
                "cmu_mb/05_06.bvh",
                "cmu_asfamc/05_07.amc"
            ]
        );
        let out: Vec<_> = validation.left_out.iter().map(|(p, _)| p.clone()).collect();
        assert_eq!(
            names(&out),
            [
                "cmu_mb/02_01.bvh",
                "cmu_asfamc/05_06.amc",
                "cmu_asfamc/09_11.amc"
            ]
        );
        assert_eq!(
            names(&files(Split::Test).files),
            ["cmu_daz/02_01.bvh", "cmu_daz/09_11.bvh"]
        );
        assert_eq!(
            names(&files(Split::Train).files),
            ["bandai/dataset1/dataset-1_walk_normal_001.bvh"]
        );
        assert!(
            validation
                .files
                .iter()
                .all(|f| !files(Split::Test).files.contains(f))
        );
        let err = split_files(&data.join("nothing"), Split::Test).expect_err("no folders");
        assert!(err.to_string().contains("cmu_daz"), "{err}");
        let _ = std::fs::remove_dir_all(&data);
    }

    #[test]
    fn trial_ids_come_from_cmu_file_names_only() {
        assert_eq!(
            cmu_trial(Path::new("a/02_01.bvh")).as_deref(),
            Some("02_01")
        );
        assert_eq!(cmu_trial(Path::new("13_39.amc")).as_deref(), Some("13_39"));
        assert_eq!(cmu_trial(Path::new("dataset-1_walk.bvh")), None);
        assert_eq!(cmu_trial(Path::new("PFNN_LocomotionFlat01_000.bvh")), None);
        assert_eq!(cmu_trial(Path::new("05.asf")), None);
    }
}
