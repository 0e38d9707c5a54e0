//! Where external motion data lives.
//!
//! CMU capture may not be redistributed, so choreo reads it from a data directory chosen by, in
//! order: an explicit path (`--data`), the `CHOREO_DATA` variable, `./data`, then
//! `../shared/assets`.

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum DataDirError {
    #[error("data directory '{0}' (from {1}) does not exist")]
    Missing(PathBuf, &'static str),
    #[error(
        "no data directory found: pass --data DIR, set CHOREO_DATA, or create ./data or ../shared/assets"
    )]
    NotFound,
}

/// Resolves the data directory by the rule above.
pub fn resolve_data_dir(explicit: Option<&Path>) -> Result<PathBuf, DataDirError> {
    if let Some(path) = explicit {
        return existing(path.to_path_buf(), "--data");
    }
    if let Some(env) = std::env::var_os("CHOREO_DATA") {
        return existing(PathBuf::from(env), "CHOREO_DATA");
    }
    ["data", "../shared/assets"]
        .into_iter()
        .map(PathBuf::from)
        .find(|p| p.is_dir())
        .ok_or(DataDirError::NotFound)
}

fn existing(path: PathBuf, source: &'static str) -> Result<PathBuf, DataDirError> {
    if path.is_dir() {
        Ok(path)
    } else {
        Err(DataDirError::Missing(path, source))
    }
}

/// The workspace root (for tests and benches run by cargo).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `../shared/assets` beside the workspace, or `CHOREO_DATA` if set (for tests and benches).
pub fn test_assets_dir() -> PathBuf {
    std::env::var_os("CHOREO_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("../shared/assets"))
}
