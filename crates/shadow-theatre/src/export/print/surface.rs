//! Marching tetrahedra on the Freudenthal (Kuhn) split of each lattice cube into six
//! tetrahedra around its main diagonal. The split is the same in every cube, so neighbouring
//! tetrahedra share faces and the zero set of the piecewise-linear interpolant is a closed,
//! embedded 2-manifold whenever no sample is exactly zero and the solid stays off the lattice
//! border: every surface edge lies in one tetrahedron face, which exactly two tetrahedra share.

use super::field::SampledField;
use glam::DVec3;
use std::collections::HashMap;

/// An indexed triangle mesh (counter-clockwise = outward).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// The six tetrahedra of a cube as corner bit masks (bit 0 = +x, 1 = +y, 2 = +z): paths
/// 000 → e_a → e_a + e_b → 111 over the permutations (a, b, c).
const TETS: [[u8; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

struct Builder<'a> {
    field: &'a SampledField,
    vertex_of_edge: HashMap<(u32, u32), u32>,
    mesh: TriMesh,
    /// The lattice edge (end points) each vertex lies on.
    edges: Vec<[DVec3; 2]>,
}

impl Builder<'_> {
    /// The surface vertex on lattice edge (p, q), created once.
    fn vertex(&mut self, p: usize, q: usize) -> u32 {
        let key = (p.min(q) as u32, p.max(q) as u32);
        if let Some(&v) = self.vertex_of_edge.get(&key) {
            return v;
        }
        let l = &self.field.lattice;
        let (vp, vq) = (
            f64::from(self.field.values[p]),
            f64::from(self.field.values[q]),
        );
        // Kept off the lattice points so no two surface vertices nearly coincide; any point
        // strictly inside the edges keeps the pieces embedded and consistently oriented.
        let t = (vp / (vp - vq)).clamp(0.02, 0.98);
        let [a, b, c] = l.coords(p);
        let [d, e, f] = l.coords(q);
        let pp = l.point(a, b, c);
        let pq = l.point(d, e, f);
        let v = self.mesh.positions.len() as u32;
        self.mesh.positions.push(pp + (pq - pp) * t);
        self.edges.push([pp, pq]);
        self.vertex_of_edge.insert(key, v);
        v
    }

    /// Adds triangle (a, b, c) facing away from `inside_to_outside`.
    fn triangle(&mut self, mut t: [u32; 3], inside_to_outside: DVec3) {
        let p = |i: u32| self.mesh.positions[i as usize];
        let n = (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
        if n.dot(inside_to_outside) < 0.0 {
            t.swap(1, 2);
        }
        self.mesh.triangles.push(t);
    }

    fn tetrahedron(&mut self, corners: [usize; 4]) {
        let l = &self.field.lattice;
        let inside: Vec<usize> = corners
            .iter()
            .copied()
            .filter(|&c| self.field.values[c] > 0.0)
            .collect();
        let outside: Vec<usize> = corners
            .iter()
            .copied()
            .filter(|&c| self.field.values[c] <= 0.0)
            .collect();
        if inside.is_empty() || outside.is_empty() {
            return;
        }
        let centre = |s: &[usize]| {
            s.iter()
                .map(|&c| {
                    let [i, j, k] = l.coords(c);
                    l.point(i, j, k)
                })
                .sum::<DVec3>()
                / s.len() as f64
        };
        let dir = centre(&outside) - centre(&inside);
        match (inside.as_slice(), outside.as_slice()) {
            (&[a], &[b, c, d]) | (&[b, c, d], &[a]) => {
                let t = [self.vertex(a, b), self.vertex(a, c), self.vertex(a, d)];
                self.triangle(t, dir);
            }
            (&[a, b], &[c, d]) => {
                // The quad ac – ad – bd – bc, split along ac – bd.
                let (ac, ad, bd, bc) = (
                    self.vertex(a, c),
                    self.vertex(a, d),
                    self.vertex(b, d),
                    self.vertex(b, c),
                );
                self.triangle([ac, ad, bd], dir);
                self.triangle([ac, bd, bc], dir);
            }
            _ => {}
        }
    }
}

/// The zero set of `field` as a closed triangle mesh, oriented with normals pointing from
/// positive (inside) to negative samples.
pub fn marching_tetrahedra(field: &SampledField) -> TriMesh {
    marching_tetrahedra_with_edges(field).0
}

/// [`marching_tetrahedra`] plus, per vertex, the lattice edge it lies on.
pub fn marching_tetrahedra_with_edges(field: &SampledField) -> (TriMesh, Vec<[DVec3; 2]>) {
    let l = &field.lattice;
    let [nx, ny, nz] = l.dims;
    let mut b = Builder {
        field,
        vertex_of_edge: HashMap::new(),
        mesh: TriMesh::default(),
        edges: Vec::new(),
    };
    if nx < 2 || ny < 2 || nz < 2 {
        return (b.mesh, b.edges);
    }
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let corner = |m: u8| {
                    l.index(
                        i + usize::from(m & 1),
                        j + usize::from((m >> 1) & 1),
                        k + usize::from((m >> 2) & 1),
                    )
                };
                let cube: [usize; 8] = std::array::from_fn(|m| corner(m as u8));
                let positive = cube.iter().filter(|&&c| field.values[c] > 0.0).count();
                if positive == 0 || positive == 8 {
                    continue;
                }
                for tet in TETS {
                    b.tetrahedron(tet.map(|m| cube[m as usize]));
                }
            }
        }
    }
    (b.mesh, b.edges)
}

