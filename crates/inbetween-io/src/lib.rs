//! File formats. Every importer converts into the core's conventions (Y up, +Z forward, metres)
//! once, at the boundary; every exporter converts back.

pub mod asf;
pub mod body_maps;
pub mod bvh;
pub mod character;
mod error_location;
pub mod gltf;
pub mod keys;
mod line_tokens;
pub mod project;
pub mod split;

use std::path::{Path, PathBuf};

use thiserror::Error;

use inbetween_core::{Clip, Skeleton};

/// One animation of a loaded file.
#[derive(Clone, Debug)]
pub struct NamedClip {
    pub name: String,
    pub clip: Clip,
}

/// What an importer found out and decided, to show the user.
#[derive(Clone, Debug, Default)]
pub struct ImportInfo {
    /// `BVH`, `glTF` or `GLB`.
    pub format: &'static str,
    /// Name of the unit (`cm`, `cmu`, …) or a number.
    pub units: String,
    pub metres_per_unit: f32,
    pub units_guessed: bool,
    pub standing_height_m: f32,
    /// How the file's axes were converted, in words.
    pub axes: String,
    /// Where the ground was found and how far the motion was raised to put it at y = 0; `None`
    /// when the file's heights were kept (or no feet were found).
    pub floor: Option<FloorInfo>,
    pub warnings: Vec<String>,
}

impl ImportInfo {
    /// What an importer found in a file read in metres. The floor is placed after reading.
    pub(crate) fn in_metres(
        format: &'static str,
        standing_height_m: f32,
        axes: impl Into<String>,
        warnings: Vec<String>,
    ) -> Self {
        Self {
            format,
            units: "m".into(),
            metres_per_unit: 1.0,
            units_guessed: false,
            standing_height_m,
            axes: axes.into(),
            floor: None,
            warnings,
        }
    }

    /// The same, with the file's own units.
    pub(crate) fn with_units(
        self,
        units: impl Into<String>,
        metres_per_unit: f32,
        units_guessed: bool,
    ) -> Self {
        Self {
            units: units.into(),
            metres_per_unit,
            units_guessed,
            ..self
        }
    }
}

/// The floor found on reading ([`inbetween_core::floor`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorInfo {
    /// The ground's height in the file (after units and axes), metres.
    pub found: inbetween_core::floor::Floor,
    /// How far the motion was moved up (negative: down): `offset_m − found.height_m`.
    pub raised_by_m: f32,
    /// The user's offset: the feet's lowest point ends this high above y = 0.
    pub offset_m: f32,
}

/// Where the ground goes on reading.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FloorPlacement {
    /// The floor found from the feet is put at y = 0 (plus [`LoadOptions::floor_offset_m`]).
    #[default]
    FromFeet,
    /// The file's own heights are kept.
    AsInFile,
}

impl std::str::FromStr for FloorPlacement {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "feet" => Ok(Self::FromFeet),
            "file" => Ok(Self::AsInFile),
            _ => Err(format!("`{s}`: expected `feet` or `file`")),
        }
    }
}

/// A skeleton and its motion from any supported file.
#[derive(Clone, Debug)]
pub struct Motion {
    pub source: PathBuf,
    pub skeleton: Skeleton,
    /// BVH: zero or one clip; glTF: one per animation.
    pub clips: Vec<NamedClip>,
    pub info: ImportInfo,
    pub origin: Origin,
}

/// Where a motion came from: what its exporter needs to write the character back faithfully.
#[derive(Clone, Debug)]
pub enum Origin {
    /// Channel layout and units of the source BVH.
    Bvh(bvh::BvhInfo),
    /// The whole source document (meshes, skins, materials), its clips moved into [`Motion::clips`].
    Gltf(Box<gltf::GltfFile>),
    /// An ASF/AMC pair (or a bare ASF): saved as BVH it keeps the ASF's units.
    Amc(asf::AmcInfo),
    /// Made from keys ([`Motion::from_keys`]): no file layout to keep.
    Keys,
}

