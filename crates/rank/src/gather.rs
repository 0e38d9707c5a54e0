//! The sparse gather Σ_k vals[k]·x[idx[k]] that DivRank's walk spends its time in, written once
//! per instruction set: plain code (four partial sums), AVX2+FMA (4-lane `vgatherdpd`) and
//! AVX-512F (8-lane `vgatherdpd`), chosen at run time by [`Isa::best`].

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

pub use skeleton::isa::Isa;
use skeleton::isa::IsaKind;

/// Σ_k vals[k]·x[idx[k]] over the common length of `idx` and `vals` on `isa`; `None` when an
/// index is out of `x` (or does not fit the gathers' signed 32-bit offsets).
pub fn gather_dot(isa: Isa, idx: &[u32], vals: &[f64], x: &[f64]) -> Option<f64> {
    let limit = x.len().min(i32::MAX as usize);
    if idx.iter().any(|&i| i as usize >= limit) {
        return None;
    }
    // SAFETY: every index was just checked to be inside `x` and below 2³¹.
    Some(unsafe { gather_dot_unchecked(isa, idx, vals, x) })
}

/// [`gather_dot`] without the index check.
///
/// # Safety
/// Every `idx[k]` (for k below the common length) must be `< x.len()` and `< 2³¹`.
pub(crate) unsafe fn gather_dot_unchecked(isa: Isa, idx: &[u32], vals: &[f64], x: &[f64]) -> f64 {
    let n = idx.len().min(vals.len());
    let (idx, vals) = (&idx[..n], &vals[..n]);
    match isa.kind() {
        IsaKind::Scalar => dot_scalar(idx, vals, x),
        // SAFETY: these kinds exist only when the CPU has the features; indices per contract.
        #[cfg(target_arch = "x86_64")]
        IsaKind::Avx2 => unsafe { dot_avx2(idx, vals, x) },
        #[cfg(target_arch = "x86_64")]
        IsaKind::Avx512 => unsafe { dot_avx512(idx, vals, x) },
    }
}

fn dot_scalar(idx: &[u32], vals: &[f64], x: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let mut i = idx.chunks_exact(4);
    let mut v = vals.chunks_exact(4);
    for (ic, vc) in (&mut i).zip(&mut v) {
        for l in 0..4 {
            acc[l] += vc[l] * x.get(ic[l] as usize).copied().unwrap_or(0.0);
        }
    }
    let tail: f64 = i
        .remainder()
        .iter()
        .zip(v.remainder())
        .map(|(j, w)| w * x.get(*j as usize).copied().unwrap_or(0.0))
        .sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Scalar tail from `k` on; indices per the callers' contract.
#[inline(always)]
unsafe fn tail_from(k: usize, idx: &[u32], vals: &[f64], x: &[f64]) -> f64 {
    let mut s = 0.0;
    for j in k..idx.len() {
        // SAFETY: j < idx.len() == vals.len(); idx[j] < x.len() by contract.
        unsafe { s += vals.get_unchecked(j) * x.get_unchecked(*idx.get_unchecked(j) as usize) };
    }
    s
}

/// # Safety
/// AVX2 and FMA present; `idx.len() == vals.len()`; every index `< x.len()` and `< 2³¹`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_avx2(idx: &[u32], vals: &[f64], x: &[f64]) -> f64 {
    let n = idx.len();
    let (ip, vp, xp) = (idx.as_ptr(), vals.as_ptr(), x.as_ptr());
    let mut acc0 = _mm256_setzero_pd();
    let mut acc1 = _mm256_setzero_pd();
    let mut k = 0;
    // SAFETY (loop body): k + 8 <= n keeps the loads inside idx and vals; the gathered
    // offsets are indices into x by contract.
    unsafe {
        while k + 8 <= n {
            let i0 = _mm_loadu_si128(ip.add(k) as *const __m128i);
            let i1 = _mm_loadu_si128(ip.add(k + 4) as *const __m128i);
            let g0 = _mm256_i32gather_pd::<8>(xp, i0);
            let g1 = _mm256_i32gather_pd::<8>(xp, i1);
            acc0 = _mm256_fmadd_pd(_mm256_loadu_pd(vp.add(k)), g0, acc0);
            acc1 = _mm256_fmadd_pd(_mm256_loadu_pd(vp.add(k + 4)), g1, acc1);
            k += 8;
        }
        if k + 4 <= n {
            let i0 = _mm_loadu_si128(ip.add(k) as *const __m128i);
            let g0 = _mm256_i32gather_pd::<8>(xp, i0);
            acc0 = _mm256_fmadd_pd(_mm256_loadu_pd(vp.add(k)), g0, acc0);
            k += 4;
        }
        let s = _mm256_add_pd(acc0, acc1);
        let lo = _mm256_castpd256_pd128(s);
        let hi = _mm256_extractf128_pd::<1>(s);
        let two = _mm_add_pd(lo, hi);
        let one = _mm_add_sd(two, _mm_unpackhi_pd(two, two));
        _mm_cvtsd_f64(one) + tail_from(k, idx, vals, x)
    }
}

