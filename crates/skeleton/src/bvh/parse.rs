use super::text::{Cursor, Token, ValueError, parse_value, utf8_text};
use super::{BvhError, BvhImport, BvhOptions, Channel, JointChannels};
use crate::{Joint, Motion, Pose, Skeleton};
use glam::{DQuat, DVec3};
use std::collections::HashSet;
use std::path::Path;

/// Reads and parses a BVH file (bytes are checked for UTF-8 first).
pub fn read_bvh(path: &Path, opts: &BvhOptions) -> Result<BvhImport, BvhError> {
    let bytes = std::fs::read(path).map_err(|err| BvhError::Read {
        path: path.to_path_buf(),
        err,
    })?;
    parse_bvh_bytes(&bytes, &path.display().to_string(), opts)
}

/// Parses BVH from raw bytes; invalid UTF-8 is reported with its byte offset, line and column.
pub fn parse_bvh_bytes(
    bytes: &[u8],
    source: &str,
    opts: &BvhOptions,
) -> Result<BvhImport, BvhError> {
    let text = utf8_text(bytes).map_err(|e| BvhError::InvalidUtf8 {
        file: source.to_string(),
        offset: e.offset,
        line: e.line,
        column: e.column,
    })?;
    parse_bvh(text, source, opts)
}

struct RawJoint {
    name: String,
    parent: Option<usize>,
    offset: DVec3,
    end_site: Option<DVec3>,
    channels: JointChannels,
}

/// Parses BVH text; `source` names the file in messages and warnings.
pub fn parse_bvh(text: &str, source: &str, opts: &BvhOptions) -> Result<BvhImport, BvhError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        return Err(BvhError::Empty {
            file: source.to_string(),
        });
    }
    if let Some(fps) = opts.fps_override
        && !(fps.is_finite() && fps > 0.0)
    {
        return Err(BvhError::BadFpsOverride {
            file: source.to_string(),
            fps,
        });
    }
    let mut p = Parser {
        cur: Cursor::new(text),
        file: source,
    };
    let root_token = p.keyword("HIERARCHY")?;
    p.keyword("ROOT")?;
    let joints = p.hierarchy()?;
    let skeleton = Skeleton::new(
        joints
            .iter()
            .map(|j| Joint {
                name: j.name.clone(),
                parent: j.parent,
                offset: j.offset,
                end_site: j.end_site,
            })
            .collect(),
    )
    .map_err(|err| BvhError::Skeleton {
        file: source.to_string(),
        line: root_token.line,
        column: root_token.column,
        joint: joints.first().map(|j| j.name.clone()).unwrap_or_default(),
        err,
    })?;
    p.keyword("MOTION")?;
    let header_frames = p.labelled_count("Frames")?;
    let frame_time = p.frame_time(opts)?;
    let mut warnings = Vec::new();
    let poses = p.motion_rows(&joints)?;
    if poses.len() as u64 != header_frames {
        warnings.push(format!(
            "{source}: header says {header_frames} frames but {} rows follow; using {}",
            poses.len(),
            poses.len()
        ));
    }
    Ok(BvhImport {
        motion: Motion {
            skeleton,
            poses,
            frame_time,
        },
        channels: joints.into_iter().map(|j| j.channels).collect(),
        warnings,
    })
}

struct Parser<'a> {
    cur: Cursor<'a>,
    file: &'a str,
}

impl<'a> Parser<'a> {
    fn eof(&self, expected: &str) -> BvhError {
        let (line, column) = self.cur.position();
        BvhError::UnexpectedEof {
            file: self.file.to_string(),
            line,
            column,
            expected: expected.to_string(),
        }
    }

    fn syntax(&self, tok: &Token, expected: &str) -> BvhError {
        BvhError::Syntax {
            file: self.file.to_string(),
            line: tok.line,
            column: tok.column,
            expected: expected.to_string(),
            found: tok.text.to_string(),
        }
    }