impl Motion {
    /// A skeleton and keys (the bundled character, a project) as a motion: one clip, the keys
    /// filled with the cubic baseline, so that anything that takes a clip takes keys too.
    pub fn from_keys(
        source: PathBuf,
        name: &str,
        skeleton: Skeleton,
        keys: &inbetween_core::interp::Keyframes,
        fps: f32,
    ) -> Result<Self, inbetween_core::interp::InterpError> {
        use inbetween_core::interp::Interpolator as _;
        let clip = inbetween_core::interp::Cubic.fill(&skeleton, keys, keys.frames(), fps)?;
        let heights = inbetween_core::kinematics::rest_positions(&skeleton);
        let (low, high) = heights
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.y), hi.max(p.y))
            });
        let standing_height_m = high - low;
        Ok(Self {
            source,
            skeleton,
            clips: vec![NamedClip {
                name: name.to_string(),
                clip,
            }],
            info: ImportInfo::in_metres(
                "keys",
                standing_height_m,
                "Y up, +Z forward (the program's own)",
                Vec::new(),
            ),
            origin: Origin::Keys,
        })
    }

    /// The clip called `selector` (a name, or an index like `"3"`), or the first one.
    pub fn selected_clip(&self, selector: Option<&str>) -> Result<&NamedClip, LoadError> {
        let path = self.source.clone();
        let found = match selector {
            None => self.clips.first(),
            Some(sel) => self
                .clips
                .iter()
                .find(|c| c.name == sel)
                .or_else(|| sel.parse::<usize>().ok().and_then(|i| self.clips.get(i))),
        };
        found.ok_or_else(|| LoadError::NoSuchClip {
            path,
            wanted: selector.unwrap_or("any").to_string(),
            available: self.clips.iter().map(|c| c.name.clone()).collect(),
        })
    }
}

/// The file formats this program reads and writes: the one list that loading, saving, their
/// messages and the editor's file dialogs and export menu take names and extensions from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Bvh,
    Glb,
    Gltf,
    /// Acclaim motion (CMU): read with its `.asf`.
    Amc,
    /// Acclaim skeleton: read as a skeleton without motion.
    Asf,
}

impl Format {
    /// Every format, in the order messages and menus list them.
    pub const ALL: [Self; 5] = [Self::Bvh, Self::Glb, Self::Gltf, Self::Amc, Self::Asf];

    /// Its name, as messages, import reports and menus show it.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Bvh => "BVH",
            Self::Glb => "GLB",
            Self::Gltf => "glTF",
            Self::Amc => "AMC",
            Self::Asf => "ASF",
        }
    }

    /// The extensions that name it, lowercase and without the dot.
    #[must_use]
    pub const fn extensions(self) -> &'static [&'static str] {
        match self {
            Self::Bvh => &["bvh"],
            Self::Glb => &["glb"],
            Self::Gltf => &["gltf"],
            Self::Amc => &["amc"],
            Self::Asf => &["asf"],
        }
    }

    /// The extension a file written in it gets.
    #[must_use]
    pub const fn extension(self) -> &'static str {
        self.extensions()[0]
    }

    /// Whether [`load_motion`] reads it.
    #[must_use]
    pub const fn can_read(self) -> bool {
        match self {
            Self::Bvh | Self::Glb | Self::Gltf | Self::Amc | Self::Asf => true,
        }
    }

    /// Whether [`save_motion`] writes it (glTF as binary `.glb` only; Acclaim is only read).
    #[must_use]
    pub const fn can_write(self) -> bool {
        match self {
            Self::Bvh | Self::Glb => true,
            Self::Gltf | Self::Amc | Self::Asf => false,
        }
    }

    /// The formats read, in order.
    pub fn readable() -> impl Iterator<Item = Self> {
        Self::ALL.into_iter().filter(|f| f.can_read())
    }

    /// The formats written, in order.
    pub fn writable() -> impl Iterator<Item = Self> {
        Self::ALL.into_iter().filter(|f| f.can_write())
    }

    /// The format a path's extension names (in any case).
    #[must_use]
    pub fn of(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Self::ALL
            .into_iter()
            .find(|f| f.extensions().contains(&ext.as_str()))
    }
}

