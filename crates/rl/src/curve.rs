//! The learning curve as text: `curve.csv`, one row per evaluation ([`CurveRow`]), written with
//! every checkpoint and when a run ends, and read back by `choreo flight compare` for runs of
//! other checkpoint formats.

use crate::dql::CurveRow;

/// The first line of a `curve.csv`.
pub const HEADER: &str = "episode,steps,eval_return,success_rate";

/// A `curve.csv` line that is not a curve row.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: expected {expected}, got `{got}`")]
pub struct CurveCsvError {
    /// 1-based line number.
    pub line: usize,
    pub expected: String,
    pub got: String,
}

/// `rows` as CSV text, [`HEADER`] first.
pub fn to_csv(rows: &[CurveRow]) -> String {
    let mut csv = format!("{HEADER}\n");
    for c in rows {
        csv.push_str(&format!(
            "{},{},{},{}\n",
            c.episode, c.steps, c.eval_return, c.success_rate
        ));
    }
    csv
}

/// Parses what [`to_csv`] writes.
pub fn parse_csv(text: &str) -> Result<Vec<CurveRow>, CurveCsvError> {
    let mut lines = text.lines();
    let first = lines.next().unwrap_or_default();
    if first != HEADER {
        return Err(CurveCsvError {
            line: 1,
            expected: format!("the header `{HEADER}`"),
            got: first.to_string(),
        });
    }
    lines
        .enumerate()
        .map(|(k, line)| {
            let bad = || CurveCsvError {
                line: k + 2,
                expected: "4 fields: whole episode and step counts, a return and a rate".into(),
                got: line.to_string(),
            };
            let fields: Vec<&str> = line.split(',').collect();
            let [episode, steps, ret, rate] = fields.as_slice() else {
                return Err(bad());
            };
            match (
                episode.parse::<u64>(),
                steps.parse::<u64>(),
                ret.parse::<f64>(),
                rate.parse::<f64>(),
            ) {
                (Ok(episode), Ok(steps), Ok(eval_return), Ok(success_rate)) => Ok(CurveRow {
                    episode,
                    steps,
                    eval_return,
                    success_rate,
                }),
                _ => Err(bad()),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_survive_the_round_trip_and_bad_lines_are_named() {
        let rows = vec![
            CurveRow {
                episode: 10,
                steps: 1000,
                eval_return: -56.66518246261516,
                success_rate: 0.0,
            },
            CurveRow {
                episode: 20,
                steps: 2150,
                eval_return: 1.5e-3,
                success_rate: 0.25,
            },
        ];
        let text = to_csv(&rows);
        assert_eq!(parse_csv(&text), Ok(rows));
        assert_eq!(parse_csv(&format!("{HEADER}\n")), Ok(Vec::new()));
        for (bad, line) in [
            ("", 1),
            ("steps,eval_return\n", 1),
            ("episode,steps,eval_return,success_rate\n10,1000,1.0\n", 2),
            (
                "episode,steps,eval_return,success_rate\n10,1000,1.0,0\n20,x,1.0,0\n",
                3,
            ),
            ("episode,steps,eval_return,success_rate\n10,-5,1.0,0\n", 2),
        ] {
            let e = parse_csv(bad).unwrap_err();
            assert_eq!(e.line, line, "{bad:?}");
            assert!(e.to_string().starts_with(&format!("line {line}: expected")));
        }
    }
}
