//! Sampled inside/outside fields on a regular lattice: closed triangle meshes by vertical ray
//! casting with winding numbers (so self-overlapping skinned bodies and several bodies give
//! their union), analytic solids by signed distance, and topology clean-up.

use glam::DVec3;

/// Regular lattice: point `(i, j, k)` sits at `origin + h·(i, j, k)`; index `i + nx·(j + ny·k)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Lattice {
    pub origin: DVec3,
    pub h: f64,
    pub dims: [usize; 3],
}

impl Lattice {
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    pub fn coords(&self, index: usize) -> [usize; 3] {
        let [nx, ny, _] = self.dims;
        [index % nx, (index / nx) % ny, index / (nx * ny)]
    }

    pub fn point(&self, i: usize, j: usize, k: usize) -> DVec3 {
        self.origin + self.h * DVec3::new(i as f64, j as f64, k as f64)
    }
}

/// A field sampled on a lattice: positive inside, in units of `h`, clamped to `[-1, 1]`, never
/// exactly zero (so every lattice edge crosses the surface at most once and strictly inside).
#[derive(Clone, Debug)]
pub struct SampledField {
    pub lattice: Lattice,
    pub values: Vec<f32>,
}

/// Clamped, zero-free sample value of a signed distance `d` (positive inside).
fn sample_value(d: f64, h: f64) -> f32 {
    let v = (d / h).clamp(-1.0, 1.0) as f32;
    if v == 0.0 { -1e-6 } else { v }
}

impl SampledField {
    /// All outside.
    pub fn empty(lattice: Lattice) -> Self {
        let n = lattice.len();
        Self {
            lattice,
            values: vec![-1.0; n],
        }
    }

