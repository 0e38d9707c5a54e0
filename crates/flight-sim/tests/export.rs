//! Trajectory CSV and animated glTF of a dragon run (validated by the Khronos validator in
//! tools/gltf-validate when it is installed).

use flight_sim::export::{Recording, write_csv, write_glb};
use flight_sim::{Keyframes, Model, SimConfig, Simulator};
use std::path::PathBuf;

fn dragon_run(seconds: f64) -> (Simulator, Recording) {
    let dir = skeleton::data::workspace_root().join("assets/creatures");
    let model = Model::load(&dir.join("dragon.json")).unwrap();
    let kf = Keyframes::load(&dir.join("dragon.energetic.keyframes.json"), &model).unwrap();
    let mut sim = Simulator::new(model, SimConfig::default());
    let mut rec = Recording::default();
    rec.record(&mut sim);
    let steps = (seconds / sim.config.dt) as usize;
    for s in 1..=steps {
        sim.target.copy_from(kf.target_at(sim.state.time));
        sim.step().unwrap();
        if s % 33 == 0 {
            rec.record(&mut sim);
        }
    }
    (sim, rec)
}

fn validator() -> Option<PathBuf> {
    let dir = skeleton::data::workspace_root().join("tools/gltf-validate");
    let required = std::env::var("CHOREO_REQUIRE_VALIDATOR").is_ok_and(|v| v == "1");
    if dir.join("node_modules/gltf-validator").is_dir() {
        return Some(dir.join("validate.js"));
    }
    assert!(
        !required,
        "CHOREO_REQUIRE_VALIDATOR=1 but the validator is not installed"
    );
    eprintln!("skipping glTF-Validator: run `cd tools/gltf-validate && npm install` to enable");
    None
}

#[test]
fn dragon_run_exports_a_csv_and_a_valid_animated_gltf() {
    let (sim, rec) = dragon_run(1.0);
    let tmp = tempfile::tempdir().unwrap();
    let csv = tmp.path().join("dragon.csv");
    write_csv(&csv, &sim.model, &rec).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), rec.frames.len() + 1);
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header.len(), 1 + sim.model.nq + sim.model.nv + 2);
    assert_eq!(header[2], "q.trunk2.y");
    let last: Vec<f64> = lines
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!((last[2] - rec.frames.last().unwrap().q[1]).abs() < 1e-12);
    assert!(last[2] < 20.0, "the dragon sinks under gravity");

    let glb = tmp.path().join("dragon.glb");
    write_glb(&glb, &sim.model, &rec).unwrap();
    let (doc, _buffers, _images) = gltf_import(&glb);
    assert_eq!(doc.nodes().count(), sim.model.bodies.len());
    assert_eq!(doc.animations().count(), 1);
    if let Some(script) = validator() {
        let out = std::process::Command::new("node")
            .arg(script)
            .arg(&glb)
            .output()
            .unwrap();
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let errors = report["issues"]["numErrors"].as_u64().unwrap();
        assert_eq!(
            errors,
            0,
            "{}",
            serde_json::to_string_pretty(&report["issues"]).unwrap()
        );
    }
}

fn gltf_import(
    path: &std::path::Path,
) -> (
    gltf::Document,
    Vec<gltf::buffer::Data>,
    Vec<gltf::image::Data>,
) {
    gltf::import(path).unwrap()
}
