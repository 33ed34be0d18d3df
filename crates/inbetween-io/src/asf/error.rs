//! Why an ASF skeleton or an AMC motion could not be read: one variant per kind of mistake, each
//! naming the file and (where there is one) the 1-based line.

use std::path::PathBuf;

use thiserror::Error;

use crate::error_location::error_location;

use inbetween_core::clip::ClipError;
use inbetween_core::skeleton::SkeletonError;

/// An error from importing ASF/AMC.
#[derive(Debug, Error)]
pub enum AsfError {
    /// The text does not follow the ASF or AMC grammar.
    #[error("{file}:{line}: expected {expected}, found {found}")]
    Syntax {
        file: String,
        line: usize,
        expected: String,
        found: String,
    },

    /// The ASF has no `:units` section, or it gives no `length`.
    #[error(
        "{file}:{line}: no `length` in `:units` before this line (ASF lengths need it: \
         CMU's files have `:units` with `length 0.45`, one unit = 1/0.45 inch)"
    )]
    MissingUnits { file: String, line: usize },

    /// A `:units` value is not usable (a length ≤ 0, an angle other than deg or rad).
    #[error("{file}:{line}: {what}, found {found}")]
    BadUnits {
        file: String,
        line: usize,
        what: &'static str,
        found: String,
    },

    /// Two bones share a name.
    #[error("{file}:{line}: bone `{name}` is defined twice (first on line {first_line})")]
    DuplicateBone {
        file: String,
        line: usize,
        name: String,
        first_line: usize,
    },

    /// The `:hierarchy` or an AMC line names a bone that the ASF does not define.
    #[error("{file}:{line}: bone `{bone}` is not in the skeleton {asf}")]
    UnknownBone {
        file: String,
        line: usize,
        bone: String,
        /// The ASF that lacks it.
        asf: String,
    },

    /// A bone of `:bonedata` is not attached by `:hierarchy` (or is attached twice, or in a loop).
    #[error("{file}:{line}: bone `{bone}` {problem}")]
    Hierarchy {
        file: String,
        line: usize,
        bone: String,
        problem: &'static str,
    },

    /// A `dof` or `order` token is not one this importer reads.
    #[error("{file}:{line}: bone `{bone}` has the degree of freedom {dof}; {why}")]
    BadDof {
        file: String,
        line: usize,
        bone: String,
        dof: String,
        why: &'static str,
    },

    /// An AMC line holds a different number of values than the bone has degrees of freedom.
    #[error("{file}:{line}: bone `{bone}` needs {expected} value(s) ({dofs}), found {found}")]
    WrongValueCount {
        file: String,
        line: usize,
        bone: String,
        expected: usize,
        found: usize,
        dofs: String,
    },

    /// A frame lacks lines for bones that have degrees of freedom (a cut file, a lost line).
    #[error("{file}:{line}: frame {frame} is truncated: no values for {}", missing.join(", "))]
    TruncatedFrame {
        file: String,
        /// The line of the frame's number.
        line: usize,
        frame: String,
        missing: Vec<String>,
    },

    /// A bone appears twice in one frame.
    #[error(
        "{file}:{line}: bone `{bone}` appears twice in frame {frame} (first on line {first_line})"
    )]
    RepeatedBone {
        file: String,
        line: usize,
        bone: String,
        frame: String,
        first_line: usize,
    },

    /// A number is NaN or infinite, or too large once converted.
    #[error("{file}:{line}: {what} is not a finite number")]
    NonFinite {
        file: String,
        line: usize,
        what: String,
    },

    /// An AMC whose ASF skeleton could not be found.
    #[error(
        "{file}:{line}: no skeleton for this motion: {} does not exist (an AMC needs its ASF: \
         put NN.asf beside NN_MM.amc, or pass --asf FILE)",
        looked_for.display()
    )]
    MissingAsf {
        file: String,
        /// The `#!OML:ASF` line naming the skeleton, else 1.
        line: usize,
        looked_for: PathBuf,
    },

    /// Nothing but whitespace and comments.
    #[error("{file}: the file is empty (expected {expected})")]
    Empty {
        file: String,
        expected: &'static str,
    },

    /// The bytes are not UTF-8 text.
    #[error("{file}:{line}: not a text file ({what} at byte {byte_offset})")]
    NotText {
        file: String,
        line: usize,
        byte_offset: usize,
        what: &'static str,
    },

    /// The bones parsed but are not a valid skeleton.
    #[error("{file}: {source}")]
    Skeleton { file: String, source: SkeletonError },

    /// The frames parsed but are not a valid clip.
    #[error("{file}: {source}")]
    Clip { file: String, source: ClipError },

    /// Reading the file failed.
    #[error("{file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
}

error_location!(AsfError {
    with_line: [
        Syntax,
        MissingUnits,
        BadUnits,
        DuplicateBone,
        UnknownBone,
        Hierarchy,
        BadDof,
        WrongValueCount,
        TruncatedFrame,
        RepeatedBone,
        NonFinite,
        MissingAsf,
        NotText,
    ],
    without_line: [Empty, Skeleton, Clip, Io],
});
