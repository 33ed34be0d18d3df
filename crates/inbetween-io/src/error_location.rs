//! Where a text format's error points: the `file()` and `line()` accessors that the BVH and the
//! ASF/AMC errors share, written once. Each error lists its variants in two groups, those with a
//! `line` and those without; the match stays exhaustive, so a new variant must be placed.

/// Writes `file()` and `line()` for an error enum whose variants all have a `file: String`
/// field, and whose variants in `with_line` also have a 1-based `line: usize`.
macro_rules! error_location {
    ($error:ident {
        with_line: [$($lined:ident),+ $(,)?],
        without_line: [$($unlined:ident),+ $(,)?] $(,)?
    }) => {
        impl $error {
            /// The file (or source name) the error is about.
            #[must_use]
            pub fn file(&self) -> &str {
                match self {
                    $(Self::$lined { file, .. })|+ | $(Self::$unlined { file, .. })|+ => file,
                }
            }

            /// The 1-based line the error points at, where there is one.
            #[must_use]
            pub fn line(&self) -> Option<usize> {
                match self {
                    $(Self::$lined { line, .. })|+ => Some(*line),
                    $(Self::$unlined { .. })|+ => None,
                }
            }
        }
    };
}

pub(crate) use error_location;
