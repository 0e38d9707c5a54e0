//! Every WGSL kernel parses and validates with naga (no GPU needed), and declares the entry
//! points the host code dispatches.

fn validate(name: &str, source: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}: {e:?}"));
    module
}

#[test]
fn shadow_and_coverage_kernels_validate() {
    let shadow = validate("shadow.wgsl", include_str!("../src/shaders/shadow.wgsl"));
    let names: Vec<&str> = shadow
        .entry_points
        .iter()
        .map(|e| e.name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "skin_project",
            "raster",
            "reduce",
            "find_cracks",
            "match_samples",
            "mismatch"
        ]
    );
    let coverage = validate(
        "coverage.wgsl",
        include_str!("../src/shaders/coverage.wgsl"),
    );
    assert_eq!(coverage.entry_points.len(), 1);
}
