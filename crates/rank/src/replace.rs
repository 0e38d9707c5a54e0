//! Action replacement (thesis §4.5, Eqs. 4.11–4.13): a new event clip (or active/responsive
//! pair) at one event node is connected to the rest of the scene by choosing one connecting
//! path per incident event edge. The p edges form a cycle around the node; choosing candidate
//! k on edge i and j on edge i+1 (mod p) costs `cost(i, k, j)`, and the total misalignment
//! E_connect is the sum around the cycle. A dynamic program over the cycle finds the optimum in
//! O(p·N³); [`brute_force`] enumerates all N^p choices as the reference.

use crate::similarity::{Placement, Xi, spatiotemporal_error};
use crate::{RankError, Result};
use motion_graph::Ground2;

/// Pairwise costs around the cycle: `tables[i]` is `counts[i] × counts[(i+1) % p]`,
/// row-major, the misalignment of candidate k on edge i next to candidate j on edge i+1.
#[derive(Clone, Debug)]
pub struct CycleCosts {
    counts: Vec<usize>,
    tables: Vec<Vec<f64>>,
}

impl CycleCosts {
    pub fn new(counts: Vec<usize>, tables: Vec<Vec<f64>>) -> Result<Self> {
        let p = counts.len();
        if p == 0 || tables.len() != p {
            return Err(RankError::Length {
                what: "action replacement cost tables".into(),
                expected: p.max(1),
                got: tables.len(),
            });
        }
        for (i, t) in tables.iter().enumerate() {
            let want = counts[i] * counts[(i + 1) % p];
            if t.len() != want {
                return Err(RankError::Length {
                    what: format!("cost table of event edge {i}"),
                    expected: want,
                    got: t.len(),
                });
            }
            if let Some(e) = t.iter().position(|x| x.is_nan()) {
                return Err(RankError::BadEntry {
                    what: format!("cost table of event edge {i}"),
                    row: e / counts[(i + 1) % p].max(1),
                    col: e % counts[(i + 1) % p].max(1),
                    value: f64::NAN,
                });
            }
        }
        if let Some(i) = counts.iter().position(|&c| c == 0) {
            return Err(RankError::Invalid {
                what: format!("event edge {i}"),
                why: "has no candidate connecting paths".into(),
            });
        }
        Ok(Self { counts, tables })
    }

    pub fn edges(&self) -> usize {
        self.counts.len()
    }

    /// Candidates on edge `i` (0 outside).
    pub fn count(&self, i: usize) -> usize {
        self.counts.get(i).copied().unwrap_or(0)
    }

    pub fn cost(&self, i: usize, k: usize, j: usize) -> f64 {
        let p = self.counts.len();
        let m = self.counts[(i + 1) % p];
        self.tables[i][k * m + j]
    }

    /// E_connect of one choice (one candidate index per edge).
    pub fn total(&self, choice: &[usize]) -> f64 {
        let p = self.counts.len();
        (0..p)
            .map(|i| self.cost(i, choice[i], choice[(i + 1) % p]))
            .sum()
    }
}

/// The best choice and its E_connect.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    pub paths: Vec<usize>,
    pub error: f64,
}

