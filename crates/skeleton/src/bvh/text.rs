//! Small text helpers shared by the BVH and ASF/AMC parsers: a whitespace tokenizer that tracks
//! line and column, UTF-8 checking with a byte position, and bounded number parsing.

/// Values whose magnitude exceeds this are rejected as corrupt (angles, offsets, positions).
pub const VALUE_LIMIT: f64 = 1e9;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Token<'a> {
    pub text: &'a str,
    /// 1-based.
    pub line: usize,
    /// 1-based byte column.
    pub column: usize,
}

/// Whitespace tokenizer; `{` and `}` are tokens of their own.
#[derive(Clone, Debug)]
pub struct Cursor<'a> {
    text: &'a str,
    pos: usize,
    line: usize,
    line_start: usize,
}

impl<'a> Cursor<'a> {
    pub fn new(text: &'a str) -> Self {
        Self {
            text,
            pos: 0,
            line: 1,
            line_start: 0,
        }
    }

    fn skip_ws(&mut self) {
        let bytes = self.text.as_bytes();
        while let Some(&b) = bytes.get(self.pos) {
            if !b.is_ascii_whitespace() {
                break;
            }
            self.pos += 1;
            if b == b'\n' {
                self.line += 1;
                self.line_start = self.pos;
            }
        }
    }

    /// Line and column of the next unread byte.
    pub fn position(&self) -> (usize, usize) {
        (self.line, self.pos - self.line_start + 1)
    }

    pub fn next_token(&mut self) -> Option<Token<'a>> {
        self.skip_ws();
        let bytes = self.text.as_bytes();
        let start = self.pos;
        let first = *bytes.get(start)?;
        let column = start - self.line_start + 1;
        if first == b'{' || first == b'}' {
            self.pos += 1;
        } else {
            while let Some(&b) = bytes.get(self.pos) {
                if b.is_ascii_whitespace() || b == b'{' || b == b'}' {
                    break;
                }
                self.pos += 1;
            }
        }
        let text = self.text.get(start..self.pos)?;
        Some(Token {
            text,
            line: self.line,
            column,
        })
    }

    pub fn peek_token(&self) -> Option<Token<'a>> {
        self.clone().next_token()
    }

    /// The unread text.
    pub fn rest(&self) -> &'a str {
        self.text.get(self.pos..).unwrap_or("")
    }
}

/// Position of the first invalid UTF-8 byte.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Utf8Position {
    pub offset: usize,
    pub line: usize,
    pub column: usize,
}

/// Checks UTF-8 and strips a byte-order mark.
pub fn utf8_text(bytes: &[u8]) -> Result<&str, Utf8Position> {
    match std::str::from_utf8(bytes) {
        Ok(text) => Ok(text.strip_prefix('\u{feff}').unwrap_or(text)),
        Err(e) => {
            let offset = e.valid_up_to();
            let before = bytes.get(..offset).unwrap_or(bytes);
            let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
            let line_start = before
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |p| p + 1);
            Err(Utf8Position {
                offset,
                line,
                column: offset - line_start + 1,
            })
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ValueError {
    NotANumber,
    /// `nan`, `inf` written as such.
    NonFinite,
    /// A numeral too large in magnitude (includes overflow to infinity).
    OutOfRange(f64),
}

/// Parses a decimal number, rejecting NaN/infinity and magnitudes above [`VALUE_LIMIT`].
pub fn parse_value(text: &str) -> Result<f64, ValueError> {
    let v: f64 = text.parse().map_err(|_| ValueError::NotANumber)?;
    if v.is_nan() {
        return Err(ValueError::NonFinite);
    }
    if v.is_infinite() {
        let spelled = text
            .trim_start_matches(['+', '-'])
            .starts_with(|c: char| c.is_ascii_alphabetic());
        return Err(if spelled {
            ValueError::NonFinite
        } else {
            ValueError::OutOfRange(VALUE_LIMIT)
        });
    }
    if v.abs() > VALUE_LIMIT {
        return Err(ValueError::OutOfRange(VALUE_LIMIT));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_carry_line_and_column() {
        let mut c = Cursor::new("A\r\n\tbb{ c}");
        let t: Vec<_> = std::iter::from_fn(|| c.next_token()).collect();
        let got: Vec<_> = t.iter().map(|t| (t.text, t.line, t.column)).collect();
        assert_eq!(
            got,
            vec![
                ("A", 1, 1),
                ("bb", 2, 2),
                ("{", 2, 4),
                ("c", 2, 6),
                ("}", 2, 7)
            ]
        );
    }

    #[test]
    fn values_are_bounded() {
        assert_eq!(parse_value(".5"), Ok(0.5));
        assert_eq!(parse_value("nan"), Err(ValueError::NonFinite));
        assert_eq!(parse_value("-inf"), Err(ValueError::NonFinite));
        assert_eq!(
            parse_value("1e400"),
            Err(ValueError::OutOfRange(VALUE_LIMIT))
        );
        assert_eq!(parse_value("2e9"), Err(ValueError::OutOfRange(VALUE_LIMIT)));
        assert_eq!(parse_value("x"), Err(ValueError::NotANumber));
    }

    #[test]
    fn utf8_error_position() {
        let e = utf8_text(b"ab\ncd\xffe").unwrap_err();
        assert_eq!(
            e,
            Utf8Position {
                offset: 5,
                line: 2,
                column: 3
            }
        );
    }
}
