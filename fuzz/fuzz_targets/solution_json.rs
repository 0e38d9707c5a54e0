#![no_main]
//! Shadow solution JSON (`choreo shadow export --solution`).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = shadow_theatre::export::parse_solution_json(text, "fuzz");
    }
});
