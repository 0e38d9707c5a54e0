#![no_main]
//! Pose JSON parsing against the canonical body skeleton.
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

static BODY: OnceLock<Option<skeleton::mesh::SkinnedMesh>> = OnceLock::new();

fuzz_target!(|data: &[u8]| {
    let body = BODY.get_or_init(|| {
        let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/body/makehuman_cmu_mb.glb")).ok()?;
        skeleton::mesh::load_gltf_slice(&bytes, "body").ok()
    });
    if let (Some(body), Ok(text)) = (body, std::str::from_utf8(data)) {
        let _ = skeleton::pose_json::parse_pose_json(text, "fuzz", &body.skeleton, &body.rest_pose);
    }
});
