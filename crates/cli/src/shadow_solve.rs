//! `choreo shadow solve`: principal poses of several actors for a target silhouette (§3.3).

use std::path::PathBuf;

use anyhow::{Context, Result};
use serde::Deserialize;
use shadow_raster::eval::EvalRequest;
use shadow_raster::scene::PoseBatch;
use shadow_theatre::casting::CastingOptions;
use shadow_theatre::energy::{EnergyWeights, Hint, Problem};
use shadow_theatre::export::{PosedActor, ShadowSolution, write_solution_json};
use shadow_theatre::solver::{SolveOptions, solve};

use crate::motion_io::load_body;
use crate::shadow::{PlacementArgs, load_stage, open_backend, read_target, shadow_image};

#[derive(Debug, Clone, clap::Args)]
pub struct ShadowSolveArgs {
    /// Target silhouette PNG (bright = shadow), placed standing on the floor line.
    #[arg(long)]
    pub target: PathBuf,
    #[command(flatten)]
    pub search: SearchArgs,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
}

/// The stage, body and principal-pose search settings shared by `solve` and `animate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SearchArgs {
    #[command(flatten)]
    pub placement: PlacementArgs,
    /// Stage JSON; the default stage when omitted.
    #[arg(long)]
    pub stage: Option<PathBuf>,
    /// Solve settings JSON: {"weights": {...}, "hints": [{"point": [x, y], "joints": ["LeftForeArm"]}]}.
    #[arg(long)]
    pub settings: Option<PathBuf>,
    /// Actor count, or `auto` (Strategy 5: from the target's size).
    #[arg(long, default_value = "auto")]
    pub actors: String,
    /// Most actors Strategy 5, the cast and the added-actor refinement may use.
    #[arg(long, default_value_t = SolveOptions::default().max_actors)]
    pub max_actors: usize,
    /// CMA-ES trials with different seeds; the best is kept.
    #[arg(long, default_value_t = 2)]
    pub trials: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Generations per CMA-ES run (λ = 40).
    #[arg(long, default_value_t = 250)]
    pub generations: u64,
    /// Wall-clock budget of the principal-pose search, seconds.
    #[arg(long)]
    pub time_budget: Option<f64>,
    /// Skip the refinements of §3.3.2 (occluded chains, mismatch parts, added actors).
    #[arg(long)]
    pub no_refine: bool,
    /// Start from a row of rest poses (Fig. 3.5a) instead of a cast of library poses.
    #[arg(long)]
    pub no_cast: bool,
    /// Width of the beam search over casts; 1 = the greedy cast.
    #[arg(long, default_value_t = CastingOptions::default().beam)]
    pub cast_beam: usize,
    /// gpu | cpu.
    #[arg(long, default_value = "cpu")]
    pub backend: String,
    /// Body glTF; the embedded body when omitted.
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Triangles of the body that casts shadows during the search.
    #[arg(long, default_value_t = shadow_raster::lod::DEFAULT_LOD_TRIANGLES)]
    pub lod: usize,
}

#[derive(Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    pub weights: EnergyWeights,
    pub hints: Vec<Hint>,
    /// Weights of the animation terms (Eqs. 3.8–3.11), for `animate`.
    pub animation: shadow_theatre::animate::AnimationWeights,
}

/// What [`SearchArgs::prepare`] loads.
pub struct Setup {
    pub backend: Box<dyn shadow_raster::eval::ShadowBackend>,
    pub stage: shadow_raster::stage::Stage,
    pub settings: Settings,
    pub body: skeleton::mesh::SkinnedMesh,
    pub lod: skeleton::mesh::SkinnedMesh,
    pub opts: SolveOptions,
}

impl SearchArgs {
    pub fn prepare(&self) -> Result<Setup> {
        let backend = open_backend(&self.backend)?;
        let stage = load_stage(self.stage.as_deref())?;
        let settings: Settings = match &self.settings {
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading {}", p.display()))?;
                serde_json::from_str(&text).with_context(|| {
                    format!(
                        "{}: expected {{\"weights\": {{…}}, \"hints\": […], \"animation\": {{…}}}}",
                        p.display()
                    )
                })?
            }
            None => Settings::default(),
        };
        let actors = match self.actors.as_str() {
            "auto" => None,
            n => Some(
                n.parse::<usize>()
                    .ok()
                    .filter(|&n| n >= 1)
                    .with_context(|| format!("--actors {n}: expected a positive count or auto"))?,
            ),
        };
        if self.max_actors == 0 || actors.is_some_and(|n| n > self.max_actors) {
            anyhow::bail!(
                "--max-actors {}: expected at least 1 and at least --actors {}",
                self.max_actors,
                self.actors
            );
        }
        let body = load_body(self.body.as_deref())?;
        let lod = shadow_raster::decimate(&body, self.lod)?;
        let opts = SolveOptions {
            actors,
            max_actors: self.max_actors,
            trials: self.trials,
            seed: self.seed,
            generations: self.generations,
            time_budget: self.time_budget,
            refine: !self.no_refine,
            casting: if self.no_cast {
                None
            } else {
                SolveOptions::default().casting.map(|c| CastingOptions {
                    beam: self.cast_beam,
                    ..c
                })
            },
            ..SolveOptions::default()
        };
        Ok(Setup {
            backend,
            stage,
            settings,
            body,
            lod,
            opts,
        })
    }
}

/// A spinner that shows the search's phase, generation, best energy and IoU live.
pub fn search_progress() -> (
    indicatif::ProgressBar,
    impl FnMut(&shadow_theatre::solver::Progress<'_>),
) {
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {elapsed} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    let shown = bar.clone();
    let report = move |p: &shadow_theatre::solver::Progress<'_>| {
        shown.set_message(format!(
            "{}: generation {}, best energy {:.4}, IoU {:.3}, {} evaluations",
            p.phase, p.generation, p.best_energy, p.best_iou, p.evaluations
        ));
        shown.tick();
    };
    (bar, report)
}

