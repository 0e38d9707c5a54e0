//! Multi-character Laplacian editing of root paths with time warping (thesis §4.3.6, after
//! Kim et al. 2009; `ranking-features-editing.md` §3).
//!
//! Each character's root path is a ground frame per frame (position, facing). The shape of a
//! path is kept through its local steps: the step from frame `i − 1` to `i` expressed in the
//! heading frame of `i − 1`, and the heading change. (Fighters often stand still, where the
//! tangent frames of a curve Laplacian vanish; heading frames do not, and a rotated step has
//! its length, so no scale compensation is needed.) The edit minimises
//! `Σ ‖p_i − p_{i−1} − R(θ_{i−1}) δ_i‖² + w_r Σ (θ_i − θ_{i−1} − ω_i)²` plus small anchors to the
//! original and weighted soft handles, subject to the hard interaction constraints
//! `H_b = H_a ∘ T` between characters (Eq. 4.6). All characters' unknowns form one sparse KKT
//! system per stage (facings, then positions for the new facings: each stage is linear) and
//! is factorised by faer's sparse LU.
//!
//! Time warping solves the same kind of system in one dimension: frame intervals stay close
//! to the originals, interacting frames get equal times (Eq. 4.7), and intervals whose rate
//! leaves `[min_rate, max_rate]` are pinned by an active set so that time never reverses.

use crate::ground::{Ground2, wrap_angle};
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};

#[derive(Debug, thiserror::Error)]
pub enum EditError {
    #[error("constraint {index}: {what}")]
    Constraint { index: usize, what: String },
    #[error("the KKT system of the {what} could not be factorised: {message}")]
    Solve { what: &'static str, message: String },
}

/// A reference to one frame of one character.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRef {
    pub character: usize,
    pub frame: usize,
}

/// Hard relative constraint: `H_b = H_a ∘ a_from_b` (position and facing), and `t_b = t_a`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interaction {
    pub a: FrameRef,
    pub b: FrameRef,
    pub a_from_b: Ground2,
}

/// Soft handle: pull a frame towards `target` with `weight`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Handle {
    pub at: FrameRef,
    pub target: Ground2,
    pub weight: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct EditOptions {
    /// Weight of heading-change differences (m² per rad²).
    pub rotation_weight: f64,
    /// Weight of the per-frame anchors to the original (fixes each path's rigid motion).
    pub anchor_weight: f64,
    /// Bounds of the time warp's rate (new / old frame interval).
    pub min_rate: f64,
    pub max_rate: f64,
}

impl Default for EditOptions {
    fn default() -> Self {
        Self {
            rotation_weight: 0.05,
            anchor_weight: 1e-4,
            min_rate: 0.5,
            max_rate: 2.0,
        }
    }
}

/// Result of the spatial edit.
#[derive(Clone, Debug, PartialEq)]
pub struct PathEdit {
    pub paths: Vec<Vec<Ground2>>,
    /// Deformation energy of the result (shape terms only, m²).
    pub energy: f64,
    /// Largest position and facing error of the hard constraints (m, rad).
    pub position_residual: f64,
    pub angle_residual: f64,
    pub max_displacement: f64,
    /// Linear solves used.
    pub iterations: usize,
}

/// Result of the time warp.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeWarp {
    pub times: Vec<Vec<f64>>,
    /// Σ (Δt' − Δt)² (s²).
    pub energy: f64,
    /// Largest synchronization error (s).
    pub residual: f64,
    /// Smallest and largest rate of the warped intervals.
    pub rate: (f64, f64),
    /// Whether the synchronization had to be relaxed to a soft constraint.
    pub relaxed: bool,
}

fn unwrap_yaws(path: &[Ground2]) -> Vec<f64> {
    let mut out = Vec::with_capacity(path.len());
    let mut prev: Option<(f64, f64)> = None;
    for g in path {
        let t = match prev {
            None => g.yaw,
            Some((raw, un)) => un + wrap_angle(g.yaw - raw),
        };
        out.push(t);
        prev = Some((g.yaw, t));
    }
    out
}