/// The extensions of `formats` for a message: `.bvh, .glb or .gltf`.
#[must_use]
pub fn extension_list(formats: impl IntoIterator<Item = Format>) -> String {
    let all: Vec<String> = formats
        .into_iter()
        .flat_map(|f| f.extensions().iter().map(|e| format!(".{e}")))
        .collect();
    match all.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// How to read a file.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Metres per file unit (BVH); guessed when `None`.
    pub metres_per_unit: Option<f32>,
    /// glTF: rate to sample animations at (default 30); BVH: overrides the header's frame time;
    /// AMC: the rate (AMC stores none; 120, CMU's rate, when `None`).
    pub fps: Option<f32>,
    /// AMC: the ASF skeleton; `None` looks for `NN.asf` beside `NN_MM.amc`.
    pub asf: Option<PathBuf>,
    /// Where the ground goes (default: found from the feet and put at y = 0).
    pub floor: FloorPlacement,
    /// With [`FloorPlacement::FromFeet`]: how high above y = 0 the feet's lowest point ends, metres.
    pub floor_offset_m: f32,
}

/// Why a file could not be loaded or saved.
#[derive(Debug, Error)]
pub enum LoadError {
    #[error(
        "{path}: unsupported file type (expected {})",
        extension_list(Format::readable())
    )]
    UnknownFormat { path: PathBuf },
    #[error(transparent)]
    Bvh(#[from] bvh::BvhError),
    #[error(transparent)]
    Gltf(#[from] gltf::GltfError),
    /// Boxed: ASF/AMC errors carry several names, and `LoadError` travels in other errors.
    #[error(transparent)]
    Asf(Box<asf::AsfError>),
    #[error("{path}: no animation `{wanted}` (the file has: {})", available.join(", "))]
    NoSuchClip {
        path: PathBuf,
        wanted: String,
        available: Vec<String>,
    },
    #[error("{path}: glTF can only be written as binary .glb here")]
    GltfTextExport { path: PathBuf },
    #[error(
        "{path}: ASF/AMC is read here, not written (save as {})",
        extension_list(Format::writable())
    )]
    AcclaimExport { path: PathBuf },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl From<asf::AsfError> for LoadError {
    fn from(e: asf::AsfError) -> Self {
        Self::Asf(Box::new(e))
    }
}

/// A motion of a file that holds at most one clip (BVH, AMC), the clip named by the file.
fn single_clip_motion(
    path: &Path,
    skeleton: Skeleton,
    clip: Option<Clip>,
    info: ImportInfo,
    origin: Origin,
) -> Motion {
    let name = path
        .file_stem()
        .map_or_else(|| "clip".into(), |s| s.to_string_lossy().into_owned());
    Motion {
        source: path.to_path_buf(),
        skeleton,
        clips: clip
            .map(|clip| NamedClip { name, clip })
            .into_iter()
            .collect(),
        info,
        origin,
    }
}

/// Loads a BVH, glTF, AMC (with its ASF) or bare ASF file by its extension, and puts the
/// floor found from the feet at y = 0 unless `opts.floor` keeps the file's heights.
pub fn load_motion(path: &Path, opts: &LoadOptions) -> Result<Motion, LoadError> {
    let mut motion = load_motion_as_in_file(path, opts)?;
    if opts.floor == FloorPlacement::FromFeet {
        place_floor(&mut motion, opts.floor_offset_m);
    }
    Ok(motion)
}

