#![no_main]
//! Motion label file JSON (`choreo motion build --labels`).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = motion_graph::labels::parse_labels(text, std::path::Path::new("fuzz"));
    }
});
