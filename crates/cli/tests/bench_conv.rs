//! `choreo bench conv`: the visuomotor convolution stack's training step.

mod common;
use common::{choreo, ok_json};

#[test]
fn reports_the_thesis_sized_stack_and_rejects_unknown_isas() {
    let r = ok_json(&[
        "bench",
        "conv",
        "--batch",
        "2",
        "--iters",
        "1",
        "--repeats",
        "1",
        "--isa",
        "scalar",
        "--json",
    ]);
    assert_eq!(r["params"], 1040 + 8224 + 9248);
    assert_eq!(r["isa"], "scalar");
    assert!(r["us_per_step"].as_f64().unwrap() > 0.0);
    let out = choreo(&["bench", "conv", "--isa", "sse9"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--isa sse9") && err.contains("scalar"),
        "{err}"
    );
}