/// # Safety
/// AVX-512F present; `idx.len() == vals.len()`; every index `< x.len()` and `< 2³¹`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn dot_avx512(idx: &[u32], vals: &[f64], x: &[f64]) -> f64 {
    let n = idx.len();
    let (ip, vp, xp) = (idx.as_ptr(), vals.as_ptr(), x.as_ptr());
    let mut acc0 = _mm512_setzero_pd();
    let mut acc1 = _mm512_setzero_pd();
    let mut k = 0;
    // SAFETY (loop body): k + 16 (or 8) <= n keeps the loads inside idx and vals; the gathered
    // offsets are indices into x by contract.
    unsafe {
        while k + 16 <= n {
            let i0 = _mm256_loadu_si256(ip.add(k) as *const __m256i);
            let i1 = _mm256_loadu_si256(ip.add(k + 8) as *const __m256i);
            let g0 = _mm512_i32gather_pd::<8>(i0, xp);
            let g1 = _mm512_i32gather_pd::<8>(i1, xp);
            acc0 = _mm512_fmadd_pd(_mm512_loadu_pd(vp.add(k)), g0, acc0);
            acc1 = _mm512_fmadd_pd(_mm512_loadu_pd(vp.add(k + 8)), g1, acc1);
            k += 16;
        }
        if k + 8 <= n {
            let i0 = _mm256_loadu_si256(ip.add(k) as *const __m256i);
            let g0 = _mm512_i32gather_pd::<8>(i0, xp);
            acc0 = _mm512_fmadd_pd(_mm512_loadu_pd(vp.add(k)), g0, acc0);
            k += 8;
        }
        _mm512_reduce_add_pd(_mm512_add_pd(acc0, acc1)) + tail_from(k, idx, vals, x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Every available instruction set agrees with a plain sum, for every length 0..70
    /// (all the vector/tail splits), and rejects an out-of-range index.
    #[test]
    fn every_isa_matches_the_plain_sum() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let x: Vec<f64> = (0..97).map(|_| rng.random::<f64>() - 0.5).collect();
        for len in 0..70 {
            let idx: Vec<u32> = (0..len).map(|_| rng.random_range(0..97)).collect();
            let vals: Vec<f64> = (0..len).map(|_| rng.random::<f64>()).collect();
            let want: f64 = idx.iter().zip(&vals).map(|(i, v)| v * x[*i as usize]).sum();
            for isa in Isa::available() {
                let got = gather_dot(isa, &idx, &vals, &x).unwrap();
                assert!(
                    (got - want).abs() < 1e-13,
                    "{} len {len}: {got} vs {want}",
                    isa.name()
                );
            }
        }
        for isa in Isa::available() {
            assert_eq!(
                gather_dot(isa, &[3, 97], &[1.0, 1.0], &x),
                None,
                "{}",
                isa.name()
            );
        }
    }
}
