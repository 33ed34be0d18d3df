//! Acclaim ASF/AMC import (CMU's own motion capture format). The ASF holds the skeleton (units,
//! the root's channel order, each bone's direction, length, `axis` frame and `dof` order, the
//! hierarchy); an AMC holds frames of values for one ASF. Both convert once into the core's
//! frame (Y up, +Z forward, metres): CMU's files are already Y up with the character's left at +x
//! (facing +Z), so only lengths are scaled, by `0.0254 / length` metres per unit.
//!
//! A bone's joint sits at the bone's start, its parent's end (as in CMU's viewer); its local
//! rotation is `C · M · C⁻¹` with `C` from `axis` (first listed axis first, about fixed axes) and
//! `M` from its AMC values (first listed dof first). Bones without dofs are joints too; bones
//! without children get their own vector as the end site.

mod amc;
mod error;
mod skeleton;

use std::path::{Path, PathBuf};

pub use amc::{AmcMotion, parse_amc};
pub use error::AsfError;
pub use skeleton::{AsfBone, AsfRoot, AsfSkeleton, METRES_PER_INCH, RootChannel, parse_asf};

pub(crate) use crate::bvh::quote;
use inbetween_core::{Clip, Skeleton};

/// The frame rate of an AMC when none is given: CMU captured at 120 fps.
pub const DEFAULT_AMC_FPS: f32 = 120.0;

/// How to read an ASF/AMC pair.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AmcImportOptions {
    /// The ASF; `None` looks for `NN.asf` beside `NN_MM.amc` (then `NN_MM.asf`).
    pub asf: Option<PathBuf>,
    /// Metres per ASF unit instead of `:units length` (one unit = 1/length inch).
    pub metres_per_unit: Option<f32>,
    /// Frames per second; AMC stores none, so `None` means [`DEFAULT_AMC_FPS`], with a warning.
    pub fps: Option<f32>,
}

/// What an import found out.
#[derive(Clone, Debug, PartialEq)]
pub struct AmcInfo {
    /// The ASF that was used.
    pub asf: PathBuf,
    /// `:units length` of the ASF.
    pub length_unit: f64,
    /// Metres per ASF unit, as applied.
    pub metres_per_unit: f32,
    /// Whether the metres per unit came from the options rather than `:units`.
    pub units_given: bool,
    /// The rest pose's height along Y, metres.
    pub standing_height_m: f32,
    /// Whether the AMC's angles were radians.
    pub radians: bool,
    pub fps: f32,
    /// Whether the frame rate was given ([`AmcImportOptions::fps`]) rather than the default.
    pub fps_given: bool,
    /// Frames read.
    pub frames: usize,
    pub warnings: Vec<String>,
}

/// An imported ASF (with an AMC's motion, if any).
#[derive(Clone, Debug, PartialEq)]
pub struct AmcFile {
    /// Metres, Y up, +Z forward.
    pub skeleton: Skeleton,
    /// `None` for a bare ASF or an AMC without frames.
    pub clip: Option<Clip>,
    pub info: AmcInfo,
}

fn read_text(path: &Path) -> Result<String, AsfError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| AsfError::Io {
        file: file.clone(),
        source,
    })?;
    text_of(bytes, &file)
}

/// The bytes as text, refusing anything that is not UTF-8 or holds a NUL.
fn text_of(bytes: Vec<u8>, file: &str) -> Result<String, AsfError> {
    let not_text = |bytes: &[u8], at: usize, what| AsfError::NotText {
        file: file.to_string(),
        line: 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count(),
        byte_offset: at,
        what,
    };
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        not_text(e.as_bytes(), at, "invalid UTF-8")
    })?;
    // `find` of one ASCII char is a memchr, cheap even in unoptimised builds.
    match text.find('\0') {
        Some(at) => Err(not_text(text.as_bytes(), at, "a NUL byte")),
        None => Ok(text),
    }
}

/// Reads and parses an ASF file.
pub fn load_asf(path: &Path) -> Result<AsfSkeleton, AsfError> {
    parse_asf(&read_text(path)?, &path.display().to_string())
}

/// Parses ASF bytes (for fuzzing and tests). `source_name` names it in errors.
pub fn parse_asf_bytes(bytes: &[u8], source_name: &str) -> Result<AsfSkeleton, AsfError> {
    parse_asf(&text_of(bytes.to_vec(), source_name)?, source_name)
}

/// Where an AMC's ASF is looked for, in order: `NN.asf` for `NN_MM.amc`, then the AMC's own
/// stem with `.asf`.
#[must_use]
pub fn asf_candidates(amc: &Path) -> Vec<PathBuf> {
    let stem = amc
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut out = Vec::new();
    if let Some((subject, _)) = stem.split_once('_') {
        out.push(amc.with_file_name(format!("{subject}.asf")));
    }
    out.push(amc.with_file_name(format!("{stem}.asf")));
    out
}