/// Eqs. 4.12–4.13: for each candidate n on edge 0, V(1, j) = cost(0, n, j) and
/// V(i, j) = min_k V(i−1, k) + cost(i−1, k, j); the cycle closes with cost(p−1, k, n).
/// Backtracking from the best closing entry gives the choice. O(p·N³) for N candidates per edge.
pub fn dynamic_program(c: &CycleCosts) -> Choice {
    let p = c.edges();
    if p == 1 {
        let (k, e) = (0..c.counts[0])
            .map(|k| (k, c.cost(0, k, k)))
            .fold((0, f64::INFINITY), |a, x| if x.1 < a.1 { x } else { a });
        return Choice {
            paths: vec![k],
            error: e,
        };
    }
    let mut best = Choice {
        paths: vec![0; p],
        error: f64::INFINITY,
    };
    // back[i][j]: the best k on edge i−1 given j on edge i (i ≥ 2).
    let mut back: Vec<Vec<usize>> = (0..p).map(|i| vec![0; c.counts[i]]).collect();
    let mut v: Vec<f64> = Vec::new();
    let mut next: Vec<f64> = Vec::new();
    for n0 in 0..c.counts[0] {
        v.clear();
        v.extend((0..c.counts[1]).map(|j| c.cost(0, n0, j)));
        for (i, back_i) in back.iter_mut().enumerate().skip(2) {
            next.clear();
            let m_prev = c.counts[i - 1];
            let m = c.counts[i];
            let t = &c.tables[i - 1];
            next.resize(m, f64::INFINITY);
            for (k, vk) in v.iter().enumerate().take(m_prev) {
                let row = &t[k * m..(k + 1) * m];
                for (j, (nj, cost)) in next.iter_mut().zip(row).enumerate() {
                    let x = vk + cost;
                    if x < *nj {
                        *nj = x;
                        back_i[j] = k;
                    }
                }
            }
            std::mem::swap(&mut v, &mut next);
        }
        let (k_last, e) = v
            .iter()
            .enumerate()
            .map(|(k, vk)| (k, vk + c.cost(p - 1, k, n0)))
            .fold((0, f64::INFINITY), |a, x| if x.1 < a.1 { x } else { a });
        if e < best.error {
            let mut paths = vec![0; p];
            paths[0] = n0;
            paths[p - 1] = k_last;
            for i in (2..p).rev() {
                paths[i - 1] = back[i][paths[i]];
            }
            best = Choice { paths, error: e };
        }
    }
    best
}

/// Exhaustive O(N^p) reference.
pub fn brute_force(c: &CycleCosts) -> Choice {
    fn rec(c: &CycleCosts, i: usize, acc: f64, cur: &mut Vec<usize>, best: &mut Choice) {
        let p = c.edges();
        if i == p {
            let e = acc + c.cost(p - 1, cur[p - 1], cur[0]);
            if e < best.error {
                best.error = e;
                best.paths.clone_from(cur);
            }
            return;
        }
        for j in 0..c.counts[i] {
            let a = if i == 0 {
                0.0
            } else {
                acc + c.cost(i - 1, cur[i - 1], j)
            };
            cur.push(j);
            rec(c, i + 1, a, cur, best);
            cur.pop();
        }
    }
    let mut best = Choice {
        paths: vec![0; c.edges()],
        error: f64::INFINITY,
    };
    rec(c, 0, 0.0, &mut Vec::with_capacity(c.edges()), &mut best);
    best
}

/// Eq. 4.11's tables: `ends[i]` are the candidate placements C_i (ground transform and time at
/// the end of each connecting path on edge i, in the scene's frame) and `targets[i]` the
/// transform and duration the new clips require between C_i and C_{i+1} (T^ar, T^r, T^ra,
/// (T^a)⁻¹ for a two-character node). cost(i, k, j) = ξ(C_i(k)⁻¹·C_{i+1}(j), targets[i]) by
/// Eq. 4.3, the time part comparing t_{i+1}(j) − t_i(k) with the target duration.
pub fn econnect_costs(
    ends: &[Vec<Placement>],
    targets: &[Placement],
    xi: &Xi,
) -> Result<CycleCosts> {
    let p = ends.len();
    if targets.len() != p {
        return Err(RankError::Length {
            what: "action replacement targets".into(),
            expected: p,
            got: targets.len(),
        });
    }
    let counts: Vec<usize> = ends.iter().map(Vec::len).collect();
    let tables = (0..p)
        .map(|i| {
            let a = &ends[i];
            let b = &ends[(i + 1) % p];
            let mut t = Vec::with_capacity(a.len() * b.len());
            for ck in a {
                let inv = ck.transform.inverse();
                for cj in b {
                    let rel = Placement {
                        transform: inv.compose(&cj.transform),
                        time: cj.time - ck.time,
                    };
                    t.push(spatiotemporal_error(&rel, &targets[i], xi));
                }
            }
            t
        })
        .collect();
    CycleCosts::new(counts, tables)
}

