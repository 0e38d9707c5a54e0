//! `choreo shadow render`: several posed bodies between the light and the screen, their
//! combined shadow scored against a target (Eqs. 3.2–3.4) on the CPU or GPU backend, drawn
//! Fig. 3.8 style.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use glam::{DQuat, DVec3};
use serde::Deserialize;
use shadow_raster::cpu::CpuBackend;
use shadow_raster::eval::{CostTarget, EvalRequest, RawEval, ShadowBackend, ShadowTerms};
use shadow_raster::gpu_backend::GpuBackend;
use shadow_raster::raster::ShadowImage;
use shadow_raster::scene::{PoseBatch, ShadowRig, ShadowScene};
use shadow_raster::stage::Stage;
use shadow_raster::target::{Mask, Placement, PlacementOptions, Target, TargetOptions};
use skeleton::mesh::SkinnedMesh;
use skeleton::{ForwardKinematics, Pose, RigidTransform};

use crate::motion_io::load_body;

#[derive(Debug, Clone, clap::Args)]
pub struct ShadowRenderArgs {
    /// Stage JSON (light, screen, props); the default stage when omitted.
    #[arg(long)]
    pub stage: Option<PathBuf>,
    /// Poses JSON: {"actors": [{"position": [x, 0, z], "yaw_degrees": 0, "pose": {pose JSON}}]};
    /// `position` is the floor point under the actor.
    #[arg(long)]
    pub poses: PathBuf,
    /// Target silhouette PNG (bright = shadow), placed standing on the floor line.
    #[arg(long)]
    pub target: Option<PathBuf>,
    #[command(flatten)]
    pub placement: PlacementArgs,
    /// gpu | cpu.
    #[arg(long, default_value = "cpu")]
    pub backend: String,
    /// Body glTF; the embedded body when omitted.
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Render a decimated body with this many triangles instead of the full mesh.
    #[arg(long)]
    pub lod: Option<usize>,
    /// Overlay PNG; with a target, a mismatch map is written beside it (`*.mismatch.png`).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the cost terms as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PosesFile {
    actors: Vec<ActorEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ActorEntry {
    position: [f64; 3],
    #[serde(default)]
    yaw_degrees: f64,
    #[serde(default)]
    pose: Option<serde_json::Value>,
}

/// Either backend behind one box.
pub fn open_backend(name: &str) -> Result<Box<dyn ShadowBackend>> {
    match name {
        "cpu" => Ok(Box::new(CpuBackend::new())),
        "gpu" => {
            let ctx = shadow_raster::GpuContext::new_blocking()
                .context("opening a GPU adapter for --backend gpu (install mesa-vulkan-drivers for lavapipe)")?;
            Ok(Box::new(GpuBackend::new(ctx)))
        }
        other => bail!("--backend {other}: expected gpu or cpu"),
    }
}

pub fn load_stage(path: Option<&Path>) -> Result<Stage> {
    match path {
        Some(p) => Ok(Stage::read_json(p)?),
        None => Ok(Stage::default()),
    }
}

/// The body, decimated when `lod` is given.
pub fn load_shadow_body(path: Option<&Path>, lod: Option<usize>) -> Result<SkinnedMesh> {
    let body = load_body(path)?;
    match lod {
        Some(n) => Ok(shadow_raster::decimate(&body, n)?),
        None => Ok(body),
    }
}

/// Lift from the rig's root to the floor: minus the lowest rest vertex.
pub fn floor_lift(body: &SkinnedMesh) -> f64 {
    -body
        .positions
        .iter()
        .map(|p| f64::from(p.y))
        .fold(f64::INFINITY, f64::min)
}

/// `world_from_joint` of a pose standing at floor point `position`, turned by `yaw`.
pub fn place(
    body: &SkinnedMesh,
    pose: &Pose,
    position: DVec3,
    yaw_degrees: f64,
) -> Vec<RigidTransform> {
    let root = RigidTransform::new(
        DQuat::from_rotation_y(yaw_degrees.to_radians()),
        position + DVec3::Y * floor_lift(body),
    );
    let mut fk = ForwardKinematics::default();
    fk.compute(&body.skeleton, pose, root);
    fk.world_from_joint
}

/// A target PNG rescaled (nearest neighbour) to `w × h`.
/// Where a target PNG goes on the screen (see [`Placement::standing_on_floor`]).
#[derive(Debug, Clone, clap::Args)]
pub struct PlacementArgs {
    /// Height of the target's foreground, metres on the screen; it stands on the floor line.
    #[arg(long, default_value_t = PlacementOptions::default().height_m)]
    pub target_height: f64,
    /// Horizontal centre of the target, metres right of the screen's centre line.
    #[arg(long, default_value_t = 0.0)]
    pub target_x: f64,
}

impl PlacementArgs {
    pub fn options(&self) -> Result<PlacementOptions> {
        if !(self.target_height.is_finite() && self.target_height > 0.0) {
            bail!(
                "--target-height {}: expected a positive height in metres",
                self.target_height
            );
        }
        if !self.target_x.is_finite() {
            bail!(
                "--target-x {}: expected a finite offset in metres",
                self.target_x
            );
        }
        Ok(PlacementOptions {
            height_m: self.target_height,
            center_x_m: self.target_x,
        })
    }
}

/// Reads a target PNG and places it on `stage`'s screen standing on the floor line.
pub fn read_target(
    path: &Path,
    stage: &Stage,
    placement: &PlacementOptions,
) -> Result<(Target, Placement)> {
    let options = TargetOptions::default();
    let source = Mask::read_png(path, options.threshold)?;
    let placed = Placement::standing_on_floor(&source, stage, placement).with_context(|| {
        format!(
            "{}: expected a silhouette (bright pixels) and a screen that meets the floor",
            path.display()
        )
    })?;
    let [w, h] = stage.screen.resolution;
    let mask = placed.resample(&source, w as usize, h as usize);
    Ok((Target::from_mask(mask, &options), placed))
}

fn read_poses(path: &Path, body: &SkinnedMesh) -> Result<Vec<Vec<RigidTransform>>> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {name}"))?;
    let file: PosesFile = serde_json::from_str(&text).with_context(|| {
        format!("{name}: expected {{\"actors\": [{{\"position\": [x, y, z], ...}}]}}")
    })?;
    if file.actors.is_empty() {
        bail!("{name}: actors: expected at least one actor");
    }
    file.actors
        .iter()
        .enumerate()
        .map(|(k, a)| {
            let pose = match &a.pose {
                Some(p) => skeleton::pose_json::parse_pose_json(
                    &p.to_string(),
                    &format!("{name}: actors[{k}].pose"),
                    &body.skeleton,
                    &body.rest_pose,
                )?,
                None => body.rest_pose.clone(),
            };
            let position = DVec3::from_array(a.position);
            if !position.is_finite() || !a.yaw_degrees.is_finite() {
                bail!("{name}: actors[{k}]: expected finite position and yaw_degrees");
            }
            Ok(place(body, &pose, position, a.yaw_degrees))
        })
        .collect()
}

