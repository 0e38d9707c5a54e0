//! Genotype ↔ phenotype map: fixed coordinates, per-coordinate scaling (initial σ per
//! coordinate) and pycma's box handling `BoundTransform` (piecewise linear–quadratic
//! transformation; the strategy runs unconstrained on the genotype).

use crate::CmaError;

/// One coordinate's box and the widths of its quadratic zones (pycma's `al`, `au`).
#[derive(Debug, Clone, Copy)]
struct Box1 {
    lb: f64,
    ub: f64,
    al: f64,
    au: f64,
}

impl Box1 {
    fn new(lb: f64, ub: f64) -> Self {
        let width = ub - lb;
        let half = if width.is_finite() {
            width / 2.0
        } else {
            f64::INFINITY
        };
        let al = if lb.is_finite() {
            half.min((1.0 + lb.abs()) / 20.0)
        } else {
            0.0
        };
        let au = if ub.is_finite() {
            half.min((1.0 + ub.abs()) / 20.0)
        } else {
            0.0
        };
        Self { lb, ub, al, au }
    }

    /// Maps any real to [lb, ub]: identity in the core, quadratic near the bounds, periodic
    /// reflection outside.
    fn transform(&self, mut x: f64) -> f64 {
        let (lb, ub, al, au) = (self.lb, self.ub, self.al, self.au);
        if lb.is_finite() && ub.is_finite() {
            let r = 2.0 * (ub - lb + al + au);
            let xlow = lb - 2.0 * al - (ub - lb) / 2.0;
            let xup = ub + 2.0 * au + (ub - lb) / 2.0;
            if x < xlow {
                x += r * (1.0 + ((xlow - x) / r).floor());
            }
            if x > xup {
                x -= r * (1.0 + ((x - xup) / r).floor());
            }
        }
        if lb.is_finite() && x < lb - al {
            x += 2.0 * (lb - al - x);
        }
        if ub.is_finite() && x > ub + au {
            x -= 2.0 * (x - ub - au);
        }
        if lb.is_finite() && x < lb + al {
            x = lb + (x - (lb - al)).powi(2) / (4.0 * al);
        } else if ub.is_finite() && x > ub - au {
            x = ub - (x - (ub + au)).powi(2) / (4.0 * au);
        }
        x
    }

    /// A genotype value that maps to `x` (x clamped into the box first).
    fn inverse(&self, x: f64) -> f64 {
        let x = x.clamp(self.lb, self.ub);
        if self.lb.is_finite() && x < self.lb + self.al {
            self.lb - self.al + (4.0 * self.al * (x - self.lb)).sqrt()
        } else if self.ub.is_finite() && x > self.ub - self.au {
            self.ub + self.au - (4.0 * self.au * (self.ub - x)).sqrt()
        } else {
            x
        }
    }
}

/// The map between the strategy's free genotype coordinates and full phenotype vectors.
#[derive(Debug, Clone)]
pub struct GenoPheno {
    n_full: usize,
    /// Full index of each free coordinate.
    free: Vec<usize>,
    /// Value of each full coordinate if it is fixed.
    fixed: Vec<Option<f64>>,
    /// Scaling of each free coordinate (per-coordinate initial σ multipliers).
    scale: Vec<f64>,
    /// Box per full coordinate; None when unbounded.
    boxes: Vec<Option<Box1>>,
}

impl GenoPheno {
    /// `stds`: per-coordinate σ multipliers (full length); `bounds`: (lower, upper), full length,
    /// ±∞ allowed; `fixed`: (full index, value).
    pub fn new(
        n_full: usize,
        stds: Option<&[f64]>,
        bounds: Option<(&[f64], &[f64])>,
        fixed: &[(usize, f64)],
    ) -> Result<Self, CmaError> {
        let mut fixed_v = vec![None; n_full];
        for &(i, v) in fixed {
            let slot = fixed_v.get_mut(i).ok_or_else(|| CmaError::InvalidOption {
                option: "fixed",
                expected: format!("index < {n_full}, got {i}"),
            })?;
            *slot = Some(v);
        }
        if let Some(s) = stds {
            if s.len() != n_full {
                return Err(CmaError::DimensionMismatch {
                    what: "stds",
                    expected: n_full,
                    got: s.len(),
                });
            }
            if let Some(k) = s.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(CmaError::InvalidOption {
                    option: "stds",
                    expected: format!("positive finite value at index {k}"),
                });
            }
        }
        let mut boxes = vec![None; n_full];
        if let Some((lo, hi)) = bounds {
            if lo.len() != n_full || hi.len() != n_full {
                return Err(CmaError::DimensionMismatch {
                    what: "bounds",
                    expected: n_full,
                    got: lo.len().min(hi.len()),
                });
            }
            for i in 0..n_full {
                if lo[i].is_nan() || hi[i].is_nan() || lo[i] >= hi[i] {
                    return Err(CmaError::InvalidOption {
                        option: "bounds",
                        expected: format!("lower < upper at index {i}"),
                    });
                }
                if lo[i].is_finite() || hi[i].is_finite() {
                    boxes[i] = Some(Box1::new(lo[i], hi[i]));
                }
            }
        }
        let free: Vec<usize> = (0..n_full).filter(|i| fixed_v[*i].is_none()).collect();
        let scale = free.iter().map(|&i| stds.map_or(1.0, |s| s[i])).collect();
        Ok(Self {
            n_full,
            free,
            fixed: fixed_v,
            scale,
            boxes,
        })
    }

    /// Number of full (phenotype) coordinates.
    pub fn n_full(&self) -> usize {
        self.n_full
    }

    /// Number of free (genotype) coordinates.
    pub fn n_free(&self) -> usize {
        self.free.len()
    }

    /// True when the map is the identity (nothing fixed, scaled or bounded).
    pub fn is_identity(&self) -> bool {
        self.free.len() == self.n_full
            && self.scale.iter().all(|s| *s == 1.0)
            && self.boxes.iter().all(Option::is_none)
    }

    /// Phenotype of genotype `g` into `x` (lengths n_free and n_full).
    pub fn to_pheno(&self, g: &[f64], x: &mut [f64]) {
        for (i, slot) in x.iter_mut().enumerate() {
            if let Some(v) = self.fixed[i] {
                *slot = v;
            }
        }
        for ((&i, &gi), &s) in self.free.iter().zip(g).zip(&self.scale) {
            let v = gi * s;
            x[i] = match &self.boxes[i] {
                Some(b) => b.transform(v),
                None => v,
            };
        }
    }

    /// A genotype mapping to phenotype `x` (out-of-box values are clamped first).
    pub fn to_geno(&self, x: &[f64], g: &mut [f64]) {
        for ((&i, gi), &s) in self.free.iter().zip(g.iter_mut()).zip(&self.scale) {
            let v = match &self.boxes[i] {
                Some(b) => b.inverse(x[i]),
                None => x[i],
            };
            *gi = v / s;
        }
    }

    /// Scaling of the free coordinates.
    pub fn scale(&self) -> &[f64] {
        &self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_stays_in_box_and_inverts_inside() {
        let b = Box1::new(-1.0, 2.0);
        for k in -400..400 {
            let g = k as f64 * 0.037;
            let x = b.transform(g);
            assert!((-1.0..=2.0).contains(&x), "{g} -> {x}");
        }
        for &x in &[-1.0, -0.97, 0.0, 1.5, 1.96, 2.0] {
            assert!((b.transform(b.inverse(x)) - x).abs() < 1e-12);
        }
        // Identity in the core.
        assert_eq!(b.transform(0.5), 0.5);
    }
}