/// Taubin smoothing (λ = 0.5, μ = −0.53 per iteration) of the surface's normal wiggles, with
/// each vertex kept on its own lattice edge (between 2 % and 98 % of it): a vertex moves along
/// its edge to the plane through its umbrella-smoothed position normal to its vertex normal.
/// Vertices anywhere strictly inside their edges keep the marching-tetrahedra surface closed,
/// consistently oriented and embedded, so smoothing cannot break the print. Vertices where
/// `locked(position)` holds stay put (sharp features such as the plate).
pub fn smooth_along_edges(
    mesh: &mut TriMesh,
    edges: &[[DVec3; 2]],
    iterations: usize,
    locked: impl Fn(DVec3) -> bool,
) {
    let n = mesh.positions.len();
    if edges.len() != n {
        return;
    }
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in &mesh.triangles {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if let Some(list) = neighbours.get_mut(a as usize)
                && !list.contains(&b)
            {
                list.push(b);
            }
            if let Some(list) = neighbours.get_mut(b as usize)
                && !list.contains(&a)
            {
                list.push(a);
            }
        }
    }
    let fixed: Vec<bool> = mesh.positions.iter().map(|&p| locked(p)).collect();
    let mut param: Vec<f64> = (0..n)
        .map(|v| {
            let [p, q] = edges[v];
            (mesh.positions[v] - p).dot(q - p) / (q - p).length_squared().max(1e-300)
        })
        .collect();
    for step in 0..2 * iterations {
        let factor = if step % 2 == 0 { 0.5 } else { -0.53 };
        let mut normals = vec![DVec3::ZERO; n];
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            let f = (b - a).cross(c - a);
            for &i in t {
                normals[i as usize] += f;
            }
        }
        let next: Vec<f64> = (0..n)
            .map(|v| {
                let list = &neighbours[v];
                let normal = normals[v].normalize_or_zero();
                let [p, q] = edges[v];
                let dir = q - p;
                let along = normal.dot(dir);
                if fixed[v] || list.is_empty() || along.abs() < 0.2 * dir.length() {
                    return param[v];
                }
                let mean = list
                    .iter()
                    .map(|&u| mesh.positions[u as usize])
                    .sum::<DVec3>()
                    / list.len() as f64;
                let offset = normal.dot(mean - mesh.positions[v]) * factor;
                (param[v] + offset / along).clamp(0.02, 0.98)
            })
            .collect();
        param = next;
        for v in 0..n {
            let [p, q] = edges[v];
            mesh.positions[v] = p + (q - p) * param[v];
        }
    }
}
