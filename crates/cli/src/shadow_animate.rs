//! `choreo shadow animate`: principal poses at a representative frame of a consistently
//! triangulated target sequence, carried through every other frame by Alg. 1 (§3.4): one
//! solution JSON per frame, an animated glTF scene, one BVH per actor, a contact sheet of the
//! frames' overlays and a summary with per-frame IoU, smoothness and foot-contact drift.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use shadow_raster::target::{Placement, Target, TargetOptions};
use shadow_theatre::animate::{AnimateOptions, Contacts, animate};
use shadow_theatre::energy::Problem;
use shadow_theatre::export::{export_bvh, export_gltf, write_solution_json};
use shadow_theatre::morph::TargetSequence;

use crate::shadow::shadow_image;
use crate::shadow_solve::{
    SearchArgs, Setup, placement_json, search_progress, shadow_solution, write_summary,
};

#[derive(Debug, Clone, clap::Args)]
pub struct ShadowAnimateArgs {
    /// A target sequence: its folder or its `sequence.json` (made by `choreo shadow morph`).
    #[arg(long)]
    pub targets: PathBuf,
    #[command(flatten)]
    pub search: SearchArgs,
    /// Frame that gets the principal poses (Alg. 1's t0).
    #[arg(long, default_value_t = 0)]
    pub representative: usize,
    /// CMA-ES generations (λ = 40) of every other frame's optimization.
    #[arg(long, default_value_t = AnimateOptions::default().frame_generations)]
    pub frame_generations: u64,
    /// Output folder: frames/frame_NNN.json, animation.glb, bvh/actorN.bvh, frames.png,
    /// summary.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Contact sheet columns.
    #[arg(long, default_value_t = 4)]
    pub columns: usize,
    #[arg(long)]
    pub json: bool,
}

fn sequence_dir(path: &Path) -> PathBuf {
    if path.is_file() {
        path.parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
    } else {
        path.to_path_buf()
    }
}

pub fn run(args: &ShadowAnimateArgs) -> Result<()> {
    let Setup {
        mut backend,
        stage,
        settings,
        body,
        lod,
        opts,
    } = args.search.prepare()?;
    let dir = sequence_dir(&args.targets);
    let sequence = TargetSequence::read(&dir)?;
    let placement = Placement::standing_on_floor(
        &sequence.rest_mask(),
        &stage,
        &args.search.placement.options()?,
    )
    .with_context(|| {
        format!(
            "{}: expected a non-empty rest shape and a screen that meets the floor",
            dir.display()
        )
    })?;
    let [w, h] = stage.screen.resolution;
    let rest_target = Target::from_mask(
        placement.resample(&sequence.rest_mask(), w as usize, h as usize),
        &TargetOptions::default(),
    );
    let problem = Problem::new(
        &stage,
        &body,
        &lod,
        &rest_target,
        settings.weights.clone(),
        &settings.hints,
    )?;
    let options = AnimateOptions {
        representative: args.representative,
        solve: opts,
        frame_generations: args.frame_generations,
        weights: settings.animation.clone(),
        ..AnimateOptions::default()
    };
    let (bar, mut report) = search_progress();
    let start = std::time::Instant::now();
    let anim = animate(
        &problem,
        &sequence,
        placement,
        backend.as_mut(),
        &options,
        &mut report,
    )?;
    let seconds = start.elapsed().as_secs_f64();
    bar.finish_and_clear();

    std::fs::create_dir_all(args.out.join("frames"))
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut solutions = Vec::with_capacity(anim.frames.len());
    let mut tiles = Vec::with_capacity(anim.frames.len());
    let mut captions = Vec::with_capacity(anim.frames.len());
    for f in &anim.frames {
        let solution = shadow_solution(&stage, &f.evaluation, &problem.weights);
        write_solution_json(
            &args.out.join(format!("frames/frame_{:03}.json", f.index)),
            &solution,
        )?;
        solutions.push(solution);
        let image = shadow_image(&f.evaluation.raw, w, h);
        tiles.push(shadow_raster::shadow_overlay(
            &image,
            anim.targets.get(f.index),
        ));
        captions.push(format!("F{} IOU {:.2}", f.index, f.evaluation.terms.iou));
    }
    let sheet = shadow_raster::contact_sheet(&tiles, args.columns.max(1), &captions);
    shadow_raster::write_png(&args.out.join("frames.png"), &sheet)?;
    export_gltf(
        &args.out.join("animation.glb"),
        &body,
        &solutions,
        anim.frame_time,
    )?;
    export_bvh(&args.out.join("bvh"), &body, &solutions, anim.frame_time)?;

    let principal_actors = anim
        .frames
        .iter()
        .find(|f| f.index == args.representative)
        .map(|f| f.evaluation.actors.clone())
        .unwrap_or_default();
    let contacts = Contacts::of(&principal_actors, &problem.space.foot_joints());
    let ious: Vec<f64> = anim.frames.iter().map(|f| f.evaluation.terms.iou).collect();
    let per_frame: Vec<serde_json::Value> = anim
        .frames
        .iter()
        .map(|f| {
            serde_json::json!({
                "frame": f.index,
                "iou": f.evaluation.terms.iou,
                "initial_iou": f.initial_iou,
                "ik_error_m": f.ik_error,
                "energy": f.evaluation.energy,
                "temporal": f.temporal,
                "contact_drift_m": contacts.max_drift(&f.evaluation.actors),
                "evaluations": f.evaluations,
            })
        })
        .collect();
    let summary = serde_json::json!({
        "targets": dir.display().to_string(),
        "placement": placement_json(&placement, &args.search.placement),
        "actors": anim.actors,
        "frames": anim.frames.len(),
        "representative": args.representative,
        "principal_iou": anim.principal.best.terms.iou,
        "mean_iou": ious.iter().sum::<f64>() / ious.len().max(1) as f64,
        "min_iou": ious.iter().copied().fold(f64::INFINITY, f64::min),
        "mean_joint_angular_velocity_rad_s": anim.mean_angular_velocity(),
        "max_contact_drift_m": anim.max_contact_drift(&contacts),
        "grounded_foot_joints": contacts.feet.iter().map(Vec::len).sum::<usize>(),
        "evaluations": anim.frames.iter().map(|f| f.evaluations).sum::<u64>(),
        "seconds": seconds,
        "per_frame": per_frame,
    });
    write_summary(&args.out, &summary, args.json, || {
        format!(
            "{}: {} actors, {} frames, IoU mean {:.3} (min {:.3}), {:.2} rad/s mean joint speed, feet drift ≤ {:.3} m, {:.0} s → {}",
            dir.display(),
            anim.actors,
            anim.frames.len(),
            summary["mean_iou"].as_f64().unwrap_or(0.0),
            summary["min_iou"].as_f64().unwrap_or(0.0),
            anim.mean_angular_velocity(),
            anim.max_contact_drift(&contacts),
            seconds,
            args.out.display()
        )
    })
}
