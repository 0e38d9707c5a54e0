#![no_main]
//! Stage JSON (light, screen, props).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = shadow_raster::stage::Stage::parse_json(text, "fuzz");
    }
});
