//! Line/token view of ASF and AMC text with positions, and number parsing with errors.

use super::AsfAmcError;
use crate::bvh::text::{ValueError, parse_value};

#[derive(Clone, Copy, Debug)]
pub struct Tok<'a> {
    pub text: &'a str,
    pub column: usize,
}

#[derive(Clone, Debug)]
pub struct Line<'a> {
    pub no: usize,
    pub toks: Vec<Tok<'a>>,
}

/// Non-empty, non-comment (`#`) lines, split on whitespace.
pub fn lines(text: &str) -> Vec<Line<'_>> {
    text.split('\n')
        .enumerate()
        .filter_map(|(k, line)| {
            let toks: Vec<Tok> = line
                .split_ascii_whitespace()
                .map(|t| Tok {
                    text: t,
                    column: t.as_ptr() as usize - line.as_ptr() as usize + 1,
                })
                .collect();
            let comment = toks.first().is_some_and(|t| t.text.starts_with('#'));
            (!toks.is_empty() && !comment).then_some(Line { no: k + 1, toks })
        })
        .collect()
}

pub fn syntax(file: &str, line: usize, tok: &Tok, expected: &str) -> AsfAmcError {
    AsfAmcError::Syntax {
        file: file.to_string(),
        line,
        column: tok.column,
        expected: expected.to_string(),
        found: tok.text.to_string(),
    }
}

/// A bounded finite number.
pub fn number(file: &str, line: usize, tok: &Tok, what: &str) -> Result<f64, AsfAmcError> {
    parse_value(tok.text).map_err(|e| match e {
        ValueError::NotANumber => syntax(file, line, tok, what),
        ValueError::NonFinite => AsfAmcError::NonFinite {
            file: file.to_string(),
            line,
            column: tok.column,
            found: tok.text.to_string(),
        },
        ValueError::OutOfRange(limit) => AsfAmcError::OutOfRange {
            file: file.to_string(),
            line,
            column: tok.column,
            found: tok.text.to_string(),
            limit,
        },
    })
}

/// `n` numbers following the keyword at token 0 of `line`.
pub fn numbers<const N: usize>(
    file: &str,
    line: &Line,
    what: &str,
) -> Result<[f64; N], AsfAmcError> {
    let mut out = [0.0; N];
    for (k, slot) in out.iter_mut().enumerate() {
        let tok = line.toks.get(k + 1).ok_or_else(|| AsfAmcError::Syntax {
            file: file.to_string(),
            line: line.no,
            column: line.toks.last().map_or(1, |t| t.column + t.text.len()),
            expected: format!("{N} numbers for {what}"),
            found: "end of line".to_string(),
        })?;
        *slot = number(file, line.no, tok, what)?;
    }
    Ok(out)
}