/// Moves every clip of `motion` so that the floor found from its feet is `offset_m` above
/// y = 0, and says so in its info. A file whose floor is already within [`FLOOR_KEPT_M`] of
/// y = 0 keeps its heights when no offset is asked for: data sets put their own floor several
/// centimetres either side of the feet's lowest point, and the contact thresholds were chosen
/// on them as they are (putting every Daz-friendly CMU test clip's lowest foot point at y = 0
/// cost the contact pass 3 % more L2P at 15 frames between keys, `eval --split test
/// --contacts`, 2026-12-24). A
/// skeleton that is not read as a body, or that has no clips (its rest pose's floor is reported
/// but not moved: the root's offset is the skeleton's), is left where it is.
pub fn place_floor(motion: &mut Motion, offset_m: f32) {
    use inbetween_core::anatomy::Anatomy;
    let anatomy = match motion.clips.first() {
        Some(first) => Anatomy::analyse_clip(&motion.skeleton, &first.clip),
        None => Anatomy::analyse(&motion.skeleton),
    };
    let Ok(anatomy) = anatomy else {
        return;
    };
    let clips: Vec<&Clip> = motion.clips.iter().map(|c| &c.clip).collect();
    let Some(found) = inbetween_core::floor::find_floor(&motion.skeleton, &anatomy, &clips) else {
        return;
    };
    let offset_m = if offset_m.is_finite() { offset_m } else { 0.0 };
    let grounded = offset_m == 0.0 && found.height_m.abs() <= FLOOR_KEPT_M;
    let raised_by_m = if motion.clips.is_empty() || grounded {
        0.0
    } else {
        offset_m - found.height_m
    };
    for c in &mut motion.clips {
        c.clip = c.clip.translated(glam::Vec3::Y * raised_by_m);
    }
    if raised_by_m.abs() > FLOOR_NOTICE_M {
        motion.info.warnings.push(format!(
            "the feet stood {:.2} m {} the ground: the motion was {} by {:.2} m to put them on it",
            found.height_m.abs(),
            if found.height_m < 0.0 {
                "below"
            } else {
                "above"
            },
            if raised_by_m > 0.0 {
                "raised"
            } else {
                "lowered"
            },
            raised_by_m.abs()
        ));
    }
    motion.info.floor = Some(FloorInfo {
        found,
        raised_by_m,
        offset_m,
    });
}

/// A floor moved by more than this is worth a warning (metres): data sets sit within a few
/// centimetres of y = 0 (docs/CONTACTS.md), a file that is half a metre off is not.
pub const FLOOR_NOTICE_M: f32 = 0.05;

/// A floor found this close to y = 0 (metres) is the file's own ground, kept as it is (see
/// [`place_floor`]). The feet's lowest point is not the sole: on the Daz-friendly CMU skeleton,
/// whose legs end at the ankle, it stands 5 to 8 cm over the ground of 14 of the 56 clips (and
/// the contact thresholds were chosen with it there); 3 clips are 17 cm to 1.83 m under it, and
/// CC_Base files about 1 m under.
pub const FLOOR_KEPT_M: f32 = 0.10;

/// [`load_motion`] with the file's own heights.
fn load_motion_as_in_file(path: &Path, opts: &LoadOptions) -> Result<Motion, LoadError> {
    match Format::of(path) {
        None => Err(LoadError::UnknownFormat {
            path: path.to_path_buf(),
        }),
        Some(format @ (Format::Amc | Format::Asf)) => {
            let amc_opts = asf::AmcImportOptions {
                asf: opts.asf.clone(),
                metres_per_unit: opts.metres_per_unit,
                fps: opts.fps,
            };
            let file = if format == Format::Amc {
                asf::load_amc(path, &amc_opts)?
            } else {
                asf::load_asf_file(path, &amc_opts)?
            };
            let units = if file.info.units_given {
                format!("{} m per unit", file.info.metres_per_unit)
            } else {
                format!(
                    "1/{} inch (`:units length {}`)",
                    file.info.length_unit, file.info.length_unit
                )
            };
            let info = ImportInfo::in_metres(
                format.name(),
                file.info.standing_height_m,
                "Y up, +Z forward as in the file",
                file.info.warnings.clone(),
            )
            .with_units(units, file.info.metres_per_unit, false);
            Ok(single_clip_motion(
                path,
                file.skeleton,
                file.clip,
                info,
                Origin::Amc(file.info),
            ))
        }
        Some(Format::Bvh) => {
            let bvh_opts = bvh::BvhImportOptions {
                units: opts.metres_per_unit,
                fps: opts.fps,
                ..Default::default()
            };
            let file = bvh::load_bvh(path, &bvh_opts)?;
            let info = ImportInfo::in_metres(
                Format::Bvh.name(),
                file.info.standing_height_m,
                file.info.axes_description(),
                file.info.warnings.clone(),
            )
            .with_units(
                file.info.units_name,
                file.info.metres_per_unit,
                file.info.units_guessed,
            );
            Ok(single_clip_motion(
                path,
                file.skeleton,
                file.clip,
                info,
                Origin::Bvh(file.info),
            ))
        }
        Some(format @ (Format::Glb | Format::Gltf)) => {
            let mut gltf_opts = gltf::GltfImportOptions::default();
            if let Some(fps) = opts.fps {
                gltf_opts.fps = fps;
            }
            let mut file = gltf::load_gltf(path, &gltf_opts)?;
            let clips = std::mem::take(&mut file.clips)
                .into_iter()
                .map(|c| NamedClip {
                    name: c.name,
                    clip: c.clip,
                })
                .collect();
            let height = file.skeleton.standing_height();
            let info = ImportInfo::in_metres(
                format.name(),
                height,
                "Y up, +Z forward (glTF convention)",
                file.info.warnings.clone(),
            );
            Ok(Motion {
                source: path.to_path_buf(),
                skeleton: file.skeleton.clone(),
                clips,
                info,
                origin: Origin::Gltf(Box::new(file)),
            })
        }
    }
}

