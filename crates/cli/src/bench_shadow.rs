//! `choreo bench shadow`: shadow evaluations per second for a CMA-ES-sized batch with every
//! kernel on (render, coverage, contour matches, coherence owners, unique parts, mismatch map).

use anyhow::{Result, bail};
use glam::{DQuat, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shadow_raster::cpu::CpuBackend;
use shadow_raster::eval::{CostTarget, EvalRequest, ShadowBackend};
use shadow_raster::scene::{PoseBatch, ShadowRig, ShadowScene};
use shadow_raster::stage::Stage;
use shadow_raster::target::{Mask, Target, TargetOptions};
use skeleton::RigidTransform;
use skeleton::mesh::SkinnedMesh;

use crate::shadow::{load_shadow_body, open_backend, place};

#[derive(Debug, Clone, clap::Args)]
pub struct BenchShadowArgs {
    /// Candidates per batch (the CMA-ES population λ).
    #[arg(long, default_value_t = 40)]
    pub candidates: usize,
    #[arg(long, default_value_t = 3)]
    pub actors: usize,
    /// Screen resolution (square).
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    /// gpu | cpu.
    #[arg(long, default_value = "cpu")]
    pub backend: String,
    /// CPU threads (default: all).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Body triangles (the optimization LOD); 0 = the full mesh.
    #[arg(long, default_value_t = shadow_raster::lod::DEFAULT_LOD_TRIANGLES)]
    pub triangles: usize,
    /// Timed batches (after one warm-up batch).
    #[arg(long, default_value_t = 20)]
    pub batches: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Leave out the on-request mismatch map (with every mismatch pixel's nearest part), which
    /// only the second refinement of §3.3.2 reads.
    #[arg(long)]
    pub no_mismatch: bool,
    /// Also write a contact sheet PNG of the first batch's shadows over the target.
    #[arg(long)]
    pub sheet: Option<std::path::PathBuf>,
    #[arg(long)]
    pub json: bool,
}

/// A random pose per actor, standing between light and screen.
fn random_actor(
    body: &SkinnedMesh,
    slot: usize,
    actors: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<RigidTransform> {
    let mut pose = body.rest_pose.clone();
    for q in pose.rotations.iter_mut().skip(1) {
        let axis = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize_or_zero();
        *q *= DQuat::from_axis_angle(axis, rng.random_range(-0.5..0.5));
    }
    let spread = 1.2 / actors.max(1) as f64;
    let x = -0.6 + spread * (slot as f64 + 0.5) + rng.random_range(-0.1..0.1);
    let z = rng.random_range(0.5..2.5);
    place(
        body,
        &pose,
        DVec3::new(x, 0.0, z),
        rng.random_range(-90.0..90.0),
    )
}

fn random_batch(
    rig: &ShadowRig,
    body: &SkinnedMesh,
    candidates: usize,
    actors: usize,
    rng: &mut ChaCha8Rng,
) -> Result<PoseBatch> {
    let mut batch = PoseBatch::new(rig, actors)?;
    for _ in 0..candidates {
        let cand: Vec<Vec<RigidTransform>> = (0..actors)
            .map(|a| random_actor(body, a, actors, rng))
            .collect();
        let refs: Vec<&[RigidTransform]> = cand.iter().map(Vec::as_slice).collect();
        batch.push(rig, &refs)?;
    }
    Ok(batch)
}

pub fn run(args: &BenchShadowArgs) -> Result<()> {
    if args.candidates == 0 || args.batches == 0 {
        bail!("--candidates and --batches must be positive");
    }
    let mut stage = Stage::default();
    stage.screen.resolution = [args.size, args.size];
    stage.validate("--size")?;
    let lod = (args.triangles > 0).then_some(args.triangles);
    let body = load_shadow_body(None, lod)?;
    let scene = ShadowScene::new(&stage, ShadowRig::new(&body)?)?;
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    // The target: the shadow of one random candidate (a realistic multi-actor silhouette).
    let reference = random_batch(&scene.rig, &body, 1, args.actors, &mut rng)?;
    let blank = CostTarget::new(
        &Target::from_mask(
            Mask::new(args.size as usize, args.size as usize),
            &TargetOptions::default(),
        ),
        2.0,
    );
    let mut backend: Box<dyn ShadowBackend> = match (args.backend.as_str(), args.threads) {
        ("cpu", Some(t)) => Box::new(CpuBackend::with_threads(t)?),
        (name, _) => open_backend(name)?,
    };
    let images = EvalRequest {
        images: true,
        ..EvalRequest::default()
    };
    let first = backend.evaluate(&scene, &reference, &blank, &images)?;
    let bits = first.first().map(|r| r.image.clone()).unwrap_or_default();
    let mask = Mask::from_fn(args.size as usize, args.size as usize, |x, y| {
        bits.get(y * args.size as usize + x)
            .is_some_and(|&b| b != 0)
    });
    let target = CostTarget::new(&Target::from_mask(mask, &TargetOptions::default()), 2.0);

    let batches: Vec<PoseBatch> = (0..args.batches.min(4))
        .map(|_| random_batch(&scene.rig, &body, args.candidates, args.actors, &mut rng))
        .collect::<Result<_>>()?;
    let request = EvalRequest {
        mismatch: !args.no_mismatch,
        ..EvalRequest::ALL_KERNELS
    };
    if let Some(b) = batches.first() {
        backend.evaluate(&scene, b, &target, &request)?;
    }
    if let (Some(path), Some(b)) = (&args.sheet, batches.first()) {
        let shots = backend.evaluate(&scene, b, &target, &images)?;
        let target_png = Target::from_mask(
            Mask::from_fn(args.size as usize, args.size as usize, |x, y| {
                target
                    .bits
                    .get(y * args.size as usize + x)
                    .is_some_and(|&t| t != 0)
            }),
            &TargetOptions::default(),
        );
        let tiles: Vec<_> = shots
            .iter()
            .map(|r| {
                shadow_raster::shadow_overlay(
                    &crate::shadow::shadow_image(r, args.size, args.size),
                    Some(&target_png),
                )
            })
            .collect();
        let captions: Vec<String> = shots
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let t = shadow_raster::eval::ShadowTerms::new(r, &target);
                format!("{k} XOR {}", t.coverage())
            })
            .collect();
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        shadow_raster::write_png(path, &shadow_raster::contact_sheet(&tiles, 8, &captions))?;
    }
    let progress = indicatif::ProgressBar::new(args.batches as u64);
    let start = std::time::Instant::now();
    let mut checksum = 0u64;
    for k in 0..args.batches {
        let batch = &batches[k % batches.len()];
        let out = backend.evaluate(&scene, batch, &target, &request)?;
        if k == 0 {
            // The first batch's shadows and costs: comparable across backends and threads.
            checksum = out
                .iter()
                .map(|r| {
                    let t = shadow_raster::eval::ShadowTerms::new(r, &target);
                    u64::from(r.union_area) + u64::from(t.coverage()) + u64::from(t.coherence)
                })
                .sum::<u64>();
        }
        progress.inc(1);
    }
    progress.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let evals = (args.batches * args.candidates) as f64;
    let rate = evals / seconds;
    let value = serde_json::json!({
        "backend": backend.name(),
        "candidates": args.candidates,
        "actors": args.actors,
        "size": args.size,
        "triangles": scene.rig.triangle_count(),
        "vertices": scene.rig.vertex_count(),
        "target_samples": target.samples.len(),
        "batches": args.batches,
        "mismatch_map": !args.no_mismatch,
        "seconds": seconds,
        "evaluations_per_second": rate,
        "ms_per_batch": 1e3 * seconds / args.batches as f64,
        "first_batch_checksum": checksum,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!(
            "{}: {:.0} evaluations/s ({} candidates × {} actors, {}², {} triangles, {:.2} ms per batch)",
            backend.name(),
            rate,
            args.candidates,
            args.actors,
            args.size,
            scene.rig.triangle_count(),
            1e3 * seconds / args.batches as f64
        );
    }
    Ok(())
}
