//! The MLP's numeric kernels: a register-blocked matrix product with fused epilogues
//! (bias + tanh, tanh derivative), column sums, tanh, Adam and MSE. Each is written once,
//! generic over a [`Simd`] lane type, and instantiated for plain f32, AVX2+FMA (8 lanes) and
//! AVX-512F (16 lanes); [`Isa::best`] picks the widest one the CPU has at run time.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

use super::MlpError;

pub use skeleton::isa::Isa;
use skeleton::isa::IsaKind;

/// A vector of f32 lanes and the register-blocking shape that suits it.
///
/// Every method is `unsafe`: the SIMD implementations may only run inside a function
/// compiled with their target features (which the per-ISA wrappers of [`per_isa!`] are) on a
/// CPU that has them (which an [`Isa`] value guarantees); pointer arguments must be valid
/// for the lanes accessed.
trait Simd {
    type V: Copy;
    const LANES: usize;
    /// Rows of a matrix-product tile.
    const MR: usize;
    /// Vectors per row of a matrix-product tile.
    const NV: usize;
    unsafe fn splat(x: f32) -> Self::V;
    unsafe fn load(p: *const f32) -> Self::V;
    /// The first `n` (1..=LANES) lanes from `p`, the others zero; only those lanes are read.
    unsafe fn load_part(p: *const f32, n: usize) -> Self::V;
    unsafe fn store(p: *mut f32, v: Self::V);
    /// Writes only the first `n` lanes.
    unsafe fn store_part(p: *mut f32, v: Self::V, n: usize);
    unsafe fn add(a: Self::V, b: Self::V) -> Self::V;
    unsafe fn sub(a: Self::V, b: Self::V) -> Self::V;
    unsafe fn mul(a: Self::V, b: Self::V) -> Self::V;
    /// a·b + c.
    unsafe fn mul_add(a: Self::V, b: Self::V, c: Self::V) -> Self::V;
    unsafe fn min(a: Self::V, b: Self::V) -> Self::V;
    unsafe fn max(a: Self::V, b: Self::V) -> Self::V;
    /// a / b (SIMD: reciprocal estimate and one Newton step, ≈ 1 ulp).
    unsafe fn div(a: Self::V, b: Self::V) -> Self::V;
    /// √a for a ≥ 0 (SIMD: a · rsqrt estimate with one Newton step, ≈ 1 ulp).
    unsafe fn sqrt(a: Self::V) -> Self::V;
    /// dst[c·dst_rs + r] = src[r·src_rs + c] for r, c < 8.
    #[inline(always)]
    unsafe fn transpose8(src: *const f32, src_rs: usize, dst: *mut f32, dst_rs: usize) {
        for r in 0..8 {
            for c in 0..8 {
                // SAFETY: the caller guarantees both 8 × 8 blocks are valid.
                unsafe { *dst.add(c * dst_rs + r) = *src.add(r * src_rs + c) };
            }
        }
    }
}

#[derive(Clone, Copy)]
struct Scalar;

