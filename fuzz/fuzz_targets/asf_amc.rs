#![no_main]
//! ASF/AMC import. The input holds an ASF, a 0xFF byte, then an AMC; without the separator
//! the whole input is tried as an ASF alone.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    match data.iter().position(|&b| b == 0xFF) {
        Some(split) => {
            let (asf, amc) = (&data[..split], &data[split + 1..]);
            if let (Ok(asf), Ok(amc)) = (std::str::from_utf8(asf), std::str::from_utf8(amc)) {
                let _ = skeleton::asf_amc::parse_asf_amc(asf, amc, "fuzz.asf", "fuzz.amc");
            }
        }
        None => {
            if let Ok(text) = std::str::from_utf8(data) {
                let _ = skeleton::asf_amc::parse_asf(text, "fuzz.asf");
            }
        }
    }
});
