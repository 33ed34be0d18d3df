//! Why a BVH file could not be read or written: one variant per kind of mistake, each naming the
//! file and (where there is one) the 1-based line, so that a user can open the file and fix it.

use thiserror::Error;

use crate::error_location::error_location;

use inbetween_core::clip::ClipError;
use inbetween_core::skeleton::SkeletonError;

/// An error from importing or exporting BVH.
#[derive(Debug, Error)]
pub enum BvhError {
    /// The file asks for more than a limit allows ([`inbetween_core::limits`]).
    #[error("{file}:{line}: {source}")]
    Limit {
        file: String,
        line: usize,
        source: inbetween_core::limits::LimitError,
    },

    /// The text does not follow the BVH grammar.
    #[error("{file}:{line}: expected {expected}, found {found}")]
    Syntax {
        file: String,
        line: usize,
        expected: String,
        found: String,
    },

    /// A `CHANNELS` list names something other than `[XYZ]position` / `[XYZ]rotation`.
    #[error(
        "{file}:{line}: joint `{joint}` has an unknown channel {channel} \
         (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)"
    )]
    BadChannel {
        file: String,
        line: usize,
        joint: String,
        channel: String,
    },

    /// A motion line holds a different number of values than the hierarchy has channels.
    #[error(
        "{file}:{line}: expected {expected} values on this motion line (one per channel), found {found}"
    )]
    WrongValueCount {
        file: String,
        line: usize,
        expected: usize,
        found: usize,
    },

    /// A number is NaN or infinite, or too large once converted to metres.
    #[error("{file}:{line}: {what} is not a finite number")]
    NonFinite {
        file: String,
        line: usize,
        what: String,
    },

    /// `Frame Time:` is zero, negative, NaN or not a number.
    #[error("{file}:{line}: expected a finite, positive `Frame Time:` in seconds, found {found}")]
    BadFrameTime {
        file: String,
        line: usize,
        found: String,
    },

    /// Two joints share a name.
    #[error("{file}:{line}: joint name `{name}` is used twice (first on line {first_line})")]
    DuplicateJoint {
        file: String,
        line: usize,
        name: String,
        first_line: usize,
    },

    /// Nothing but whitespace.
    #[error("{file}: the file is empty (expected `HIERARCHY`)")]
    Empty { file: String },

    /// The bytes are not UTF-8 text (a binary file, or a text file in another encoding).
    #[error("{file}:{line}: not a text file ({what} at byte {byte_offset})")]
    NotText {
        file: String,
        line: usize,
        byte_offset: usize,
        /// `invalid UTF-8` or `a NUL byte`.
        what: &'static str,
    },

    /// The file ends (or `MOTION` starts) while a joint block is still open.
    #[error("{file}:{line}: missing `}}` closing joint `{joint}` opened on line {open_line}")]
    MissingBrace {
        file: String,
        line: usize,
        joint: String,
        open_line: usize,
    },

    /// The file ends before all the frames that `Frames:` announced.
    #[error(
        "{file}:{line}: the file ends after {found} of the {expected} frames announced by `Frames:`"
    )]
    MissingFrames {
        file: String,
        line: usize,
        expected: usize,
        found: usize,
    },

    /// The hierarchy parsed but is not a valid skeleton.
    #[error("{file}: {source}")]
    Skeleton { file: String, source: SkeletonError },

    /// The motion parsed but is not a valid clip.
    #[error("{file}: {source}")]
    Clip { file: String, source: ClipError },

    /// Reading or writing the file failed.
    #[error("{file}: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
}

error_location!(BvhError {
    with_line: [
        Syntax,
        Limit,
        BadChannel,
        WrongValueCount,
        NonFinite,
        BadFrameTime,
        DuplicateJoint,
        NotText,
        MissingBrace,
        MissingFrames,
    ],
    without_line: [Empty, Skeleton, Clip, Io],
});

/// A piece of the input quoted in an error message: short, and with control characters escaped
/// so that binary garbage cannot mangle a terminal.
pub(crate) fn quote(text: &str) -> String {
    const MAX_CHARS: usize = 40;
    let mut out = String::from("`");
    for (i, c) in text.chars().enumerate() {
        if i == MAX_CHARS {
            out.push('…');
            break;
        }
        out.extend(c.escape_debug());
    }
    out.push('`');
    out
}