/// `R(θ) v` on the ground (x, z) and its derivative in θ.
fn rot(theta: f64, v: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let (s, c) = theta.sin_cos();
    let r = [v[0] * c + v[1] * s, -v[0] * s + v[1] * c];
    (r, [r[1], -r[0]])
}

fn rot_inv(theta: f64, v: [f64; 2]) -> [f64; 2] {
    rot(-theta, v).0
}

/// One hard constraint `Σ a_k x_k = d` (one `d` per right-hand side).
type ConstraintRow = (Vec<(usize, f64)>, Vec<f64>);

/// Most hard constraints [`Kkt::solve`] eliminates through a dense Schur complement.
const MAX_SCHUR_ROWS: usize = 600;

/// A sparse least-squares problem with linear equality constraints and `cols` right-hand
/// sides sharing the matrix.
struct Kkt {
    n: usize,
    cols: usize,
    h: Vec<Triplet<usize, usize, f64>>,
    g: Vec<Vec<f64>>,
    c_rows: Vec<ConstraintRow>,
}

impl Kkt {
    fn new(n: usize, cols: usize) -> Self {
        Self {
            n,
            cols,
            h: Vec::new(),
            g: vec![vec![0.0; n]; cols],
            c_rows: Vec::new(),
        }
    }

    /// Adds `w ‖Σ a_k x_k − b‖²` (one `b` per right-hand side).
    fn row(&mut self, entries: &[(usize, f64)], b: &[f64], w: f64) {
        for &(i, a) in entries {
            for (col, &bc) in b.iter().enumerate().take(self.cols) {
                self.g[col][i] += w * a * bc;
            }
            for &(j, c) in entries {
                self.h.push(Triplet::new(i, j, w * a * c));
            }
        }
    }

    /// Adds the hard constraint `Σ a_k x_k = d`.
    fn constrain(&mut self, entries: Vec<(usize, f64)>, d: Vec<f64>) {
        self.c_rows.push((entries, d));
    }

    fn solve(&self, what: &'static str) -> Result<Vec<Vec<f64>>, EditError> {
        if let Some(x) = self.solve_chains() {
            return Ok(x);
        }
        self.solve_sparse_lu(what)
    }

