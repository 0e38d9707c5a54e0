//! Printable model of a solution (thesis §3.5.3): the posed skinned bodies fused with a ground
//! plate and thickened foot supports into ONE closed 2-manifold.
//!
//! The union of the bodies (winding number ≥ 1, which also removes the self-overlaps linear
//! blend skinning leaves at bent joints), the plate box and frusta under the feet is sampled on
//! a lattice of `voxel_mm` at print scale; stray fragments are dropped and cavities filled; the
//! surface is extracted by marching tetrahedra, which is closed, consistently oriented and free
//! of self-intersections by construction. Output units: millimetres at print scale, Y up, the
//! plate's bottom at `y = 0` and its top at the stage floor.

pub mod check;
pub mod field;
pub mod surface;

use super::{ExportError, ShadowSolution, invalid};
pub use check::{MeshStats, encode_obj, encode_stl, mesh_stats, self_intersections};
use field::{Lattice, SampledField, box_sdf, frustum_sdf};
use glam::DVec3;
use skeleton::mesh::SkinnedMesh;
use std::path::Path;
pub use surface::{
    TriMesh, marching_tetrahedra, marching_tetrahedra_with_edges, smooth_along_edges,
};

/// Print settings. Lengths ending in `_mm` are at print scale.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PrintOptions {
    /// Model size / stage size (0.1 = 1:10).
    pub scale: f64,
    /// Lattice spacing.
    pub voxel_mm: f64,
    pub plate_thickness_mm: f64,
    /// Plate overhang around the feet.
    pub plate_margin_mm: f64,
    /// Foot support radius where it meets the foot joint and where it meets the plate.
    pub support_top_radius_mm: f64,
    pub support_bottom_radius_mm: f64,
    /// Foot joints higher than this above the floor (stage metres) get no support, except
    /// each actor's lowest one.
    pub support_max_height_m: f64,
    /// Taubin smoothing iterations, each vertex kept on its lattice edge (0 = none).
    pub smoothing_iterations: usize,
}

impl Default for PrintOptions {
    fn default() -> Self {
        Self {
            scale: 0.1,
            voxel_mm: 0.5,
            plate_thickness_mm: 3.0,
            plate_margin_mm: 6.0,
            support_top_radius_mm: 2.5,
            support_bottom_radius_mm: 4.0,
            support_max_height_m: 0.25,
            smoothing_iterations: 3,
        }
    }
}

/// What [`build_print_mesh`] made.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PrintReport {
    pub options: PrintOptions,
    pub stats: MeshStats,
    /// Lattice points per axis.
    pub lattice: [usize; 3],
    pub plate_min_mm: [f64; 3],
    pub plate_max_mm: [f64; 3],
    /// Lowest skinned body vertex (before fusion), print mm; the plate top is the floor.
    pub bodies_min_y_mm: f64,
    /// Foot supports: (actor, joint name, top point in print mm).
    pub supports: Vec<(usize, String, [f64; 3])>,
    /// Solid lattice points dropped as fragments not connected to the model (e.g. fingers
    /// thinner than the lattice).
    pub dropped_points: usize,
    /// Empty lattice points filled as enclosed cavities.
    pub filled_points: usize,
}

/// Output format, from the file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PrintFormat {
    Stl,
    Obj,
}

impl PrintFormat {
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Some(Self::Stl),
            "obj" => Some(Self::Obj),
            _ => None,
        }
    }
}

const FOOT_JOINTS: [&str; 4] = ["LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"];

fn check_options(file: &str, o: &PrintOptions) -> Result<(), ExportError> {
    let fields = [
        ("scale", o.scale, false),
        ("voxel_mm", o.voxel_mm, false),
        ("plate_thickness_mm", o.plate_thickness_mm, false),
        ("plate_margin_mm", o.plate_margin_mm, true),
        ("support_top_radius_mm", o.support_top_radius_mm, false),
        (
            "support_bottom_radius_mm",
            o.support_bottom_radius_mm,
            false,
        ),
        ("support_max_height_m", o.support_max_height_m, true),
    ];
    for (name, v, zero_ok) in fields {
        if !(v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0))) {
            let expected = if zero_ok {
                "a finite number ≥ 0"
            } else {
                "a positive finite number"
            };
            return Err(invalid(
                file,
                format!("print options: {name}"),
                format!("{expected}, found {v}"),
            ));
        }
    }
    Ok(())
}