    fn token(&mut self, expected: &str) -> Result<Token<'a>, BvhError> {
        self.cur.next_token().ok_or_else(|| self.eof(expected))
    }

    fn keyword(&mut self, kw: &str) -> Result<Token<'a>, BvhError> {
        let tok = self.token(&format!("'{kw}'"))?;
        if tok.text.eq_ignore_ascii_case(kw) {
            Ok(tok)
        } else {
            Err(self.syntax(&tok, &format!("'{kw}'")))
        }
    }

    fn number(&mut self, what: &str) -> Result<f64, BvhError> {
        let tok = self.token(what)?;
        self.value(&tok, what)
    }

    fn value(&self, tok: &Token, what: &str) -> Result<f64, BvhError> {
        value_at(self.file, tok.text, tok.line, tok.column, what)
    }

    fn vec3(&mut self, what: &str) -> Result<DVec3, BvhError> {
        Ok(DVec3::new(
            self.number(what)?,
            self.number(what)?,
            self.number(what)?,
        ))
    }

    /// Joint name: the rest of the line up to an opening brace.
    fn name(&mut self) -> Result<(String, Token<'a>), BvhError> {
        let first = self.token("a joint name")?;
        if first.text == "{" {
            return Err(self.syntax(&first, "a joint name"));
        }
        let mut name = first.text.to_string();
        while let Some(tok) = self.cur.peek_token() {
            if tok.line != first.line || tok.text == "{" {
                break;
            }
            self.cur.next_token();
            name.push(' ');
            name.push_str(tok.text);
        }
        Ok((name, first))
    }

    fn hierarchy(&mut self) -> Result<Vec<RawJoint>, BvhError> {
        let mut joints: Vec<RawJoint> = Vec::new();
        let mut names = HashSet::new();
        let mut stack: Vec<usize> = Vec::new();
        let (name, tok) = self.name()?;
        self.open_joint(&mut joints, &mut names, &mut stack, name, tok, None)?;
        const NEXT: &str = "'JOINT', 'End Site' or '}'";
        while let Some(&top) = stack.last() {
            let tok = self.token(NEXT)?;
            if tok.text.eq_ignore_ascii_case("JOINT") {
                let (name, tok) = self.name()?;
                self.open_joint(&mut joints, &mut names, &mut stack, name, tok, Some(top))?;
            } else if tok.text.eq_ignore_ascii_case("End") {
                self.keyword("Site")?;
                self.keyword("{")?;
                self.keyword("OFFSET")?;
                let site = self.vec3("an End Site OFFSET value")?;
                self.keyword("}")?;
                if let Some(j) = joints.get_mut(top)
                    && j.end_site.is_none()
                {
                    j.end_site = Some(site);
                }
            } else if tok.text == "}" {
                stack.pop();
            } else {
                return Err(self.syntax(&tok, NEXT));
            }
        }
        Ok(joints)
    }

    fn open_joint(
        &mut self,
        joints: &mut Vec<RawJoint>,
        names: &mut HashSet<String>,
        stack: &mut Vec<usize>,
        name: String,
        name_tok: Token<'a>,
        parent: Option<usize>,
    ) -> Result<(), BvhError> {
        if !names.insert(name.clone()) {
            return Err(BvhError::Skeleton {
                file: self.file.to_string(),
                line: name_tok.line,
                column: name_tok.column,
                joint: name.clone(),
                err: crate::SkeletonError::DuplicateName(name),
            });
        }
        self.keyword("{")?;
        self.keyword("OFFSET")?;
        let offset = self.vec3("an OFFSET value")?;
        let mut channels = JointChannels::default();
        if self
            .cur
            .peek_token()
            .is_some_and(|t| t.text.eq_ignore_ascii_case("CHANNELS"))
        {
            self.cur.next_token();
            channels = self.channels(&name)?;
        }
        stack.push(joints.len());
        joints.push(RawJoint {
            name,
            parent,
            offset,
            end_site: None,
            channels,
        });
        Ok(())
    }

    fn channels(&mut self, joint: &str) -> Result<JointChannels, BvhError> {
        let tok = self.token("a CHANNELS count")?;
        let count = match tok.text.parse::<usize>() {
            Ok(n) if n <= 6 => n,
            _ => {
                return Err(BvhError::ChannelCount {
                    file: self.file.to_string(),
                    line: tok.line,
                    column: tok.column,
                    found: tok.text.to_string(),
                });
            }
        };
        let mut channels = Vec::with_capacity(count);
        for _ in 0..count {
            let tok = self.token("a channel name")?;
            let ch = Channel::parse(tok.text).ok_or_else(|| BvhError::UnknownChannel {
                file: self.file.to_string(),
                line: tok.line,
                column: tok.column,
                found: tok.text.to_string(),
            })?;
            if channels.contains(&ch) {
                return Err(BvhError::DuplicateChannel {
                    file: self.file.to_string(),
                    line: tok.line,
                    column: tok.column,
                    channel: ch.name(),
                    joint: joint.to_string(),
                });
            }
            channels.push(ch);
        }
        Ok(JointChannels { channels })
    }

    /// `Frames: N` (also `Frames : N`).
    fn labelled_count(&mut self, label: &str) -> Result<u64, BvhError> {
        self.label(label)?;
        let tok = self.token("a frame count")?;
        tok.text
            .parse::<u64>()
            .map_err(|_| self.syntax(&tok, "a non-negative integer frame count"))
    }

    fn label(&mut self, label: &str) -> Result<(), BvhError> {
        let with_colon = format!("{label}:");
        let tok = self.token(&format!("'{with_colon}'"))?;
        if tok.text.eq_ignore_ascii_case(&with_colon) {
            return Ok(());
        }
        if tok.text.eq_ignore_ascii_case(label) {
            self.keyword(":")?;
            return Ok(());
        }
        Err(self.syntax(&tok, &format!("'{with_colon}'")))
    }

    fn frame_time(&mut self, opts: &BvhOptions) -> Result<f64, BvhError> {
        self.keyword("Frame")?;
        self.label("Time")?;
        let tok = self.token("a frame time")?;
        if let Some(fps) = opts.fps_override {
            return Ok(1.0 / fps);
        }
        match tok.text.parse::<f64>() {
            Ok(t) if t.is_finite() && t > 0.0 && t < 1e3 => Ok(snap_frame_time(tok.text, t)),
            _ => Err(BvhError::BadFrameTime {
                file: self.file.to_string(),
                line: tok.line,
                column: tok.column,
                found: tok.text.to_string(),
            }),
        }
    }

    fn motion_rows(&mut self, joints: &[RawJoint]) -> Result<Vec<Pose>, BvhError> {
        let expected: usize = joints.iter().map(|j| j.channels.len()).sum();
        let animated_offsets = joints.iter().skip(1).any(|j| j.channels.has_position());
        let offsets: Vec<DVec3> = joints.iter().map(|j| j.offset).collect();
        let mut values = Vec::with_capacity(expected);
        let mut poses = Vec::new();
        let (first_line, _) = self.cur.position();
        for (k, line) in self.cur.rest().split('\n').enumerate() {
            let line_no = first_line + k;
            values.clear();
            for tok in line.split_ascii_whitespace() {
                let column = tok.as_ptr() as usize - line.as_ptr() as usize + 1;
                if values.len() == expected {
                    return Err(BvhError::ValueCount {
                        file: self.file.to_string(),
                        line: line_no,
                        column,
                        expected,
                        found: line.split_ascii_whitespace().count(),
                    });
                }
                values.push(value_at(
                    self.file,
                    tok,
                    line_no,
                    column,
                    "a channel value",
                )?);
            }
            if values.is_empty() {
                continue;
            }
            if values.len() != expected {
                return Err(BvhError::ValueCount {
                    file: self.file.to_string(),
                    line: line_no,
                    column: line.trim_end().len() + 1,
                    expected,
                    found: values.len(),
                });
            }
            poses.push(pose_from_values(
                joints,
                &offsets,
                animated_offsets,
                &values,
            ));
        }
        Ok(poses)
    }
}

