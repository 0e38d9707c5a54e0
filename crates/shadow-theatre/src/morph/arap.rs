//! As-rigid-as-possible shape manipulation in two closed-form steps (Igarashi, Moscovich and
//! Hughes 2005), the deformation the thesis used to make its target sequences (§3.4).
//!
//! Step 1 (scale-free construction) keeps every triangle's vertex in the local frame of its
//! opposite edge: vertex k = i + x (j − i) + y R₉₀ (j − i), summed over the three choices of k;
//! a quadratic energy vᵀ G v. Step 2 (scale adjustment) fits each rest triangle to the step-1
//! result by a rotation (closed-form 2D Procrustes) and then asks every mesh edge to match the
//! fitted edges, a Laplacian system H v = b per coordinate. Handles are hard constraints: the
//! free vertices solve G₀₀ u = −G₀₁ q and H₀₀ u = b₀ − H₀₁ q, both factored once per handle set.

use super::MorphError;
use super::mesh::Triangulation;
use super::sparse::{EnvelopeCholesky, FactorError, SymmetricBuilder, reverse_cuthill_mckee};
use glam::DVec2;
use std::collections::HashMap;

/// R₉₀ as used in the local frames: (x, y) ↦ (y, −x).
fn r90(v: DVec2) -> DVec2 {
    DVec2::new(v.y, -v.x)
}

/// The factored ARAP systems for one mesh and one set of handle vertices.
#[derive(Clone, Debug)]
pub struct ArapDeformer {
    rest: Vec<DVec2>,
    triangles: Vec<[u32; 3]>,
    handles: Vec<usize>,
    /// Position of each vertex among the free unknowns, `None` for handles.
    free_index: Vec<Option<usize>>,
    /// Step 1: G₀₀ over (x, y) of the free vertices, and the coupling G₀₁ as
    /// (free row, handle, 2×2 block) entries.
    g_free: EnvelopeCholesky,
    g_coupling: Vec<(usize, usize, [[f64; 2]; 2])>,
    /// Step 2: H₀₀ over the free vertices and the coupling H₀₁ as (free row, handle, weight).
    h_free: EnvelopeCholesky,
    h_coupling: Vec<(usize, usize, f64)>,
    /// Each triangle's rest corners relative to its centroid.
    rest_centred: Vec<[DVec2; 3]>,
}

