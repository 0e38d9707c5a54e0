use std::path::PathBuf;

/// Everything that can go wrong reading or writing BVH. `file` is the source name given to the
/// parser; `line`/`column` are 1-based.
#[derive(Debug, thiserror::Error)]
pub enum BvhError {
    #[error("{}: cannot read: {err}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        err: std::io::Error,
    },
    #[error("{}: cannot write: {err}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        err: std::io::Error,
    },
    #[error("{file}: empty file, expected 'HIERARCHY'")]
    Empty { file: String },
    #[error("{file}:{line}:{column}: invalid UTF-8 at byte offset {offset}")]
    InvalidUtf8 {
        file: String,
        offset: usize,
        line: usize,
        column: usize,
    },
    #[error("{file}:{line}:{column}: expected {expected}, found end of file (truncated?)")]
    UnexpectedEof {
        file: String,
        line: usize,
        column: usize,
        expected: String,
    },
    #[error("{file}:{line}:{column}: expected {expected}, found '{found}'")]
    Syntax {
        file: String,
        line: usize,
        column: usize,
        expected: String,
        found: String,
    },
    #[error("{file}:{line}:{column}: expected CHANNELS count 0 to 6, found {found}")]
    ChannelCount {
        file: String,
        line: usize,
        column: usize,
        found: String,
    },
    #[error(
        "{file}:{line}:{column}: expected a channel name (Xposition … Zrotation), found '{found}'"
    )]
    UnknownChannel {
        file: String,
        line: usize,
        column: usize,
        found: String,
    },
    #[error("{file}:{line}:{column}: channel {channel} listed twice for joint '{joint}'")]
    DuplicateChannel {
        file: String,
        line: usize,
        column: usize,
        channel: String,
        joint: String,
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
    #[error(
        "{file}:{line}:{column}: expected a positive frame time in seconds, found '{found}' (use an fps override)"
    )]
    BadFrameTime {
        file: String,
        line: usize,
        column: usize,
        found: String,
    },
    #[error("{file}: fps override must be positive and finite, found {fps}")]
    BadFpsOverride { file: String, fps: f64 },
    #[error(
        "{file}:{line}:{column}: motion line has {found} values, expected {expected} (one per channel)"
    )]
    ValueCount {
        file: String,
        line: usize,
        column: usize,
        expected: usize,
        found: usize,
    },
    #[error("{file}:{line}:{column}: joint '{joint}': {err}")]
    Skeleton {
        file: String,
        line: usize,
        column: usize,
        joint: String,
        #[source]
        err: crate::SkeletonError,
    },
}