impl Simd for Scalar {
    type V = f32;
    const LANES: usize = 1;
    const MR: usize = 4;
    const NV: usize = 4;
    #[inline(always)]
    unsafe fn splat(x: f32) -> f32 {
        x
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> f32 {
        // SAFETY: the caller guarantees `p` is valid for one read.
        unsafe { *p }
    }
    #[inline(always)]
    unsafe fn load_part(p: *const f32, _n: usize) -> f32 {
        // SAFETY: n ≥ 1 = LANES, so this is a full one-lane read the caller guarantees.
        unsafe { *p }
    }
    #[inline(always)]
    unsafe fn store(p: *mut f32, v: f32) {
        // SAFETY: the caller guarantees `p` is valid for one write.
        unsafe { *p = v }
    }
    #[inline(always)]
    unsafe fn store_part(p: *mut f32, v: f32, _n: usize) {
        // SAFETY: as `load_part`.
        unsafe { *p = v }
    }
    #[inline(always)]
    unsafe fn add(a: f32, b: f32) -> f32 {
        a + b
    }
    #[inline(always)]
    unsafe fn sub(a: f32, b: f32) -> f32 {
        a - b
    }
    #[inline(always)]
    unsafe fn mul(a: f32, b: f32) -> f32 {
        a * b
    }
    #[inline(always)]
    unsafe fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
    #[inline(always)]
    unsafe fn min(a: f32, b: f32) -> f32 {
        a.min(b)
    }
    #[inline(always)]
    unsafe fn max(a: f32, b: f32) -> f32 {
        a.max(b)
    }
    #[inline(always)]
    unsafe fn div(a: f32, b: f32) -> f32 {
        a / b
    }
    #[inline(always)]
    unsafe fn sqrt(a: f32) -> f32 {
        a.sqrt()
    }
}

#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Avx2;

/// `MASK8[8 - n..][..8]` has its first n lanes set.
#[cfg(target_arch = "x86_64")]
static MASK8: [i32; 16] = [-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0];

// SAFETY (all methods): callers run inside `#[target_feature(enable = "avx2,fma")]`
// functions, reached only through an `Isa` of kind Avx2 (features detected), and pass
// pointers valid for the lanes they access (masked lanes are not accessed).
#[cfg(target_arch = "x86_64")]
impl Simd for Avx2 {
    type V = __m256;
    const LANES: usize = 8;
    const MR: usize = 6;
    const NV: usize = 2;
    #[inline(always)]
    unsafe fn splat(x: f32) -> __m256 {
        unsafe { _mm256_set1_ps(x) }
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> __m256 {
        unsafe { _mm256_loadu_ps(p) }
    }
    #[inline(always)]
    unsafe fn load_part(p: *const f32, n: usize) -> __m256 {
        unsafe {
            let m = _mm256_loadu_si256(MASK8.as_ptr().add(8 - n.min(8)) as *const __m256i);
            _mm256_maskload_ps(p, m)
        }
    }
    #[inline(always)]
    unsafe fn store(p: *mut f32, v: __m256) {
        unsafe { _mm256_storeu_ps(p, v) }
    }
    #[inline(always)]
    unsafe fn store_part(p: *mut f32, v: __m256, n: usize) {
        unsafe {
            let m = _mm256_loadu_si256(MASK8.as_ptr().add(8 - n.min(8)) as *const __m256i);
            _mm256_maskstore_ps(p, m, v)
        }
    }
    #[inline(always)]
    unsafe fn add(a: __m256, b: __m256) -> __m256 {
        unsafe { _mm256_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn sub(a: __m256, b: __m256) -> __m256 {
        unsafe { _mm256_sub_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul(a: __m256, b: __m256) -> __m256 {
        unsafe { _mm256_mul_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul_add(a: __m256, b: __m256, c: __m256) -> __m256 {
        unsafe { _mm256_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn min(a: __m256, b: __m256) -> __m256 {
        unsafe { _mm256_min_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn max(a: __m256, b: __m256) -> __m256 {
        unsafe { _mm256_max_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn div(a: __m256, b: __m256) -> __m256 {
        unsafe {
            let r = _mm256_rcp_ps(b);
            // r' = r (2 − b r)
            let r = _mm256_mul_ps(r, _mm256_fnmadd_ps(b, r, _mm256_set1_ps(2.0)));
            _mm256_mul_ps(a, r)
        }
    }
    #[inline(always)]
    unsafe fn sqrt(a: __m256) -> __m256 {
        unsafe {
            let x = _mm256_max_ps(a, _mm256_set1_ps(f32::MIN_POSITIVE));
            let r = _mm256_rsqrt_ps(x);
            // r' = r (1.5 − 0.5 x r²); √a = a r'
            let h = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5), x), r);
            let r = _mm256_mul_ps(r, _mm256_fnmadd_ps(h, r, _mm256_set1_ps(1.5)));
            _mm256_mul_ps(a, r)
        }
    }
    #[inline(always)]
    unsafe fn transpose8(src: *const f32, src_rs: usize, dst: *mut f32, dst_rs: usize) {
        unsafe { transpose8_avx(src, src_rs, dst, dst_rs) }
    }
}

/// 8 × 8 transpose in ymm registers (unpack, shuffle, 128-bit permute).
///
/// # Safety
/// Only inside functions compiled with AVX (implied by avx2 and avx512f); both 8 × 8
/// blocks must be valid.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn transpose8_avx(src: *const f32, src_rs: usize, dst: *mut f32, dst_rs: usize) {
    // SAFETY: the caller's contract.
    unsafe {
        let r = |i: usize| _mm256_loadu_ps(src.add(i * src_rs));
        let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
        let (r4, r5, r6, r7) = (r(4), r(5), r(6), r(7));
        let t0 = _mm256_unpacklo_ps(r0, r1);
        let t1 = _mm256_unpackhi_ps(r0, r1);
        let t2 = _mm256_unpacklo_ps(r2, r3);
        let t3 = _mm256_unpackhi_ps(r2, r3);
        let t4 = _mm256_unpacklo_ps(r4, r5);
        let t5 = _mm256_unpackhi_ps(r4, r5);
        let t6 = _mm256_unpacklo_ps(r6, r7);
        let t7 = _mm256_unpackhi_ps(r6, r7);
        let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
        let s1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
        let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
        let s3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
        let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
        let s5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
        let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
        let s7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
        let w = |i: usize, v: __m256| _mm256_storeu_ps(dst.add(i * dst_rs), v);
        w(0, _mm256_permute2f128_ps::<0x20>(s0, s4));
        w(1, _mm256_permute2f128_ps::<0x20>(s1, s5));
        w(2, _mm256_permute2f128_ps::<0x20>(s2, s6));
        w(3, _mm256_permute2f128_ps::<0x20>(s3, s7));
        w(4, _mm256_permute2f128_ps::<0x31>(s0, s4));
        w(5, _mm256_permute2f128_ps::<0x31>(s1, s5));
        w(6, _mm256_permute2f128_ps::<0x31>(s2, s6));
        w(7, _mm256_permute2f128_ps::<0x31>(s3, s7));
    }
}

#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
struct Avx512;

#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn mask16(n: usize) -> __mmask16 {
    ((1u32 << n.min(16)) - 1) as __mmask16
}

// SAFETY (all methods): callers run inside `#[target_feature(enable = "avx512f")]`
// functions, reached only through an `Isa` of kind Avx512 (feature detected), and pass
// pointers valid for the lanes they access (masked lanes are not accessed).
#[cfg(target_arch = "x86_64")]
impl Simd for Avx512 {
    type V = __m512;
    const LANES: usize = 16;
    const MR: usize = 6;
    const NV: usize = 4;
    #[inline(always)]
    unsafe fn splat(x: f32) -> __m512 {
        unsafe { _mm512_set1_ps(x) }
    }
    #[inline(always)]
    unsafe fn load(p: *const f32) -> __m512 {
        unsafe { _mm512_loadu_ps(p) }
    }
    #[inline(always)]
    unsafe fn load_part(p: *const f32, n: usize) -> __m512 {
        unsafe { _mm512_maskz_loadu_ps(mask16(n), p) }
    }
    #[inline(always)]
    unsafe fn store(p: *mut f32, v: __m512) {
        unsafe { _mm512_storeu_ps(p, v) }
    }
    #[inline(always)]
    unsafe fn store_part(p: *mut f32, v: __m512, n: usize) {
        unsafe { _mm512_mask_storeu_ps(p, mask16(n), v) }
    }
    #[inline(always)]
    unsafe fn add(a: __m512, b: __m512) -> __m512 {
        unsafe { _mm512_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn sub(a: __m512, b: __m512) -> __m512 {
        unsafe { _mm512_sub_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul(a: __m512, b: __m512) -> __m512 {
        unsafe { _mm512_mul_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn mul_add(a: __m512, b: __m512, c: __m512) -> __m512 {
        unsafe { _mm512_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn min(a: __m512, b: __m512) -> __m512 {
        unsafe { _mm512_min_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn max(a: __m512, b: __m512) -> __m512 {
        unsafe { _mm512_max_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn div(a: __m512, b: __m512) -> __m512 {
        unsafe {
            let r = _mm512_rcp14_ps(b);
            let r = _mm512_mul_ps(r, _mm512_fnmadd_ps(b, r, _mm512_set1_ps(2.0)));
            _mm512_mul_ps(a, r)
        }
    }
    #[inline(always)]
    unsafe fn sqrt(a: __m512) -> __m512 {
        unsafe {
            let x = _mm512_max_ps(a, _mm512_set1_ps(f32::MIN_POSITIVE));
            let r = _mm512_rsqrt14_ps(x);
            let h = _mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(0.5), x), r);
            let r = _mm512_mul_ps(r, _mm512_fnmadd_ps(h, r, _mm512_set1_ps(1.5)));
            _mm512_mul_ps(a, r)
        }
    }
    #[inline(always)]
    unsafe fn transpose8(src: *const f32, src_rs: usize, dst: *mut f32, dst_rs: usize) {
        unsafe { transpose8_avx(src, src_rs, dst, dst_rs) }
    }
}

/// Generates `unsafe fn $name(isa, args…)` calling the generic `$generic::<S>(args…)` with
/// `S` the lane type of `isa`, from inside a function compiled for that instruction set.
/// Callers must meet `$generic`'s pointer contract.
macro_rules! per_isa {
    ($name:ident => $generic:ident ( $($p:ident : $t:ty),* $(,)? )) => {
        #[allow(clippy::too_many_arguments)]
        unsafe fn $name(isa: Isa, $($p: $t),*) {
            match isa.kind() {
                #[cfg(target_arch = "x86_64")]
                IsaKind::Avx512 => {
                    #[target_feature(enable = "avx512f")]
                    #[allow(clippy::too_many_arguments)]
                    unsafe fn imp($($p: $t),*) {
                        // SAFETY: compiled for avx512f; the pointer contract is the caller's.
                        unsafe { $generic::<Avx512>($($p),*) }
                    }
                    // SAFETY: an Isa of kind Avx512 exists only when avx512f was detected.
                    unsafe { imp($($p),*) }
                }
                #[cfg(target_arch = "x86_64")]
                IsaKind::Avx2 => {
                    #[target_feature(enable = "avx2,fma")]
                    #[allow(clippy::too_many_arguments)]
                    unsafe fn imp($($p: $t),*) {
                        // SAFETY: compiled for avx2+fma; the pointer contract is the caller's.
                        unsafe { $generic::<Avx2>($($p),*) }
                    }
                    // SAFETY: an Isa of kind Avx2 exists only when avx2 and fma were detected.
                    unsafe { imp($($p),*) }
                }
                // SAFETY: plain f32 code; the pointer contract is the caller's.
                IsaKind::Scalar => unsafe { $generic::<Scalar>($($p),*) },
            }
        }
    };
}

// ---------------------------------------------------------------------------------------
// Matrix product

/// Shape of C (m × n) ⊕= A (m × k) · B (k × n): A(i, p) = a[i·a_rs + p·a_cs],
/// B(p, j) = b[p·b_rs + j], C(i, j) = c[i·c_rs + j].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    pub m: usize,
    pub n: usize,
    pub k: usize,
    pub a_rs: usize,
    pub a_cs: usize,
    pub b_rs: usize,
    pub c_rs: usize,
}

/// What is done with a tile of P = A·B before it is stored in C.
#[derive(Debug, Clone, Copy)]
pub enum Epilogue<'a> {
    /// C = P.
    Store,
    /// C += P.
    Add,
    /// C = act(P + bias) with bias[j] per column; act = tanh or identity.
    Bias { bias: &'a [f32], tanh: bool },
    /// C = P ⊙ (1 − y²) with y(i, j) = y[i·y_rs + j] (backpropagation through tanh).
    TanhDeriv { y: &'a [f32], y_rs: usize },
}

#[derive(Clone, Copy)]
enum EpiRaw {
    Store,
    Add,
    Bias { bias: *const f32, tanh: bool },
    TanhDeriv { y: *const f32, y_rs: usize },
}

/// Number of elements spanned by a rows × cols view with strides (rs, cs); None on overflow.
fn span(rows: usize, rs: usize, cols: usize, cs: usize) -> Option<usize> {
    if rows == 0 || cols == 0 {
        return Some(0);
    }
    (rows - 1)
        .checked_mul(rs)?
        .checked_add((cols - 1).checked_mul(cs)?)?
        .checked_add(1)
}

fn need(what: &'static str, expected: Option<usize>, got: usize) -> Result<(), MlpError> {
    match expected {
        Some(e) if e <= got => Ok(()),
        _ => Err(MlpError::Shape {
            what,
            expected: expected.unwrap_or(usize::MAX),
            got,
        }),
    }
}

/// C ⊕= A·B (see [`Shape`], [`Epilogue`]), register-blocked in MR × (NV·LANES) tiles whose
/// accumulators stay in registers over the whole k loop.
pub fn gemm(
    isa: Isa,
    s: &Shape,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
    epi: Epilogue,
) -> Result<(), MlpError> {
    if s.m == 0 || s.n == 0 {
        return Ok(());
    }
    if s.k > 0 {
        need("product operand A", span(s.m, s.a_rs, s.k, s.a_cs), a.len())?;
        need("product operand B", span(s.k, s.b_rs, s.n, 1), b.len())?;
    }
    need("product result C", span(s.m, s.c_rs, s.n, 1), c.len())?;
    let raw = match epi {
        Epilogue::Store => EpiRaw::Store,
        Epilogue::Add => EpiRaw::Add,
        Epilogue::Bias { bias, tanh } => {
            need("bias", Some(s.n), bias.len())?;
            EpiRaw::Bias {
                bias: bias.as_ptr(),
                tanh,
            }
        }
        Epilogue::TanhDeriv { y, y_rs } => {
            need("activations", span(s.m, y_rs, s.n, 1), y.len())?;
            EpiRaw::TanhDeriv {
                y: y.as_ptr(),
                y_rs,
            }
        }
    };
    // SAFETY: the spans checked above cover every element the kernel reads or writes
    // (loads of a partial vector are masked to the n columns); `c` is a unique borrow, so
    // it aliases none of the inputs.
    unsafe { gemm_isa(isa, s, a.as_ptr(), b.as_ptr(), c.as_mut_ptr(), raw) };
    Ok(())
}

per_isa!(gemm_isa => gemm_g(s: &Shape, a: *const f32, b: *const f32, c: *mut f32, epi: EpiRaw));

/// Pointer contract: A, B, C valid for the spans of `s` (C for writes), C disjoint from
/// A, B and the epilogue's inputs, which are valid for n (bias) or m × n (y) elements.
#[inline(always)]
unsafe fn gemm_g<S: Simd>(s: &Shape, a: *const f32, b: *const f32, c: *mut f32, epi: EpiRaw) {
    let l = S::LANES;
    let mut j0 = 0;
    while j0 < s.n {
        let w = (S::NV * l).min(s.n - j0);
        let nv = w.div_ceil(l);
        let t = TileCols {
            j0,
            tail: w - (nv - 1) * l,
        };
        let mut i0 = 0;
        while i0 < s.m {
            let mr = S::MR.min(s.m - i0);
            macro_rules! dispatch {
                ($(($r:literal, $v:literal))*) => {
                    match (mr, nv) {
                        // SAFETY: the tile lies inside C (rows i0..i0+mr, columns
                        // j0..j0+w); the contract is passed on.
                        $(($r, $v) => unsafe { tile::<S, $r, $v>(s, a, b, c, epi, i0, t) },)*
                        _ => {}
                    }
                };
            }
            dispatch!(
                (1, 1)(1, 2)(1, 3)(1, 4)(2, 1)(2, 2)(2, 3)(2, 4)(3, 1)(3, 2)(3, 3)(3, 4)(4, 1)(
                    4, 2
                )(4, 3)(4, 4)(5, 1)(5, 2)(5, 3)(5, 4)(6, 1)(6, 2)(6, 3)(6, 4)
            );
            i0 += mr;
        }
        j0 += w;
    }
}

#[derive(Clone, Copy)]
struct TileCols {
    j0: usize,
    /// Valid lanes of the tile's last vector (1..=LANES).
    tail: usize,
}

/// One MR × NV-vector tile of C at (i0, t.j0).
#[inline(always)]
unsafe fn tile<S: Simd, const MR: usize, const NV: usize>(
    s: &Shape,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
    epi: EpiRaw,
    i0: usize,
    t: TileCols,
) {
    let l = S::LANES;
    let (a_rs, a_cs, b_rs, c_rs) = (s.a_rs, s.a_cs, s.b_rs, s.c_rs);
    // SAFETY (whole body): every offset stays inside the spans of the caller's contract:
    // rows i0 + r < m, columns j0 + v·l + lane < n (the last vector masked to `tail`),
    // p < k.
    unsafe {
        let a0 = a.wrapping_add(i0 * a_rs);
        let b0 = b.wrapping_add(t.j0);
        let mut acc = [[S::splat(0.0); NV]; MR];
        for p in 0..s.k {
            let bp = b0.add(p * b_rs);
            let mut bv = [S::splat(0.0); NV];
            for (v, x) in bv.iter_mut().enumerate() {
                *x = if v + 1 < NV {
                    S::load(bp.add(v * l))
                } else {
                    S::load_part(bp.add(v * l), t.tail)
                };
            }
            let ap = a0.add(p * a_cs);
            for (r, accr) in acc.iter_mut().enumerate() {
                let x = S::splat(*ap.add(r * a_rs));
                for (acv, bx) in accr.iter_mut().zip(&bv) {
                    *acv = S::mul_add(x, *bx, *acv);
                }
            }
        }
        let one = S::splat(1.0);
        for (r, accr) in acc.iter().enumerate() {
            let cp = c.add((i0 + r) * c_rs + t.j0);
            for (v, &x) in accr.iter().enumerate() {
                let n = if v + 1 < NV { l } else { t.tail };
                let off = v * l;
                let y = match epi {
                    EpiRaw::Store => x,
                    EpiRaw::Add => S::add(x, S::load_part(cp.add(off), n)),
                    EpiRaw::Bias { bias, tanh } => {
                        let z = S::add(x, S::load_part(bias.add(t.j0 + off), n));
                        if tanh { tanh_v::<S>(z) } else { z }
                    }
                    EpiRaw::TanhDeriv { y, y_rs } => {
                        let yv = S::load_part(y.add((i0 + r) * y_rs + t.j0 + off), n);
                        S::mul(x, S::sub(one, S::mul(yv, yv)))
                    }
                };
                if v + 1 < NV {
                    S::store(cp.add(off), y);
                } else {
                    S::store_part(cp.add(off), y, n);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// tanh

/// tanh by a clamped odd rational approximation (Eigen's float kernel, ≈ 1e-7 absolute).
#[inline(always)]
unsafe fn tanh_v<S: Simd>(x: S::V) -> S::V {
    const CLAMP: f32 = 7.905_311;
    // SAFETY: lane arithmetic only; the caller runs in S's target-feature context.
    unsafe {
        let x = S::min(S::max(x, S::splat(-CLAMP)), S::splat(CLAMP));
        let x2 = S::mul(x, x);
        let mut p = S::splat(-2.760_768_5e-16);
        for c in [
            2.000_188e-13,
            -8.604_672e-11,
            5.122_297e-8,
            1.485_722_4e-5,
            6.372_619_3e-4,
            4.893_524_6e-3,
        ] {
            p = S::mul_add(p, x2, S::splat(c));
        }
        p = S::mul(p, x);
        let mut q = S::splat(1.198_258_4e-6);
        for c in [1.185_347_1e-4, 2.268_434_6e-3, 4.893_525e-3] {
            q = S::mul_add(q, x2, S::splat(c));
        }
        S::div(p, q)
    }
}

/// Applies tanh (the same approximation as the fused forward epilogue) in place.
pub fn tanh_in_place(isa: Isa, x: &mut [f32]) {
    // SAFETY: pointer and length come from one slice.
    unsafe { tanh_isa(isa, x.as_mut_ptr(), x.len()) }
}

per_isa!(tanh_isa => tanh_g(x: *mut f32, n: usize));

/// Pointer contract: `x` valid for n reads and writes.
#[inline(always)]
unsafe fn tanh_g<S: Simd>(x: *mut f32, n: usize) {
    let l = S::LANES;
    let mut i = 0;
    // SAFETY: i + l ≤ n in the loop, then the masked tail covers i..n.
    unsafe {
        while i + l <= n {
            S::store(x.add(i), tanh_v::<S>(S::load(x.add(i))));
            i += l;
        }
        if i < n {
            let w = n - i;
            S::store_part(x.add(i), tanh_v::<S>(S::load_part(x.add(i), w)), w);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Column sums (bias gradients)

/// out[j] = Σ_i x[i·rs + j] for i < m, j < n.
pub fn col_sums(isa: Isa, x: &[f32], m: usize, rs: usize, out: &mut [f32]) -> Result<(), MlpError> {
    let n = out.len();
    if n == 0 {
        return Ok(());
    }
    need("column-sum input", span(m, rs, n, 1), x.len())?;
    // SAFETY: the span check covers every element read; `out` is a unique borrow of n.
    unsafe { col_sums_isa(isa, x.as_ptr(), m, rs, out.as_mut_ptr(), n) };
    Ok(())
}

per_isa!(col_sums_isa => col_sums_g(x: *const f32, m: usize, rs: usize, out: *mut f32, n: usize));

/// Pointer contract: x valid for the m × n span with row stride rs, out for n writes.
#[inline(always)]
unsafe fn col_sums_g<S: Simd>(x: *const f32, m: usize, rs: usize, out: *mut f32, n: usize) {
    const NV: usize = 4;
    let l = S::LANES;
    let mut j0 = 0;
    // SAFETY: columns j0 + v·l + lane < n (last vector masked), rows < m.
    unsafe {
        while j0 < n {
            let w = (NV * l).min(n - j0);
            let nv = w.div_ceil(l);
            let lanes = |v: usize| if v + 1 < nv { l } else { w - v * l };
            let mut acc = [S::splat(0.0); NV];
            for i in 0..m {
                let xp = x.add(i * rs + j0);
                for (v, a) in acc.iter_mut().enumerate().take(nv) {
                    *a = S::add(*a, S::load_part(xp.add(v * l), lanes(v)));
                }
            }
            for (v, a) in acc.iter().enumerate().take(nv) {
                S::store_part(out.add(j0 + v * l), *a, lanes(v));
            }
            j0 += w;
        }
    }
}

// ---------------------------------------------------------------------------------------
// Adam

/// Per-step Adam constants: m ← b1 m + (1 − b1) g, v ← b2 v + (1 − b2) g²,
/// p ← p − step · m / (√v + eps), with the bias corrections folded into step and eps.
#[derive(Debug, Clone, Copy)]
pub struct AdamStep {
    pub b1: f32,
    pub b2: f32,
    pub step: f32,
    pub eps: f32,
}

/// One fused Adam update over contiguous slices of equal length.
pub fn adam(
    isa: Isa,
    k: &AdamStep,
    p: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
) -> Result<(), MlpError> {
    let n = p.len();
    need("Adam gradient", Some(n), g.len())?;
    need("Adam first moment", Some(n), m.len())?;
    need("Adam second moment", Some(n), v.len())?;
    // SAFETY: four slices of at least n elements, three of them unique borrows.
    unsafe {
        adam_isa(
            isa,
            k,
            p.as_mut_ptr(),
            g.as_ptr(),
            m.as_mut_ptr(),
            v.as_mut_ptr(),
            n,
        )
    };
    Ok(())
}

per_isa!(adam_isa => adam_g(k: &AdamStep, p: *mut f32, g: *const f32, m: *mut f32, v: *mut f32, n: usize));

/// Pointer contract: p, g, m, v valid for n elements (p, m, v writable, disjoint).
#[inline(always)]
unsafe fn adam_g<S: Simd>(
    k: &AdamStep,
    p: *mut f32,
    g: *const f32,
    m: *mut f32,
    v: *mut f32,
    n: usize,
) {
    let l = S::LANES;
    // SAFETY: offsets i..i+w with w ≤ n − i; partial vectors are masked.
    unsafe {
        let (b1, c1) = (S::splat(k.b1), S::splat(1.0 - k.b1));
        let (b2, c2) = (S::splat(k.b2), S::splat(1.0 - k.b2));
        let (step, eps) = (S::splat(k.step), S::splat(k.eps));
        let mut i = 0;
        while i < n {
            let w = l.min(n - i);
            let gv = ld::<S>(g.add(i), w);
            let mv = S::mul_add(b1, ld::<S>(m.add(i), w), S::mul(c1, gv));
            let vv = S::mul_add(b2, ld::<S>(v.add(i), w), S::mul(c2, S::mul(gv, gv)));
            let den = S::add(S::sqrt(vv), eps);
            let pv = S::sub(ld::<S>(p.add(i), w), S::div(S::mul(step, mv), den));
            st::<S>(m.add(i), mv, w);
            st::<S>(v.add(i), vv, w);
            st::<S>(p.add(i), pv, w);
            i += w;
        }
    }
}

/// The first w lanes at q (a full load when w = LANES).
#[inline(always)]
unsafe fn ld<S: Simd>(q: *const f32, w: usize) -> S::V {
    // SAFETY: the caller guarantees q is valid for w ≥ 1 reads.
    unsafe {
        if w == S::LANES {
            S::load(q)
        } else {
            S::load_part(q, w)
        }
    }
}

/// Writes the first w lanes at q.
#[inline(always)]
unsafe fn st<S: Simd>(q: *mut f32, x: S::V, w: usize) {
    // SAFETY: the caller guarantees q is valid for w ≥ 1 writes.
    unsafe {
        if w == S::LANES {
            S::store(q, x)
        } else {
            S::store_part(q, x, w)
        }
    }
}

// ---------------------------------------------------------------------------------------
// Plain helpers

/// dst (cols × rows) = transpose of src (rows × cols), both row-major and dense; 8 × 8
/// blocks in registers.
pub fn transpose(isa: Isa, src: &[f32], rows: usize, cols: usize, dst: &mut Vec<f32>) {
    dst.resize(rows * cols, 0.0);
    if src.len() < rows * cols {
        dst.fill(0.0);
        return;
    }
    // SAFETY: src holds rows × cols elements and dst was sized to match.
    unsafe { transpose_isa(isa, src.as_ptr(), rows, cols, dst.as_mut_ptr()) }
}

per_isa!(transpose_isa => transpose_g(src: *const f32, rows: usize, cols: usize, dst: *mut f32));

/// Pointer contract: src valid for rows × cols reads, dst for as many writes, disjoint.
#[inline(always)]
unsafe fn transpose_g<S: Simd>(src: *const f32, rows: usize, cols: usize, dst: *mut f32) {
    let (r8, c8) = (rows / 8 * 8, cols / 8 * 8);
    // SAFETY: all offsets are r · cols + c (src) and c · rows + r (dst) with r < rows,
    // c < cols.
    unsafe {
        for r0 in (0..r8).step_by(8) {
            for c0 in (0..c8).step_by(8) {
                S::transpose8(src.add(r0 * cols + c0), cols, dst.add(c0 * rows + r0), rows);
            }
        }
        for r in 0..rows {
            let cs = if r < r8 { c8 } else { 0 };
            for c in cs..cols {
                *dst.add(c * rows + r) = *src.add(r * cols + c);
            }
        }
    }
}

/// d = (2 / N)(y − t) and the mean squared error (1/N) Σ (y − t)² (accumulated in f64).
pub fn mse(y: &[f32], t: &[f32], d: &mut [f32]) -> f64 {
    let n = y.len().min(t.len()).min(d.len());
    let scale = 2.0 / n.max(1) as f32;
    const L: usize = 8;
    let mut acc = [0.0f64; L];
    let (yc, ty) = (y[..n].chunks_exact(L), y[..n].chunks_exact(L).remainder());
    let (tc, tt) = (t[..n].chunks_exact(L), t[..n].chunks_exact(L).remainder());
    let mut dc = d[..n].chunks_exact_mut(L);
    for ((yv, tv), dv) in yc.zip(tc).zip(&mut dc) {
        for (((a, y), t), d) in acc.iter_mut().zip(yv).zip(tv).zip(dv.iter_mut()) {
            let e = y - t;
            *a += (e as f64) * (e as f64);
            *d = scale * e;
        }
    }
    for (((a, y), t), d) in acc
        .iter_mut()
        .zip(ty)
        .zip(tt)
        .zip(dc.into_remainder().iter_mut())
    {
        let e = y - t;
        *a += (e as f64) * (e as f64);
        *d = scale * e;
    }
    acc.iter().sum::<f64>() / n.max(1) as f64
}
