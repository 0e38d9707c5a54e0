#![no_main]
//! `curve.csv` learning curves (`choreo flight compare` on runs of other checkpoint formats).
//! Whatever parses must write back to text that parses to the same rows.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(rows) = rl::curve::parse_csv(text) {
        let again = rl::curve::parse_csv(&rl::curve::to_csv(&rows));
        let same = again.as_ref().is_ok_and(|a| {
            a.len() == rows.len()
                && a.iter().zip(&rows).all(|(x, y)| {
                    let same =
                        |p: f64, q: f64| p.to_bits() == q.to_bits() || p.is_nan() && q.is_nan();
                    x.episode == y.episode
                        && x.steps == y.steps
                        && same(x.eval_return, y.eval_return)
                        && same(x.success_rate, y.success_rate)
                })
        });
        assert!(same, "round trip changed {rows:?}");
    }
});