    /// The KKT system by its structure when `H` is tridiagonal (each character's path is a
    /// chain) and positive definite and the constraints are few: `H = L D Lᵀ` in linear time,
    /// `x = H⁻¹g − Y λ` with `Y = H⁻¹Cᵀ` (each column confined to the chains its constraint
    /// touches) and the Schur complement `C Y λ = C H⁻¹g − d` by dense Cholesky, refined
    /// twice on the constraint residual. `None` when that does not apply (then the sparse LU).
    fn solve_chains(&self) -> Option<Vec<Vec<f64>>> {
        let n = self.n;
        let m = self.c_rows.len();
        if n == 0 || m > MAX_SCHUR_ROWS {
            return None;
        }
        // H: diagonal and sub-diagonal (`sub[i]` couples i − 1 and i).
        let mut diag = vec![0.0; n];
        let mut sub = vec![0.0; n];
        for t in &self.h {
            let (i, j) = (t.row, t.col);
            if i >= n || j >= n {
                return None;
            }
            if i == j {
                diag[i] += t.val;
            } else if j + 1 == i {
                sub[i] += t.val;
            } else if i + 1 != j {
                return None;
            }
        }
        // L D Lᵀ: `l[i]` below the diagonal, pivots `piv`.
        let scale = diag.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        let mut l = vec![0.0; n];
        let mut piv = vec![0.0; n];
        for i in 0..n {
            let mut p = diag[i];
            if i > 0 && sub[i] != 0.0 {
                l[i] = sub[i] / piv[i - 1];
                p -= l[i] * sub[i];
            }
            if p.is_nan() || p <= 1e-13 * scale {
                return None;
            }
            piv[i] = p;
        }
        // Chains: maximal ranges without zero couplings.
        let mut chain_start = vec![0usize; n];
        for i in 1..n {
            chain_start[i] = if sub[i] == 0.0 { i } else { chain_start[i - 1] };
        }
        let mut chain_end = vec![n; n];
        for i in (0..n - 1).rev() {
            chain_end[i] = if sub[i + 1] == 0.0 {
                i + 1
            } else {
                chain_end[i + 1]
            };
        }
        // In place H⁻¹ v on the range [lo, hi) (a union of whole chains).
        let solve_range = |v: &mut [f64], lo: usize| {
            let len = v.len();
            for k in 1..len {
                v[k] -= l[lo + k] * v[k - 1];
            }
            for (x, p) in v.iter_mut().zip(&piv[lo..lo + len]) {
                *x /= p;
            }
            for k in (0..len.saturating_sub(1)).rev() {
                v[k] -= l[lo + k + 1] * v[k + 1];
            }
        };
        // Y: per constraint, its values on the chains it touches.
        let mut y: Vec<Vec<(usize, Vec<f64>)>> = Vec::with_capacity(m);
        for (entries, _) in &self.c_rows {
            let mut parts: Vec<(usize, Vec<f64>)> = Vec::new();
            for &(i, a) in entries {
                if i >= n {
                    return None;
                }
                let (lo, hi) = (chain_start[i], chain_end[i]);
                let part = match parts.iter_mut().find(|(s, _)| *s == lo) {
                    Some(p) => p,
                    None => {
                        parts.push((lo, vec![0.0; hi - lo]));
                        parts.last_mut()?
                    }
                };
                part.1[i - lo] += a;
            }
            for (lo, v) in &mut parts {
                solve_range(v, *lo);
            }
            y.push(parts);
        }
        let y_at = |k: usize, i: usize| -> f64 {
            y[k].iter()
                .find(|(lo, v)| i >= *lo && i < lo + v.len())
                .map_or(0.0, |(lo, v)| v[i - lo])
        };
        let c_dot = |k: usize, v: &dyn Fn(usize) -> f64| -> f64 {
            self.c_rows[k].0.iter().map(|&(i, a)| a * v(i)).sum()
        };
        // S = C Y (symmetric positive definite for independent constraints), Cholesky.
        let mut s = vec![0.0; m * m];
        for r in 0..m {
            for c in 0..=r {
                let v = c_dot(r, &|i| y_at(c, i));
                s[r * m + c] = v;
                s[c * m + r] = v;
            }
        }
        let s_scale = (0..m).fold(0.0f64, |a, k| a.max(s[k * m + k].abs()));
        let chol = skeleton::linalg::Cholesky::factor(s, m, 1e-12 * s_scale)?;
        let mut out = Vec::with_capacity(self.cols);
        for col in 0..self.cols {
            let mut x = self.g.get(col)?.clone();
            let mut lo = 0;
            while lo < n {
                let hi = chain_end[lo];
                solve_range(&mut x[lo..hi], lo);
                lo = hi;
            }
            // λ from the constraint residual of x, applied as x −= Y λ; twice more to refine.
            for _ in 0..3 {
                let mut r: Vec<f64> = (0..m)
                    .map(|k| {
                        let d = self.c_rows[k].1.get(col).copied().unwrap_or(0.0);
                        c_dot(k, &|i| x[i]) - d
                    })
                    .collect();
                if r.iter().all(|v| *v == 0.0) {
                    break;
                }
                chol.solve_in_place(&mut r);
                for (k, parts) in y.iter().enumerate() {
                    for (lo, v) in parts {
                        for (xi, yi) in x[*lo..lo + v.len()].iter_mut().zip(v) {
                            *xi -= r[k] * yi;
                        }
                    }
                }
            }
            if x.iter().any(|v| !v.is_finite()) {
                return None;
            }
            out.push(x);
        }
        Some(out)
    }

