//! Printability checks of a triangle mesh and STL/OBJ encoders.

use super::surface::TriMesh;
use glam::DVec3;
use std::collections::HashMap;
use std::fmt::Write as _;

/// Topology and size of a triangle mesh.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MeshStats {
    pub vertices: usize,
    pub triangles: usize,
    pub edges: usize,
    /// Directed edges used by more than one triangle, or whose reverse no triangle uses (0 for
    /// a closed, consistently oriented 2-manifold).
    pub bad_edges: usize,
    /// Connected components (by shared vertices).
    pub components: usize,
    /// `V − E + F` (2 per genus-0 closed component).
    pub euler_characteristic: i64,
    /// Signed volume by the divergence theorem, `Σ a·(b×c)/6` (positive when outward).
    pub volume: f64,
    pub surface_area: f64,
    pub bbox_min: [f64; 3],
    pub bbox_max: [f64; 3],
}

impl MeshStats {
    pub fn is_closed_manifold(&self) -> bool {
        self.bad_edges == 0 && self.triangles > 0
    }
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

/// Computes [`MeshStats`] of `positions` / `triangles` (indices out of range count as bad edges).
pub fn mesh_stats(positions: &[DVec3], triangles: &[[u32; 3]]) -> MeshStats {
    let n = positions.len();
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(triangles.len() * 3);
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let (mut volume, mut area) = (0.0, 0.0);
    let mut bad = 0;
    for t in triangles {
        if t.iter().any(|&i| i as usize >= n) {
            bad += 3;
            continue;
        }
        for e in 0..3 {
            *directed.entry((t[e], t[(e + 1) % 3])).or_insert(0) += 1;
        }
        let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[1]));
        parent[a as usize] = b;
        let (b, c) = (find(&mut parent, t[1]), find(&mut parent, t[2]));
        parent[b as usize] = c;
        let [p, q, r] = t.map(|i| positions[i as usize]);
        volume += p.dot(q.cross(r)) / 6.0;
        area += (q - p).cross(r - p).length() * 0.5;
    }
    for (&(a, b), &count) in &directed {
        if count != 1 || directed.get(&(b, a)) != Some(&1) {
            bad += 1;
        }
    }
    let mut used = vec![false; n];
    for t in triangles.iter().flatten() {
        if let Some(u) = used.get_mut(*t as usize) {
            *u = true;
        }
    }
    let mut roots = std::collections::HashSet::new();
    for v in 0..n as u32 {
        if used[v as usize] {
            roots.insert(find(&mut parent, v));
        }
    }
    let mut undirected = std::collections::HashSet::new();
    for &(a, b) in directed.keys() {
        undirected.insert((a.min(b), a.max(b)));
    }
    let vertices = used.iter().filter(|&&u| u).count();
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    for (p, _) in positions.iter().zip(&used).filter(|(_, u)| **u) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    MeshStats {
        vertices,
        triangles: triangles.len(),
        edges: undirected.len(),
        bad_edges: bad,
        components: roots.len(),
        euler_characteristic: vertices as i64 - undirected.len() as i64 + triangles.len() as i64,
        volume,
        surface_area: area,
        bbox_min: lo.to_array(),
        bbox_max: hi.to_array(),
    }
}

/// Binary STL: 80-byte header, triangle count, per triangle the unit normal and three corners.
pub fn encode_stl(mesh: &TriMesh, header: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(84 + 50 * mesh.triangles.len());
    let mut head = [b' '; 80];
    for (slot, b) in head.iter_mut().zip(header.bytes()) {
        *slot = b;
    }
    out.extend_from_slice(&head);
    out.extend_from_slice(&(mesh.triangles.len() as u32).to_le_bytes());
    let p = |i: u32| mesh.positions.get(i as usize).copied().unwrap_or_default();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(p);
        let n = (b - a).cross(c - a).normalize_or_zero();
        for v in [n, a, b, c] {
            for x in v.to_array() {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&0u16.to_le_bytes());
    }
    out
}

