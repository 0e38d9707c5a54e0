//! `choreo scene`: candidate scenes from an event graph (thesis §4.3): generate, export,
//! random graphs. Each subcommand group lives in its own function; new groups (rank, plot,
//! …) add a variant to [`SceneCommand`] and an arm to [`run`].

use anyhow::{Context, bail};
use motion_graph::event_graph::{EventEntry, EventGraphFile, load_event_graph};
use motion_graph::generate::{GenerateOptions, Generator};
use motion_graph::interaction::InteractionPair;
use motion_graph::pipeline;
use motion_graph::scene::SceneSet;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Clone, clap::Args)]
pub struct SceneArgs {
    #[command(subcommand)]
    pub command: SceneCommand,
}

#[derive(Debug, Clone, clap::Subcommand)]
pub enum SceneCommand {
    /// Generate candidate scenes for an event graph from a built motion directory.
    Generate(GenerateArgs),
    /// Export one scene as one BVH per character or as an animated glTF scene.
    Export(ExportArgs),
    /// Write a random fight event graph.
    Random(RandomArgs),
    /// Rank the candidate scenes (quality, VisualRank or DivRank) with coverage figures.
    Rank(crate::scene_rank::RankArgs),
    /// MDS scatter PNG of the set with each method's top k marked, and the coverage table.
    Plot(crate::scene_rank::PlotArgs),
    /// Action replacement at one event by dynamic programming (Eqs. 4.11–4.13).
    Replace(crate::scene_rank::ReplaceArgs),
    /// Partner changing: new crossing pairs for one event's interaction.
    Partner(crate::scene_rank::PartnerArgs),
    /// Add a position/facing constraint and re-solve the Laplacian edit.
    Constrain(crate::scene_rank::ConstrainArgs),
}

#[derive(Debug, Clone, clap::Args)]
pub struct GenerateArgs {
    /// Event graph (JSON).
    #[arg(long)]
    pub graph: PathBuf,
    /// A directory written by `choreo motion build`.
    #[arg(long)]
    pub db: PathBuf,
    #[arg(long, default_value_t = 1000)]
    pub count: usize,
    #[arg(long, default_value_t = 10_000)]
    pub samples_per_cycle: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory (scenes.bin, summary.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the figures as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, clap::ValueEnum, PartialEq, Eq)]
pub enum ExportFormat {
    Bvh,
    Gltf,
    /// A PNG strip of skinned silhouettes (side view of the first interaction's line, and
    /// from above) at the interaction frames, one colour per character.
    Strip,
}

#[derive(Debug, Clone, clap::Args)]
pub struct ExportArgs {
    /// A directory written by `choreo scene generate`.
    #[arg(long)]
    pub scenes: PathBuf,
    /// The motion directory the scenes were generated from (default: recorded in the set).
    #[arg(long)]
    pub db: Option<PathBuf>,
    #[arg(long)]
    pub index: usize,
    #[arg(long, value_enum)]
    pub format: ExportFormat,
    /// A directory for BVH (one file per character), a .glb file for glTF, a .png for strip.
    #[arg(long)]
    pub out: PathBuf,
    /// Output frame rate.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Skinned body (.gltf/.glb) for glTF; default the embedded body.
    #[arg(long)]
    pub body: Option<PathBuf>,
}

#[derive(Debug, Clone, clap::Args)]
pub struct RandomArgs {
    #[arg(long, default_value_t = 20)]
    pub actors: usize,
    #[arg(long, default_value_t = 268)]
    pub events: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: &SceneArgs) -> anyhow::Result<()> {
    match &args.command {
        SceneCommand::Generate(a) => generate(a),
        SceneCommand::Export(a) => export(a),
        SceneCommand::Random(a) => random(a),
        SceneCommand::Rank(a) => crate::scene_rank::run_rank(a),
        SceneCommand::Plot(a) => crate::scene_rank::run_plot(a),
        SceneCommand::Replace(a) => crate::scene_rank::run_replace(a),
        SceneCommand::Partner(a) => crate::scene_rank::run_partner(a),
        SceneCommand::Constrain(a) => crate::scene_rank::run_constrain(a),
    }
}