impl ArapDeformer {
    /// Builds and factors the systems; `handles` are vertex indices (at least two, distinct).
    pub fn new(mesh: &Triangulation, handles: &[usize]) -> Result<Self, MorphError> {
        let n = mesh.vertices.len();
        let mut seen = vec![false; n];
        for &h in handles {
            if h >= n {
                return Err(MorphError::Handles(format!(
                    "handle vertex {h} out of range (mesh has {n} vertices)"
                )));
            }
            if seen[h] {
                return Err(MorphError::Handles(format!(
                    "two handles on mesh vertex {h}"
                )));
            }
            seen[h] = true;
        }
        if handles.len() < 2 {
            return Err(MorphError::Handles(format!(
                "ARAP needs at least two handles, got {}",
                handles.len()
            )));
        }
        if mesh.vertices.len() == handles.len() {
            return Err(MorphError::Handles("every vertex is a handle".into()));
        }
        // Order the free vertices by reverse Cuthill–McKee on the mesh graph.
        let mut adjacency = vec![Vec::new(); n];
        for t in &mesh.triangles {
            for k in 0..3 {
                let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
                adjacency[a].push(b);
                adjacency[b].push(a);
            }
        }
        for list in &mut adjacency {
            list.sort_unstable();
            list.dedup();
        }
        let free_adjacency: Vec<Vec<usize>> = (0..n)
            .map(|v| {
                if seen[v] {
                    Vec::new()
                } else {
                    adjacency[v].iter().copied().filter(|&w| !seen[w]).collect()
                }
            })
            .collect();
        let mut free_index = vec![None; n];
        let mut next = 0usize;
        for v in reverse_cuthill_mckee(&free_adjacency) {
            if !seen[v] {
                free_index[v] = Some(next);
                next += 1;
            }
        }
        let n_free = next;
        let handle_slot: HashMap<usize, usize> =
            handles.iter().enumerate().map(|(k, &h)| (h, k)).collect();

        // Step 1: G = Σ Cᵀ C over the three local-frame residuals of every triangle.
        let mut g = SymmetricBuilder::new(2 * n_free);
        let mut g_coupling_map: HashMap<(usize, usize), [[f64; 2]; 2]> = HashMap::new();
        let mut h = SymmetricBuilder::new(n_free);
        let mut h_coupling_map: HashMap<(usize, usize), f64> = HashMap::new();
        let mut rest_centred = Vec::with_capacity(mesh.triangles.len());
        for t in &mesh.triangles {
            let idx = t.map(|i| i as usize);
            let p = idx.map(|i| mesh.vertices[i]);
            let centroid = (p[0] + p[1] + p[2]) / 3.0;
            rest_centred.push(p.map(|q| q - centroid));
            for k in 0..3 {
                let (i, j, m) = (k, (k + 1) % 3, (k + 2) % 3);
                let d = p[j] - p[i];
                let len2 = d.length_squared();
                if len2 <= 0.0 {
                    return Err(MorphError::Triangulation(format!(
                        "degenerate edge {}–{}",
                        idx[i], idx[j]
                    )));
                }
                let r = p[m] - p[i];
                let x = r.dot(d) / len2;
                let y = r.dot(r90(d)) / len2;
                // residual = v_m + A_i v_i + A_j v_j with 2×2 blocks (R = [[0, 1], [−1, 0]]).
                let blocks = [
                    (idx[m], [[1.0, 0.0], [0.0, 1.0]]),
                    (idx[i], [[-(1.0 - x), y], [-y, -(1.0 - x)]]),
                    (idx[j], [[-x, -y], [y, -x]]),
                ];
                for &(a, ba) in &blocks {
                    for &(b, bb) in &blocks {
                        // (Baᵀ Bb)[r][c] = Σ_s Ba[s][r] Bb[s][c]
                        let mut block = [[0.0; 2]; 2];
                        for (rr, row) in block.iter_mut().enumerate() {
                            for (cc, cell) in row.iter_mut().enumerate() {
                                *cell = ba[0][rr] * bb[0][cc] + ba[1][rr] * bb[1][cc];
                            }
                        }
                        match (free_index[a], free_index[b]) {
                            (Some(fa), Some(fb)) => {
                                for (rr, row) in block.iter().enumerate() {
                                    for (cc, &value) in row.iter().enumerate() {
                                        let (r_, c_) = (2 * fa + rr, 2 * fb + cc);
                                        // Each unordered pair is visited twice (a,b) and (b,a);
                                        // keep only the lower triangle once.
                                        if r_ >= c_ {
                                            g.add(r_, c_, value);
                                        }
                                    }
                                }
                            }
                            (Some(fa), None) => {
                                let slot = handle_slot.get(&b).copied().unwrap_or(0);
                                let e = g_coupling_map.entry((fa, slot)).or_insert([[0.0; 2]; 2]);
                                for rr in 0..2 {
                                    for cc in 0..2 {
                                        e[rr][cc] += block[rr][cc];
                                    }
                                }
                            }
                            _ => {}
                        }
                    }
                }
                // Step 2 edge (i, j) of this triangle: Laplacian contribution.
                let (a, b) = (idx[i], idx[j]);
                for (u, w) in [(a, b), (b, a)] {
                    match (free_index[u], free_index[w]) {
                        (Some(fu), Some(fw)) => {
                            h.add(fu, fu, 1.0);
                            if fu > fw {
                                h.add(fu, fw, -1.0);
                            }
                        }
                        (Some(fu), None) => {
                            h.add(fu, fu, 1.0);
                            let slot = handle_slot.get(&w).copied().unwrap_or(0);
                            *h_coupling_map.entry((fu, slot)).or_insert(0.0) -= 1.0;
                        }
                        _ => {}
                    }
                }
            }
        }
        let singular = |e: FactorError| {
            MorphError::Handles(format!(
                "the ARAP system is singular ({e}): every part of the mesh needs two handles"
            ))
        };
        let g_free = EnvelopeCholesky::factor(&g).map_err(singular)?;
        let h_free = EnvelopeCholesky::factor(&h).map_err(singular)?;
        let mut g_coupling: Vec<_> = g_coupling_map
            .into_iter()
            .map(|((f, s), b)| (f, s, b))
            .collect();
        g_coupling.sort_by_key(|&(f, s, _)| (f, s));
        let mut h_coupling: Vec<_> = h_coupling_map
            .into_iter()
            .map(|((f, s), w)| (f, s, w))
            .collect();
        h_coupling.sort_by_key(|&(f, s, _)| (f, s));
        Ok(Self {
            rest: mesh.vertices.clone(),
            triangles: mesh.triangles.clone(),
            handles: handles.to_vec(),
            free_index,
            g_free,
            g_coupling,
            h_free,
            h_coupling,
            rest_centred,
        })
    }

    pub fn handles(&self) -> &[usize] {
        &self.handles
    }

    /// Stored entries of the two Cholesky factors.
    pub fn factor_entries(&self) -> usize {
        self.g_free.stored() + self.h_free.stored()
    }

    /// Step 1 only: the scale-free construction for these handle positions.
    pub fn scale_free(&self, targets: &[DVec2]) -> Result<Vec<DVec2>, MorphError> {
        self.check_targets(targets)?;
        let n_free = self.h_free.dim();
        let mut rhs = vec![0.0; 2 * n_free];
        for &(f, slot, block) in &self.g_coupling {
            let q = targets[slot];
            rhs[2 * f] -= block[0][0] * q.x + block[0][1] * q.y;
            rhs[2 * f + 1] -= block[1][0] * q.x + block[1][1] * q.y;
        }
        self.g_free.solve_in_place(&mut rhs);
        Ok(self.assemble(targets, |f| DVec2::new(rhs[2 * f], rhs[2 * f + 1])))
    }

