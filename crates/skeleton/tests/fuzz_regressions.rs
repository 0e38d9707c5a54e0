//! Inputs the fuzz targets (`fuzz/`) once crashed on, kept under `tests/malformed/fuzz/<target>/`:
//! each must now give an error naming the file, never a panic.

use skeleton::data::workspace_root;
use std::path::PathBuf;

fn crashers(target: &str) -> Vec<PathBuf> {
    let dir = workspace_root().join("tests/malformed/fuzz").join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map(|entries| entries.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.sort();
    files
}

#[test]
fn gltf_crashers_are_errors() {
    let files = crashers("gltf");
    assert!(
        !files.is_empty(),
        "the glTF fuzz regression corpus is present"
    );
    for path in files {
        let bytes = std::fs::read(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let error = skeleton::mesh::load_gltf_slice(&bytes, &name).unwrap_err();
        assert!(error.to_string().starts_with(&name), "{error}");
    }
}

#[test]
fn the_non_utf8_buffer_uri_is_reported_as_such() {
    let path = workspace_root().join("tests/malformed/fuzz/gltf/fuzz_crash_uri_not_utf8.gltf");
    let bytes = std::fs::read(&path).unwrap();
    let error = skeleton::mesh::load_gltf_slice(&bytes, "crash.gltf").unwrap_err();
    assert!(
        error
            .to_string()
            .contains("does not percent-decode to UTF-8"),
        "{error}"
    );
}
