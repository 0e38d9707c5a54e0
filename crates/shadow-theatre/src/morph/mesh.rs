//! The consistent interior triangulation of a target shape (thesis §3.4.1, Alg. 1): the
//! largest component's marching-squares loops simplified by Douglas–Peucker, meshed by a
//! constrained Delaunay triangulation with Ruppert-style Steiner points (angle and area
//! bounds), keeping only the triangles inside the shape.

use super::MorphError;
use glam::DVec2;
use serde::{Deserialize, Serialize};
use shadow_raster::target::{ContourKind, Mask, extract_contours};
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation as _,
};
use std::collections::{HashMap, HashSet};

/// How to mesh a silhouette.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshOptions {
    /// Douglas–Peucker tolerance for the boundary polygon, pixels.
    pub simplify_tolerance: f64,
    /// Largest triangle area allowed by the refinement, square pixels.
    pub max_triangle_area: f64,
    /// Smallest interior angle the refinement aims for, degrees.
    pub min_angle_deg: f64,
    /// Holes whose simplified polygon encloses less area (square pixels) are filled.
    pub min_hole_area: f64,
}

impl Default for MeshOptions {
    fn default() -> Self {
        Self {
            simplify_tolerance: 1.0,
            max_triangle_area: 40.0,
            min_angle_deg: 25.0,
            min_hole_area: 6.0,
        }
    }
}

/// A triangle mesh of a shape in pixel coordinates (x right, y down; pixel (x, y) covers
/// [x, x+1] × [y, y+1]). Every triangle `[a, b, c]` has positive `(b − a) × (c − a)` at rest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Triangulation {
    pub vertices: Vec<DVec2>,
    pub triangles: Vec<[u32; 3]>,
}

/// Mesh statistics.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MeshStats {
    pub vertices: usize,
    pub triangles: usize,
    pub boundary_vertices: usize,
    pub holes: usize,
    pub min_angle_deg: f64,
    pub area: f64,
}

impl Triangulation {
    /// Meshes the largest 8-connected component of `mask` (holes kept).
    pub fn from_mask(mask: &Mask, options: &MeshOptions) -> Result<Self, MorphError> {
        let (labels, count) = mask.components();
        if count == 0 {
            return Err(MorphError::EmptyShape);
        }
        let mut sizes = vec![0u64; count as usize];
        for &l in &labels {
            if l > 0 {
                sizes[(l - 1) as usize] += 1;
            }
        }
        let largest = (0..count as usize)
            .max_by_key(|&c| (sizes[c], std::cmp::Reverse(c)))
            .unwrap_or(0) as u32;
        let component = Mask {
            width: mask.width,
            height: mask.height,
            data: labels.iter().map(|&l| l == largest + 1).collect(),
        };
        let contours = extract_contours(&component, 0.5);
        let mut loops: Vec<Vec<DVec2>> = Vec::new();
        for contour in &contours {
            let points: Vec<DVec2> = contour
                .samples
                .iter()
                .map(|s| DVec2::new(f64::from(s.position.x), f64::from(s.position.y)))
                .collect();
            let simplified = simplify_closed(&points, options.simplify_tolerance.max(0.0));
            if simplified.len() < 3 {
                continue;
            }
            let area = polygon_area(&simplified).abs();
            if contour.kind == ContourKind::Hole && area < options.min_hole_area {
                continue;
            }
            if contour.kind == ContourKind::Outer && area < 1.0 {
                continue;
            }
            loops.push(simplified);
        }
        if loops.is_empty() {
            return Err(MorphError::EmptyShape);
        }
        triangulate_loops(&loops, options)
    }

    pub fn stats(&self) -> MeshStats {
        let mut edge_count: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edge_count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        let mut boundary: HashSet<u32> = HashSet::new();
        for (&(a, b), &c) in &edge_count {
            if c == 1 {
                boundary.insert(a);
                boundary.insert(b);
            }
        }
        // Euler: V − E + F = 1 − holes for a disc with holes (F without the outer face).
        let euler =
            self.vertices.len() as i64 - edge_count.len() as i64 + self.triangles.len() as i64;
        let min_angle = self
            .triangles
            .iter()
            .map(|t| triangle_min_angle(self.corners(t)))
            .fold(f64::INFINITY, f64::min);
        MeshStats {
            vertices: self.vertices.len(),
            triangles: self.triangles.len(),
            boundary_vertices: boundary.len(),
            holes: (1 - euler).max(0) as usize,
            min_angle_deg: min_angle.to_degrees(),
            area: self.area_with(&self.vertices),
        }
    }