/// Convenience: a placement from (x, z, yaw, time).
pub fn placement(x: f64, z: f64, yaw: f64, time: f64) -> Placement {
    Placement {
        transform: Ground2::new(x, z, yaw),
        time,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn tables(p: usize, n: usize, vals: &[f64]) -> CycleCosts {
        let t = (0..p)
            .map(|i| {
                (0..n * n)
                    .map(|k| vals[(i * n * n + k) % vals.len()])
                    .collect()
            })
            .collect();
        CycleCosts::new(vec![n; p], t).unwrap()
    }

    proptest! {
        #[test]
        fn dp_equals_brute_force(p in 1usize..5, n in 1usize..6,
                                 vals in proptest::collection::vec(0.0f64..10.0, 1..200)) {
            let c = tables(p, n, &vals);
            let a = dynamic_program(&c);
            let b = brute_force(&c);
            prop_assert!((a.error - b.error).abs() < 1e-9);
            prop_assert!((c.total(&a.paths) - a.error).abs() < 1e-9);
        }
    }

    #[test]
    fn uneven_counts_and_errors() {
        // Edge 0 has 2 candidates, edge 1 has 3, edge 2 has 1.
        let t0 = vec![5.0, 1.0, 4.0, 2.0, 3.0, 0.5];
        let t1 = vec![1.0, 2.0, 0.0];
        let t2 = vec![0.0, 3.0];
        let c = CycleCosts::new(vec![2, 3, 1], vec![t0, t1, t2]).unwrap();
        let a = dynamic_program(&c);
        assert_eq!(a, brute_force(&c));
        // Options: (0,j,0): t0[j] + t1[j] + 0 = 6,3,4 ; (1,j,0): t0[3+j] + t1[j] + 3 = 6,8,3.5.
        assert_eq!(a.paths, vec![0, 1, 0]);
        assert!((a.error - 3.0).abs() < 1e-12);
        assert!(CycleCosts::new(vec![2, 2], vec![vec![0.0; 4]]).is_err());
        assert!(CycleCosts::new(vec![2, 0], vec![vec![], vec![]]).is_err());
    }

    #[test]
    fn econnect_finds_exact_cycle() {
        // Four edges; the exact placements close the cycle T_ar·T_r·T_ra·(T_a)⁻¹ with zero error.
        let xi = Xi::default();
        let c1 = placement(0.0, 0.0, 0.0, 0.0);
        let c2 = placement(1.0, 0.0, 0.5, 1.0);
        let c3 = placement(1.0, 2.0, 1.0, 3.0);
        let c4 = placement(0.0, 1.0, -0.3, 4.0);
        let cs = [c1, c2, c3, c4];
        let targets: Vec<Placement> = (0..4)
            .map(|i| {
                let (a, b) = (&cs[i], &cs[(i + 1) % 4]);
                Placement {
                    transform: a.transform.inverse().compose(&b.transform),
                    time: b.time - a.time,
                }
            })
            .collect();
        let decoy = |c: &Placement, s: f64| {
            placement(
                c.transform.x + s,
                c.transform.z,
                c.transform.yaw,
                c.time + s,
            )
        };
        let ends: Vec<Vec<Placement>> = cs
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let mut v = vec![decoy(c, 0.3), decoy(c, -0.2)];
                v.insert(i % 3, *c);
                v
            })
            .collect();
        let costs = econnect_costs(&ends, &targets, &xi).unwrap();
        let best = dynamic_program(&costs);
        assert!(best.error < 1e-9, "{best:?}");
        let want: Vec<usize> = (0..4).map(|i| i % 3).collect();
        assert_eq!(best.paths, want);
    }
}
