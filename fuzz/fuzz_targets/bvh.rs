#![no_main]
//! BVH import must answer every byte string with a motion or an error, never a panic; whatever
//! it accepts must survive export and re-import.
use libfuzzer_sys::fuzz_target;
use skeleton::bvh::{BvhOptions, BvhWriteOptions, parse_bvh, parse_bvh_bytes, write_bvh_with_channels};

fuzz_target!(|data: &[u8]| {
    let opts = BvhOptions::default();
    if let Ok(imported) = parse_bvh_bytes(data, "fuzz.bvh", &opts) {
        let text = write_bvh_with_channels(&imported.motion, &imported.channels, &BvhWriteOptions::default());
        let again = parse_bvh(&text, "fuzz-roundtrip.bvh", &opts);
        assert!(again.is_ok(), "exported BVH did not re-import: {:?}", again.err());
    }
});