    /// Both steps: the deformed positions of every vertex with the handles at `targets`.
    pub fn deform(&self, targets: &[DVec2]) -> Result<Vec<DVec2>, MorphError> {
        let intermediate = self.scale_free(targets)?;
        let n_free = self.h_free.dim();
        let mut bx = vec![0.0; n_free];
        let mut by = vec![0.0; n_free];
        for (t, rest) in self.triangles.iter().zip(&self.rest_centred) {
            let idx = t.map(|i| i as usize);
            let q = idx.map(|i| intermediate[i]);
            let centroid = (q[0] + q[1] + q[2]) / 3.0;
            let (mut dot, mut cross) = (0.0f64, 0.0f64);
            for k in 0..3 {
                let qc = q[k] - centroid;
                dot += rest[k].dot(qc);
                cross += rest[k].perp_dot(qc);
            }
            let norm = dot.hypot(cross);
            let rotation = if norm > 0.0 {
                DVec2::new(dot / norm, cross / norm)
            } else {
                DVec2::X
            };
            let fitted = rest.map(|p| rotation.rotate(p));
            for k in 0..3 {
                let (i, j) = (k, (k + 1) % 3);
                // E = |v_a − v_b − (f_a − f_b)|² for edge (a, b) = (idx[i], idx[j]).
                let d = fitted[i] - fitted[j];
                for (a, sign) in [(idx[i], 1.0), (idx[j], -1.0)] {
                    if let Some(fa) = self.free_index[a] {
                        bx[fa] += sign * d.x;
                        by[fa] += sign * d.y;
                    }
                }
            }
        }
        for &(f, slot, w) in &self.h_coupling {
            let q = targets[slot];
            bx[f] -= w * q.x;
            by[f] -= w * q.y;
        }
        self.h_free.solve_in_place(&mut bx);
        self.h_free.solve_in_place(&mut by);
        Ok(self.assemble(targets, |f| DVec2::new(bx[f], by[f])))
    }

    fn check_targets(&self, targets: &[DVec2]) -> Result<(), MorphError> {
        if targets.len() != self.handles.len() {
            return Err(MorphError::Handles(format!(
                "expected {} handle positions, got {}",
                self.handles.len(),
                targets.len()
            )));
        }
        if let Some(k) = targets.iter().position(|t| !t.is_finite()) {
            return Err(MorphError::Handles(format!(
                "handle {k}: position is not finite"
            )));
        }
        Ok(())
    }

    fn assemble(&self, targets: &[DVec2], free: impl Fn(usize) -> DVec2) -> Vec<DVec2> {
        let mut out = self.rest.clone();
        for (v, slot) in self.free_index.iter().enumerate() {
            if let Some(f) = slot {
                out[v] = free(*f);
            }
        }
        for (&h, &q) in self.handles.iter().zip(targets) {
            out[h] = q;
        }
        out
    }
}

/// Per-triangle distortion of a deformation: the singular values σ₁ ≥ σ₂ of the 2×2
/// deformation gradient F = D′ D⁻¹ give max(σ₁, 1/σ₂) (1 for a rigid triangle; infinite
/// for a flipped or collapsed one).
pub fn triangle_distortion(rest: [DVec2; 3], deformed: [DVec2; 3]) -> f64 {
    let (d1, d2) = (rest[1] - rest[0], rest[2] - rest[0]);
    let (e1, e2) = (deformed[1] - deformed[0], deformed[2] - deformed[0]);
    let det = d1.perp_dot(d2);
    if det.abs() <= f64::EPSILON {
        return f64::INFINITY;
    }
    // D⁻¹ = [[d2.y, −d2.x], [−d1.y, d1.x]] / det; F = [e1 e2] D⁻¹.
    let f00 = (e1.x * d2.y - e2.x * d1.y) / det;
    let f01 = (-e1.x * d2.x + e2.x * d1.x) / det;
    let f10 = (e1.y * d2.y - e2.y * d1.y) / det;
    let f11 = (-e1.y * d2.x + e2.y * d1.x) / det;
    let det_f = f00 * f11 - f01 * f10;
    if det_f <= 0.0 {
        return f64::INFINITY;
    }
    let frob2 = f00 * f00 + f01 * f01 + f10 * f10 + f11 * f11;
    let disc = (frob2 * frob2 - 4.0 * det_f * det_f).max(0.0).sqrt();
    let s1 = ((frob2 + disc) * 0.5).sqrt();
    let s2 = det_f / s1;
    s1.max(1.0 / s2)
}
