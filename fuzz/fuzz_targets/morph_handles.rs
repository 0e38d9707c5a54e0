#![no_main]
//! ARAP handle keyframes JSON (`choreo shadow morph --handles`).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = shadow_theatre::morph::HandleKeyframes::parse(text);
    }
});
