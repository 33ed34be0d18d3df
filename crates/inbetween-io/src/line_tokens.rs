//! Tokens of a text line by line, for the motion parts of BVH and AMC files: the hot loop of an
//! import sees every byte here. Each format names the bytes it counts as space within a line, so
//! that its motion splits the way the rest of its file does.

/// Which bytes are space within a line (`\n` ends lines and is handled apart), as a table: a
/// lookup per byte stays cheap even in unoptimised test builds.
pub(crate) type SpaceTable = [bool; 256];

/// Space within a BVH line: the bytes `is_ascii_whitespace` accepts but `\n`, so that the motion
/// splits where the hierarchy's tokenizer does.
pub(crate) const ASCII_SPACE: SpaceTable = inline_space(false);

/// Space within an AMC line: [`ASCII_SPACE`] and the vertical tab, the bytes `split_whitespace`
/// splits on in the ASF skeleton it goes with (within ASCII).
pub(crate) const ASCII_SPACE_AND_VERTICAL_TAB: SpaceTable = inline_space(true);

const fn inline_space(vertical_tab: bool) -> SpaceTable {
    let mut table = [false; 256];
    table[b' ' as usize] = true;
    table[b'\t' as usize] = true;
    table[b'\r' as usize] = true;
    table[0x0c] = true;
    table[0x0b] = vertical_tab;
    table
}

/// A cursor over a text that hands out the tokens of one line at a time.
pub(crate) struct LineTokens<'a> {
    text: &'a str,
    pos: usize,
    space: &'static SpaceTable,
}

impl<'a> LineTokens<'a> {
    /// A cursor at the start of `text`, splitting on `space`.
    pub fn new(text: &'a str, space: &'static SpaceTable) -> Self {
        Self {
            text,
            pos: 0,
            space,
        }
    }

    /// The next token on the current line, or `None` at its end (the cursor stays on the `\n`).
    pub fn token(&mut self) -> Option<&'a str> {
        let bytes = self.text.as_bytes();
        let space = self.space;
        let mut pos = self.pos;
        while pos < bytes.len() && space[usize::from(bytes[pos])] {
            pos += 1;
        }
        let start = pos;
        while pos < bytes.len() && bytes[pos] != b'\n' && !space[usize::from(bytes[pos])] {
            pos += 1;
        }
        self.pos = pos;
        // Token boundaries are ASCII bytes, so they are char boundaries too.
        (pos > start).then(|| self.text.get(start..pos)).flatten()
    }

    /// Moves past the current line's `\n`; false at the end of the text.
    pub fn next_line(&mut self) -> bool {
        let bytes = self.text.as_bytes();
        while self.pos < bytes.len() && bytes[self.pos] != b'\n' {
            self.pos += 1;
        }
        if self.pos >= bytes.len() {
            return false;
        }
        self.pos += 1;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines<'a>(text: &'a str, space: &'static SpaceTable) -> Vec<Vec<&'a str>> {
        let mut cursor = LineTokens::new(text, space);
        let mut lines = Vec::new();
        loop {
            lines.push(std::iter::from_fn(|| cursor.token()).collect());
            if !cursor.next_line() {
                return lines;
            }
        }
    }

    #[test]
    fn splits_lines_and_tokens() {
        assert_eq!(
            lines("1 2\t3\r\n\n 4\x0c5", &ASCII_SPACE),
            [vec!["1", "2", "3"], vec![], vec!["4", "5"]]
        );
    }

    #[test]
    fn vertical_tab_is_space_only_where_asked() {
        assert_eq!(lines("1\x0b2", &ASCII_SPACE), [vec!["1\x0b2"]]);
        assert_eq!(
            lines("1\x0b2", &ASCII_SPACE_AND_VERTICAL_TAB),
            [vec!["1", "2"]]
        );
    }

    #[test]
    fn next_line_skips_what_was_not_read() {
        let mut cursor = LineTokens::new("a b c\nd", &ASCII_SPACE);
        assert_eq!(cursor.token(), Some("a"));
        assert!(cursor.next_line());
        assert_eq!(cursor.token(), Some("d"));
        assert!(!cursor.next_line());
    }
}
