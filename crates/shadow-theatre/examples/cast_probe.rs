//! Scores a hand-made cast of library poses against a target, optionally refined by block
//! sweeps: what a given arrangement of actors can reach. Each entry is a library pose's name
//! and the floor point (x, z) it stands on; overlays go to `OUT.cast.png` and, with
//! `GENERATIONS` > 0, `OUT.swept.png`.
//!
//! `cargo run --release -p shadow-theatre --example cast_probe -- TARGET.png GENERATIONS OUT "POSE NAME|x|z" ...`

use anyhow::{Context, Result, bail};
use shadow_raster::cpu::CpuBackend;
use shadow_raster::eval::EvalRequest;
use shadow_raster::raster::ShadowImage;
use shadow_raster::stage::Stage;
use shadow_raster::target::{Mask, Placement, PlacementOptions, Target, TargetOptions};
use shadow_theatre::casting::library::canonical_poses;
use shadow_theatre::energy::{EnergyWeights, Problem};
use skeleton::ForwardKinematics;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [target, generations, out, entries @ ..] = args.as_slice() else {
        bail!("usage: cast_probe TARGET.png GENERATIONS OUT \"POSE|x|z\" ...");
    };
    let generations: u64 = generations.parse()?;
    let stage = Stage::default();
    let options = TargetOptions::default();
    let source = Mask::read_png(std::path::Path::new(target), options.threshold)?;
    let placed = Placement::standing_on_floor(&source, &stage, &PlacementOptions::default())
        .context("placement")?;
    let [w, h] = stage.screen.resolution;
    let mask = placed.resample(&source, w as usize, h as usize);
    let target = Target::from_mask(mask, &options);
    let body = skeleton::mesh::load_gltf(
        &skeleton::data::test_assets_dir().join("body/makehuman_cmu_mb.glb"),
    )?;
    let lod = shadow_raster::decimate(&body, shadow_raster::lod::DEFAULT_LOD_TRIANGLES)?;
    let p = Problem::new(&stage, &body, &lod, &target, EnergyWeights::default(), &[])?;
    let library = canonical_poses();
    let mut fk = ForwardKinematics::default();
    let mut x = Vec::new();
    for e in entries {
        let parts: Vec<&str> = e.split('|').collect();
        let [name, px, pz] = parts.as_slice() else {
            bail!("entry {e}: expected POSE|x|z");
        };
        let (px, pz): (f64, f64) = (px.parse()?, pz.parse()?);
        let pose = library
            .iter()
            .find(|q| q.name == *name)
            .with_context(|| format!("no library pose {name}"))?;
        let s = shadow_theatre::casting::steady(&p, pose, pz, &mut fk);
        x.extend(s.params(px, pz));
    }
    let actors = entries.len();
    let mut cpu = CpuBackend::new();
    let all = EvalRequest {
        parts: true,
        mismatch: true,
        images: true,
        ..EvalRequest::default()
    };
    let report = |label: &str, x: &[f64], cpu: &mut CpuBackend| -> Result<()> {
        let e = p.evaluate(cpu, &[x], actors, &all)?.remove(0);
        let reports = p.actor_reports(&e.actors);
        let com = reports
            .iter()
            .map(|r| r.com_margin)
            .fold(f64::INFINITY, f64::min);
        println!(
            "{label}: IoU {:.4} energy {:.4} min COM margin {com:.3}",
            e.terms.iou, e.energy
        );
        let image = ShadowImage {
            width: w,
            height: h,
            bits: e.raw.image.clone(),
        };
        let path = format!("{out}.{label}.png");
        shadow_raster::write_png(
            std::path::Path::new(&path),
            &shadow_raster::shadow_overlay(&image, Some(&target)),
        )?;
        Ok(())
    };
    report("cast", &x, &mut cpu)?;
    if generations > 0 {
        let (xr, _, evals) =
            shadow_theatre::solver::block_sweeps(&p, &mut cpu, &x, actors, generations, 2, 1)?;
        println!("{evals} evaluations");
        report("swept", &xr, &mut cpu)?;
    }
    Ok(())
}