    /// The three rest corner positions of a triangle (the origin for an index out of range).
    pub fn corners(&self, t: &[u32; 3]) -> [DVec2; 3] {
        t.map(|i| self.vertices.get(i as usize).copied().unwrap_or_default())
    }

    /// Signed area of the mesh with these vertex positions (positive at rest).
    pub fn area_with(&self, vertices: &[DVec2]) -> f64 {
        self.triangles
            .iter()
            .filter_map(|t| {
                let [a, b, c] = [t[0], t[1], t[2]].map(|i| vertices.get(i as usize).copied());
                Some(0.5 * (b? - a?).perp_dot(c? - a?))
            })
            .sum()
    }

    /// Index of the vertex nearest to `p` and its distance.
    pub fn nearest_vertex(&self, p: DVec2) -> Option<(usize, f64)> {
        self.vertices
            .iter()
            .enumerate()
            .map(|(i, v)| (i, v.distance(p)))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
    }

    /// Checks that every index is in range; used on data read from files.
    pub(crate) fn validate(&self) -> Result<(), String> {
        let n = self.vertices.len();
        for (k, t) in self.triangles.iter().enumerate() {
            if let Some(bad) = t.iter().find(|&&i| i as usize >= n) {
                return Err(format!(
                    "triangles[{k}]: vertex index {bad} out of range (0..{n})"
                ));
            }
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(format!("triangles[{k}]: repeated vertex index {t:?}"));
            }
        }
        if let Some(k) = self.vertices.iter().position(|v| !v.is_finite()) {
            return Err(format!("rest_vertices[{k}]: not a finite position"));
        }
        Ok(())
    }
}

fn triangulate_loops(
    loops: &[Vec<DVec2>],
    options: &MeshOptions,
) -> Result<Triangulation, MorphError> {
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::new();
    for polygon in loops {
        let mut handles = Vec::with_capacity(polygon.len());
        for p in polygon {
            let h = cdt
                .insert(Point2::new(p.x, p.y))
                .map_err(|e| MorphError::Triangulation(format!("inserting {p}: {e:?}")))?;
            handles.push(h);
        }
        for k in 0..handles.len() {
            let (a, b) = (handles[k], handles[(k + 1) % handles.len()]);
            if a != b {
                cdt.add_constraint_and_split(a, b, |p| p);
            }
        }
    }
    let base = cdt.num_vertices();
    let params = RefinementParameters::<f64>::new()
        .with_angle_limit(AngleLimit::from_deg(options.min_angle_deg.clamp(0.0, 33.0)))
        .with_max_allowed_area(options.max_triangle_area.max(1.0))
        .with_min_required_area(0.25)
        .with_max_additional_vertices(base * 10 + 20_000)
        .exclude_outer_faces(true);
    let result = cdt.refine(params);
    let excluded: HashSet<usize> = result.excluded_faces.iter().map(|f| f.index()).collect();
    let mut triangles: Vec<[usize; 3]> = Vec::new();
    for face in cdt.inner_faces() {
        if excluded.contains(&face.fix().index()) {
            continue;
        }
        let v = face.vertices().map(|v| v.fix().index());
        triangles.push(v);
    }
    let positions: Vec<DVec2> = cdt
        .vertices()
        .map(|v| {
            let p = v.position();
            DVec2::new(p.x, p.y)
        })
        .collect();
    let triangles = largest_edge_connected(&triangles);
    if triangles.is_empty() {
        return Err(MorphError::Triangulation(
            "no triangle inside the shape".into(),
        ));
    }
    // Compact the vertex indices in first-use order and orient every triangle positively.
    let mut remap: HashMap<usize, u32> = HashMap::new();
    let mut vertices = Vec::new();
    let mut out = Vec::with_capacity(triangles.len());
    for t in triangles {
        let mut idx = [0u32; 3];
        for (k, &v) in t.iter().enumerate() {
            idx[k] = *remap.entry(v).or_insert_with(|| {
                vertices.push(positions[v]);
                (vertices.len() - 1) as u32
            });
        }
        let [a, b, c] = idx.map(|i| vertices[i as usize]);
        if (b - a).perp_dot(c - a) < 0.0 {
            idx.swap(1, 2);
        }
        out.push(idx);
    }
    Ok(Triangulation {
        vertices,
        triangles: out,
    })
}

