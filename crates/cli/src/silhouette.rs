//! `choreo silhouette`: orthographic CPU silhouette of a posed skinned body.

use crate::motion_io::{load_body, load_motion};
use anyhow::{Context, Result, bail};
use glam::DVec2;
use skeleton::Pose;
use skeleton::mesh::SkinnedMesh;
use skeleton::silhouette::{Bitmap, Framing, View, iou, render_silhouette};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct SilhouetteArgs {
    /// Skinned body (.glb/.gltf); default: the embedded MakeHuman body.
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Motion whose frame poses the body (retargeted by joint names).
    #[arg(long)]
    pub motion: Option<PathBuf>,
    /// Frame of --motion to use.
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Pose file applied on top (see `skeleton::pose_json`).
    #[arg(long)]
    pub pose_json: Option<PathBuf>,
    /// Viewing direction.
    #[arg(long, value_enum, default_value_t = ViewArg::Front)]
    pub view: ViewArg,
    /// Image width and height in pixels.
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Reference silhouette to compare with: prints the IoU.
    #[arg(long)]
    pub compare: Option<PathBuf>,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum ViewArg {
    Front,
    Side,
    Top,
}

impl From<ViewArg> for View {
    fn from(v: ViewArg) -> Self {
        match v {
            ViewArg::Front => View::Front,
            ViewArg::Side => View::Side,
            ViewArg::Top => View::Top,
        }
    }
}

pub fn run(args: &SilhouetteArgs) -> Result<()> {
    if args.size == 0 || args.size > 16384 {
        bail!("--size must be between 1 and 16384, got {}", args.size);
    }
    let mesh = load_body(args.mesh.as_deref())?;
    let mut pose = match &args.motion {
        Some(path) => motion_pose(&mesh, path, args.frame)?,
        None => mesh.rest_pose.clone(),
    };
    if let Some(p) = &args.pose_json {
        pose = skeleton::pose_json::read_pose_json(p, &mesh.skeleton, &pose)?;
    }
    // A motion places the body anywhere on the stage: keep the scale, follow the body.
    let follow = args.motion.is_some();
    let bitmap = render_pose(&mesh, &pose, args.view.into(), args.size, follow);
    bitmap
        .write_png(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let score = match &args.compare {
        Some(reference) => Some(compare(&bitmap, reference)?),
        None => None,
    };
    if args.json {
        let summary = serde_json::json!({
            "out": args.out.display().to_string(),
            "size": args.size,
            "foreground_pixels": bitmap.data.iter().filter(|&&b| b).count(),
            "iou": score,
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("wrote {}", args.out.display());
        if let Some(s) = score {
            println!("IoU with reference: {s:.4}");
        }
    }
    Ok(())
}

/// Skins `pose` and rasterises it at the reference scale (`Framing::body`): a 2 m square
/// view centred as the reference silhouettes are, or, with `follow`, on the posed body.
pub fn render_pose(mesh: &SkinnedMesh, pose: &Pose, view: View, size: u32, follow: bool) -> Bitmap {
    let positions = skeleton::skinning::skin_pose(mesh, pose);
    let mut framing = Framing::body(size);
    if follow {
        let (lo, hi) =
            positions
                .iter()
                .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), &p| {
                    let q = view.project(p);
                    (lo.min(q), hi.max(q))
                });
        if lo.is_finite() && hi.is_finite() {
            framing.centre = (lo + hi) * 0.5;
        }
    }
    render_silhouette(&positions, &mesh.indices, view, size, framing)
}

fn motion_pose(mesh: &SkinnedMesh, path: &Path, frame: usize) -> Result<Pose> {
    let loaded = load_motion(path, None, None)?;
    let canonical = skeleton::convention::to_canonical(&loaded.motion)?;
    let retargeted = skeleton::retarget::retarget(&canonical, &mesh.skeleton)?;
    let count = retargeted.frame_count();
    retargeted.poses.get(frame).cloned().with_context(|| {
        format!(
            "{}: --frame {frame} is out of range (the motion has {count} frames)",
            path.display()
        )
    })
}

fn compare(bitmap: &Bitmap, reference: &Path) -> Result<f64> {
    let reference_bitmap = Bitmap::read_png(reference)
        .with_context(|| format!("reading reference {}", reference.display()))?;
    if (reference_bitmap.width, reference_bitmap.height) != (bitmap.width, bitmap.height) {
        bail!(
            "{}: reference is {}×{}, the render is {}×{}",
            reference.display(),
            reference_bitmap.width,
            reference_bitmap.height,
            bitmap.width,
            bitmap.height
        );
    }
    Ok(iou(bitmap, &reference_bitmap))
}