pub fn run(args: &ShadowSolveArgs) -> Result<()> {
    let Setup {
        mut backend,
        stage,
        settings,
        body,
        lod,
        opts,
    } = args.search.prepare()?;
    let [w, h] = stage.screen.resolution;
    let (target, placement) = read_target(&args.target, &stage, &args.search.placement.options()?)?;
    let problem = Problem::new(
        &stage,
        &body,
        &lod,
        &target,
        settings.weights.clone(),
        &settings.hints,
    )?;
    let (bar, mut report) = search_progress();
    let solution = solve(&problem, backend.as_mut(), &opts, &mut report)?;
    bar.finish_and_clear();

    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let eval = &solution.best;
    let image = shadow_image(&eval.raw, w, h);
    shadow_raster::write_png(
        &args.out.join("overlay.png"),
        &shadow_raster::shadow_overlay(&image, Some(&target)),
    )?;
    shadow_raster::write_png(
        &args.out.join("mismatch.png"),
        &shadow_raster::mismatch_map(&image, &target),
    )?;
    // Fig. 3.8 strip: the whole shadow, then each actor's own.
    let mut tiles = vec![shadow_raster::shadow_overlay(&image, Some(&target))];
    let mut captions = vec!["ALL".to_owned()];
    // Every actor alone, as the candidates of one single-actor batch.
    let mut batch = PoseBatch::new(&problem.scene.rig, 1)?;
    for actor in &eval.actors {
        batch.push(&problem.scene.rig, &[actor.world_from_joint.as_slice()])?;
    }
    let request = EvalRequest {
        images: true,
        ..EvalRequest::default()
    };
    let singles = backend.evaluate(&problem.scene, &batch, &problem.target, &request)?;
    for (a, raw) in singles.iter().enumerate() {
        let mut single = shadow_image(raw, w, h);
        // Keep the actor's colour: move its bit 0 to bit a.
        for b in &mut single.bits {
            *b = if *b != 0 { 1 << a } else { 0 };
        }
        tiles.push(shadow_raster::shadow_overlay(&single, None));
        captions.push(format!("ACTOR {}", a + 1));
    }
    let strip = shadow_raster::contact_sheet(&tiles, tiles.len(), &captions);
    shadow_raster::write_png(&args.out.join("strip.png"), &strip)?;

    let reports = problem.actor_reports(&eval.actors);
    let weighted = eval.terms.weighted(&problem.weights);
    let summary = serde_json::json!({
        "target": args.target.display().to_string(),
        "placement": placement_json(&placement, &args.search.placement),
        "actors": solution.actors,
        "iou": eval.terms.iou,
        "contour_rms_px": eval.terms.contour_position.sqrt(),
        "energy": eval.energy,
        "energies": &weighted,
        "terms": eval.terms,
        "actor_reports": reports,
        "min_com_margin": reports.iter().map(|r| r.com_margin).fold(f64::INFINITY, f64::min),
        "max_penetration": reports.iter().map(|r| r.max_penetration).fold(0.0, f64::max),
        "shadow_area": eval.raw.actor_area,
        "evaluations": solution.evaluations,
        "seconds": solution.seconds,
        "steps": solution.steps,
        "backend": backend.name(),
    });
    let solution_file = shadow_solution(&stage, eval, &problem.weights);
    // `choreo shadow export --solution DIR` reads this.
    write_solution_json(&args.out.join("solution.json"), &solution_file)?;
    write_summary(&args.out, &summary, args.json, || {
        format!(
            "{}: {} actors, IoU {:.3}, contour RMS {:.2} px, min COM margin {:.3} m, {} evaluations in {:.1} s → {}",
            args.target.display(),
            solution.actors,
            eval.terms.iou,
            eval.terms.contour_position.sqrt(),
            summary["min_com_margin"].as_f64().unwrap_or(0.0),
            solution.evaluations,
            solution.seconds,
            args.out.display()
        )
    })
}

/// One solved frame in the export format (`choreo shadow export` reads it).
pub fn shadow_solution(
    stage: &shadow_raster::stage::Stage,
    eval: &shadow_theatre::energy::Evaluation,
    weights: &EnergyWeights,
) -> ShadowSolution {
    ShadowSolution {
        stage: stage.clone(),
        actors: eval
            .actors
            .iter()
            .map(|a| PosedActor {
                pose: a.pose.clone(),
                world_from_root: a.world_from_root,
            })
            .collect(),
        energies: eval.terms.weighted(weights),
        actor_shadow_area: eval.raw.actor_area.clone(),
        iou: eval.terms.iou,
    }
}

pub fn placement_json(
    placement: &shadow_raster::target::Placement,
    args: &PlacementArgs,
) -> serde_json::Value {
    serde_json::json!({
        "scale": placement.scale,
        "offset_px": [placement.offset.x, placement.offset.y],
        "height_m": args.target_height,
        "center_x_m": args.target_x,
    })
}

/// Writes `summary.json` into `out` (atomically) and prints it, or the one-line `line()`.
pub fn write_summary(
    out: &std::path::Path,
    summary: &serde_json::Value,
    json: bool,
    line: impl FnOnce() -> String,
) -> Result<()> {
    let text = serde_json::to_string_pretty(summary)?;
    crate::motion_io::write_atomic(&out.join("summary.json"), text.as_bytes())?;
    if json {
        println!("{text}");
    } else {
        println!("{}", line());
    }
    Ok(())
}