/// Keeps the largest set of triangles connected through shared edges (a pinch at one vertex
/// would let a part rotate freely in the ARAP step).
fn largest_edge_connected(triangles: &[[usize; 3]]) -> Vec<[usize; 3]> {
    let mut by_edge: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (k, t) in triangles.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(k);
        }
    }
    let mut label = vec![usize::MAX; triangles.len()];
    let mut best = (0usize, 0usize);
    let mut next = 0usize;
    for start in 0..triangles.len() {
        if label[start] != usize::MAX {
            continue;
        }
        let mut size = 0;
        let mut stack = vec![start];
        label[start] = next;
        while let Some(k) = stack.pop() {
            size += 1;
            let t = triangles[k];
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                for &m in by_edge.get(&(a.min(b), a.max(b))).into_iter().flatten() {
                    if label[m] == usize::MAX {
                        label[m] = next;
                        stack.push(m);
                    }
                }
            }
        }
        if size > best.1 {
            best = (next, size);
        }
        next += 1;
    }
    triangles
        .iter()
        .zip(&label)
        .filter(|(_, l)| **l == best.0)
        .map(|(t, _)| *t)
        .collect()
}

/// Douglas–Peucker on a closed loop: split at the first point and the point farthest from it.
pub(crate) fn simplify_closed(points: &[DVec2], tolerance: f64) -> Vec<DVec2> {
    let n = points.len();
    if n < 4 {
        return points.to_vec();
    }
    let far = (1..n)
        .max_by(|&a, &b| {
            points[a]
                .distance_squared(points[0])
                .total_cmp(&points[b].distance_squared(points[0]))
        })
        .unwrap_or(n / 2);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[far] = true;
    let mut chain: Vec<DVec2> = points.to_vec();
    chain.push(points[0]);
    let mut keep_chain = keep.clone();
    keep_chain.push(true);
    douglas_peucker(&chain, 0, far, tolerance, &mut keep_chain);
    douglas_peucker(&chain, far, n, tolerance, &mut keep_chain);
    (0..n)
        .filter(|&i| keep_chain[i])
        .map(|i| points[i])
        .collect()
}

fn douglas_peucker(points: &[DVec2], first: usize, last: usize, tolerance: f64, keep: &mut [bool]) {
    let mut stack = vec![(first, last)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (points[a], points[b]);
        let (mut worst, mut worst_d) = (a, -1.0);
        for (i, &p) in points.iter().enumerate().take(b).skip(a + 1) {
            let d = segment_distance(p, pa, pb);
            if d > worst_d {
                worst = i;
                worst_d = d;
            }
        }
        if worst_d > tolerance {
            keep[worst] = true;
            stack.push((a, worst));
            stack.push((worst, b));
        }
    }
}

fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let len2 = d.length_squared();
    if len2 <= 0.0 {
        return p.distance(a);
    }
    let t = ((p - a).dot(d) / len2).clamp(0.0, 1.0);
    p.distance(a + d * t)
}

/// Signed area of a closed polygon (shoelace).
pub(crate) fn polygon_area(points: &[DVec2]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| points[i].perp_dot(points[(i + 1) % n]))
        .sum::<f64>()
        * 0.5
}

/// Smallest interior angle of a triangle, radians.
pub(crate) fn triangle_min_angle([a, b, c]: [DVec2; 3]) -> f64 {
    let angle = |p: DVec2, q: DVec2, r: DVec2| {
        let (u, v) = (q - p, r - p);
        u.perp_dot(v).abs().atan2(u.dot(v))
    };
    angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b))
}
