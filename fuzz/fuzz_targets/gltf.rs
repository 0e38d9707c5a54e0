#![no_main]
//! glTF/GLB loading must answer every byte string with a mesh or an error, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = skeleton::mesh::load_gltf_slice(data, "fuzz");
});
