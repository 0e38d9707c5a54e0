//! Dynamic time warping: the minimum summed local cost over monotone alignments of two
//! sequences (steps (1,0), (0,1), (1,1)). Event clips are compared by DTW over their per-frame
//! relational feature bits with the Hamming distance as local cost (thesis §4.4.2).

/// DTW with any local cost; `f64::INFINITY` when exactly one sequence is empty, 0 for two
/// empty ones. O(|a|·|b|) time, O(|b|) memory.
pub fn dtw<T>(a: &[T], b: &[T], cost: impl Fn(&T, &T) -> f64) -> f64 {
    dtw_with_length(a, b, cost).0
}

/// DTW cost and the number of steps of an optimal alignment path.
pub fn dtw_with_length<T>(a: &[T], b: &[T], cost: impl Fn(&T, &T) -> f64) -> (f64, usize) {
    if a.is_empty() || b.is_empty() {
        let c = if a.is_empty() && b.is_empty() {
            0.0
        } else {
            f64::INFINITY
        };
        return (c, 0);
    }
    let m = b.len();
    let mut prev: Vec<(f64, usize)> = vec![(f64::INFINITY, 0); m];
    let mut cur: Vec<(f64, usize)> = vec![(f64::INFINITY, 0); m];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            let c = cost(x, y);
            let best = if i == 0 && j == 0 {
                (0.0, 0)
            } else {
                let mut best = (f64::INFINITY, 0);
                let mut take = |v: (f64, usize)| {
                    if v.0 < best.0 || (v.0 == best.0 && v.1 < best.1) {
                        best = v;
                    }
                };
                if i > 0 {
                    take(prev[j]);
                }
                if j > 0 {
                    take(cur[j - 1]);
                }
                if i > 0 && j > 0 {
                    take(prev[j - 1]);
                }
                best
            };
            cur[j] = (best.0 + c, best.1 + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[m - 1]
}

/// Hamming distance of two feature bit vectors.
pub fn hamming(a: &u64, b: &u64) -> f64 {
    (a ^ b).count_ones() as f64
}

/// DTW with Hamming local cost over per-frame bit vectors, divided by the alignment length so
/// that clips of different durations compare on the same scale: the mean number of differing
/// features per aligned frame pair (a spec decision; the thesis does not say how it
/// normalises).
pub fn feature_dtw(a: &[u64], b: &[u64]) -> f64 {
    let (c, len) = dtw_with_length(a, b, hamming);
    if len == 0 { c } else { c / len as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_cases() {
        let a = [0.0, 2.0, 1.0, 3.0, 0.0, 1.0];
        let b = [0.0, 1.0, 2.0, 3.0, 1.0];
        assert!((dtw(&a, &b, |x: &f64, y: &f64| (x - y).abs()) - 3.0).abs() < 1e-12);
        let sq = dtw(&a, &b, |x: &f64, y: &f64| (x - y).powi(2)).sqrt();
        assert!((sq - 3f64.sqrt()).abs() < 1e-12);
        let bits = |r: [u8; 3]| r.iter().fold(0u64, |acc, &x| (acc << 1) | x as u64);
        let fa: Vec<u64> = [[0, 1, 1], [0, 1, 0], [1, 1, 0], [1, 0, 0]]
            .into_iter()
            .map(bits)
            .collect();
        let fb: Vec<u64> = [[0, 1, 1], [1, 1, 0], [1, 0, 0]]
            .into_iter()
            .map(bits)
            .collect();
        assert_eq!(dtw(&fa, &fb, hamming), 1.0);
        // Path length 4 (every frame of the longer clip once): mean 1/4.
        assert!((feature_dtw(&fa, &fb) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn identity_symmetry_and_empty() {
        let a = [1u64, 5, 7, 7, 2];
        assert_eq!(dtw(&a, &a, hamming), 0.0);
        let b = [1u64, 4, 7, 2];
        assert_eq!(dtw(&a, &b, hamming), dtw(&b, &a, hamming));
        assert_eq!(dtw(&a, &[], hamming), f64::INFINITY);
        assert_eq!(dtw::<u64>(&[], &[], hamming), 0.0);
    }
}