fn value_at(
    file: &str,
    text: &str,
    line: usize,
    column: usize,
    what: &str,
) -> Result<f64, BvhError> {
    parse_value(text).map_err(|e| match e {
        ValueError::NotANumber => BvhError::Syntax {
            file: file.to_string(),
            line,
            column,
            expected: what.to_string(),
            found: text.to_string(),
        },
        ValueError::NonFinite => BvhError::NonFinite {
            file: file.to_string(),
            line,
            column,
            found: text.to_string(),
        },
        ValueError::OutOfRange(limit) => BvhError::OutOfRange {
            file: file.to_string(),
            line,
            column,
            found: text.to_string(),
            limit,
        },
    })
}

fn pose_from_values(
    joints: &[RawJoint],
    offsets: &[DVec3],
    animated_offsets: bool,
    values: &[f64],
) -> Pose {
    let mut it = values.iter().copied();
    let mut rotations = Vec::with_capacity(joints.len());
    let mut root_translation = DVec3::ZERO;
    let mut locals = animated_offsets.then(|| offsets.to_vec());
    for (j, joint) in joints.iter().enumerate() {
        let mut q = DQuat::IDENTITY;
        let mut t = if j == 0 { DVec3::ZERO } else { joint.offset };
        for ch in &joint.channels.channels {
            let v = it.next().unwrap_or(0.0);
            match ch {
                Channel::Rotation(a) => q *= a.rotation(v),
                Channel::Position(a) => t[a.index()] = v,
            }
        }
        rotations.push(q.normalize());
        if j == 0 {
            root_translation = t;
        } else if let Some(slot) = locals.as_mut().and_then(|l| l.get_mut(j)) {
            *slot = t;
        }
    }
    Pose {
        root_translation,
        rotations,
        local_translations: locals,
    }
}

/// Files print the frame time rounded (`0.0083333` for 120 fps). When the printed value is
/// exactly `1/n` rounded to its printed decimals for a whole rate `n` ≤ 1000, returns `1/n`.
fn snap_frame_time(text: &str, t: f64) -> f64 {
    let decimals = text.split_once('.').map_or(0, |(_, frac)| {
        frac.bytes().take_while(u8::is_ascii_digit).count()
    });
    if decimals < 4 || text.contains(['e', 'E']) {
        return t;
    }
    let rate = (1.0 / t).round();
    let half_ulp = 0.5 * 10f64.powi(-(decimals as i32));
    if (1.0..=1000.0).contains(&rate) && (1.0 / rate - t).abs() <= half_ulp * (1.0 + 1e-9) {
        1.0 / rate
    } else {
        t
    }
}

#[cfg(test)]
mod frame_time_tests {
    use super::snap_frame_time;

    #[test]
    fn printed_frame_times_snap_to_whole_rates() {
        assert_eq!(snap_frame_time("0.0083333", 0.0083333), 1.0 / 120.0);
        assert_eq!(snap_frame_time("0.033333", 0.033333), 1.0 / 30.0);
        assert_eq!(snap_frame_time("0.01", 0.01), 0.01);
        // Not a rounding of 1/n: kept as written.
        assert_eq!(snap_frame_time("0.0083000", 0.0083), 0.0083);
    }
}
