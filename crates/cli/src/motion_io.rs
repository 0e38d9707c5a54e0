//! Loading motions and meshes by file extension.

use anyhow::{Context, Result, bail};
use skeleton::Motion;
use skeleton::bvh::{BvhOptions, read_bvh};
use skeleton::mesh::SkinnedMesh;
use std::path::{Path, PathBuf};

/// The body shipped with choreo (MakeHuman / MPFB2, CC0), embedded in the binary.
pub const EMBEDDED_BODY: &[u8] = include_bytes!("../../../assets/body/makehuman_cmu_mb.glb");

/// A motion read from disk plus what the reader noticed.
pub struct LoadedMotion {
    pub motion: Motion,
    pub warnings: Vec<String>,
    /// Metres per file length unit, when the format states it (ASF `:units`).
    pub metres_per_unit: Option<f64>,
}

pub fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Reads a `.bvh`, or an `.amc` with its `.asf` (given, or `<subject>.asf` beside it).
pub fn load_motion(path: &Path, asf: Option<&Path>, fps: Option<f64>) -> Result<LoadedMotion> {
    match extension(path).as_str() {
        "bvh" => {
            let opts = BvhOptions { fps_override: fps };
            let imported = read_bvh(path, &opts)?;
            Ok(LoadedMotion {
                motion: imported.motion,
                warnings: imported.warnings,
                metres_per_unit: None,
            })
        }
        "amc" => {
            let asf = match asf {
                Some(a) => a.to_path_buf(),
                None => find_asf(path)?,
            };
            let mut imported = skeleton::asf_amc::read_asf_amc(&asf, path)?;
            if let Some(fps) = fps {
                if !(fps.is_finite() && fps > 0.0) {
                    bail!("--fps must be a positive number, got {fps}");
                }
                imported.motion.frame_time = 1.0 / fps;
            }
            Ok(LoadedMotion {
                motion: imported.motion,
                warnings: imported.warnings,
                metres_per_unit: Some(imported.length_unit_metres),
            })
        }
        other => bail!(
            "{}: unsupported motion extension '.{other}' (expected .bvh or .amc)",
            path.display()
        ),
    }
}

/// CMU names trials `<subject>_<trial>.amc` beside `<subject>.asf`.
fn find_asf(amc: &Path) -> Result<PathBuf> {
    let stem = amc.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let subject = stem.split('_').next().unwrap_or(stem);
    let candidate = amc.with_file_name(format!("{subject}.asf"));
    if candidate.is_file() {
        Ok(candidate)
    } else {
        bail!(
            "{}: no skeleton file given and {} does not exist; pass --asf FILE",
            amc.display(),
            candidate.display()
        )
    }
}

/// Loads a skinned body from a path, or the embedded one.
pub fn load_body(path: Option<&Path>) -> Result<SkinnedMesh> {
    match path {
        Some(p) => {
            skeleton::mesh::load_gltf(p).with_context(|| format!("loading body {}", p.display()))
        }
        None => skeleton::mesh::load_gltf_slice(EMBEDDED_BODY, "embedded body")
            .context("loading the embedded body"),
    }
}

/// Creates `path`'s folder if needed, then writes `bytes` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    skeleton::atomic::write_atomic(path, bytes)
        .with_context(|| format!("writing {}", path.display()))
}
