#![no_main]
//! Binary network files: `policy.bin` (MLP), `visuomotor.bin` and `checkpoint.bin`
//! (`choreo flight eval | visuomotor | train --resume`). A file that decodes must also run a
//! forward pass without panicking.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = rl::mlp::Mlp::from_bytes(data, "fuzz") {
        let n = m.n_inputs();
        if n <= 4096 {
            let mut ws = rl::mlp::Workspace::default();
            let _ = m.forward(&vec![0.0; n], 1, &mut ws);
        }
    }
    if let Ok(v) = rl::visuomotor::VisuomotorNet::from_bytes(data, "fuzz") {
        let (no, ni, _) = v.data_dims();
        if no + ni <= 1 << 16 {
            let mut ws = rl::visuomotor::VisuomotorWorkspace::default();
            let _ = v.forward(&vec![0.0; no], &vec![0.0; ni], 1, &mut ws);
        }
    }
    let _ = rl::checkpoint::decode(data, "fuzz");
});