/// Samples the union of bodies, plate and supports and extracts one closed surface.
pub fn build_print_mesh(
    body: &SkinnedMesh,
    solution: &ShadowSolution,
    options: &PrintOptions,
) -> Result<(TriMesh, PrintReport), ExportError> {
    let file = "solution";
    check_options(file, options)?;
    super::check_sequence(file, body, std::slice::from_ref(solution))?;
    let floor = f64::from(solution.stage.floor_height);
    let mm = options.scale * 1000.0;
    let t = options.plate_thickness_mm;

    // Posed bodies and foot joints in stage metres.
    let mut world_triangles = Vec::new();
    let mut feet: Vec<(usize, String, DVec3)> = Vec::new();
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    let mut foot_lo = DVec3::INFINITY;
    let mut foot_hi = DVec3::NEG_INFINITY;
    for (a, actor) in solution.actors.iter().enumerate() {
        let joints = super::actor_world_from_joint(body, actor);
        let verts: Vec<DVec3> = skeleton::skinning::skin(body, &joints)
            .iter()
            .map(|v| v.as_dvec3())
            .collect();
        for &v in &verts {
            lo = lo.min(v);
            hi = hi.max(v);
            if v.y < floor + 0.1 {
                foot_lo = foot_lo.min(v);
                foot_hi = foot_hi.max(v);
            }
        }
        for tri in body.indices.chunks_exact(3) {
            if let (Some(&p), Some(&q), Some(&r)) = (
                verts.get(tri[0] as usize),
                verts.get(tri[1] as usize),
                verts.get(tri[2] as usize),
            ) {
                world_triangles.push([p, q, r]);
            }
        }
        let mut actor_feet: Vec<(String, DVec3)> = FOOT_JOINTS
            .iter()
            .filter_map(|name| {
                let j = body.skeleton.find(name)?;
                Some((name.to_string(), joints.get(j)?.translation))
            })
            .collect();
        actor_feet.sort_by(|p, q| p.1.y.total_cmp(&q.1.y));
        for (k, (name, p)) in actor_feet.into_iter().enumerate() {
            if k == 0 || p.y - floor <= options.support_max_height_m {
                feet.push((a, name, p));
            }
        }
    }
    if !lo.is_finite() {
        return Err(invalid(file, "actors", "posed bodies with finite vertices"));
    }
    for (_, _, p) in &feet {
        foot_lo = foot_lo.min(*p);
        foot_hi = foot_hi.max(*p);
    }
    if !foot_lo.is_finite() {
        (foot_lo, foot_hi) = (lo, hi);
    }
    // Print frame: centre of the feet's footprint at the floor → (0, t, 0), in millimetres.
    let anchor = DVec3::new(
        (foot_lo.x + foot_hi.x) * 0.5,
        floor,
        (foot_lo.z + foot_hi.z) * 0.5,
    );
    let to_print = |p: DVec3| (p - anchor) * mm + DVec3::new(0.0, t, 0.0);
    let print_triangles: Vec<[DVec3; 3]> = world_triangles
        .iter()
        .map(|tri| tri.map(to_print))
        .collect();
    let bodies_lo = to_print(lo);
    let bodies_hi = to_print(hi);
    let margin = options.plate_margin_mm;
    let plate_lo = DVec3::new(
        to_print(foot_lo).x - margin,
        0.0,
        to_print(foot_lo).z - margin,
    );
    let plate_hi = DVec3::new(
        to_print(foot_hi).x + margin,
        t,
        to_print(foot_hi).z + margin,
    );
    let supports: Vec<(usize, String, DVec3)> = feet
        .into_iter()
        .map(|(a, n, p)| (a, n, to_print(p)))
        .collect();

    // Lattice: y = 0 halfway between two layers; two empty layers of padding everywhere.
    let h = options.voxel_mm;
    let model_lo = bodies_lo.min(plate_lo);
    let model_hi = bodies_hi.max(plate_hi);
    let below = (-model_lo.y / h).ceil().max(0.0) * h;
    let origin = DVec3::new(model_lo.x - 2.0 * h, -2.5 * h - below, model_lo.z - 2.0 * h);
    let dims = [0, 1, 2].map(|a| ((model_hi[a] - origin[a]) / h).ceil() as usize + 3);
    let points = dims.iter().map(|&d| d as f64).product::<f64>();
    if points > 40e6 {
        return Err(invalid(
            file,
            "print options: voxel_mm",
            format!("a lattice under 40 M points; {h} mm needs {points:.0} (raise voxel_mm)"),
        ));
    }
    let lattice = Lattice { origin, h, dims };
    let mut field = SampledField::empty(lattice.clone());
    field.union_triangles(&print_triangles);
    field.union_sdf(plate_lo, plate_hi, |p| box_sdf(p, plate_lo, plate_hi));
    let (r0, r1) = (
        options.support_bottom_radius_mm,
        options.support_top_radius_mm,
    );
    for (_, _, top) in &supports {
        let y0 = t * 0.5;
        let y1 = top.y.max(t + r1);
        let r = r0.max(r1);
        let lo = DVec3::new(top.x - r, y0, top.z - r);
        let hi = DVec3::new(top.x + r, y1, top.z + r);
        field.union_sdf(lo, hi, |p| frustum_sdf(p, *top, y0, y1, r0, r1));
    }
    let (dropped, filled) = field.keep_largest_solid();
    let (mut mesh, edges) = marching_tetrahedra_with_edges(&field);
    // The plate and the supports' feet come from exact distances and have sharp rims: only
    // the bodies above them are smoothed.
    let locked = |p: DVec3| p.y < t + 2.0 * h;
    smooth_along_edges(&mut mesh, &edges, options.smoothing_iterations, locked);
    let stats = mesh_stats(&mesh.positions, &mesh.triangles);
    let report = PrintReport {
        options: options.clone(),
        stats,
        lattice: dims,
        plate_min_mm: plate_lo.to_array(),
        plate_max_mm: plate_hi.to_array(),
        bodies_min_y_mm: bodies_lo.y,
        supports: supports
            .into_iter()
            .map(|(a, n, p)| (a, n, p.to_array()))
            .collect(),
        dropped_points: dropped,
        filled_points: filled,
    };
    Ok((mesh, report))
}

/// Builds the print mesh of `solution` and writes it as binary STL or OBJ (by `path`'s
/// extension), atomically; returns the report.
pub fn export_print(
    path: &Path,
    body: &SkinnedMesh,
    solution: &ShadowSolution,
    options: &PrintOptions,
) -> Result<PrintReport, ExportError> {
    let file = path.display().to_string();
    let format = PrintFormat::from_path(path)
        .ok_or_else(|| invalid(&file, "extension", "a .stl or .obj output path"))?;
    let (mesh, report) = build_print_mesh(body, solution, options)?;
    if !report.stats.is_closed_manifold() {
        return Err(invalid(
            &file,
            "print mesh",
            format!(
                "a closed manifold, found {} bad edges",
                report.stats.bad_edges
            ),
        ));
    }
    let note = format!(
        "choreo shadow print, mm, Y up, scale {}, voxel {} mm",
        options.scale, options.voxel_mm
    );
    let bytes = match format {
        PrintFormat::Stl => encode_stl(&mesh, &note),
        PrintFormat::Obj => encode_obj(&mesh, &note).into_bytes(),
    };
    skeleton::atomic::write_atomic(path, &bytes)
        .map_err(|source| ExportError::Write { file, source })?;
    Ok(report)
}