    /// The KKT system by faer's sparse LU (any structure).
    fn solve_sparse_lu(&self, what: &'static str) -> Result<Vec<Vec<f64>>, EditError> {
        let m = self.c_rows.len();
        let size = self.n + m;
        let mut trips = self.h.clone();
        for (r, (entries, _)) in self.c_rows.iter().enumerate() {
            for &(i, a) in entries {
                trips.push(Triplet::new(self.n + r, i, a));
                trips.push(Triplet::new(i, self.n + r, a));
            }
        }
        let err = |message: String| EditError::Solve { what, message };
        let mat = SparseColMat::<usize, f64>::try_new_from_triplets(size, size, &trips)
            .map_err(|e| err(format!("{e:?}")))?;
        let lu = mat.sp_lu().map_err(|e| err(format!("{e:?}")))?;
        let rhs = faer::Mat::<f64>::from_fn(size, self.cols, |i, c| {
            if i < self.n {
                self.g[c][i]
            } else {
                self.c_rows[i - self.n].1.get(c).copied().unwrap_or(0.0)
            }
        });
        let x = lu.solve(&rhs);
        let out: Vec<Vec<f64>> = (0..self.cols)
            .map(|c| (0..self.n).map(|i| x[(i, c)]).collect())
            .collect();
        if out.iter().flatten().any(|v| !v.is_finite()) {
            return Err(err("singular system (non-finite solution)".into()));
        }
        Ok(out)
    }
}

fn check_refs(paths_len: &[usize], interactions: &[Interaction]) -> Result<(), EditError> {
    for (k, c) in interactions.iter().enumerate() {
        for f in [c.a, c.b] {
            let ok = paths_len.get(f.character).is_some_and(|&n| f.frame < n);
            if !ok {
                return Err(EditError::Constraint {
                    index: k,
                    what: format!("character {} frame {} does not exist", f.character, f.frame),
                });
            }
        }
        if c.a.character == c.b.character {
            return Err(EditError::Constraint {
                index: k,
                what: "both frames belong to one character".into(),
            });
        }
    }
    Ok(())
}

/// Errors of the hard constraints for the given paths: (position m, facing rad).
pub fn constraint_residuals(paths: &[Vec<Ground2>], interactions: &[Interaction]) -> (f64, f64) {
    let mut pos: f64 = 0.0;
    let mut ang: f64 = 0.0;
    for c in interactions {
        let (Some(ha), Some(hb)) = (
            paths.get(c.a.character).and_then(|p| p.get(c.a.frame)),
            paths.get(c.b.character).and_then(|p| p.get(c.b.frame)),
        ) else {
            continue;
        };
        let want = ha.compose(&c.a_from_b);
        pos = pos.max(((want.x - hb.x).powi(2) + (want.z - hb.z).powi(2)).sqrt());
        ang = ang.max(wrap_angle(want.yaw - hb.yaw).abs());
    }
    (pos, ang)
}

