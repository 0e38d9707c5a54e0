//! `choreo shadow morph`: a consistently triangulated target sequence from one silhouette by
//! as-rigid-as-possible shape manipulation with handle keyframes (thesis §3.4, Alg. 1 input).

use std::path::PathBuf;

use anyhow::{Context, Result};
use glam::DVec2;
use image::{Rgb, RgbImage};
use shadow_raster::picture::{contact_sheet, write_png};
use shadow_raster::target::Mask;
use shadow_theatre::morph::{
    HandleKeyframes, MeshOptions, MorphOptions, TargetSequence, morph_sequence,
};

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Target silhouette PNG (bright = shape); its largest component is meshed, holes kept.
    #[arg(long)]
    pub target: PathBuf,
    /// Handle keyframes JSON (schema in assets/sequences/README.md).
    #[arg(long)]
    pub handles: PathBuf,
    /// Output folder: frame_NNN.png masks, sequence.json, contact_sheet.png (frames over the
    /// rest shape in grey, handles red) and mesh.png (the rest triangulation, 2×).
    #[arg(long)]
    pub out: PathBuf,
    /// Largest triangle area of the mesh, square pixels.
    #[arg(long, default_value_t = MeshOptions::default().max_triangle_area)]
    pub max_triangle_area: f64,
    /// Douglas–Peucker tolerance of the boundary polygon, pixels.
    #[arg(long, default_value_t = MeshOptions::default().simplify_tolerance)]
    pub simplify_tolerance: f64,
    /// Smallest interior angle the mesh refinement aims for, degrees.
    #[arg(long, default_value_t = MeshOptions::default().min_angle_deg)]
    pub min_angle: f64,
    /// Draw every frame's triangle edges on the contact sheet too.
    #[arg(long)]
    pub wireframe: bool,
    /// Contact sheet columns.
    #[arg(long, default_value_t = 4)]
    pub columns: usize,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &Args) -> Result<()> {
    let start = std::time::Instant::now();
    let mask = Mask::read_png(&args.target, 128)?;
    let keyframes = HandleKeyframes::read(&args.handles)?;
    let options = MorphOptions {
        mesh: MeshOptions {
            max_triangle_area: args.max_triangle_area,
            simplify_tolerance: args.simplify_tolerance,
            min_angle_deg: args.min_angle,
            ..MeshOptions::default()
        },
        ..MorphOptions::default()
    };
    let source = args
        .target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let progress = indicatif::ProgressBar::new(keyframes.frames as u64);
    let outcome = morph_sequence(&mask, &source, &keyframes, &options, |done, _| {
        progress.set_position(done as u64)
    })
    .with_context(|| {
        format!(
            "morphing {} with {}",
            args.target.display(),
            args.handles.display()
        )
    })?;
    progress.finish_and_clear();
    let sequence = &outcome.sequence;
    sequence.write(&args.out)?;
    let tiles: Vec<RgbImage> = (0..sequence.frames.len())
        .map(|i| frame_tile(sequence, i, 1, args.wireframe))
        .collect();
    let captions: Vec<String> = outcome
        .frames
        .iter()
        .map(|r| {
            format!(
                "{} A={:.3} D={:.2}",
                r.index, r.area_ratio, r.max_distortion
            )
        })
        .collect();
    let sheet = contact_sheet(&tiles, args.columns, &captions);
    write_png(&args.out.join("contact_sheet.png"), &sheet)?;
    write_png(
        &args.out.join("mesh.png"),
        &frame_tile(sequence, 0, 2, true),
    )?;
    let max_distortion = outcome
        .frames
        .iter()
        .map(|r| r.max_distortion)
        .fold(1.0, f64::max);
    if args.json {
        let value = serde_json::json!({
            "target": args.target.display().to_string(),
            "out": args.out.display().to_string(),
            "vertices": outcome.mesh.vertices,
            "triangles": outcome.mesh.triangles,
            "boundary_vertices": outcome.mesh.boundary_vertices,
            "holes": outcome.mesh.holes,
            "min_angle_deg": outcome.mesh.min_angle_deg,
            "rest_iou": outcome.rest_iou,
            "handles": sequence.handles.iter().map(|h| serde_json::json!({
                "name": h.name,
                "vertex": h.vertex,
                "snap_distance": sequence.triangulation.vertices.get(h.vertex as usize).map(|v| h.rest.distance(*v)),
            })).collect::<Vec<_>>(),
            "frames": sequence.frames.len(),
            "fps": sequence.fps,
            "max_distortion": max_distortion,
            "per_frame": outcome.frames,
            "seconds": start.elapsed().as_secs_f64(),
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!(
            "{}: {} vertices, {} triangles, {} frames (rest IoU {:.4}, max distortion {:.3}) → {}",
            source,
            outcome.mesh.vertices,
            outcome.mesh.triangles,
            sequence.frames.len(),
            outcome.rest_iou,
            max_distortion,
            args.out.display()
        );
    }
    Ok(())
}

/// Frame `i`'s mask (white) over the rest shape (grey), with its handles and optionally its
/// triangle edges, enlarged `scale` times.
fn frame_tile(sequence: &TargetSequence, i: usize, scale: u32, wireframe: bool) -> RgbImage {
    let mask = sequence.frame_mask(i);
    let rest = sequence.rest_mask();
    let (w, h) = (
        sequence.width as u32 * scale,
        sequence.height as u32 * scale,
    );
    let mut img = RgbImage::from_fn(w, h, |x, y| {
        let (px, py) = (i64::from(x / scale), i64::from(y / scale));
        match (mask.get(px, py), rest.get(px, py)) {
            (true, _) => Rgb([235, 235, 235]),
            (false, true) => Rgb([85, 85, 100]),
            (false, false) => Rgb([30, 30, 40]),
        }
    });
    let Some(frame) = sequence.frames.get(i) else {
        return img;
    };
    let s = f64::from(scale);
    if wireframe {
        for t in &sequence.triangulation.triangles {
            for k in 0..3 {
                let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
                draw_line(
                    &mut img,
                    frame.vertices[a] * s,
                    frame.vertices[b] * s,
                    [90, 140, 220],
                );
            }
        }
    }
    for handle in &sequence.handles {
        let Some(&p) = frame.vertices.get(handle.vertex as usize) else {
            continue;
        };
        let p = p * s;
        let r = 2 * scale as i64;
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (p.x as i64 + dx, p.y as i64 + dy);
                if dx * dx + dy * dy <= r * r
                    && x >= 0
                    && y >= 0
                    && x < i64::from(w)
                    && y < i64::from(h)
                {
                    img.put_pixel(x as u32, y as u32, Rgb([230, 60, 40]));
                }
            }
        }
    }
    img
}

fn draw_line(img: &mut RgbImage, a: DVec2, b: DVec2, colour: [u8; 3]) {
    let steps = (b - a).abs().max_element().ceil().max(1.0) as usize;
    for k in 0..=steps {
        let p = a.lerp(b, k as f64 / steps as f64);
        let (x, y) = (p.x.floor(), p.y.floor());
        if x >= 0.0 && y >= 0.0 && x < f64::from(img.width()) && y < f64::from(img.height()) {
            img.put_pixel(x as u32, y as u32, Rgb(colour));
        }
    }
}