/// The line of `#!OML:ASF …` (the AMC's own note of its skeleton), else 1.
fn asf_note_line(amc_text: &str) -> usize {
    amc_text
        .lines()
        .position(|l| l.trim_start().starts_with("#!OML:ASF"))
        .map_or(1, |i| i + 1)
}

/// Reads a bare ASF as a skeleton without motion.
pub fn load_asf_file(path: &Path, opts: &AmcImportOptions) -> Result<AmcFile, AsfError> {
    let asf = load_asf(path)?;
    finish(asf, path.to_path_buf(), None, opts)
}

/// Reads an AMC and its ASF ([`AmcImportOptions::asf`], else [`asf_candidates`]).
pub fn load_amc(path: &Path, opts: &AmcImportOptions) -> Result<AmcFile, AsfError> {
    let file = path.display().to_string();
    let text = read_text(path)?;
    let asf_path = match &opts.asf {
        Some(p) => p.clone(),
        None => {
            let candidates = asf_candidates(path);
            let found = candidates.iter().find(|c| c.is_file()).cloned();
            match found {
                Some(p) => p,
                None => {
                    return Err(AsfError::MissingAsf {
                        file,
                        line: asf_note_line(&text),
                        looked_for: candidates.into_iter().next().unwrap_or_default(),
                    });
                }
            }
        }
    };
    if !asf_path.is_file() {
        return Err(AsfError::MissingAsf {
            file,
            line: asf_note_line(&text),
            looked_for: asf_path,
        });
    }
    let asf = load_asf(&asf_path)?;
    finish(asf, asf_path, Some((&text, &file)), opts)
}

/// Parses an AMC text against ASF text (both in memory; for fuzzing and tests).
pub fn parse_asf_amc(
    asf_text: &str,
    asf_name: &str,
    amc_text: &str,
    amc_name: &str,
    opts: &AmcImportOptions,
) -> Result<AmcFile, AsfError> {
    let asf = parse_asf(asf_text, asf_name)?;
    finish(
        asf,
        PathBuf::from(asf_name),
        Some((amc_text, amc_name)),
        opts,
    )
}

fn finish(
    asf: AsfSkeleton,
    asf_path: PathBuf,
    amc: Option<(&str, &str)>,
    opts: &AmcImportOptions,
) -> Result<AmcFile, AsfError> {
    let mut warnings = asf.warnings.clone();
    let given = opts.metres_per_unit.filter(|m| m.is_finite() && *m > 0.0);
    if let Some(m) = opts.metres_per_unit.filter(|_| given.is_none()) {
        warnings.push(format!(
            "ignored the units override {m} (metres per unit must be positive)"
        ));
    }
    let metres_per_unit = given.map_or_else(|| asf.metres_per_unit(), f64::from);
    let skeleton = asf.skeleton(metres_per_unit)?;
    let fps_given = opts.fps.filter(|f| f.is_finite() && *f > 0.0);
    let fps = fps_given.unwrap_or(DEFAULT_AMC_FPS);
    let (clip, radians) = match amc {
        None => (None, asf.radians),
        Some((text, name)) => {
            let motion = parse_amc(text, name, &asf, metres_per_unit, fps)?;
            warnings.extend(motion.warnings);
            if fps_given.is_none() && motion.clip.is_some() {
                warnings.push(format!(
                    "AMC stores no frame rate: {} fps assumed (CMU's rate); set the frame rate to change it",
                    inbetween_core::clip::fmt_fps(fps)
                ));
            }
            (motion.clip, motion.radians)
        }
    };
    let standing_height_m = standing_height(&skeleton);
    let info = AmcInfo {
        asf: asf_path,
        length_unit: asf.length_unit,
        metres_per_unit: metres_per_unit as f32,
        units_given: given.is_some(),
        standing_height_m,
        radians,
        fps,
        fps_given: fps_given.is_some(),
        frames: clip.as_ref().map_or(0, Clip::frames),
        warnings,
    };
    Ok(AmcFile {
        skeleton,
        clip,
        info,
    })
}

/// Height of the rest pose (joints and end sites) along Y.
fn standing_height(skeleton: &Skeleton) -> f32 {
    let pos = inbetween_core::kinematics::rest_positions(skeleton);
    let tips = skeleton
        .joints()
        .iter()
        .zip(&pos)
        .filter_map(|(j, &p)| j.end_site.map(|e| p + e));
    let (lo, hi) = pos
        .iter()
        .copied()
        .chain(tips)
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    if hi >= lo { hi - lo } else { 0.0 }
}