/// Peak resident memory of this process (Linux `VmHWM`), in MiB.
fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

pub(crate) const DB_LINK: &str = "db_dir.txt";

/// The motion directory of a scene set: `--db` when given, else the one `scene generate`
/// recorded in the set's directory.
pub(crate) fn db_dir(scenes: &std::path::Path, db: Option<&PathBuf>) -> anyhow::Result<PathBuf> {
    if let Some(d) = db {
        return Ok(d.clone());
    }
    let p = scenes.join(DB_LINK);
    Ok(PathBuf::from(
        std::fs::read_to_string(&p)
            .with_context(|| format!("reading '{}' (or pass --db)", p.display()))?
            .trim(),
    ))
}

fn load_pairs(db_dir: &Path) -> anyhow::Result<Vec<InteractionPair>> {
    let p = db_dir.join(pipeline::PAIRS_FILE);
    let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))
}

fn generate(a: &GenerateArgs) -> anyhow::Result<()> {
    if a.count == 0 {
        bail!("--count: expected at least 1 scene");
    }
    let t = Instant::now();
    let (db, segments, graph, paths) = pipeline::load(&a.db)
        .with_context(|| format!("loading the motion directory {}", a.db.display()))?;
    let pairs = load_pairs(&a.db)?;
    let t_load = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let verbs: BTreeSet<String> = segments
        .iter()
        .filter(|s| s.is_event())
        .map(|s| s.verb.clone())
        .collect();
    let labels: BTreeSet<String> = segments
        .iter()
        .flat_map(|s| s.adverbs.iter().chain(&s.phrases).cloned())
        .collect();
    let event_graph = load_event_graph(&a.graph, &verbs, &labels)?;
    let options = GenerateOptions {
        count: a.count,
        samples_per_cycle: a.samples_per_cycle,
        seed: a.seed,
        ..GenerateOptions::default()
    };
    let generator = Generator::new(
        &db,
        &segments,
        &graph,
        &paths,
        &pairs,
        &event_graph,
        options,
    )
    .with_context(|| format!("event graph {}", a.graph.display()))?;
    let t_prepare = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let bar = indicatif::ProgressBar::new(a.count as u64);
    if a.json {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} scenes {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let set = generator
        .generate(&|| bar.inc(1))
        .with_context(|| format!("generating scenes for {}", a.graph.display()))?;
    bar.finish_and_clear();
    let t_generate = t.elapsed().as_secs_f64();
    let t = Instant::now();
    set.save(&a.out)?;
    let db_abs = std::fs::canonicalize(&a.db).unwrap_or_else(|_| a.db.clone());
    motion_io_write(&a.out.join(DB_LINK), db_abs.to_string_lossy().as_bytes())?;
    let t_save = t.elapsed().as_secs_f64();
    let n = set.scenes.len() as f64;
    let h = 1.0 / db.fps;
    let within = set
        .scenes
        .iter()
        .filter(|s| s.residuals.within(0.05, h))
        .count();
    let mut contact: Vec<f64> = set
        .scenes
        .iter()
        .flat_map(|s| s.residuals.contact.iter().copied())
        .collect();
    contact.sort_by(f64::total_cmp);
    let median = |v: &[f64]| v.get(v.len() / 2).copied().unwrap_or(0.0);
    let max_of = |f: &dyn Fn(&motion_graph::scene::CandidateScene) -> f64| {
        set.scenes.iter().map(f).fold(0.0, f64::max)
    };
    let mut xi: Vec<f64> = set
        .scenes
        .iter()
        .flat_map(|s| s.residuals.cycle_xi.iter().copied())
        .collect();
    xi.sort_by(f64::total_cmp);
    let bytes = std::fs::metadata(a.out.join(motion_graph::scene::SCENES_FILE))
        .map(|m| m.len())
        .unwrap_or(0);
    let report = json!({
        "graph": event_graph.name,
        "characters": event_graph.characters.len(),
        "events": generator.preparation.events,
        "edges": generator.preparation.edges,
        "cycles": generator.preparation.cycles,
        "cycle_walks": generator.preparation.cycle_descriptions,
        "candidates_before_pruning": generator.preparation.candidates_before_pruning,
        "candidates_after_pruning": generator.preparation.candidates_after_pruning,
        "pruned_clips": generator.preparation.pruned,
        "pseudo_idle_edges": generator.preparation.pseudo_idle_edges,
        "scenes": set.scenes.len(),
        "samples_per_cycle": a.samples_per_cycle,
        "seed": a.seed,
        "seconds": {
            "load": t_load,
            "prepare": t_prepare,
            "generate": t_generate,
            "save": t_save,
        },
        "peak_memory_mib": peak_memory_mib(),
        "scenes_bin_bytes": bytes,
        "residuals": {
            "share_within_5cm_1frame": within as f64 / n,
            "max_position_m": max_of(&|s| s.residuals.position),
            "max_angle_rad": max_of(&|s| s.residuals.angle),
            "max_time_s": max_of(&|s| s.residuals.time),
            "median_cycle_xi": median(&xi),
            "max_cycle_xi": xi.last().copied().unwrap_or(0.0),
            "median_contact_m": median(&contact),
            "mean_duration_s": set.scenes.iter().map(|s| s.duration).sum::<f64>() / n,
        },
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{}: {} events, {} edges, {} cycles; {} of {} candidates kept after pruning",
            event_graph.name,
            generator.preparation.events,
            generator.preparation.edges,
            generator.preparation.cycles,
            generator.preparation.candidates_after_pruning,
            generator.preparation.candidates_before_pruning
        );
        println!(
            "{} scenes in {:.2} s ({:.1}% within 5 cm and one frame) → {}",
            set.scenes.len(),
            t_generate,
            100.0 * within as f64 / n,
            a.out.display()
        );
    }
    Ok(())
}

fn motion_io_write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    crate::motion_io::write_atomic(path, bytes)
}