    /// Union (pointwise max) with the signed distance `sdf` (positive inside), evaluated only
    /// inside the box `[lo, hi]` padded by one cell (outside it `sdf` must be ≤ −h).
    pub fn union_sdf(&mut self, lo: DVec3, hi: DVec3, sdf: impl Fn(DVec3) -> f64) {
        let l = &self.lattice;
        let range = |a: usize| {
            let first = ((lo[a] - l.origin[a]) / l.h).floor() - 1.0;
            let last = ((hi[a] - l.origin[a]) / l.h).ceil() + 1.0;
            let max = (l.dims[a] as f64 - 1.0).max(0.0);
            (
                first.clamp(0.0, max) as usize,
                last.clamp(0.0, max) as usize,
            )
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        for k in rz.0..=rz.1 {
            for j in ry.0..=ry.1 {
                for i in rx.0..=rx.1 {
                    let idx = l.index(i, j, k);
                    let v = sample_value(sdf(l.point(i, j, k)), l.h);
                    if v > self.values[idx] {
                        self.values[idx] = v;
                    }
                }
            }
        }
    }

    /// Union with the solid bounded by closed, outward-oriented triangles.
    ///
    /// Every lattice line along x, y and z is a ray: crossings of triangles facing against the
    /// ray enter (+1), facing along it leave (−1), and the solid is where the winding number is
    /// ≥ 1 (so overlapping parts and bodies merge). Inside is the majority of the three rays'
    /// verdicts; the distance combines the three axial distances `d_a` to the nearest boundary
    /// as `1/√(Σ 1/d_a²)`, which is exact for a locally planar surface (`d_a = d/|n_a|`).
    pub fn union_triangles(&mut self, triangles: &[[DVec3; 3]]) {
        let h = self.lattice.h;
        let cap = 2.0 * h;
        let n = self.values.len();
        let mut inv_sq = vec![0.0f32; n];
        let mut votes = vec![0u8; n];
        for axis in 0..3 {
            self.axial_distances(triangles, axis, cap, |idx, d| {
                if d > 0.0 {
                    votes[idx] += 1;
                }
                let a = d.abs().max(1e-6 * h);
                if a < cap {
                    inv_sq[idx] += (1.0 / (a * a)) as f32;
                }
            });
        }
        for idx in 0..n {
            let mag = if inv_sq[idx] > 0.0 {
                1.0 / f64::from(inv_sq[idx]).sqrt()
            } else {
                cap
            };
            let d = if votes[idx] >= 2 { mag } else { -mag };
            let v = sample_value(d, h);
            if v > self.values[idx] {
                self.values[idx] = v;
            }
        }
    }

    /// Casts the lattice lines along `axis` through `triangles` and reports, for every lattice
    /// point inside the winding ≥ 1 set or less than `cap` outside it (along its line), the
    /// signed distance along the line to the set's nearest boundary (positive inside, capped
    /// at `cap`).
    fn axial_distances(
        &self,
        triangles: &[[DVec3; 3]],
        axis: usize,
        cap: f64,
        mut report: impl FnMut(usize, f64),
    ) {
        let l = &self.lattice;
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        let (nu, nw, na) = (l.dims[u], l.dims[w], l.dims[axis]);
        // A tiny irrational shift of the rays keeps them off mesh edges and vertices.
        let (su, sw) = (0.318_309_886e-5 * l.h, 0.577_215_664e-5 * l.h);
        let (ou, ow) = (l.origin[u] + su, l.origin[w] + sw);
        let mut crossings: Vec<Vec<(f64, i32)>> = vec![Vec::new(); nu * nw];
        let span = |lo: f64, hi: f64, o: f64, n: usize| -> Option<(usize, usize)> {
            let first = ((lo - o) / l.h).ceil().max(0.0);
            let last = ((hi - o) / l.h).floor().min(n as f64 - 1.0);
            (first <= last).then_some((first as usize, last as usize))
        };
        for t in triangles {
            let [a, b, c] = *t;
            let facing = (b - a).cross(c - a)[axis];
            if facing == 0.0 || !facing.is_finite() {
                continue;
            }
            let lo = a.min(b).min(c);
            let hi = a.max(b).max(c);
            let (Some((i0, i1)), Some((k0, k1))) =
                (span(lo[u], hi[u], ou, nu), span(lo[w], hi[w], ow, nw))
            else {
                continue;
            };
            let area = (b[u] - a[u]) * (c[w] - a[w]) - (b[w] - a[w]) * (c[u] - a[u]);
            if area == 0.0 {
                continue;
            }
            let enter = if facing < 0.0 { 1 } else { -1 };
            for k in k0..=k1 {
                let z = ow + l.h * k as f64;
                for i in i0..=i1 {
                    let x = ou + l.h * i as f64;
                    // Barycentric coordinates of the ray in the projected triangle.
                    let wb = ((x - a[u]) * (c[w] - a[w]) - (z - a[w]) * (c[u] - a[u])) / area;
                    let wc = ((b[u] - a[u]) * (z - a[w]) - (b[w] - a[w]) * (x - a[u])) / area;
                    let wa = 1.0 - wb - wc;
                    if wa < 0.0 || wb < 0.0 || wc < 0.0 {
                        continue;
                    }
                    let y = wa * a[axis] + wb * b[axis] + wc * c[axis];
                    crossings[i + nu * k].push((y, enter));
                }
            }
        }
        let mut intervals: Vec<(f64, f64)> = Vec::new();
        for k in 0..nw {
            for i in 0..nu {
                let column = &mut crossings[i + nu * k];
                if column.is_empty() {
                    continue;
                }
                column.sort_by(|p, q| p.0.total_cmp(&q.0));
                intervals.clear();
                let (mut winding, mut start) = (0, 0.0);
                for &(y, step) in column.iter() {
                    let before = winding;
                    winding += step;
                    if before < 1 && winding >= 1 {
                        start = y;
                    } else if before >= 1 && winding < 1 {
                        intervals.push((start, y));
                    }
                }
                if intervals.is_empty() {
                    continue;
                }
                let mut next = 0;
                for j in 0..na {
                    let y = l.origin[axis] + l.h * j as f64;
                    while next + 1 < intervals.len() && intervals[next].1 < y {
                        next += 1;
                    }
                    let mut d = f64::NEG_INFINITY;
                    for &(a, b) in
                        &intervals[next.saturating_sub(1)..(next + 2).min(intervals.len())]
                    {
                        // Signed distance to the interval [a, b] along the line.
                        let s = if y < a {
                            y - a
                        } else if y > b {
                            b - y
                        } else {
                            (y - a).min(b - y)
                        };
                        d = d.max(s);
                    }
                    if d > -cap {
                        let mut c = [0; 3];
                        c[axis] = j;
                        c[u] = i;
                        c[w] = k;
                        report(l.index(c[0], c[1], c[2]), d.min(cap));
                    }
                }
            }
        }
    }

    /// The 14 lattice neighbours joined to a point by edges of the Freudenthal (Kuhn)
    /// tetrahedra that marching tetrahedra uses: ±(subset sums of the axes).
    fn neighbours(&self, index: usize, out: &mut Vec<usize>) {
        out.clear();
        let [nx, ny, nz] = self.lattice.dims;
        let [i, j, k] = self.lattice.coords(index);
        for mask in 1..8u8 {
            let d = [
                (mask & 1) as isize,
                ((mask >> 1) & 1) as isize,
                ((mask >> 2) & 1) as isize,
            ];
            for sign in [1isize, -1] {
                let (a, b, c) = (
                    i as isize + sign * d[0],
                    j as isize + sign * d[1],
                    k as isize + sign * d[2],
                );
                if a >= 0
                    && b >= 0
                    && c >= 0
                    && (a as usize) < nx
                    && (b as usize) < ny
                    && (c as usize) < nz
                {
                    out.push(self.lattice.index(a as usize, b as usize, c as usize));
                }
            }
        }
    }

    /// Labels connected components of points with `inside(value)` (tetrahedral-edge
    /// connectivity); returns per-point labels (`u32::MAX` = not in the set) and sizes.
    fn components(&self, inside: impl Fn(f32) -> bool) -> (Vec<u32>, Vec<usize>) {
        let mut label = vec![u32::MAX; self.values.len()];
        let mut sizes = Vec::new();
        let (mut stack, mut nb) = (Vec::new(), Vec::new());
        for seed in 0..self.values.len() {
            if label[seed] != u32::MAX || !inside(self.values[seed]) {
                continue;
            }
            let id = sizes.len() as u32;
            label[seed] = id;
            stack.push(seed);
            let mut size = 0;
            while let Some(p) = stack.pop() {
                size += 1;
                self.neighbours(p, &mut nb);
                for &q in &nb {
                    if label[q] == u32::MAX && inside(self.values[q]) {
                        label[q] = id;
                        stack.push(q);
                    }
                }
            }
            sizes.push(size);
        }
        (label, sizes)
    }

    /// Keeps only the largest solid component and fills enclosed cavities, so the extracted
    /// surface is one connected closed sheet. Returns (solid points dropped, cavity points
    /// filled).
    pub fn keep_largest_solid(&mut self) -> (usize, usize) {
        let (label, sizes) = self.components(|v| v > 0.0);
        let mut dropped = 0;
        if let Some(best) = (0..sizes.len()).max_by_key(|&c| sizes[c]) {
            for (v, &l) in self.values.iter_mut().zip(&label) {
                if l != u32::MAX && l as usize != best {
                    *v = -v.abs().max(1e-6);
                    dropped += 1;
                }
            }
        }
        // Empty space not connected to the lattice border is a cavity.
        let (label, _) = self.components(|v| v <= 0.0);
        let [nx, ny, nz] = self.lattice.dims;
        let mut outside = std::collections::HashSet::new();
        for (idx, &l) in label.iter().enumerate() {
            let [i, j, k] = self.lattice.coords(idx);
            let border = i == 0 || j == 0 || k == 0 || i + 1 == nx || j + 1 == ny || k + 1 == nz;
            if border && l != u32::MAX {
                outside.insert(l);
            }
        }
        let mut filled = 0;
        for (v, &l) in self.values.iter_mut().zip(&label) {
            if l != u32::MAX && !outside.contains(&l) {
                *v = v.abs().max(1e-6);
                filled += 1;
            }
        }
        (dropped, filled)
    }
}

/// Signed distance to an axis-aligned box (positive inside).
pub fn box_sdf(p: DVec3, lo: DVec3, hi: DVec3) -> f64 {
    let c = (lo + hi) * 0.5;
    let q = (p - c).abs() - (hi - lo) * 0.5;
    -(q.max(DVec3::ZERO).length() + q.max_element().min(0.0))
}

/// Signed (approximate, conservative outside) distance to a vertical frustum with axis through
/// `(x, z) = (axis.x, axis.z)` from `y0` (radius `r0`) to `y1` (radius `r1`).
pub fn frustum_sdf(p: DVec3, axis: DVec3, y0: f64, y1: f64, r0: f64, r1: f64) -> f64 {
    let r = ((p.x - axis.x).powi(2) + (p.z - axis.z).powi(2)).sqrt();
    let t = ((p.y - y0) / (y1 - y0)).clamp(0.0, 1.0);
    let radius = r0 + (r1 - r0) * t;
    let slope = ((r1 - r0) / (y1 - y0)).hypot(1.0);
    let side = (radius - r) / slope;
    let caps = (p.y - y0).min(y1 - p.y);
    if side >= 0.0 && caps >= 0.0 {
        side.min(caps)
    } else {
        -(side.min(0.0).powi(2) + caps.min(0.0).powi(2)).sqrt()
    }
}
