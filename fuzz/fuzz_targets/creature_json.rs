#![no_main]
//! Creature JSON (`choreo flight simulate --creature`).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = flight_sim::model::Model::from_json(text, "fuzz");
    }
});