fn export(a: &ExportArgs) -> anyhow::Result<()> {
    let set = SceneSet::load(&a.scenes)?;
    let db_dir = db_dir(&a.scenes, a.db.as_ref())?;
    let db = motion_graph::db::MotionDb::load_cache(&db_dir)
        .with_context(|| format!("loading the database in {}", db_dir.display()))?;
    if db.checksum != set.info.db_checksum {
        bail!(
            "{}: the scenes were generated from another database (checksum {:#x}, this one {:#x})",
            db_dir.display(),
            set.info.db_checksum,
            db.checksum
        );
    }
    let Some(scene) = set.scenes.get(a.index) else {
        bail!(
            "--index {}: the set has {} scenes (0..{})",
            a.index,
            set.scenes.len(),
            set.scenes.len().saturating_sub(1)
        );
    };
    if !(a.fps.is_finite() && a.fps > 0.0) {
        bail!("--fps: expected a positive frame rate, got {}", a.fps);
    }
    let motions = scene.motions(&db, a.fps)?;
    match a.format {
        ExportFormat::Bvh => {
            std::fs::create_dir_all(&a.out)
                .with_context(|| format!("creating {}", a.out.display()))?;
            for (c, m) in scene.characters.iter().zip(&motions) {
                let path = a.out.join(format!("{}.bvh", c.name));
                skeleton::bvh::write_bvh_file(&path, m, &Default::default())?;
                println!("wrote {} ({} frames)", path.display(), m.frame_count());
            }
        }
        ExportFormat::Strip => {
            let body = crate::motion_io::load_body(a.body.as_deref())?;
            let mut retargeted = Vec::with_capacity(motions.len());
            for (c, m) in scene.characters.iter().zip(&motions) {
                let canonical = skeleton::convention::to_canonical(m)
                    .with_context(|| format!("{}: canonical skeleton", c.name))?;
                retargeted.push(
                    skeleton::retarget::retarget(&canonical, &body.skeleton)
                        .with_context(|| format!("{}: retargeting onto the body", c.name))?,
                );
            }
            let (t0, _) = scene.time_span();
            let mut frames: Vec<usize> = scene
                .constraints
                .iter()
                .filter_map(|c| {
                    let t = scene
                        .characters
                        .get(c.active)?
                        .times
                        .get(c.active_frame as usize)?;
                    Some(((t - t0) * a.fps).round() as usize)
                })
                .collect();
            if frames.is_empty() {
                let n = motions.first().map_or(1, |m| m.frame_count());
                frames = (0..6).map(|k| k * n.saturating_sub(1) / 5).collect();
            }
            frames.truncate(8);
            let img = silhouette_strip(&body, &retargeted, &frames, scene)?;
            crate::motion_io::write_atomic(&a.out, &png_bytes(&img)?)?;
            println!(
                "wrote {} ({} frames: {:?})",
                a.out.display(),
                frames.len(),
                frames
            );
        }
        ExportFormat::Gltf => {
            let body = crate::motion_io::load_body(a.body.as_deref())?;
            let mut characters = Vec::with_capacity(motions.len());
            for (c, m) in scene.characters.iter().zip(&motions) {
                let canonical = skeleton::convention::to_canonical(m)
                    .with_context(|| format!("{}: canonical skeleton", c.name))?;
                let retargeted = skeleton::retarget::retarget(&canonical, &body.skeleton)
                    .with_context(|| format!("{}: retargeting onto the body", c.name))?;
                characters.push(skeleton::gltf_export::AnimatedCharacter {
                    mesh: body.clone(),
                    motion: retargeted,
                    world_from_root: skeleton::RigidTransform::IDENTITY,
                });
            }
            if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
            }
            skeleton::gltf_export::write_glb(&a.out, &characters)?;
            println!(
                "wrote {} ({} characters, {} frames)",
                a.out.display(),
                characters.len(),
                motions.first().map_or(0, |m| m.frame_count())
            );
        }
    }
    Ok(())
}

