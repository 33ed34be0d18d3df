//! `--body-map MAP.json` and `--body-map-out MAP.json`: reading a skeleton with roles the user
//! gives when the anatomy's guess fails or is wrong.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::Args;

use inbetween_core::anatomy::Anatomy;
use inbetween_core::body_map::BodyMap;
use inbetween_core::{Clip, Skeleton};

/// Where the body's roles come from.
#[derive(Debug, Args, Clone, Default)]
pub struct BodyMapArgs {
    /// A body map (JSON: hips, spine, neck, head, and per side clavicle, upper_arm, forearm,
    /// hand, thigh, shin, foot, toe, by joint name) to read the skeleton with instead of
    /// guessing. Make one with `inspect FILE --body-map-out MAP.json` and edit it.
    #[arg(long, value_name = "MAP.json")]
    pub body_map: Option<PathBuf>,
}

impl BodyMapArgs {
    /// The map named by `--body-map`, read; `None` without the flag.
    pub fn read(&self) -> anyhow::Result<Option<BodyMap>> {
        self.body_map.as_deref().map(read_map).transpose()
    }
}

/// `--source-body-map MAP.json` (repeatable): maps for source skeletons whose guess fails or
/// is wrong, each used for the sources of the skeleton it was made for.
#[derive(Debug, Args, Clone, Default)]
pub struct SourceMapArgs {
    /// A body map for the source files of its skeleton (repeat for several skeletons); sources
    /// of other skeletons are read with the anatomy's guess. Make one with `inspect FILE
    /// --body-map-out MAP.json`.
    #[arg(long = "source-body-map", value_name = "MAP.json")]
    pub source_body_map: Vec<PathBuf>,
}

/// The maps of `--source-body-map`, by the skeleton they were made for.
#[derive(Debug, Default)]
pub struct SourceMaps {
    maps: Vec<(PathBuf, BodyMap)>,
}

impl SourceMapArgs {
    /// Reads every map.
    pub fn read(&self) -> anyhow::Result<SourceMaps> {
        let maps = self
            .source_body_map
            .iter()
            .map(|p| Ok((p.clone(), read_map(p)?)))
            .collect::<anyhow::Result<_>>()?;
        Ok(SourceMaps { maps })
    }
}

impl SourceMaps {
    /// The map made for `skeleton`, if one was given.
    #[must_use]
    pub fn for_skeleton(&self, skeleton: &Skeleton) -> Option<&BodyMap> {
        let fingerprint = skeleton.fingerprint();
        self.maps
            .iter()
            .find(|(_, m)| m.fingerprint == fingerprint)
            .map(|(_, m)| m)
    }

    /// Refuses a map made for none of `skeletons` (a map for another rig than the sources').
    pub fn check_used<'a>(
        &self,
        skeletons: impl IntoIterator<Item = &'a Skeleton>,
    ) -> anyhow::Result<()> {
        let prints: Vec<String> = skeletons.into_iter().map(Skeleton::fingerprint).collect();
        for (path, map) in &self.maps {
            anyhow::ensure!(
                prints.contains(&map.fingerprint),
                "the source body map {} was made for skeleton {}, and no source has it (the \
                 sources' skeletons: {})",
                path.display(),
                map.fingerprint,
                prints.join(", ")
            );
        }
        Ok(())
    }
}

/// Reads a body map file.
pub fn read_map(path: &Path) -> anyhow::Result<BodyMap> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("could not read the body map {}", path.display()))?;
    serde_json::from_str(&text)
        .with_context(|| format!("{} is not a body map (JSON)", path.display()))
}

/// Writes a body map as pretty JSON.
pub fn write_map(path: &Path, map: &BodyMap) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(map)?;
    std::fs::write(path, text + "\n")
        .with_context(|| format!("could not write the body map {}", path.display()))
}

/// How to get past a failed guess, for error messages.
#[must_use]
pub fn help(file: &Path) -> String {
    format!(
        "pass the body's roles with `--body-map MAP.json`; make one with `inbetween inspect {} \
         --body-map-out MAP.json` (it writes the guess, or an empty map when the guess fails), \
         then put joint names in its roles",
        file.display()
    )
}

/// The skeleton's anatomy: from the map when given, else guessed (with the clip, for a
/// skeleton whose rest pose does not stand).
pub fn anatomy(
    skeleton: &Skeleton,
    clip: Option<&Clip>,
    map: Option<&BodyMap>,
    file: &Path,
) -> anyhow::Result<Anatomy> {
    match map {
        Some(map) => Anatomy::from_body_map(skeleton, map)
            .with_context(|| format!("{}: the body map does not fit", file.display())),
        None => match clip {
            Some(c) => Anatomy::analyse_clip(skeleton, c),
            None => Anatomy::analyse(skeleton),
        }
        .map_err(|e| anyhow::anyhow!("{}: {e}\n  hint: {}", file.display(), help(file))),
    }
}

/// The map to write for a skeleton: the roles of its anatomy, or an empty map with its
/// fingerprint when there is none.
#[must_use]
pub fn map_for(skeleton: &Skeleton, anatomy: Option<&Anatomy>) -> BodyMap {
    anatomy.map_or_else(
        || BodyMap {
            fingerprint: skeleton.fingerprint(),
            ..BodyMap::default()
        },
        |a| BodyMap::from_anatomy(skeleton, a),
    )
}
