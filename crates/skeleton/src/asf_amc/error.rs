use std::path::PathBuf;

/// Errors of the ASF/AMC reader. `file` names the source; `line`/`column` are 1-based.
#[derive(Debug, thiserror::Error)]
pub enum AsfAmcError {
    #[error("{}: cannot read: {err}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        err: std::io::Error,
    },
    #[error("{file}: empty file, expected {expected}")]
    Empty { file: String, expected: String },
    #[error("{file}:{line}:{column}: invalid UTF-8 at byte offset {offset}")]
    InvalidUtf8 {
        file: String,
        offset: usize,
        line: usize,
        column: usize,
    },
    #[error("{file}:{line}:{column}: expected {expected}, found '{found}'")]
    Syntax {
        file: String,
        line: usize,
        column: usize,
        expected: String,
        found: String,
    },
    #[error("{file}:{line}: expected {expected}, found end of file (truncated?)")]
    UnexpectedEof {
        file: String,
        line: usize,
        expected: String,
    },
    #[error("{file}:{line}:{column}: expected a dof name (rx ry rz tx ty tz l), found '{found}'")]
    UnknownDof {
        file: String,
        line: usize,
        column: usize,
        found: String,
    },
    #[error("{file}:{line}:{column}: expected a finite number, found '{found}'")]
    NonFinite {
        file: String,
        line: usize,
        column: usize,
        found: String,
    },
    #[error("{file}:{line}:{column}: expected a magnitude below {limit:e}, found '{found}'")]
    OutOfRange {
        file: String,
        line: usize,
        column: usize,
        found: String,
        limit: f64,
    },
    #[error("{file}:{line}:{column}: expected a bone defined in :bonedata, found '{name}'")]
    UnknownBone {
        file: String,
        line: usize,
        column: usize,
        name: String,
    },
    #[error("{file}:{line}: bone '{name}' is defined twice")]
    DuplicateBone {
        file: String,
        line: usize,
        name: String,
    },
    #[error("{file}:{line}: bone '{name}' {problem}")]
    Hierarchy {
        file: String,
        line: usize,
        name: String,
        problem: String,
    },
    #[error("{file}: expected a '{section}' section")]
    MissingSection { file: String, section: String },
    #[error(
        "{file}:{line}: frame {frame} has no values for bone '{bone}' (expected {expected} values)"
    )]
    MissingBone {
        file: String,
        line: usize,
        frame: u64,
        bone: String,
        expected: usize,
    },
    #[error(
        "{file}:{line}:{column}: bone '{bone}' has {found} values, expected {expected} (one per dof)"
    )]
    ValueCount {
        file: String,
        line: usize,
        column: usize,
        bone: String,
        expected: usize,
        found: usize,
    },
    #[error("{file}: invalid skeleton: {err}")]
    Skeleton {
        file: String,
        #[source]
        err: crate::SkeletonError,
    },
}