/// Saves a clip by the output's extension. A source of the same format is written back
/// faithfully: a BVH keeps its channel layout and units, a glTF keeps its meshes, skins and
/// materials and gets the clip as a new animation.
pub fn save_motion(
    path: &Path,
    skeleton: &Skeleton,
    clip: &Clip,
    name: &str,
    source: Option<&Motion>,
) -> Result<(), LoadError> {
    let same_skeleton = source.filter(|m| m.skeleton.fingerprint() == skeleton.fingerprint());
    match Format::of(path) {
        None => Err(LoadError::UnknownFormat {
            path: path.to_path_buf(),
        }),
        Some(Format::Gltf) => Err(LoadError::GltfTextExport {
            path: path.to_path_buf(),
        }),
        Some(Format::Amc | Format::Asf) => Err(LoadError::AcclaimExport {
            path: path.to_path_buf(),
        }),
        Some(Format::Bvh) => {
            let opts = match same_skeleton.map(|m| &m.origin) {
                Some(Origin::Bvh(info)) => bvh::BvhExportOptions {
                    metres_per_unit: f64::from(info.metres_per_unit),
                    layout: Some(info.channels.clone()),
                    ..Default::default()
                },
                // CMU's own BVH releases keep the ASF's units and write ZYX rotations.
                Some(Origin::Amc(info)) => bvh::BvhExportOptions {
                    metres_per_unit: f64::from(info.metres_per_unit),
                    rotation_order: bvh::RotationOrder::ZYX,
                    ..Default::default()
                },
                _ => bvh::BvhExportOptions::default(),
            };
            Ok(bvh::save_bvh(path, skeleton, Some(clip), &opts)?)
        }
        Some(Format::Glb) => {
            let doc = match same_skeleton.map(|m| &m.origin) {
                Some(Origin::Gltf(file)) => Some(file.as_ref()),
                _ => None,
            };
            Ok(gltf::save_glb(
                path,
                skeleton,
                clip,
                name,
                doc,
                &gltf::GltfExportOptions::default(),
            )?)
        }
    }
}

/// Writes a file atomically: a temporary file beside it is renamed over it, so a crash or a full
/// disk never leaves half a file where the user's file was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(
        path.file_name()
            .unwrap_or_else(|| std::ffi::OsStr::new("out")),
    );
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(bytes)?;
            f.sync_all()
        })
        .and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Why [`motion_files`] found nothing to read.
#[derive(Debug, Error)]
pub enum FilesError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: no such file or folder")]
    Missing { path: PathBuf },
    #[error("no {} files in {inputs:?}", extension_list(Format::ALL.into_iter().filter(|f| is_clip_format(*f))))]
    Empty { inputs: Vec<PathBuf> },
}

/// Whether a folder's files of `format` are clips ([`motion_files`] takes them): an `.asf` beside
/// `.amc` files is their skeleton.
fn is_clip_format(format: Format) -> bool {
    format.can_read() && format != Format::Asf
}