/// The spatial Laplacian edit of every character's root path at once, in two linear
/// solves: the facings first (the facing constraints `θ_b − θ_a = yaw` are linear), then
/// the positions with the steps rotated by the new facings (for fixed facings the relative
/// position constraints `p_b = p_a + R(θ_a) t` are linear too, and x and z share one matrix).
pub fn edit_paths(
    paths: &[Vec<Ground2>],
    interactions: &[Interaction],
    handles: &[Handle],
    opts: &EditOptions,
) -> Result<PathEdit, EditError> {
    let lens: Vec<usize> = paths.iter().map(Vec::len).collect();
    check_refs(&lens, interactions)?;
    let mut offset = Vec::with_capacity(paths.len());
    let mut n = 0;
    for &l in &lens {
        offset.push(n);
        n += l;
    }
    let col = |c: usize, i: usize| offset[c] + i;
    let valid = |f: &FrameRef| f.character < lens.len() && f.frame < lens[f.character];
    // Reference shape: local steps and heading changes.
    let theta0: Vec<Vec<f64>> = paths.iter().map(|p| unwrap_yaws(p)).collect();
    let steps: Vec<Vec<[f64; 2]>> = paths
        .iter()
        .zip(&theta0)
        .map(|(p, th)| {
            (1..p.len())
                .map(|i| rot_inv(th[i - 1], [p[i].x - p[i - 1].x, p[i].z - p[i - 1].z]))
                .collect()
        })
        .collect();
    let wr = opts.rotation_weight.max(1e-9);
    let w0 = opts.anchor_weight;
    // 1. Facings.
    let mut kkt = Kkt::new(n, 1);
    for (c, th) in theta0.iter().enumerate() {
        for i in 1..th.len() {
            kkt.row(
                &[(col(c, i), 1.0), (col(c, i - 1), -1.0)],
                &[th[i] - th[i - 1]],
                1.0,
            );
        }
        for (i, &t) in th.iter().enumerate() {
            kkt.row(&[(col(c, i), 1.0)], &[t], w0);
        }
    }
    for h in handles.iter().filter(|h| valid(&h.at)) {
        let t = theta0[h.at.character][h.at.frame];
        kkt.row(
            &[(col(h.at.character, h.at.frame), 1.0)],
            &[t + wrap_angle(h.target.yaw - t)],
            h.weight / wr,
        );
    }
    for ic in interactions {
        let (a, b) = (ic.a, ic.b);
        let (tha, thb) = (theta0[a.character][a.frame], theta0[b.character][b.frame]);
        // θ_b − θ_a = yaw + 2πm, the branch nearest the original.
        let want = (thb - tha) - wrap_angle(thb - tha - ic.a_from_b.yaw);
        kkt.constrain(
            vec![
                (col(b.character, b.frame), 1.0),
                (col(a.character, a.frame), -1.0),
            ],
            vec![want],
        );
    }
    let theta = kkt
        .solve("facing edit")?
        .into_iter()
        .next()
        .unwrap_or_default();
    // 2. Positions.
    let mut kkt = Kkt::new(n, 2);
    for (c, p) in paths.iter().enumerate() {
        for i in 1..p.len() {
            let (r, _) = rot(theta[col(c, i - 1)], steps[c][i - 1]);
            kkt.row(&[(col(c, i), 1.0), (col(c, i - 1), -1.0)], &r, 1.0);
        }
        for (i, g) in p.iter().enumerate() {
            kkt.row(&[(col(c, i), 1.0)], &[g.x, g.z], w0);
        }
    }
    for h in handles.iter().filter(|h| valid(&h.at)) {
        kkt.row(
            &[(col(h.at.character, h.at.frame), 1.0)],
            &[h.target.x, h.target.z],
            h.weight,
        );
    }
    for ic in interactions {
        let (a, b) = (ic.a, ic.b);
        let (r, _) = rot(
            theta[col(a.character, a.frame)],
            [ic.a_from_b.x, ic.a_from_b.z],
        );
        kkt.constrain(
            vec![
                (col(b.character, b.frame), 1.0),
                (col(a.character, a.frame), -1.0),
            ],
            r.to_vec(),
        );
    }
    let xz = kkt.solve("position edit")?;
    let (xs, zs) = (&xz[0], &xz[1]);
    let mut out = Vec::with_capacity(paths.len());
    let mut energy = 0.0;
    let mut max_displacement: f64 = 0.0;
    for (c, p) in paths.iter().enumerate() {
        let q: Vec<Ground2> = (0..p.len())
            .map(|i| Ground2::new(xs[col(c, i)], zs[col(c, i)], wrap_angle(theta[col(c, i)])))
            .collect();
        for i in 1..p.len() {
            let (r, _) = rot(theta[col(c, i - 1)], steps[c][i - 1]);
            let ex = xs[col(c, i)] - xs[col(c, i - 1)] - r[0];
            let ez = zs[col(c, i)] - zs[col(c, i - 1)] - r[1];
            let om = theta[col(c, i)] - theta[col(c, i - 1)] - (theta0[c][i] - theta0[c][i - 1]);
            energy += ex * ex + ez * ez + wr * om * om;
        }
        for (a, b) in p.iter().zip(&q) {
            max_displacement =
                max_displacement.max(((a.x - b.x).powi(2) + (a.z - b.z).powi(2)).sqrt());
        }
        out.push(q);
    }
    let (position_residual, angle_residual) = constraint_residuals(&out, interactions);
    Ok(PathEdit {
        paths: out,
        energy,
        position_residual,
        angle_residual,
        max_displacement,
        iterations: 2,
    })
}