const COLOURS: [[u8; 3]; 8] = [
    [214, 39, 40],
    [31, 119, 180],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
];

fn png_bytes(img: &image::RgbImage) -> anyhow::Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)?;
    Ok(out.into_inner())
}

/// Two rows of tiles (side view across the first interaction, view from above) at `frames`.
fn silhouette_strip(
    body: &skeleton::mesh::SkinnedMesh,
    motions: &[skeleton::Motion],
    frames: &[usize],
    scene: &motion_graph::scene::CandidateScene,
) -> anyhow::Result<image::RgbImage> {
    use skeleton::silhouette::{Framing, View, render_silhouette};
    const TILE: u32 = 320;
    // Turn the world so the first interaction's line runs along +X.
    let yaw = scene
        .constraints
        .first()
        .and_then(|c| {
            let a = scene
                .characters
                .get(c.active)?
                .root_path
                .get(c.active_frame as usize)?;
            let r = scene
                .characters
                .get(c.responsive)?
                .root_path
                .get(c.responsive_frame as usize)?;
            Some((r.z - a.z).atan2(r.x - a.x))
        })
        .unwrap_or(0.0);
    let turn = glam::DQuat::from_rotation_y(-yaw);
    let mut img = image::RgbImage::from_pixel(
        TILE * frames.len() as u32,
        2 * TILE,
        image::Rgb([250, 250, 250]),
    );
    for (col, &f) in frames.iter().enumerate() {
        let skinned: Vec<Vec<glam::Vec3>> = motions
            .iter()
            .map(|m| {
                let pose = &m.poses[f.min(m.frame_count().saturating_sub(1))];
                let world = skeleton::forward_kinematics(&m.skeleton, pose);
                skeleton::skinning::skin(body, &world)
                    .into_iter()
                    .map(|p| (turn * p.as_dvec3()).as_vec3())
                    .collect()
            })
            .collect();
        for (row, view) in [View::Front, View::Top].into_iter().enumerate() {
            let mut lo = glam::DVec2::splat(f64::INFINITY);
            let mut hi = glam::DVec2::splat(f64::NEG_INFINITY);
            for p in skinned.iter().flatten() {
                let q = view.project(*p);
                lo = lo.min(q);
                hi = hi.max(q);
            }
            let framing = Framing::fit((lo, hi), TILE, 0.08);
            for (c, pos) in skinned.iter().enumerate() {
                let bm = render_silhouette(pos, &body.indices, view, TILE, framing);
                let colour = COLOURS[c % COLOURS.len()];
                for y in 0..TILE {
                    for x in 0..TILE {
                        if bm.get(x, y) {
                            let px =
                                img.get_pixel_mut(col as u32 * TILE + x, row as u32 * TILE + y);
                            // Overlaps darken.
                            if px.0 == [250, 250, 250] {
                                px.0 = colour;
                            } else {
                                px.0 = [px.0[0] / 2, px.0[1] / 2, px.0[2] / 2];
                            }
                        }
                    }
                }
            }
            // Floor line in the side view: y = 0.
            if row == 0 {
                let y0 = framing.to_pixel(glam::DVec2::new(0.0, 0.0), TILE, TILE).y;
                if (0.0..TILE as f64).contains(&y0) {
                    for x in 0..TILE {
                        img.put_pixel(col as u32 * TILE + x, y0 as u32, image::Rgb([90, 90, 90]));
                    }
                }
            }
        }
        for y in 0..2 * TILE {
            img.put_pixel(col as u32 * TILE, y, image::Rgb([180, 180, 180]));
        }
    }
    Ok(img)
}

