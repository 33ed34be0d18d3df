//! A tokenizer over the BVH text that tracks 1-based line numbers. Tokens are slices of the
//! input (no allocation); `{` and `}` are tokens of their own even when glued to a word.

/// One token and the line it starts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Token<'a> {
    pub text: &'a str,
    pub line: usize,
}

/// A cursor over the text.
pub(crate) struct Lexer<'a> {
    text: &'a str,
    pos: usize,
    line: usize,
}

fn is_space(b: u8) -> bool {
    // The bytes `split_ascii_whitespace` splits on, so that hierarchy and motion agree.
    b.is_ascii_whitespace()
}

impl<'a> Lexer<'a> {
    pub fn new(text: &'a str) -> Self {
        // A UTF-8 byte-order mark is not part of the grammar.
        let pos = if text.starts_with('\u{feff}') {
            '\u{feff}'.len_utf8()
        } else {
            0
        };
        Self { text, pos, line: 1 }
    }

    /// The line the cursor is on.
    pub fn line(&self) -> usize {
        self.line
    }

    fn skip_space(&mut self) {
        let bytes = self.text.as_bytes();
        while let Some(&b) = bytes.get(self.pos) {
            if !is_space(b) {
                break;
            }
            if b == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
    }

    /// The next token without consuming it.
    pub fn peek(&mut self) -> Option<Token<'a>> {
        self.skip_space();
        let bytes = self.text.as_bytes();
        let start = self.pos;
        let first = *bytes.get(start)?;
        let end = if first == b'{' || first == b'}' {
            start + 1
        } else {
            let mut end = start;
            while let Some(&b) = bytes.get(end) {
                if is_space(b) || b == b'{' || b == b'}' {
                    break;
                }
                end += 1;
            }
            end
        };
        // Token boundaries are ASCII bytes, so they are char boundaries too.
        self.text.get(start..end).map(|text| Token {
            text,
            line: self.line,
        })
    }

    /// The next token.
    pub fn next_token(&mut self) -> Option<Token<'a>> {
        let token = self.peek()?;
        self.pos += token.text.len();
        Some(token)
    }

    /// The next token if it starts on `line` (used for names, which run to the end of a line).
    pub fn next_on_line(&mut self, line: usize) -> Option<Token<'a>> {
        let token = self.peek()?;
        (token.line == line).then(|| {
            self.pos += token.text.len();
            token
        })
    }

    /// Consumes the rest of the current line (up to and including its newline) and returns it
    /// without the newline, or `None` at the end of the text.
    pub fn next_line(&mut self) -> Option<(&'a str, usize)> {
        let rest = self.text.get(self.pos..)?;
        if rest.is_empty() {
            return None;
        }
        let line = self.line;
        match rest.find('\n') {
            Some(i) => {
                self.pos += i + 1;
                self.line += 1;
                Some((&rest[..i], line))
            }
            None => {
                self.pos = self.text.len();
                Some((rest, line))
            }
        }
    }

    /// The text after the cursor.
    pub fn rest(&self) -> &'a str {
        self.text.get(self.pos..).unwrap_or("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_braces_and_counts_lines() {
        let mut lx = Lexer::new("ROOT Hips{\r\n\tOFFSET 1 2\t3\n}");
        let texts: Vec<(&str, usize)> = std::iter::from_fn(|| lx.next_token())
            .map(|t| (t.text, t.line))
            .collect();
        assert_eq!(
            texts,
            [
                ("ROOT", 1),
                ("Hips", 1),
                ("{", 1),
                ("OFFSET", 2),
                ("1", 2),
                ("2", 2),
                ("3", 2),
                ("}", 3)
            ]
        );
    }

    #[test]
    fn lines_after_tokens() {
        let mut lx = Lexer::new("MOTION\nFrames: 2\r\nlast");
        assert_eq!(lx.next_token().map(|t| t.text), Some("MOTION"));
        assert_eq!(lx.next_line(), Some(("", 1)));
        assert_eq!(lx.next_line(), Some(("Frames: 2\r", 2)));
        assert_eq!(lx.next_line(), Some(("last", 3)));
        assert_eq!(lx.next_line(), None);
    }
}