pub fn run_render(args: &ShadowRenderArgs) -> Result<()> {
    let mut backend = open_backend(&args.backend)?;
    let stage = load_stage(args.stage.as_deref())?;
    let body = load_shadow_body(args.body.as_deref(), args.lod)?;
    let actors = read_poses(&args.poses, &body)?;
    let [w, h] = stage.screen.resolution;
    let placement = args.placement.options()?;
    let target = args
        .target
        .as_deref()
        .map(|p| read_target(p, &stage, &placement).map(|(t, _)| t))
        .transpose()?;
    let empty;
    let target_ref = match &target {
        Some(t) => t,
        None => {
            empty = Target::from_mask(Mask::new(w as usize, h as usize), &TargetOptions::default());
            &empty
        }
    };
    let cost_target = CostTarget::new(target_ref, 2.0);
    let scene = ShadowScene::new(&stage, ShadowRig::new(&body)?)?;
    let mut batch = PoseBatch::new(&scene.rig, actors.len())?;
    let refs: Vec<&[RigidTransform]> = actors.iter().map(Vec::as_slice).collect();
    batch.push(&scene.rig, &refs)?;
    let request = EvalRequest {
        parts: true,
        mismatch: false,
        images: true,
        ..EvalRequest::default()
    };
    let raw = backend
        .evaluate(&scene, &batch, &cost_target, &request)?
        .into_iter()
        .next()
        .context("the backend returned no result")?;
    let image = shadow_image(&raw, w, h);
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    shadow_raster::write_png(
        &args.out,
        &shadow_raster::shadow_overlay(&image, target.as_ref()),
    )?;
    if let Some(t) = &target {
        let path = args.out.with_extension("mismatch.png");
        shadow_raster::write_png(&path, &shadow_raster::mismatch_map(&image, t))?;
    }
    let terms = ShadowTerms::new(&raw, &cost_target);
    report(&terms, &scene, backend.name(), target.is_some(), args.json)
}

pub fn shadow_image(raw: &RawEval, w: u32, h: u32) -> ShadowImage {
    ShadowImage {
        width: w,
        height: h,
        bits: raw.image.clone(),
    }
}

fn report(
    terms: &ShadowTerms,
    scene: &ShadowScene,
    backend: String,
    with_target: bool,
    json: bool,
) -> Result<()> {
    let occluded: Vec<String> = terms
        .part_unique
        .iter()
        .enumerate()
        .flat_map(|(a, parts)| {
            parts
                .iter()
                .zip(&scene.rig.part_names)
                .filter(|(n, _)| **n == 0)
                .map(move |(_, name)| format!("actor {a} {name}"))
        })
        .collect();
    if json {
        let value = serde_json::json!({
            "backend": backend,
            "terms": terms,
            "coverage": terms.coverage(),
            "occluded_parts": occluded,
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    println!("backend: {backend}");
    println!("shadow areas per actor (px): {:?}", terms.actor_area);
    if with_target {
        println!(
            "coverage (Eq. 3.3): T\\S {} + S\\T {} = {} px",
            terms.target_minus_shadow,
            terms.shadow_minus_target,
            terms.coverage()
        );
        println!(
            "contour (Eq. 3.2): position {:.1} px², normal {:.2}, curvature {:.3} over the target samples",
            terms.contour_position, terms.contour_normal, terms.contour_curvature
        );
        println!("coherence (Eq. 3.4): {} owner changes", terms.coherence);
    }
    println!(
        "parts without a unique shadow pixel (occluded or off screen): {}",
        if occluded.is_empty() {
            "none".into()
        } else {
            occluded.join(", ")
        }
    );
    Ok(())
}