/// A random fight: each event is, with chance 0.27, a punch between a random attacker and
/// defender with any response, else a single fighter's idle (the shipped walks, runs, jumps and
/// kicks are too poorly connected to follow each other in long random chains); events are
/// appended to their characters' sequences in order.
pub fn random_graph(actors: usize, events: usize, seed: u64) -> EventGraphFile {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let characters: Vec<String> = (0..actors).map(|k| format!("A{:02}", k + 1)).collect();
    let mut evs = BTreeMap::new();
    let mut sequences: BTreeMap<String, Vec<String>> =
        characters.iter().map(|c| (c.clone(), Vec::new())).collect();
    let width = events.to_string().len();
    for k in 0..events {
        let id = format!("e{:0width$}", k + 1);
        let a = rng.random_range(0..actors);
        // About a quarter of the events are exchanges between two fighters (as in the
        // thesis' 268-event scene with 320 edges); the rest walks, jumps and idles.
        let single = actors < 2 || rng.random_bool(0.73);
        let entry = if single {
            let verb = "idle";
            EventEntry {
                verb: verb.into(),
                active: vec![characters[a].clone()],
                responsive: vec![],
                response: None,
                labels: vec![],
            }
        } else {
            let mut r = rng.random_range(0..actors - 1);
            if r >= a {
                r += 1;
            }
            EventEntry {
                verb: "punch".into(),
                active: vec![characters[a].clone()],
                responsive: vec![characters[r].clone()],
                response: None,
                labels: vec![],
            }
        };
        for p in entry.active.iter().chain(&entry.responsive) {
            if let Some(s) = sequences.get_mut(p) {
                s.push(id.clone());
            }
        }
        evs.insert(id, entry);
    }
    EventGraphFile {
        name: format!("random-{actors}x{events}-seed{seed}"),
        characters,
        events: evs,
        sequences,
    }
}

fn random(a: &RandomArgs) -> anyhow::Result<()> {
    if a.actors == 0 || a.events == 0 {
        bail!("--actors and --events: expected at least 1");
    }
    let g = random_graph(a.actors, a.events, a.seed);
    let text = serde_json::to_string_pretty(&g)?;
    motion_io_write(&a.out, text.as_bytes())?;
    let index: BTreeMap<&str, usize> = g
        .events
        .keys()
        .enumerate()
        .map(|(i, k)| (k.as_str(), i))
        .collect();
    let mut edges = Vec::new();
    for seq in g.sequences.values() {
        for w in seq.windows(2) {
            if let (Some(&x), Some(&y)) = (index.get(w[0].as_str()), index.get(w[1].as_str())) {
                edges.push((x, y));
            }
        }
    }
    println!(
        "wrote {}: {} actors, {} events, {} edges, {} cycles",
        a.out.display(),
        a.actors,
        g.events.len(),
        edges.len(),
        motion_graph::cycles::cycle_rank(g.events.len(), &edges)
    );
    Ok(())
}
