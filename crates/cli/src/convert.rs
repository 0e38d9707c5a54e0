//! `choreo convert`: motion format and frame-rate conversion, and motion → animated glTF body.

use crate::motion_io::{extension, load_body, load_motion};
use anyhow::{Context, Result, bail};
use skeleton::RigidTransform;
use skeleton::bvh::{BvhWriteOptions, write_bvh_file};
use skeleton::euler::RotationOrder;
use skeleton::gltf_export::{AnimatedCharacter, write_glb};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ConvertArgs {
    /// Input motion: .bvh, or .amc (with --asf or `<subject>.asf` beside it).
    pub input: PathBuf,
    /// Output: .bvh (motion) or .glb (the body animated by the motion).
    pub output: PathBuf,
    /// Skeleton file for an .amc input.
    #[arg(long)]
    pub asf: Option<PathBuf>,
    /// Override the input's frame rate.
    #[arg(long)]
    pub fps: Option<f64>,
    /// Resample the output to this frame rate (slerp).
    #[arg(long)]
    pub out_fps: Option<f64>,
    /// Rotation channel order for every joint of a BVH output (e.g. ZYX, XYZ); default: keep
    /// each joint's input order.
    #[arg(long, value_parser = parse_order)]
    pub rotation_order: Option<RotationOrder>,
    /// Write a BVH output in metres (lengths scaled by the detected unit, e.g. CMU ≈ 0.0564 m).
    #[arg(long)]
    pub metres: bool,
    /// Skinned body for a .glb output (default: the embedded MakeHuman body).
    #[arg(long)]
    pub body: Option<PathBuf>,
}

fn parse_order(s: &str) -> Result<RotationOrder, String> {
    match s.to_ascii_uppercase().as_str() {
        "XYZ" => Ok(RotationOrder::XYZ),
        "XZY" => Ok(RotationOrder::XZY),
        "YXZ" => Ok(RotationOrder::YXZ),
        "YZX" => Ok(RotationOrder::YZX),
        "ZXY" => Ok(RotationOrder::ZXY),
        "ZYX" => Ok(RotationOrder::ZYX),
        _ => Err(format!(
            "'{s}' is not a rotation order (one of XYZ XZY YXZ YZX ZXY ZYX)"
        )),
    }
}

pub fn run(args: &ConvertArgs) -> Result<()> {
    let loaded = load_motion(&args.input, args.asf.as_deref(), args.fps)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let mut motion = loaded.motion;
    if let Some(fps) = args.out_fps {
        if !(fps.is_finite() && fps > 0.0) {
            bail!("--out-fps must be a positive number, got {fps}");
        }
        motion = skeleton::resample::resample(&motion, fps);
    }
    match extension(&args.output).as_str() {
        "bvh" => {
            if args.metres {
                motion = match loaded.metres_per_unit {
                    Some(scale) => motion.scaled(scale),
                    None => skeleton::convention::to_metres(&motion),
                };
            }
            let opts = BvhWriteOptions {
                rotation_order: args.rotation_order,
                ..BvhWriteOptions::default()
            };
            write_bvh_file(&args.output, &motion, &opts)?;
        }
        "glb" => {
            let body = load_body(args.body.as_deref())?;
            let canonical = skeleton::convention::to_canonical(&motion).with_context(|| {
                format!(
                    "mapping {} onto the canonical skeleton",
                    args.input.display()
                )
            })?;
            let retargeted = skeleton::retarget::retarget(&canonical, &body.skeleton)
                .context("retargeting the motion onto the body")?;
            let character = AnimatedCharacter {
                mesh: body,
                motion: retargeted,
                world_from_root: RigidTransform::IDENTITY,
            };
            write_glb(&args.output, std::slice::from_ref(&character))?;
        }
        other => bail!(
            "{}: unsupported output extension '.{other}' (expected .bvh or .glb)",
            args.output.display()
        ),
    }
    println!(
        "wrote {} ({} frames at {} fps)",
        args.output.display(),
        motion.frame_count(),
        motion.fps()
    );
    Ok(())
}
