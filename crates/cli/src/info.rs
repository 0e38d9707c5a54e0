//! `choreo info`: what a motion or mesh file holds.

use crate::motion_io::{LoadedMotion, extension, load_motion};
use anyhow::Result;
use glam::DVec3;
use serde::Serialize;
use skeleton::convention::{Convention, metres_per_unit};
use skeleton::{ForwardKinematics, RigidTransform};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct InfoArgs {
    /// A .bvh, .amc, .gltf or .glb file.
    pub file: PathBuf,
    /// Skeleton file for an .amc (default: `<subject>.asf` beside it).
    #[arg(long)]
    pub asf: Option<PathBuf>,
    /// Override the frame rate stated by the file.
    #[arg(long)]
    pub fps: Option<f64>,
    /// Print a machine-readable JSON summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct MotionInfo {
    file: String,
    kind: &'static str,
    joints: usize,
    joint_names: Vec<String>,
    convention: String,
    frames: usize,
    fps: f64,
    duration_s: f64,
    metres_per_unit: f64,
    bbox_min: [f64; 3],
    bbox_max: [f64; 3],
    bbox_min_m: [f64; 3],
    bbox_max_m: [f64; 3],
    warnings: Vec<String>,
}

#[derive(Serialize)]
struct MeshInfo {
    file: String,
    kind: &'static str,
    name: String,
    vertices: usize,
    triangles: usize,
    joints: usize,
    joint_names: Vec<String>,
    convention: String,
    bbox_min_m: [f64; 3],
    bbox_max_m: [f64; 3],
}

pub fn run(args: &InfoArgs) -> Result<()> {
    match extension(&args.file).as_str() {
        "gltf" | "glb" => mesh_info(args),
        _ => motion_info(args),
    }
}

fn motion_info(args: &InfoArgs) -> Result<()> {
    let LoadedMotion {
        motion,
        warnings,
        metres_per_unit: stated,
    } = load_motion(&args.file, args.asf.as_deref(), args.fps)?;
    let convention = Convention::detect(&motion.skeleton);
    let scale = stated.unwrap_or_else(|| metres_per_unit(&motion.skeleton, convention));
    let (lo, hi) = motion_bbox(&motion);
    let info = MotionInfo {
        file: args.file.display().to_string(),
        kind: if extension(&args.file) == "amc" {
            "asf/amc"
        } else {
            "bvh"
        },
        joints: motion.skeleton.len(),
        joint_names: motion
            .skeleton
            .joints()
            .iter()
            .map(|j| j.name.clone())
            .collect(),
        convention: format!("{convention:?}"),
        frames: motion.frame_count(),
        fps: motion.fps(),
        duration_s: motion.duration(),
        metres_per_unit: scale,
        bbox_min: lo.to_array(),
        bbox_max: hi.to_array(),
        bbox_min_m: (lo * scale).to_array(),
        bbox_max_m: (hi * scale).to_array(),
        warnings,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
    } else {
        println!("{} ({})", info.file, info.kind);
        println!("  joints      {} ({})", info.joints, info.convention);
        println!(
            "  frames      {} at {} fps, {:.3} s",
            info.frames,
            fmt_fps(info.fps),
            info.duration_s
        );
        println!("  units       {:.5} m per unit", info.metres_per_unit);
        println!(
            "  bbox (m)    {} .. {}",
            fmt_vec(info.bbox_min_m),
            fmt_vec(info.bbox_max_m)
        );
        for w in &info.warnings {
            println!("  warning     {w}");
        }
    }
    Ok(())
}

fn mesh_info(args: &InfoArgs) -> Result<()> {
    let mesh = skeleton::mesh::load_gltf(&args.file)?;
    let (lo, hi) =
        mesh.positions
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
                let p = p.as_dvec3();
                (lo.min(p), hi.max(p))
            });
    let info = MeshInfo {
        file: args.file.display().to_string(),
        kind: "gltf",
        name: mesh.name.clone(),
        vertices: mesh.positions.len(),
        triangles: mesh.indices.len() / 3,
        joints: mesh.skeleton.len(),
        joint_names: mesh
            .skeleton
            .joints()
            .iter()
            .map(|j| j.name.clone())
            .collect(),
        convention: format!("{:?}", Convention::detect(&mesh.skeleton)),
        bbox_min_m: lo.to_array(),
        bbox_max_m: hi.to_array(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
    } else {
        println!("{} (skinned mesh '{}')", info.file, info.name);
        println!("  vertices    {}", info.vertices);
        println!("  triangles   {}", info.triangles);
        println!("  joints      {} ({})", info.joints, info.convention);
        println!(
            "  bbox (m)    {} .. {}",
            fmt_vec(info.bbox_min_m),
            fmt_vec(info.bbox_max_m)
        );
    }
    Ok(())
}

/// Bounding box of all joint positions over all frames (file units).
fn motion_bbox(motion: &skeleton::Motion) -> (DVec3, DVec3) {
    let mut fk = ForwardKinematics::default();
    let mut lo = DVec3::INFINITY;
    let mut hi = DVec3::NEG_INFINITY;
    for pose in &motion.poses {
        fk.compute(&motion.skeleton, pose, RigidTransform::IDENTITY);
        for p in fk.positions() {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    if motion.poses.is_empty() {
        (DVec3::ZERO, DVec3::ZERO)
    } else {
        (lo, hi)
    }
}

fn fmt_fps(fps: f64) -> String {
    if (fps - fps.round()).abs() < 1e-6 {
        format!("{}", fps.round())
    } else {
        format!("{fps:.3}")
    }
}

fn fmt_vec(v: [f64; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3})", v[0], v[1], v[2])
}
