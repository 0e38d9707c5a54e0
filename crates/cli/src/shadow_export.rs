//! `choreo shadow export`: a solved shadow-theatre stage as a glTF scene, one BVH per actor, or
//! a printable STL/OBJ of the posed bodies on a ground plate (thesis §3.5.3).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use shadow_theatre::export::{
    PrintOptions, ShadowSolution, export_bvh, export_gltf, print, read_solution_json,
};

use crate::motion_io::load_body;

#[derive(Debug, Clone, clap::Args)]
pub struct ShadowExportArgs {
    /// A solution JSON, or a folder holding `solution.json` (one frame) or `frame*.json`
    /// (a sequence, in name order).
    #[arg(long)]
    pub solution: PathBuf,
    /// gltf | stl | obj | bvh.
    #[arg(long)]
    pub format: String,
    /// Output file (.glb, .stl, .obj) or, for bvh, a folder (`actor0.bvh`, …).
    #[arg(long)]
    pub out: PathBuf,
    /// Body glTF; the embedded body when omitted.
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Print lattice spacing in millimetres at print scale (stl/obj).
    #[arg(long, default_value_t = PrintOptions::default().voxel_mm)]
    pub voxel_mm: f64,
    /// Print scale, model size / stage size (stl/obj; 0.1 = 1:10).
    #[arg(long, default_value_t = PrintOptions::default().scale)]
    pub scale: f64,
    /// Which frame of a sequence to print (stl/obj).
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Seconds per frame of a sequence (gltf/bvh).
    #[arg(long, default_value_t = 1.0 / 30.0)]
    pub frame_time: f64,
    /// Print a JSON report on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The frames named by `--solution`.
fn load_solutions(path: &Path) -> Result<Vec<ShadowSolution>> {
    if !path.is_dir() {
        return Ok(vec![read_solution_json(path)?]);
    }
    let single = path.join("solution.json");
    if single.is_file() {
        return Ok(vec![read_solution_json(&single)?]);
    }
    let mut frames: Vec<PathBuf> = std::fs::read_dir(path)
        .with_context(|| format!("listing {}", path.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|e| e == "json")
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("frame"))
        })
        .collect();
    frames.sort();
    if frames.is_empty() {
        bail!(
            "{}: no solution.json or frame*.json in this folder",
            path.display()
        );
    }
    frames
        .iter()
        .map(|f| read_solution_json(f).map_err(Into::into))
        .collect()
}

pub fn run(args: &ShadowExportArgs) -> Result<()> {
    let solutions = load_solutions(&args.solution)?;
    let body = load_body(args.body.as_deref())?;
    let started = Instant::now();
    let mut report = serde_json::json!({
        "format": args.format,
        "out": args.out.display().to_string(),
        "frames": solutions.len(),
        "actors": solutions[0].actors.len(),
    });
    match args.format.as_str() {
        "gltf" | "glb" => {
            export_gltf(&args.out, &body, &solutions, args.frame_time)?;
            eprintln!(
                "wrote {} ({} actors, {} frames, light and screen)",
                args.out.display(),
                solutions[0].actors.len(),
                solutions.len()
            );
        }
        "bvh" => {
            let paths = export_bvh(&args.out, &body, &solutions, args.frame_time)?;
            for p in &paths {
                eprintln!("wrote {}", p.display());
            }
            report["files"] = paths.iter().map(|p| p.display().to_string()).collect();
        }
        "stl" | "obj" => {
            let ext_ok = print::PrintFormat::from_path(&args.out)
                .is_some_and(|f| (f == print::PrintFormat::Stl) == (args.format == "stl"));
            if !ext_ok {
                bail!(
                    "--out {}: expected a .{} file for --format {}",
                    args.out.display(),
                    args.format,
                    args.format
                );
            }
            let Some(solution) = solutions.get(args.frame) else {
                bail!(
                    "--frame {}: the solution has {} frames",
                    args.frame,
                    solutions.len()
                );
            };
            let options = PrintOptions {
                voxel_mm: args.voxel_mm,
                scale: args.scale,
                ..PrintOptions::default()
            };
            let spinner = indicatif::ProgressBar::new_spinner();
            spinner.set_message(format!(
                "sampling bodies, plate and supports on a {} mm lattice, marching tetrahedra",
                options.voxel_mm
            ));
            spinner.enable_steady_tick(std::time::Duration::from_millis(200));
            let (mesh, print_report) = print::build_print_mesh(&body, solution, &options)?;
            spinner.finish_and_clear();
            let s = &print_report.stats;
            if !s.is_closed_manifold() {
                bail!(
                    "print mesh is not a closed manifold ({} bad edges)",
                    s.bad_edges
                );
            }
            let note = format!(
                "choreo shadow print, mm, Y up, scale {}, voxel {} mm",
                options.scale, options.voxel_mm
            );
            let bytes = if args.format == "stl" {
                print::encode_stl(&mesh, &note)
            } else {
                print::encode_obj(&mesh, &note).into_bytes()
            };
            crate::motion_io::write_atomic(&args.out, &bytes)?;
            let png = args.out.with_extension("png");
            shadow_theatre::export::preview::write_views_png(&png, &mesh, 512)?;
            eprintln!(
                "wrote {} ({} triangles, {:.1} cm³, {:.0}×{:.0}×{:.0} mm, {} component, Euler {}, \
                 {} bad edges) and {}",
                args.out.display(),
                s.triangles,
                s.volume / 1000.0,
                s.bbox_max[0] - s.bbox_min[0],
                s.bbox_max[1] - s.bbox_min[1],
                s.bbox_max[2] - s.bbox_min[2],
                s.components,
                s.euler_characteristic,
                s.bad_edges,
                png.display()
            );
            report["print"] = serde_json::to_value(&print_report)?;
            report["preview"] = png.display().to_string().into();
        }
        other => bail!("--format {other}: expected gltf, stl, obj or bvh"),
    }
    report["seconds"] = started.elapsed().as_secs_f64().into();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}