/// Every `.bvh`, `.glb`, `.gltf` and `.amc` file in the given files and folders (recursively),
/// sorted. A folder's `.asf` files are skeletons of its `.amc` files, not clips: they are left out
/// (a `.asf` named on its own is kept).
pub fn motion_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, FilesError> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
        for entry in std::fs::read_dir(dir)? {
            let path = entry?.path();
            if path.is_dir() {
                walk(&path, out)?;
            } else if Format::of(&path).is_some_and(is_clip_format) {
                out.push(path);
            }
        }
        Ok(())
    }
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            walk(input, &mut files).map_err(|source| FilesError::Io {
                path: input.clone(),
                source,
            })?;
        } else if input.is_file() {
            files.push(input.clone());
        } else {
            return Err(FilesError::Missing {
                path: input.clone(),
            });
        }
    }
    files.sort();
    files.dedup();
    if files.is_empty() {
        return Err(FilesError::Empty {
            inputs: inputs.to_vec(),
        });
    }
    Ok(files)
}

#[cfg(test)]
mod floor_tests {
    use glam::{Quat, Vec3};
    use inbetween_core::Pose;
    use inbetween_core::fixtures::test_humanoid;

    use super::*;

    fn standing_at(root_y: f32) -> Motion {
        let skeleton = test_humanoid();
        let poses: Vec<Pose> = (0..30)
            .map(|f| Pose {
                root_pos: Vec3::new(0.0, root_y, 0.02 * f as f32),
                rot_local: vec![Quat::IDENTITY; skeleton.len()],
            })
            .collect();
        let clip = Clip::from_poses(&poses, skeleton.len(), 30.0).unwrap();
        single_clip_motion(
            Path::new("walk.bvh"),
            skeleton,
            Some(clip),
            ImportInfo::default(),
            Origin::Keys,
        )
    }

    #[test]
    fn a_grounded_file_keeps_its_heights_and_a_sunk_one_is_raised() {
        // The test humanoid's toe tips are 8 mm under its root's height minus 0.9 m.
        let mut grounded = standing_at(0.93);
        place_floor(&mut grounded, 0.0);
        let floor = grounded.info.floor.unwrap();
        assert_eq!(floor.raised_by_m, 0.0, "{floor:?}");
        assert!(grounded.info.warnings.is_empty());

        let mut sunk = standing_at(0.4);
        place_floor(&mut sunk, 0.0);
        let floor = sunk.info.floor.unwrap();
        assert!((floor.raised_by_m - 0.5085).abs() < 1e-3, "{floor:?}");
        assert!(
            sunk.info.warnings[0].contains("raised by 0.51 m"),
            "{:?}",
            sunk.info.warnings
        );

        // An offset asked for is always honoured.
        let mut lifted = standing_at(0.93);
        place_floor(&mut lifted, 0.1);
        let floor = lifted.info.floor.unwrap();
        assert!((floor.raised_by_m - (0.1 - floor.found.height_m)).abs() < 1e-6);
    }
}

#[cfg(test)]
mod format_tests {
    use super::*;

    #[test]
    fn an_unknown_extension_is_refused_naming_the_formats_read() {
        // A BVH file under a name no format has: refused by its name, never parsed.
        let dir = std::env::temp_dir().join(format!("inbetween-format-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temporary folder");
        let path = dir.join("walk.fbx");
        std::fs::write(&path, "HIERARCHY\nROOT Hips\n{\n}\n").expect("written");
        let err = load_motion(&path, &LoadOptions::default()).expect_err("refused");
        std::fs::remove_dir_all(&dir).ok();
        assert!(matches!(err, LoadError::UnknownFormat { .. }), "{err:?}");
        let text = err.to_string();
        assert!(
            text.ends_with(
                "walk.fbx: unsupported file type (expected .bvh, .glb, .gltf, .amc or .asf)"
            ),
            "{text}"
        );
        for format in Format::readable() {
            for ext in format.extensions() {
                assert!(text.contains(&format!(".{ext}")), "{text} names .{ext}");
            }
        }
    }

    #[test]
    fn each_extension_names_its_format_in_any_case() {
        for format in Format::ALL {
            for ext in format.extensions() {
                let upper = format!("clip.{}", ext.to_uppercase());
                assert_eq!(Format::of(Path::new(&upper)), Some(format), "{upper}");
            }
        }
        assert_eq!(Format::of(Path::new("clip")), None);
        assert_eq!(
            Format::writable().collect::<Vec<_>>(),
            [Format::Bvh, Format::Glb]
        );
        assert_eq!(extension_list(Format::writable()), ".bvh or .glb");
    }
}
