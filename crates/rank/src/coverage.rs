//! Diversity and coverage of a top-k selection over the candidate set: mean pairwise distance
//! of the selected scenes, how many k-medoids clusters of the whole set they hit, and the mean
//! distance of the other scenes to their nearest selected one.

use crate::{RankError, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Figures for one selection.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Coverage {
    pub selected: usize,
    pub mean_pairwise_distance: f64,
    pub clusters: usize,
    pub clusters_hit: usize,
    pub mean_distance_to_nearest_selected: f64,
}

/// k-medoids of a distance matrix: medoid indices and each item's cluster.
#[derive(Clone, Debug)]
pub struct Medoids {
    pub medoids: Vec<usize>,
    pub assignment: Vec<usize>,
    pub cost: f64,
}

fn check(d: &[f64], n: usize) -> Result<()> {
    if d.len() != n * n {
        return Err(RankError::NotSquare {
            what: "distance matrix".into(),
            n,
            len: d.len(),
        });
    }
    Ok(())
}

fn assign(d: &[f64], n: usize, medoids: &[usize]) -> (Vec<usize>, f64) {
    let mut cost = 0.0;
    let a = (0..n)
        .map(|i| {
            let (c, best) = medoids
                .iter()
                .enumerate()
                .map(|(c, &m)| (c, d[i * n + m]))
                .fold(
                    (0, f64::INFINITY),
                    |acc, x| if x.1 < acc.1 { x } else { acc },
                );
            cost += best;
            c
        })
        .collect();
    (a, cost)
}

/// k-medoids by k-medoids++ seeding and alternating assignment / medoid update, best of
/// `restarts` seeded runs.
pub fn k_medoids(d: &[f64], n: usize, k: usize, restarts: usize, seed: u64) -> Result<Medoids> {
    check(d, n)?;
    let k = k.min(n);
    if k == 0 {
        return Ok(Medoids {
            medoids: Vec::new(),
            assignment: vec![0; n],
            cost: 0.0,
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<Medoids> = None;
    for _ in 0..restarts.max(1) {
        let mut medoids = vec![rng.random_range(0..n)];
        while medoids.len() < k {
            let w: Vec<f64> = (0..n)
                .map(|i| {
                    medoids
                        .iter()
                        .map(|&m| d[i * n + m])
                        .fold(f64::INFINITY, f64::min)
                        .powi(2)
                })
                .collect();
            let total: f64 = w.iter().sum();
            let next = if total > 0.0 {
                let mut r = rng.random::<f64>() * total;
                let mut pick = n - 1;
                for (i, wi) in w.iter().enumerate() {
                    if r < *wi {
                        pick = i;
                        break;
                    }
                    r -= wi;
                }
                pick
            } else {
                match (0..n).find(|i| !medoids.contains(i)) {
                    Some(i) => i,
                    None => break,
                }
            };
            if medoids.contains(&next) {
                match (0..n).find(|i| !medoids.contains(i)) {
                    Some(i) => medoids.push(i),
                    None => break,
                }
            } else {
                medoids.push(next);
            }
        }
        let (mut assignment, mut cost) = assign(d, n, &medoids);
        for _ in 0..100 {
            let mut changed = false;
            for (c, m) in medoids.iter_mut().enumerate() {
                let members: Vec<usize> = (0..n).filter(|&i| assignment[i] == c).collect();
                let cand = members.iter().copied().min_by(|&a, &b| {
                    let sa: f64 = members.iter().map(|&j| d[a * n + j]).sum();
                    let sb: f64 = members.iter().map(|&j| d[b * n + j]).sum();
                    sa.total_cmp(&sb).then(a.cmp(&b))
                });
                if let Some(cand) = cand
                    && cand != *m
                {
                    let old: f64 = members.iter().map(|&j| d[*m * n + j]).sum();
                    let new: f64 = members.iter().map(|&j| d[cand * n + j]).sum();
                    if new < old {
                        *m = cand;
                        changed = true;
                    }
                }
            }
            let (a, c) = assign(d, n, &medoids);
            assignment = a;
            cost = c;
            if !changed {
                break;
            }
        }
        if best.as_ref().is_none_or(|b| cost < b.cost) {
            best = Some(Medoids {
                medoids,
                assignment,
                cost,
            });
        }
    }
    best.ok_or_else(|| RankError::Invalid {
        what: "k-medoids".into(),
        why: "no run".into(),
    })
}

/// Coverage figures of `selected` (indices into the n items) against `clusters`.
pub fn coverage(d: &[f64], n: usize, selected: &[usize], clusters: &Medoids) -> Result<Coverage> {
    check(d, n)?;
    if let Some(&bad) = selected.iter().find(|&&s| s >= n) {
        return Err(RankError::Invalid {
            what: "selection".into(),
            why: format!("index {bad} is outside the {n} items"),
        });
    }
    let mut pair_sum = 0.0;
    let mut pairs = 0usize;
    for (a, &i) in selected.iter().enumerate() {
        for &j in &selected[a + 1..] {
            pair_sum += d[i * n + j];
            pairs += 1;
        }
    }
    let mut hit: Vec<usize> = selected
        .iter()
        .filter_map(|&s| clusters.assignment.get(s).copied())
        .collect();
    hit.sort_unstable();
    hit.dedup();
    let others: Vec<usize> = (0..n).filter(|i| !selected.contains(i)).collect();
    let near: f64 = others
        .iter()
        .map(|&i| {
            selected
                .iter()
                .map(|&s| d[i * n + s])
                .fold(f64::INFINITY, f64::min)
        })
        .sum();
    Ok(Coverage {
        selected: selected.len(),
        mean_pairwise_distance: if pairs > 0 {
            pair_sum / pairs as f64
        } else {
            0.0
        },
        clusters: clusters.medoids.len(),
        clusters_hit: hit.len(),
        mean_distance_to_nearest_selected: if others.is_empty() || selected.is_empty() {
            0.0
        } else {
            near / others.len() as f64
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three tight groups on a line at 0, 10 and 20.
    fn groups() -> (Vec<f64>, usize) {
        let x: [f64; 9] = [0.0, 0.1, 0.2, 10.0, 10.1, 10.2, 20.0, 20.1, 20.2];
        let n = x.len();
        let d = (0..n * n).map(|k| (x[k / n] - x[k % n]).abs()).collect();
        (d, n)
    }

    #[test]
    fn medoids_find_groups_and_coverage_counts() {
        let (d, n) = groups();
        let m = k_medoids(&d, n, 3, 5, 7).unwrap();
        let mut med = m.medoids.clone();
        med.sort();
        assert_eq!(med, vec![1, 4, 7]);
        assert!((m.cost - 0.6).abs() < 1e-9);
        let one = coverage(&d, n, &[0, 1, 2], &m).unwrap();
        assert_eq!(one.clusters_hit, 1);
        assert!((one.mean_pairwise_distance - (0.1 + 0.2 + 0.1) / 3.0).abs() < 1e-12);
        let all = coverage(&d, n, &[0, 3, 6], &m).unwrap();
        assert_eq!(all.clusters_hit, 3);
        // Others are 0.1 or 0.2 from their group's first item.
        assert!((all.mean_distance_to_nearest_selected - 0.15).abs() < 1e-12);
        assert!(coverage(&d, n, &[9], &m).is_err());
    }
}
