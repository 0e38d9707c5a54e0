//! Helpers shared by the CLI test binaries: run `choreo` as a user would.
#![allow(dead_code)] // each test binary uses its own subset

use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Output};

/// The repository root (shipped assets).
pub fn repo() -> PathBuf {
    skeleton::data::workspace_root()
}

/// The shared data directory (CMU capture, the body, silhouettes).
pub fn assets() -> PathBuf {
    skeleton::data::test_assets_dir()
}

pub fn choreo(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_choreo"))
        .args(args)
        .output()
        .expect("the choreo binary runs")
}

/// Stdout of a run that must succeed.
pub fn ok(args: &[&str]) -> String {
    let out = choreo(args);
    assert!(
        out.status.success(),
        "choreo {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 on stdout")
}

/// Stderr of a run that must fail with a message containing `expect`.
pub fn fails_with(args: &[&str], expect: &str) -> String {
    let out = choreo(args);
    assert!(!out.status.success(), "choreo {args:?} succeeded");
    refused(&out, &[expect])
}

/// Checks that a run failed and that its error names every one of `expect`; the error.
pub fn refused(out: &Output, expect: &[&str]) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "succeeded: {err}");
    for e in expect {
        assert!(err.contains(e), "expected {e:?} in: {err}");
    }
    err
}

/// JSON stdout of a run that must succeed.
pub fn ok_json(args: &[&str]) -> Value {
    serde_json::from_str(&ok(args)).expect("JSON on stdout")
}
