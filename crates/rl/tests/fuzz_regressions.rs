//! Network files the `networks` fuzz target (`fuzz/`) once crashed on, kept under
//! `tests/malformed/fuzz/networks/`: each must now be refused with an error naming the file.

use skeleton::data::workspace_root;

#[test]
fn network_crashers_are_errors() {
    let dir = workspace_root().join("tests/malformed/fuzz/networks");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "the regression corpus is present");
    for path in files {
        let bytes = std::fs::read(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let e = rl::mlp::Mlp::from_bytes(&bytes, &name).unwrap_err();
        assert!(e.to_string().contains(&name), "{e}");
        assert!(rl::visuomotor::VisuomotorNet::from_bytes(&bytes, &name).is_err());
        assert!(rl::checkpoint::decode(&bytes, &name).is_err());
    }
}

/// A stage whose blocks leave outputs uncovered (the crasher's shape: a huge output count
/// with nothing writing it) is refused, as is a block whose weight size overflows.
#[test]
fn stages_must_be_tiled_by_their_blocks() {
    use rand::SeedableRng;
    let spec = rl::mlp::MlpSpec {
        branches: vec![(3, 4), (2, 2)],
        hidden: vec![5],
        outputs: 2,
    };
    let net = rl::mlp::Mlp::new(&spec, &mut rand_chacha::ChaCha8Rng::seed_from_u64(1)).unwrap();
    assert_eq!(net.validate(), Ok(()));
    let mut wide = net.clone();
    wide.stages[1].n_out = 1 << 50;
    assert!(wide.validate().unwrap_err().contains("cover"));
    let mut overflow = net.clone();
    overflow.stages[0].blocks[0].in_len = usize::MAX;
    assert!(overflow.validate().is_err());
    let back = rl::mlp::Mlp::from_bytes(&wide.to_bytes(), "wide.bin").unwrap_err();
    assert!(back.to_string().contains("wide.bin"), "{back}");
}
