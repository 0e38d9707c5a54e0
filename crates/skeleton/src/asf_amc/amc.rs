//! Acclaim motion capture (AMC) parser: `:FULLY-SPECIFIED`/`:DEGREES` header, then a frame
//! number line followed by one `bone v…` line per animated segment.

use super::lines::{lines, number, syntax};
use super::{Asf, AsfAmcError};
use std::collections::HashMap;

#[derive(Clone, Debug, PartialEq)]
pub struct AmcFrame {
    pub number: u64,
    pub line: usize,
    /// Values per segment: index 0 is the root, `k + 1` is `asf.bones[k]` (empty if no dofs).
    pub values: Vec<Vec<f64>>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Amc {
    /// `Some(true)` for `:DEGREES`, `Some(false)` for `:RADIANS`, else the ASF unit applies.
    pub degrees: Option<bool>,
    pub fully_specified: bool,
    pub frames: Vec<AmcFrame>,
}

/// Parses AMC text against its skeleton: every segment with dofs must appear in every frame
/// with exactly one value per dof.
pub fn parse_amc(text: &str, source: &str, asf: &Asf) -> Result<Amc, AsfAmcError> {
    let file = source;
    let mut segment: HashMap<&str, usize> = HashMap::new();
    segment.insert("root", 0);
    for (k, b) in asf.bones.iter().enumerate() {
        segment.insert(b.name.as_str(), k + 1);
    }
    let dof_counts: Vec<usize> = std::iter::once(asf.root.order.len())
        .chain(asf.bones.iter().map(|b| b.dofs.len()))
        .collect();
    let names: Vec<&str> = std::iter::once("root")
        .chain(asf.bones.iter().map(|b| b.name.as_str()))
        .collect();
    let mut amc = Amc {
        degrees: None,
        fully_specified: false,
        frames: Vec::new(),
    };
    let mut current: Option<AmcFrame> = None;
    let all = lines(text);
    let finish = |frame: AmcFrame, next_line: usize| -> Result<AmcFrame, AsfAmcError> {
        for (seg, vals) in frame.values.iter().enumerate() {
            let expected = dof_counts.get(seg).copied().unwrap_or(0);
            if expected > 0 && vals.is_empty() {
                return Err(AsfAmcError::MissingBone {
                    file: file.to_string(),
                    line: next_line,
                    frame: frame.number,
                    bone: names.get(seg).copied().unwrap_or("?").to_string(),
                    expected,
                });
            }
        }
        Ok(frame)
    };
    for line in &all {
        let Some(head) = line.toks.first() else {
            continue;
        };
        if head.text.starts_with(':') {
            match head.text.to_ascii_uppercase().as_str() {
                ":FULLY-SPECIFIED" => amc.fully_specified = true,
                ":DEGREES" => amc.degrees = Some(true),
                ":RADIANS" => amc.degrees = Some(false),
                _ => {}
            }
            continue;
        }
        if line.toks.len() == 1
            && let Ok(n) = head.text.parse::<u64>()
        {
            if let Some(frame) = current.take() {
                amc.frames.push(finish(frame, line.no)?);
            }
            current = Some(AmcFrame {
                number: n,
                line: line.no,
                values: vec![Vec::new(); names.len()],
            });
            continue;
        }
        let Some(frame) = current.as_mut() else {
            return Err(syntax(file, line.no, head, "a frame number"));
        };
        let seg = *segment
            .get(head.text)
            .ok_or_else(|| AsfAmcError::UnknownBone {
                file: file.to_string(),
                line: line.no,
                column: head.column,
                name: head.text.to_string(),
            })?;
        let expected = dof_counts.get(seg).copied().unwrap_or(0);
        let found = line.toks.len() - 1;
        if found != expected {
            let column = line.toks.get(expected + 1).map_or_else(
                || line.toks.last().map_or(1, |t| t.column + t.text.len()),
                |t| t.column,
            );
            return Err(AsfAmcError::ValueCount {
                file: file.to_string(),
                line: line.no,
                column,
                bone: head.text.to_string(),
                expected,
                found,
            });
        }
        let vals = line
            .toks
            .iter()
            .skip(1)
            .map(|t| number(file, line.no, t, "a dof value"))
            .collect::<Result<Vec<f64>, _>>()?;
        if let Some(slot) = frame.values.get_mut(seg) {
            *slot = vals;
        }
    }
    if let Some(frame) = current.take() {
        let end = all.last().map_or(1, |l| l.no + 1);
        amc.frames.push(finish(frame, end)?);
    }
    if amc.frames.is_empty() {
        return Err(AsfAmcError::Empty {
            file: file.to_string(),
            expected: "at least one AMC frame".to_string(),
        });
    }
    Ok(amc)
}