/// Largest synchronization error of `times` (s).
pub fn sync_residual(times: &[Vec<f64>], interactions: &[Interaction]) -> f64 {
    interactions
        .iter()
        .filter_map(|c| {
            let ta = times.get(c.a.character)?.get(c.a.frame)?;
            let tb = times.get(c.b.character)?.get(c.b.frame)?;
            Some((ta - tb).abs())
        })
        .fold(0.0, f64::max)
}

/// Time warp of every character's frame times at once (see the module text).
pub fn time_warp(
    times: &[Vec<f64>],
    interactions: &[Interaction],
    opts: &EditOptions,
) -> Result<TimeWarp, EditError> {
    let lens: Vec<usize> = times.iter().map(Vec::len).collect();
    check_refs(&lens, interactions)?;
    let mut offset = Vec::with_capacity(times.len());
    let mut n = 0;
    for &l in &lens {
        offset.push(n);
        n += l;
    }
    // Pinned intervals: per character and interval, the fixed length.
    let mut pinned: Vec<Vec<Option<f64>>> = lens.iter().map(|&l| vec![None; l]).collect();
    let mut pins: Vec<(usize, usize, f64)> = Vec::new();
    let mut relaxed = false;
    let build = |pinned: &[Vec<Option<f64>>], pins: &[(usize, usize, f64)], soft_sync: bool| {
        let mut kkt = Kkt::new(n, 1);
        for (c, t) in times.iter().enumerate() {
            for i in 1..t.len() {
                if pinned[c][i].is_some() {
                    continue;
                }
                kkt.row(
                    &[(offset[c] + i, 1.0), (offset[c] + i - 1, -1.0)],
                    &[t[i] - t[i - 1]],
                    1.0,
                );
            }
            for (i, &v) in t.iter().enumerate() {
                kkt.row(&[(offset[c] + i, 1.0)], &[v], opts.anchor_weight);
            }
        }
        for &(c, i, len) in pins {
            kkt.constrain(
                vec![(offset[c] + i, 1.0), (offset[c] + i - 1, -1.0)],
                vec![len],
            );
        }
        for ic in interactions {
            let entries = [
                (offset[ic.a.character] + ic.a.frame, 1.0),
                (offset[ic.b.character] + ic.b.frame, -1.0),
            ];
            if soft_sync {
                kkt.row(&entries, &[0.0], 1e4);
            } else {
                kkt.constrain(entries.to_vec(), vec![0.0]);
            }
        }
        kkt
    };
    let mut solution = None;
    for _ in 0..50 {
        let kkt = build(&pinned, &pins, relaxed);
        // The sparse LU here: its rounding of the warped times is the one the stored scene
        // spans (and frame counts of exports) were measured with.
        let x = match kkt.solve_sparse_lu("time warp") {
            Ok(x) => x.into_iter().next().unwrap_or_default(),
            Err(_) if !relaxed => {
                // The pinned intervals cannot meet every synchronization: keep them soft.
                relaxed = true;
                continue;
            }
            Err(e) => return Err(e),
        };
        let mut violated = false;
        for (c, t) in times.iter().enumerate() {
            for i in 1..t.len() {
                let old = t[i] - t[i - 1];
                if old <= 0.0 || pinned[c][i].is_some() {
                    continue;
                }
                let rate = (x[offset[c] + i] - x[offset[c] + i - 1]) / old;
                let bound = if rate < opts.min_rate - 1e-9 {
                    Some(opts.min_rate)
                } else if rate > opts.max_rate + 1e-9 {
                    Some(opts.max_rate)
                } else {
                    None
                };
                if let Some(b) = bound {
                    pinned[c][i] = Some(b * old);
                    pins.push((c, i, b * old));
                    violated = true;
                }
            }
        }
        solution = Some(x);
        if !violated {
            break;
        }
    }
    let x = solution.unwrap_or_else(|| times.iter().flatten().copied().collect());
    let mut out = Vec::with_capacity(times.len());
    let mut energy = 0.0;
    let mut rate = (f64::INFINITY, f64::NEG_INFINITY);
    for (c, t) in times.iter().enumerate() {
        let mut w: Vec<f64> = (0..t.len()).map(|i| x[offset[c] + i]).collect();
        // Clamp any interval the active set could not pin (never reverse time).
        for i in 1..w.len() {
            let old = t[i] - t[i - 1];
            let lo = w[i - 1] + opts.min_rate * old.max(0.0);
            if w[i] < lo {
                w[i] = lo;
            }
            let new = w[i] - w[i - 1];
            energy += (new - old).powi(2);
            if old > 0.0 {
                rate.0 = rate.0.min(new / old);
                rate.1 = rate.1.max(new / old);
            }
        }
        out.push(w);
    }
    if rate.0 > rate.1 {
        rate = (1.0, 1.0);
    }
    let residual = sync_residual(&out, interactions);
    Ok(TimeWarp {
        times: out,
        energy,
        residual,
        rate,
        relaxed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A curving walk: 60 frames, 4 cm steps, turning 1° per frame.
    fn walk(x0: f64, z0: f64, yaw0: f64, n: usize) -> Vec<Ground2> {
        let mut g = Ground2::new(x0, z0, yaw0);
        let mut out = vec![g];
        for _ in 1..n {
            g = g.compose(&Ground2::new(0.0, 0.04, 1f64.to_radians()));
            out.push(g);
        }
        out
    }

    #[test]
    fn unchanged_without_constraints() {
        let paths = vec![walk(0.0, 0.0, 0.3, 60), walk(2.0, 1.0, -2.0, 40)];
        let r = edit_paths(&paths, &[], &[], &EditOptions::default()).unwrap();
        for (a, b) in paths.iter().flatten().zip(r.paths.iter().flatten()) {
            assert!(a.difference(b, 1.0) < 1e-9, "{a:?} {b:?}");
        }
        assert!(r.energy < 1e-16);
        let times = vec![
            (0..60).map(|i| i as f64 / 30.0).collect::<Vec<_>>(),
            (0..40).map(|i| 0.5 + i as f64 / 30.0).collect(),
        ];
        let w = time_warp(&times, &[], &EditOptions::default()).unwrap();
        for (a, b) in times.iter().flatten().zip(w.times.iter().flatten()) {
            assert!((a - b).abs() < 1e-9);
        }
    }

    #[test]
    fn meets_hard_constraints() {
        let paths = vec![walk(0.0, 0.0, 0.3, 60), walk(2.0, 1.0, -2.0, 40)];
        // B's frame 30 must stand 1 m in front of A's frame 45, facing it (yaw π), though it
        // is about 1.5 m and 40° off; A's frame 10 must see B's frame 5 at (−1, 0.5).
        let want = Ground2::new(0.0, 1.0, std::f64::consts::PI);
        let cons = [
            Interaction {
                a: FrameRef {
                    character: 0,
                    frame: 45,
                },
                b: FrameRef {
                    character: 1,
                    frame: 30,
                },
                a_from_b: want,
            },
            Interaction {
                a: FrameRef {
                    character: 0,
                    frame: 10,
                },
                b: FrameRef {
                    character: 1,
                    frame: 5,
                },
                a_from_b: Ground2::new(-1.0, 0.5, 0.2),
            },
        ];
        let (p0, _) = constraint_residuals(&paths, &cons);
        assert!(p0 > 0.5);
        let r = edit_paths(&paths, &cons, &[], &EditOptions::default()).unwrap();
        assert!(r.position_residual < 1e-6, "{}", r.position_residual);
        assert!(r.angle_residual < 1e-6, "{}", r.angle_residual);
        let b = r.paths[1][30];
        let a = r.paths[0][45];
        assert!(a.compose(&want).difference(&b, 1.0) < 1e-6);
        assert!(r.energy > 0.0);
        // Step lengths stay close to 4 cm (shape kept, deformation spread).
        for p in &r.paths {
            for w in p.windows(2) {
                let d = ((w[1].x - w[0].x).powi(2) + (w[1].z - w[0].z).powi(2)).sqrt();
                assert!((d - 0.04).abs() < 0.05, "{d}");
            }
        }
    }

    #[test]
    fn time_warp_synchronizes_and_is_monotone() {
        let h = 1.0 / 30.0;
        let times = vec![
            (0..90).map(|i| i as f64 * h).collect::<Vec<_>>(),
            (0..90).map(|i| 0.4 + i as f64 * h).collect(),
        ];
        // A's frame 20 with B's frame 10 (0.07 s apart), A's 80 with B's 30 (1.07 s apart):
        // B must run slower than A between them, beyond the 2× bound at first try.
        let cons = [
            Interaction {
                a: FrameRef {
                    character: 0,
                    frame: 20,
                },
                b: FrameRef {
                    character: 1,
                    frame: 10,
                },
                a_from_b: Ground2::IDENTITY,
            },
            Interaction {
                a: FrameRef {
                    character: 0,
                    frame: 80,
                },
                b: FrameRef {
                    character: 1,
                    frame: 30,
                },
                a_from_b: Ground2::IDENTITY,
            },
        ];
        let opts = EditOptions::default();
        let w = time_warp(&times, &cons, &opts).unwrap();
        assert!(w.residual < 1e-6, "{}", w.residual);
        for t in &w.times {
            for p in t.windows(2) {
                let rate = (p[1] - p[0]) / h;
                assert!(rate > 0.0);
                assert!(
                    rate >= opts.min_rate - 1e-6 && rate <= opts.max_rate + 1e-6,
                    "{rate}"
                );
            }
        }
        assert!(w.rate.1 > 1.5);
    }

    /// Three chains (one split by a missing coupling) with anchors, a few couplings and
    /// hard constraints across them; two right-hand sides.
    fn chain_system() -> Kkt {
        let lens = [40usize, 25, 31];
        let n: usize = lens.iter().sum();
        let mut kkt = Kkt::new(n, 2);
        let mut start = 0;
        for (c, &l) in lens.iter().enumerate() {
            for i in 0..l {
                let x = (start + i) as f64;
                kkt.row(&[(start + i, 1.0)], &[x.sin(), 0.3 * x], 1e-3);
                if i > 0 && !(c == 2 && i == 15) {
                    kkt.row(
                        &[(start + i, 1.0), (start + i - 1, -1.0)],
                        &[0.1 * (x * 0.7).cos(), 0.05],
                        1.0 + 0.01 * i as f64,
                    );
                }
            }
            start += l;
        }
        kkt.constrain(vec![(45, 1.0), (10, -1.0)], vec![0.5, -0.2]);
        kkt.constrain(vec![(70, 1.0), (30, -1.0)], vec![-0.3, 0.1]);
        kkt.constrain(vec![(90, 1.0), (50, -1.0)], vec![1.0, 2.0]);
        kkt.constrain(vec![(21, 1.0), (20, -1.0)], vec![0.04, 0.04]);
        kkt
    }

    #[test]
    fn chain_solver_agrees_with_the_sparse_lu() {
        let kkt = chain_system();
        let fast = kkt.solve_chains().expect("chain structure");
        let lu = kkt.solve_sparse_lu("test").unwrap();
        for (a, b) in fast.iter().flatten().zip(lu.iter().flatten()) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        // The hard constraints hold to rounding.
        for (entries, d) in &kkt.c_rows {
            for (col, x) in fast.iter().enumerate() {
                let v: f64 = entries.iter().map(|&(i, a)| a * x[i]).sum();
                assert!((v - d[col]).abs() < 1e-12, "{v} vs {}", d[col]);
            }
        }
    }

    #[test]
    fn chain_solver_declines_other_structures() {
        let mut kkt = chain_system();
        // A term coupling two characters makes H non-tridiagonal: the sparse LU answers.
        kkt.row(&[(5, 1.0), (60, -1.0)], &[0.0, 0.0], 10.0);
        assert!(kkt.solve_chains().is_none());
        assert!(kkt.solve("test").is_ok());
        // Two identical constraints: the Schur complement is singular.
        let mut kkt = chain_system();
        kkt.constrain(vec![(45, 1.0), (10, -1.0)], vec![0.5, -0.2]);
        assert!(kkt.solve_chains().is_none());
    }
}