/// Wavefront OBJ text (`v` lines then 1-based `f` lines).
pub fn encode_obj(mesh: &TriMesh, comment: &str) -> String {
    let mut out = String::with_capacity(40 * (mesh.positions.len() + mesh.triangles.len()));
    for line in comment.lines() {
        let _ = writeln!(out, "# {line}");
    }
    for p in &mesh.positions {
        let _ = writeln!(out, "v {:.4} {:.4} {:.4}", p.x, p.y, p.z);
    }
    for t in &mesh.triangles {
        let _ = writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    out
}

/// Whether segment `p`–`q` crosses the interior of triangle `t` (Möller–Trumbore, with a small
/// relative margin so touching at shared geometry does not count).
fn segment_crosses(p: DVec3, q: DVec3, t: [DVec3; 3]) -> bool {
    let d = q - p;
    let (e1, e2) = (t[1] - t[0], t[2] - t[0]);
    let s = d.cross(e2);
    let det = e1.dot(s);
    let scale = e1.length() * e2.length() * d.length();
    if det.abs() <= 1e-12 * scale {
        return false;
    }
    let o = p - t[0];
    let u = o.dot(s) / det;
    let r = o.cross(e1);
    let v = d.dot(r) / det;
    let w = e2.dot(r) / det;
    let eps = 1e-9;
    u > eps && v > eps && u + v < 1.0 - eps && w > eps && w < 1.0 - eps
}

/// Pairs of triangles sharing no vertex where an edge of one crosses the other (a
/// self-intersection), found through a uniform grid of triangle bounding boxes. Coplanar
/// overlaps are not detected.
pub fn self_intersections(positions: &[DVec3], triangles: &[[u32; 3]]) -> usize {
    let corners = |t: &[u32; 3]| -> Option<[DVec3; 3]> {
        let g = |i: u32| positions.get(i as usize).copied();
        Some([g(t[0])?, g(t[1])?, g(t[2])?])
    };
    let tris: Vec<Option<[DVec3; 3]>> = triangles.iter().map(corners).collect();
    let mean_edge = tris
        .iter()
        .flatten()
        .map(|t| (t[1] - t[0]).length())
        .sum::<f64>()
        / tris.len().max(1) as f64;
    let cell = (2.0 * mean_edge).max(1e-9);
    let key = |p: DVec3| (p / cell).floor().as_i64vec3().to_array();
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for (i, t) in tris.iter().enumerate() {
        let Some(t) = t else { continue };
        let lo = key(t[0].min(t[1]).min(t[2]));
        let hi = key(t[0].max(t[1]).max(t[2]));
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    grid.entry([x, y, z]).or_default().push(i as u32);
                }
            }
        }
    }
    let mut pairs = std::collections::HashSet::new();
    for list in grid.values() {
        for (n, &a) in list.iter().enumerate() {
            for &b in &list[n + 1..] {
                let (ta, tb) = (triangles[a as usize], triangles[b as usize]);
                if ta.iter().any(|v| tb.contains(v)) {
                    continue;
                }
                let (Some(pa), Some(pb)) = (tris[a as usize], tris[b as usize]) else {
                    continue;
                };
                let lo = pa[0].min(pa[1]).min(pa[2]).max(pb[0].min(pb[1]).min(pb[2]));
                let hi = pa[0].max(pa[1]).max(pa[2]).min(pb[0].max(pb[1]).max(pb[2]));
                if lo.cmpgt(hi).any() {
                    continue;
                }
                let crosses = (0..3).any(|e| {
                    segment_crosses(pa[e], pa[(e + 1) % 3], pb)
                        || segment_crosses(pb[e], pb[(e + 1) % 3], pa)
                });
                if crosses {
                    pairs.insert((a.min(b), a.max(b)));
                }
            }
        }
    }
    pairs.len()
}
