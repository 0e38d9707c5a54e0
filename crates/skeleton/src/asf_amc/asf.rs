//! Acclaim skeleton file (ASF) parser.

use super::lines::{Line, lines, number, numbers, syntax};
use super::{AsfAmcError, Dof};
use crate::euler::RotationOrder;
use glam::DVec3;

/// `:units`. Lengths in the file are in units of `1/length` inches (CMU: length 0.45).
#[derive(Clone, Debug, PartialEq)]
pub struct AsfUnits {
    pub mass: f64,
    pub length: f64,
    pub angle_degrees: bool,
}

/// `:root`: dof order of the AMC root line, axis order and rest placement.
#[derive(Clone, Debug, PartialEq)]
pub struct AsfRoot {
    pub order: Vec<Dof>,
    /// Order letters as written after `axis` (e.g. "XYZ": X applied first).
    pub axis: RotationOrder,
    pub position: DVec3,
    pub orientation: DVec3,
}

/// One `begin … end` block of `:bonedata`.
#[derive(Clone, Debug, PartialEq)]
pub struct AsfBone {
    pub id: Option<i64>,
    pub name: String,
    pub direction: DVec3,
    pub length: f64,
    /// Angles of the bone's local axes, one per letter of `axis_order`, in the ASF angle unit.
    pub axis: [f64; 3],
    pub axis_order: RotationOrder,
    pub dofs: Vec<Dof>,
    /// One `(min, max)` per dof (may be ±inf).
    pub limits: Vec<(f64, f64)>,
    /// Line of the `name` entry.
    pub line: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Asf {
    pub name: Option<String>,
    pub units: AsfUnits,
    pub root: AsfRoot,
    pub bones: Vec<AsfBone>,
    /// `(line, parent, children)` per `:hierarchy` line.
    pub hierarchy: Vec<(usize, String, Vec<String>)>,
}

fn dof_list(file: &str, line: &Line, from: usize) -> Result<Vec<Dof>, AsfAmcError> {
    line.toks
        .iter()
        .skip(from)
        .map(|t| {
            Dof::parse(t.text).ok_or_else(|| AsfAmcError::UnknownDof {
                file: file.to_string(),
                line: line.no,
                column: t.column,
                found: t.text.to_string(),
            })
        })
        .collect()
}

fn order_token(file: &str, line: &Line, index: usize) -> Result<RotationOrder, AsfAmcError> {
    let tok = line.toks.get(index).ok_or_else(|| AsfAmcError::Syntax {
        file: file.to_string(),
        line: line.no,
        column: line.toks.last().map_or(1, |t| t.column + t.text.len()),
        expected: "an axis order such as XYZ".to_string(),
        found: "end of line".to_string(),
    })?;
    RotationOrder::parse(tok.text)
        .ok_or_else(|| syntax(file, line.no, tok, "an axis order such as XYZ"))
}

/// Parses ASF text; `source` names the file in errors.
pub fn parse_asf(text: &str, source: &str) -> Result<Asf, AsfAmcError> {
    let file = source;
    let all = lines(text);
    if all.is_empty() {
        return Err(AsfAmcError::Empty {
            file: file.to_string(),
            expected: "ASF sections (:units, :root, :bonedata, :hierarchy)".to_string(),
        });
    }
    let mut asf = Asf {
        name: None,
        units: AsfUnits {
            mass: 1.0,
            length: 1.0,
            angle_degrees: true,
        },
        root: AsfRoot {
            order: vec![Dof::Tx, Dof::Ty, Dof::Tz, Dof::Rx, Dof::Ry, Dof::Rz],
            axis: RotationOrder::XYZ,
            position: DVec3::ZERO,
            orientation: DVec3::ZERO,
        },
        bones: Vec::new(),
        hierarchy: Vec::new(),
    };
    let (mut saw_bonedata, mut saw_hierarchy) = (false, false);
    let mut section = String::new();
    let mut bone: Option<AsfBone> = None;
    let mut pending_limits = 0usize;
    for line in &all {
        let Some(head) = line.toks.first() else {
            continue;
        };
        let key = head.text;
        if key.starts_with(':') {
            if let Some(b) = &bone {
                return Err(AsfAmcError::UnexpectedEof {
                    file: file.to_string(),
                    line: line.no,
                    expected: format!("'end' of bone '{}'", b.name),
                });
            }
            section = key.to_ascii_lowercase();
            match section.as_str() {
                ":name" => asf.name = line.toks.get(1).map(|t| t.text.to_string()),
                ":bonedata" => saw_bonedata = true,
                ":hierarchy" => saw_hierarchy = true,
                _ => {}
            }
            continue;
        }
        match section.as_str() {
            ":units" => match key.to_ascii_lowercase().as_str() {
                "mass" => asf.units.mass = numbers::<1>(file, line, "mass")?[0],
                "length" => {
                    let v = numbers::<1>(file, line, "length")?[0];
                    if v <= 0.0 {
                        return Err(syntax(
                            file,
                            line.no,
                            line.toks.get(1).unwrap_or(head),
                            "a positive length unit",
                        ));
                    }
                    asf.units.length = v;
                }
                "angle" => {
                    let tok = line.toks.get(1).unwrap_or(head);
                    asf.units.angle_degrees = match tok.text.to_ascii_lowercase().as_str() {
                        "deg" | "degree" | "degrees" => true,
                        "rad" | "radian" | "radians" => false,
                        _ => return Err(syntax(file, line.no, tok, "'deg' or 'rad'")),
                    };
                }
                _ => return Err(syntax(file, line.no, head, "'mass', 'length' or 'angle'")),
            },
            ":root" => match key.to_ascii_lowercase().as_str() {
                "order" => asf.root.order = dof_list(file, line, 1)?,
                "axis" => asf.root.axis = order_token(file, line, 1)?,
                "position" => {
                    asf.root.position = DVec3::from_array(numbers::<3>(file, line, "position")?)
                }
                "orientation" => {
                    asf.root.orientation =
                        DVec3::from_array(numbers::<3>(file, line, "orientation")?)
                }
                _ => {
                    return Err(syntax(
                        file,
                        line.no,
                        head,
                        "'order', 'axis', 'position' or 'orientation'",
                    ));
                }
            },
            ":bonedata" => {
                if pending_limits > 0
                    && let Some(b) = bone.as_mut()
                    && (key.starts_with('(') || key.parse::<f64>().is_ok())
                {
                    read_limits(file, line, 0, b, &mut pending_limits)?;
                    continue;
                }
                match key.to_ascii_lowercase().as_str() {
                    "begin" => {
                        bone = Some(AsfBone {
                            id: None,
                            name: String::new(),
                            direction: DVec3::ZERO,
                            length: 0.0,
                            axis: [0.0; 3],
                            axis_order: RotationOrder::XYZ,
                            dofs: Vec::new(),
                            limits: Vec::new(),
                            line: line.no,
                        })
                    }
                    "end" => {
                        let Some(b) = bone.take() else {
                            return Err(syntax(file, line.no, head, "'begin'"));
                        };
                        if b.name.is_empty() {
                            return Err(AsfAmcError::Hierarchy {
                                file: file.to_string(),
                                line: b.line,
                                name: String::new(),
                                problem: "has no 'name'".to_string(),
                            });
                        }
                        if asf.bones.iter().any(|o| o.name == b.name) || b.name == "root" {
                            return Err(AsfAmcError::DuplicateBone {
                                file: file.to_string(),
                                line: b.line,
                                name: b.name,
                            });
                        }
                        asf.bones.push(b);
                    }
                    other => {
                        let Some(b) = bone.as_mut() else {
                            return Err(syntax(file, line.no, head, "'begin'"));
                        };
                        match other {
                            "id" => b.id = line.toks.get(1).and_then(|t| t.text.parse().ok()),
                            "name" => {
                                b.name = line
                                    .toks
                                    .get(1)
                                    .map(|t| t.text.to_string())
                                    .unwrap_or_default();
                                b.line = line.no;
                            }
                            "direction" => {
                                b.direction =
                                    DVec3::from_array(numbers::<3>(file, line, "direction")?)
                            }
                            "length" => b.length = numbers::<1>(file, line, "length")?[0],
                            "axis" => {
                                b.axis = numbers::<3>(file, line, "axis")?;
                                b.axis_order = order_token(file, line, 4)?;
                            }
                            "dof" => b.dofs = dof_list(file, line, 1)?,
                            "limits" => {
                                pending_limits = b.dofs.len();
                                read_limits(file, line, 1, b, &mut pending_limits)?;
                            }
                            "bodymass" | "cofmass" => {}
                            _ => {
                                return Err(syntax(
                                    file,
                                    line.no,
                                    head,
                                    "a bone entry (id, name, direction, length, axis, dof, limits)",
                                ));
                            }
                        }
                    }
                }
            }
            ":hierarchy" => match key.to_ascii_lowercase().as_str() {
                "begin" | "end" => {}
                _ => asf.hierarchy.push((
                    line.no,
                    key.to_string(),
                    line.toks
                        .iter()
                        .skip(1)
                        .map(|t| t.text.to_string())
                        .collect(),
                )),
            },
            _ => {}
        }
    }
    if let Some(b) = bone {
        return Err(AsfAmcError::UnexpectedEof {
            file: file.to_string(),
            line: all.last().map_or(1, |l| l.no),
            expected: format!("'end' of bone '{}'", b.name),
        });
    }
    for (present, name) in [(saw_bonedata, ":bonedata"), (saw_hierarchy, ":hierarchy")] {
        if !present {
            return Err(AsfAmcError::MissingSection {
                file: file.to_string(),
                section: name.to_string(),
            });
        }
    }
    Ok(asf)
}

/// Reads `(min max)` pairs from `line` starting at token `from`.
fn read_limits(
    file: &str,
    line: &Line,
    from: usize,
    bone: &mut AsfBone,
    pending: &mut usize,
) -> Result<(), AsfAmcError> {
    let mut values = Vec::new();
    for tok in line.toks.iter().skip(from) {
        let trimmed = tok.text.trim_matches(|c| c == '(' || c == ')');
        if trimmed.is_empty() {
            continue;
        }
        let v = match trimmed.to_ascii_lowercase().as_str() {
            "inf" | "+inf" => f64::INFINITY,
            "-inf" => f64::NEG_INFINITY,
            _ => {
                let inner = super::lines::Tok {
                    text: trimmed,
                    column: tok.column,
                };
                number(file, line.no, &inner, "a limit value")?
            }
        };
        values.push(v);
    }
    if values.len() % 2 != 0 {
        return Err(AsfAmcError::Syntax {
            file: file.to_string(),
            line: line.no,
            column: line.toks.get(from).map_or(1, |t| t.column),
            expected: "limits as (min max) pairs".to_string(),
            found: format!("{} values", values.len()),
        });
    }
    for pair in values.chunks_exact(2) {
        let &[lo, hi] = pair else { continue };
        if *pending == 0 {
            return Err(AsfAmcError::Syntax {
                file: file.to_string(),
                line: line.no,
                column: line.toks.first().map_or(1, |t| t.column),
                expected: format!("{} limit pairs (one per dof)", bone.dofs.len()),
                found: "more".to_string(),
            });
        }
        bone.limits.push((lo, hi));
        *pending -= 1;
    }
    Ok(())
}
