//! `choreo scene rank | plot | replace | partner | constrain`: ranking and refining candidate
//! scenes (thesis §4.4–4.5) with the `rank` library. This file turns a scene set into the plain
//! inputs the library takes: per scene the event clips (rows of the affinity matrix), the
//! connecting spans between a character's events (ground transform and duration) and the
//! plausibility measurements.

use crate::scene::DB_LINK;
use anyhow::{Context, bail};
use motion_graph::Ground2;
use motion_graph::db::MotionDb;
use motion_graph::interaction::InteractionPair;
use motion_graph::labels::Segment;
use motion_graph::paths::PathTable;
use motion_graph::pipeline;
use motion_graph::scene::{CandidateScene, PieceKind, SceneConstraint, SceneSet};
use rank::affinity::Affinity;
use rank::coverage::{Coverage, coverage, k_medoids};
use rank::graph::DenseGraph;
use rank::plausibility::{PlausibilityTerms, PlausibilityWeights, SceneMeasures, plausibility};
use rank::ranking::{Method, RankOptions, Ranking, RankingGraph, rank_scenes};
use rank::similarity::{ClipDistances, Placement, SceneDescriptor, SimilarityWeights};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SceneMethod {
    Quality,
    Visualrank,
    Divrank,
    DivrankCumulative,
}

impl SceneMethod {
    fn method(self) -> Method {
        match self {
            SceneMethod::Quality => Method::Quality,
            SceneMethod::Visualrank => Method::Visualrank,
            SceneMethod::Divrank => Method::Divrank,
            SceneMethod::DivrankCumulative => Method::DivrankCumulative,
        }
    }
}

/// Inputs shared by the ranking commands.
#[derive(Debug, Clone, clap::Args)]
pub struct SetArgs {
    /// A directory written by `choreo scene generate`.
    #[arg(long)]
    pub scenes: PathBuf,
    /// The motion directory (default: the one recorded in the scene directory).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Plausibility weights (JSON object: deform_spatial, deform_temporal, residual_spatial,
    /// residual_temporal, collision, diversity, preference).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Eq. 4.9's path weight w_p.
    #[arg(long, default_value_t = 1.0)]
    pub w_p: f64,
    /// Eq. 4.9's event-set weight w_s.
    #[arg(long, default_value_t = 1.0)]
    pub w_s: f64,
    /// DivRank's α.
    #[arg(long, default_value_t = 0.25)]
    pub alpha: f64,
    /// PageRank's d / DivRank's λ.
    #[arg(long, default_value_t = 0.85)]
    pub damping: f64,
    /// Keep each scene's k most similar scenes in the ranking graph (0: the dense graph).
    /// The thesis does not say how dense its graph is; 30 neighbours keeps DivRank's walk
    /// local and re-ranking fast.
    #[arg(long, default_value_t = 30)]
    pub neighbours: usize,
    /// k-medoids clusters for the coverage figures.
    #[arg(long, default_value_t = 10)]
    pub clusters: usize,
    /// Seed of the k-medoids restarts.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the inputs of the ranking for inspection to this directory: `terms.f64` (n×n×3
    /// little-endian f64: Eq. 4.9's event, path and Jaccard terms), `penalties.json` and
    /// `clusters.json` (k-medoids medoids and assignment).
    #[arg(long)]
    pub dump: Option<PathBuf>,
}

#[derive(Debug, Clone, clap::Args)]
pub struct RankArgs {
    #[command(flatten)]
    pub set: SetArgs,
    #[arg(long, value_enum, default_value = "divrank")]
    pub method: SceneMethod,
    #[arg(long, default_value_t = 10)]
    pub top: usize,
    /// Re-rank the loaded set with these plausibility weights (repeatable) without
    /// regenerating or recomputing similarities; each is timed over `--repeat` runs.
    #[arg(long)]
    pub rerank: Vec<PathBuf>,
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, clap::Args)]
pub struct PlotArgs {
    #[command(flatten)]
    pub set: SetArgs,
    /// PNG: MDS scatter with the top k of quality, VisualRank, DivRank and cumulative DivRank,
    /// one panel each.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 10)]
    pub top: usize,
    /// SMACOF iterations after the classical MDS start (0: classical only).
    #[arg(long, default_value_t = 100)]
    pub smacof: usize,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, clap::Args)]
pub struct ReplaceArgs {
    #[command(flatten)]
    pub set: SetArgs,
    #[arg(long)]
    pub index: usize,
    /// Event id of the graph.
    #[arg(long)]
    pub event: String,
    /// How many alternatives to list.
    #[arg(long, default_value_t = 5)]
    pub list: usize,
    /// Also run the O(N^p) brute force on the best alternative and compare.
    #[arg(long)]
    pub check: bool,
    /// Write the set with the edited scene (the chosen alternative spliced in with the DP's
    /// connecting paths, interactions re-solved) to this directory; `scene export` reads it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Which listed alternative `--out` writes (default: the best one that differs from the
    /// current clips).
    #[arg(long)]
    pub choice: Option<usize>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, clap::Args)]
pub struct PartnerArgs {
    #[command(flatten)]
    pub set: SetArgs,
    #[arg(long)]
    pub index: usize,
    #[arg(long)]
    pub event: String,
    /// Largest relative-position difference of corresponding interactions (m).
    #[arg(long, default_value_t = 0.3)]
    pub translation: f64,
    /// Largest relative-facing difference (rad).
    #[arg(long, default_value_t = 0.5)]
    pub angle: f64,
    /// Largest contact-distance difference (m).
    #[arg(long, default_value_t = 0.1)]
    pub distance: f64,
    /// Write the set with the edited scene (the crossing pair at the event, connected by the
    /// action-replacement DP, its halfway constraint met by the edit) to this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Which listed crossing `--out` writes (default 0: the smallest mismatch).
    #[arg(long)]
    pub choice: Option<usize>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, clap::Args)]
pub struct ConstrainArgs {
    #[command(flatten)]
    pub set: SetArgs,
    #[arg(long)]
    pub index: usize,
    /// Character name.
    #[arg(long)]
    pub character: String,
    /// Scene time (s).
    #[arg(long)]
    pub time: f64,
    /// Ground position `X,Z` (m).
    #[arg(long)]
    pub position: String,
    /// Facing (degrees about +Y); default: keep the current facing.
    #[arg(long)]
    pub facing: Option<f64>,
    /// Handle weight relative to the Laplacian shape terms.
    #[arg(long, default_value_t = 100.0)]
    pub weight: f64,
    /// Write the set with the edited scene to this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

/// A loaded scene set with its motion directory and affinity matrix.
struct Ctx {
    set: SceneSet,
    db: MotionDb,
    db_dir: PathBuf,
    segments: Vec<Segment>,
    paths: PathTable,
    affinity: Affinity,
    load_seconds: f64,
}

fn load(a: &SetArgs) -> anyhow::Result<Ctx> {
    let t = Instant::now();
    let set = SceneSet::load(&a.scenes)
        .with_context(|| format!("loading scenes from '{}'", a.scenes.display()))?;
    if set.scenes.is_empty() {
        bail!("'{}': the set has no scenes", a.scenes.display());
    }
    let db_dir = crate::scene::db_dir(&a.scenes, a.db.as_ref())?;
    let (db, segments, _graph, paths) = pipeline::load(&db_dir)
        .with_context(|| format!("loading the motion directory '{}'", db_dir.display()))?;
    if db.checksum != set.info.db_checksum {
        bail!(
            "'{}': the scenes were generated from another database (checksum {:#x}, this one {:#x})",
            db_dir.display(),
            set.info.db_checksum,
            db.checksum
        );
    }
    let events = rank::affinity::event_clips(&segments);
    let (affinity, _) = rank::affinity::load_or_build(&db, &events, &db_dir)?;
    Ok(Ctx {
        set,
        db,
        db_dir,
        segments,
        paths,
        affinity,
        load_seconds: t.elapsed().as_secs_f64(),
    })
}

/// One event-clip piece of a character: (event, segment name, first node, last node).
fn event_pieces(scene: &CandidateScene, c: usize) -> Vec<(usize, String, usize, usize)> {
    let mut v: Vec<_> = scene
        .characters
        .get(c)
        .map(|ch| {
            ch.pieces
                .iter()
                .filter_map(|p| match &p.kind {
                    PieceKind::EventClip { event, segment } if p.len > 0 => Some((
                        *event,
                        segment.clone(),
                        p.start as usize,
                        (p.start + p.len - 1) as usize,
                    )),
                    _ => None,
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort_by_key(|x| x.2);
    v
}

/// The plain Eq. 4.9 inputs of one scene.
fn descriptor(ctx: &Ctx, scene: &CandidateScene) -> anyhow::Result<SceneDescriptor> {
    let n_events = ctx.set.info.events.len();
    let mut events: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n_events];
    let mut paths = Vec::new();
    let fps = ctx.db.fps;
    for (c, ch) in scene.characters.iter().enumerate() {
        let pieces = event_pieces(scene, c);
        for (e, seg, _, _) in &pieces {
            let id = ctx.affinity.index(seg).with_context(|| {
                format!(
                    "scene {}: event clip '{seg}' is not in the affinity matrix",
                    scene.index
                )
            })?;
            if let Some(slot) = events.get_mut(*e) {
                slot.push((c, id));
            }
        }
        for w in pieces.windows(2) {
            let (end, start) = (w[0].3, w[1].2);
            let (Some(a), Some(b)) = (ch.original_path.get(end), ch.original_path.get(start))
            else {
                bail!(
                    "scene {}: character {} has fewer path frames than pieces",
                    scene.index,
                    ch.name
                );
            };
            paths.push(Placement {
                transform: a.relative(b),
                time: start.saturating_sub(end) as f64 / fps,
            });
        }
    }
    Ok(SceneDescriptor {
        events: events
            .into_iter()
            .map(|mut v| {
                v.sort();
                v.into_iter().map(|(_, id)| id).collect()
            })
            .collect(),
        paths,
    })
}

/// Body-sphere collision (P_col) sampled at 10 frames per second.
fn collision(ctx: &Ctx, scene: &CandidateScene) -> anyhow::Result<f64> {
    let fps = 10.0;
    let motions = scene.motions(&ctx.db, fps)?;
    let names: Vec<String> = ctx
        .db
        .skeleton
        .joints()
        .iter()
        .map(|j| j.name.clone())
        .collect();
    let frames = motions.iter().map(|m| m.poses.len()).min().unwrap_or(0);
    let mut per_frame = Vec::with_capacity(frames);
    for f in 0..frames {
        let chars = motions
            .iter()
            .map(|m| {
                let world = skeleton::forward_kinematics(&m.skeleton, &m.poses[f]);
                let pos: Vec<glam::DVec3> = world.iter().map(|t| t.translation).collect();
                rank::plausibility::body_spheres(&names, &pos)
            })
            .collect();
        per_frame.push(chars);
    }
    let (t0, _) = scene.time_span();
    Ok(rank::plausibility::collision_penalty(
        &per_frame,
        t0,
        1.0 / fps,
        &intended_contacts(scene),
    ))
}

/// The scene-time spans of each interaction's clips (from the first clip's start to the last
/// one's end, both characters), where their bodies are meant to meet.
fn intended_contacts(scene: &CandidateScene) -> Vec<rank::plausibility::IntendedContact> {
    let span = |c: usize, e: usize| -> Option<(f64, f64)> {
        let ch = scene.characters.get(c)?;
        let p = ch.pieces.iter().find(|p| {
            p.len > 0 && matches!(&p.kind, PieceKind::EventClip { event, .. } if *event == e)
        })?;
        let a = *ch.times.get(p.start as usize)?;
        let b = *ch.times.get((p.start + p.len - 1) as usize)?;
        Some((a, b))
    };
    scene
        .constraints
        .iter()
        .filter_map(|k| {
            let (a0, a1) = span(k.active, k.event)?;
            let (b0, b1) = span(k.responsive, k.event)?;
            Some(rank::plausibility::IntendedContact {
                a: k.active,
                b: k.responsive,
                from: a0.min(b0),
                to: a1.max(b1),
            })
        })
        .collect()
}

fn measures(
    ctx: &Ctx,
    scene: &CandidateScene,
    d: &SceneDescriptor,
) -> anyhow::Result<SceneMeasures> {
    Ok(SceneMeasures {
        deform_spatial: scene.energies.spatial,
        deform_temporal: scene.energies.temporal,
        residual_spatial: scene.residuals.position + scene.residuals.angle,
        residual_temporal: scene.residuals.time,
        collision: collision(ctx, scene)?,
        clips: d.events.iter().flatten().copied().collect(),
    })
}

/// Everything the ranking needs, computed once per invocation.
struct Prepared {
    measures: Vec<SceneMeasures>,
    distances: Vec<f64>,
    graph: RankingGraph,
    clusters: rank::coverage::Medoids,
    seconds: BTreeMap<&'static str, f64>,
}

fn prepare(ctx: &Ctx, a: &SetArgs, quiet: bool) -> anyhow::Result<Prepared> {
    let mut seconds = BTreeMap::new();
    seconds.insert("load", ctx.load_seconds);
    let t = Instant::now();
    let n = ctx.set.scenes.len();
    let bar = indicatif::ProgressBar::new(n as u64);
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let mut descriptors = Vec::with_capacity(n);
    let mut measures_v = Vec::with_capacity(n);
    for s in &ctx.set.scenes {
        let d = descriptor(ctx, s)?;
        measures_v.push(measures(ctx, s, &d)?);
        descriptors.push(d);
        bar.inc(1);
    }
    bar.finish_and_clear();
    seconds.insert("scene_inputs", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let w = SimilarityWeights {
        w_p: a.w_p,
        w_s: a.w_s,
        ..Default::default()
    };
    let clips = ClipDistances {
        n: ctx.affinity.len(),
        d: &ctx.affinity.d,
    };
    let distances = rank::similarity::distance_matrix(&descriptors, &clips, &w)?;
    let sim = rank::similarity::similarity_matrix(&distances, n, w.epsilon);
    let graph = RankingGraph::new(
        &DenseGraph::from_similarity(n, &sim, "scene similarity")?.nearest_neighbours(a.neighbours),
        a.alpha,
    )?;
    seconds.insert("distances", t.elapsed().as_secs_f64());
    let t = Instant::now();
    let clusters = k_medoids(&distances, n, a.clusters, 8, a.seed)?;
    seconds.insert("clusters", t.elapsed().as_secs_f64());
    if let Some(dir) = &a.dump {
        dump(dir, &descriptors, &clips, &w, &measures_v, &clusters)?;
    }
    Ok(Prepared {
        measures: measures_v,
        distances,
        graph,
        clusters,
        seconds,
    })
}

/// `--dump`: the Eq. 4.9 terms of every pair, the measures and the clusters.
fn dump(
    dir: &std::path::Path,
    descriptors: &[SceneDescriptor],
    clips: &ClipDistances,
    w: &SimilarityWeights,
    measures: &[SceneMeasures],
    clusters: &rank::coverage::Medoids,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating '{}'", dir.display()))?;
    let mut bytes = Vec::with_capacity(descriptors.len().pow(2) * 24);
    for s in descriptors {
        for t in descriptors {
            for x in rank::similarity::scene_distance_terms(s, t, clips, w)? {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    let write = |name: &str, b: &[u8]| {
        let p = dir.join(name);
        skeleton::atomic::write_atomic(&p, b).with_context(|| format!("writing '{}'", p.display()))
    };
    write("terms.f64", &bytes)?;
    write("measures.json", serde_json::to_string(measures)?.as_bytes())?;
    write(
        "clusters.json",
        serde_json::to_string(&json!({"medoids": clusters.medoids, "assignment": clusters.assignment, "cost": clusters.cost}))?.as_bytes(),
    )?;
    Ok(())
}

fn weights(a: &SetArgs) -> anyhow::Result<PlausibilityWeights> {
    match &a.weights {
        None => Ok(PlausibilityWeights::default()),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading weights '{}'", p.display()))?;
            Ok(PlausibilityWeights::from_json(&text, p)?)
        }
    }
}

/// Re-rankable step: penalties from the weights, then the ranking itself.
fn rank_with(
    p: &Prepared,
    w: &PlausibilityWeights,
    method: Method,
    a: &SetArgs,
) -> anyhow::Result<(Vec<PlausibilityTerms>, Ranking)> {
    let prefs = BTreeMap::new();
    let terms: Vec<PlausibilityTerms> = p
        .measures
        .iter()
        .map(|m| plausibility(m, w, &prefs))
        .collect();
    let penalties: Vec<f64> = terms.iter().map(|t| t.total).collect();
    let o = RankOptions {
        method,
        damping: a.damping,
        ..Default::default()
    };
    Ok((terms, rank_scenes(&penalties, &p.graph, &o)?))
}

pub fn run_rank(a: &RankArgs) -> anyhow::Result<()> {
    let ctx = load(&a.set)?;
    let p = prepare(&ctx, &a.set, a.json)?;
    let w = weights(&a.set)?;
    let t = Instant::now();
    let (terms, r) = rank_with(&p, &w, a.method.method(), &a.set)?;
    let rank_seconds = t.elapsed().as_secs_f64();
    let n = ctx.set.scenes.len();
    let top: Vec<usize> = r.order.iter().take(a.top).copied().collect();
    let cov = coverage(&p.distances, n, &top, &p.clusters)?;
    let mut seconds = p.seconds.clone();
    seconds.insert("rank", rank_seconds);
    // Re-ranking: only the penalties and the walk are recomputed.
    let mut reranks = Vec::new();
    for path in &a.rerank {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading weights '{}'", path.display()))?;
        let w2 = PlausibilityWeights::from_json(&text, path)?;
        let mut times = Vec::with_capacity(a.repeat.max(1));
        let mut last = None;
        for _ in 0..a.repeat.max(1) {
            let t = Instant::now();
            let (_, r2) = rank_with(&p, &w2, a.method.method(), &a.set)?;
            times.push(t.elapsed().as_secs_f64());
            last = Some(r2);
        }
        times.sort_by(f64::total_cmp);
        let iterations = last.as_ref().map_or(0, |r2| r2.iterations);
        let ranked: Vec<usize> = last
            .map(|r2| {
                r2.order
                    .iter()
                    .take(a.top)
                    .map(|&i| ctx.set.scenes[i].index)
                    .collect()
            })
            .unwrap_or_default();
        reranks.push(json!({
            "weights": path,
            "runs": times.len(),
            "iterations": iterations,
            "min_seconds": times.first(),
            "median_seconds": times.get(times.len() / 2),
            "ranked": ranked,
        }));
    }
    if a.json {
        let rows: Vec<_> = top
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                json!({
                    "rank": k + 1,
                    "index": ctx.set.scenes[i].index,
                    "score": r.scores[i],
                    "plausibility": terms[i],
                    "collision_m_s": p.measures[i].collision,
                })
            })
            .collect();
        let out = json!({
            "method": r.method.name(),
            "iterations": r.iterations,
            "scenes": n,
            "top": rows,
            "ranked": top.iter().map(|&i| ctx.set.scenes[i].index).collect::<Vec<_>>(),
            "coverage": cov,
            "cluster_sizes": cluster_sizes(&p.clusters),
            "graph_edges": p.graph.edges(),
            "weights": w,
            "seconds": seconds,
            "rerank": reranks,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} of {n} scenes by {} ({rank_seconds:.4} s to rank):",
            top.len(),
            r.method.name()
        );
        for (k, &i) in top.iter().enumerate() {
            println!(
                "{:>3}. scene {:>5}  score {:.5}  P {:.3}",
                k + 1,
                ctx.set.scenes[i].index,
                r.scores[i],
                terms[i].total
            );
        }
        print_coverage(r.method.name(), &cov);
        for x in &reranks {
            println!(
                "re-rank with {}: {:.4} s (median of {})",
                x["weights"], x["median_seconds"], x["runs"]
            );
        }
    }
    Ok(())
}

/// Members of each k-medoids cluster.
fn cluster_sizes(m: &rank::coverage::Medoids) -> Vec<usize> {
    let mut v = vec![0; m.medoids.len()];
    for &c in &m.assignment {
        if let Some(x) = v.get_mut(c) {
            *x += 1;
        }
    }
    v
}

fn print_coverage(name: &str, c: &Coverage) {
    println!(
        "{name}: {} of {} clusters hit, mean pairwise distance {:.4}, mean distance to nearest selected {:.4}",
        c.clusters_hit, c.clusters, c.mean_pairwise_distance, c.mean_distance_to_nearest_selected
    );
}

pub fn run_plot(a: &PlotArgs) -> anyhow::Result<()> {
    let ctx = load(&a.set)?;
    let p = prepare(&ctx, &a.set, a.json)?;
    let w = weights(&a.set)?;
    let n = ctx.set.scenes.len();
    let t = Instant::now();
    let start = rank::mds::classical_mds(&p.distances, n, 2)?;
    let (points, stress) = if a.smacof > 0 {
        rank::mds::smacof(
            &p.distances,
            n,
            2,
            Some(start.points.clone()),
            a.smacof,
            1e-6,
        )?
    } else {
        let s = rank::mds::stress(&p.distances, n, &start.points);
        (start.points.clone(), s)
    };
    let mds_seconds = t.elapsed().as_secs_f64();
    let pts: Vec<[f64; 2]> = points
        .iter()
        .map(|q| {
            [
                q.first().copied().unwrap_or(0.0),
                q.get(1).copied().unwrap_or(0.0),
            ]
        })
        .collect();
    let mut rows = Vec::new();
    let mut tops: Vec<(Method, Vec<usize>)> = Vec::new();
    for m in [
        Method::Quality,
        Method::Visualrank,
        Method::Divrank,
        Method::DivrankCumulative,
    ] {
        let (_, r) = rank_with(&p, &w, m, &a.set)?;
        let top: Vec<usize> = r.order.iter().take(a.top).copied().collect();
        let cov = coverage(&p.distances, n, &top, &p.clusters)?;
        rows.push(json!({"method": m.name(), "coverage": cov,
            "top": top.iter().map(|&i| ctx.set.scenes[i].index).collect::<Vec<_>>()}));
        if !a.json {
            print_coverage(m.name(), &cov);
        }
        tops.push((m, top));
    }
    let panels: Vec<(&str, &[usize])> =
        tops.iter().map(|(m, t)| (m.name(), t.as_slice())).collect();
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating '{}'", dir.display()))?;
    }
    rank::plot::write_scatter(&a.out, &pts, &panels)?;
    let total: f64 = (0..n * n).map(|k| p.distances[k].powi(2)).sum::<f64>() / 2.0;
    let out = json!({
        "scenes": n,
        "graph": ctx.set.info.graph_name,
        "png": a.out,
        "panels": ["quality", "visualrank", "divrank", "divrank-cumulative"],
        "cluster_sizes": cluster_sizes(&p.clusters),
        "methods": rows,
        "mds": {
            "classical_top_eigenvalues": start.eigenvalues,
            "smacof_iterations": a.smacof,
            "stress": stress,
            "normalised_stress": (stress / total.max(1e-300)).sqrt(),
            "seconds": mds_seconds,
        },
        "seconds": p.seconds,
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "wrote {} (panels: quality, visualrank, divrank, divrank-cumulative; top {} red)",
            a.out.display(),
            a.top
        );
    }
    Ok(())
}

fn event_index(ctx: &Ctx, event: &str) -> anyhow::Result<usize> {
    ctx.set
        .info
        .events
        .iter()
        .position(|e| e == event)
        .with_context(|| {
            format!(
                "--event {event}: the graph's events are {}",
                ctx.set.info.events.join(", ")
            )
        })
}

fn scene_at(ctx: &Ctx, index: usize) -> anyhow::Result<&CandidateScene> {
    ctx.set.scenes.get(index).with_context(|| {
        format!(
            "--index {index}: the set has {} scenes (0..{})",
            ctx.set.scenes.len(),
            ctx.set.scenes.len().saturating_sub(1)
        )
    })
}

pub fn run_constrain(a: &ConstrainArgs) -> anyhow::Result<()> {
    use motion_graph::editing::{EditOptions, FrameRef, Handle, Interaction, edit_paths};
    let ctx = load(&a.set)?;
    let scene = scene_at(&ctx, a.index)?;
    let c = scene
        .characters
        .iter()
        .position(|ch| ch.name == a.character)
        .with_context(|| {
            let names: Vec<&str> = scene.characters.iter().map(|c| c.name.as_str()).collect();
            format!(
                "--character {}: the scene's characters are {}",
                a.character,
                names.join(", ")
            )
        })?;
    let xz: Vec<f64> = a
        .position
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--position '{}': expected X,Z in metres", a.position))?;
    let &[x, z] = xz.as_slice() else {
        bail!("--position '{}': expected two numbers X,Z", a.position);
    };
    let ch = &scene.characters[c];
    let frame = ch
        .times
        .iter()
        .enumerate()
        .min_by(|p, q| (p.1 - a.time).abs().total_cmp(&(q.1 - a.time).abs()))
        .map(|(i, _)| i)
        .with_context(|| format!("character {} has no frames", ch.name))?;
    let before = *ch
        .root_path
        .get(frame)
        .with_context(|| format!("character {}: root path shorter than its times", ch.name))?;
    let yaw = a.facing.map_or(before.yaw, f64::to_radians);
    let paths: Vec<Vec<Ground2>> = scene
        .characters
        .iter()
        .map(|c| c.root_path.clone())
        .collect();
    let interactions: Vec<Interaction> = scene
        .constraints
        .iter()
        .map(SceneConstraint::interaction)
        .collect();
    let handle = Handle {
        at: FrameRef {
            character: c,
            frame,
        },
        target: Ground2::new(x, z, yaw),
        weight: a.weight,
    };
    let t = Instant::now();
    let edit = edit_paths(&paths, &interactions, &[handle], &EditOptions::default())?;
    let seconds = t.elapsed().as_secs_f64();
    let after = *edit
        .paths
        .get(c)
        .and_then(|p| p.get(frame))
        .context("the edit returned fewer frames")?;
    let out = json!({
        "scene": scene.index,
        "character": ch.name,
        "frame": frame,
        "time": ch.times[frame],
        "target": {"x": x, "z": z, "facing_deg": yaw.to_degrees()},
        "before": {"x": before.x, "z": before.z, "facing_deg": before.yaw.to_degrees()},
        "after": {"x": after.x, "z": after.z, "facing_deg": after.yaw.to_degrees()},
        "distance_to_target_m": ((after.x - x).powi(2) + (after.z - z).powi(2)).sqrt(),
        "interaction_position_residual_m": edit.position_residual,
        "interaction_angle_residual_rad": edit.angle_residual,
        "deformation_energy": edit.energy,
        "max_displacement_m": edit.max_displacement,
        "seconds": seconds,
    });
    if let Some(dir) = &a.out {
        let mut edited = scene.clone();
        for (track, p) in edited.characters.iter_mut().zip(&edit.paths) {
            track.root_path.clone_from(p);
        }
        edited.energies.spatial = edit.energy;
        edited.energies.max_displacement = edit.max_displacement;
        edited.residuals.position = edit.position_residual;
        edited.residuals.angle = edit.angle_residual;
        edited.residuals.contact = rank::splice::contact_distances(&ctx.db, &edited)?;
        save_with(&ctx, a.index, edited, dir)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{} at {:.2} s: ({:.3}, {:.3}) → ({:.3}, {:.3}), target ({x:.3}, {z:.3}); interactions kept within {:.4} m",
            ch.name, ch.times[frame], before.x, before.z, after.x, after.z, edit.position_residual
        );
    }
    Ok(())
}

fn heading(ctx: &Ctx, seg: &Segment, frame: usize) -> anyhow::Result<Ground2> {
    ctx.db
        .clips
        .get(seg.clip)
        .and_then(|c| c.heading.get(frame))
        .copied()
        .with_context(|| format!("segment '{}': frame {frame} is outside its clip", seg.name))
}

fn segment<'a>(ctx: &'a Ctx, name: &str) -> anyhow::Result<&'a Segment> {
    ctx.segments
        .iter()
        .find(|s| s.name == name)
        .with_context(|| format!("event clip '{name}' is not in the labels"))
}

/// Candidate placements of one slot of Eq. 4.11: the ends of every connecting path from
/// `from` to `to`, seen from a fixed placement (`anchor`, forwards for incoming paths,
/// backwards for outgoing ones).
fn path_ends(ctx: &Ctx, from: &str, to: &str, anchor: Placement, incoming: bool) -> Vec<Placement> {
    let idx = |n: &str| ctx.paths.events.iter().position(|e| e == n);
    let (Some(f), Some(t)) = (idx(from), idx(to)) else {
        return Vec::new();
    };
    let Some(entry) = ctx.paths.get(f, t) else {
        return Vec::new();
    };
    entry
        .paths
        .iter()
        .map(|p| {
            let d = p.duration(ctx.paths.fps);
            if incoming {
                Placement {
                    transform: anchor.transform.compose(&p.transform),
                    time: anchor.time + d,
                }
            } else {
                Placement {
                    transform: anchor.transform.compose(&p.transform.inverse()),
                    time: anchor.time - d,
                }
            }
        })
        .collect()
}

/// One slot's candidates: paths from the previous / to the next event clip of character `c`
/// (with `true`), or, at the start or end of its sequence or next to a pseudo idle node, the
/// current clip's own placement (with `false`: no connecting path to choose).
fn slot(
    ctx: &Ctx,
    scene: &CandidateScene,
    c: usize,
    e: usize,
    new_clip: &str,
    incoming: bool,
) -> anyhow::Result<(Vec<Placement>, bool)> {
    let fps = ctx.db.fps;
    let ch = scene
        .characters
        .get(c)
        .with_context(|| format!("scene {}: no character {c}", scene.index))?;
    let (prev, cur, next) = rank::splice::neighbour_pieces(ch, e)
        .with_context(|| format!("character {} plays no clip at event {e}", ch.name))?;
    let at = |node: usize| -> anyhow::Result<Placement> {
        Ok(Placement {
            transform: *ch
                .original_path
                .get(node)
                .context("path shorter than its pieces")?,
            time: node as f64 / fps,
        })
    };
    let piece = |i: usize| -> anyhow::Result<(String, usize, usize)> {
        let p = ch.pieces.get(i).context("piece index outside the track")?;
        let name = match &p.kind {
            PieceKind::EventClip { segment, .. } => segment.clone(),
            _ => bail!("piece {i} of {} is not an event clip", ch.name),
        };
        Ok((name, p.start as usize, (p.start + p.len) as usize - 1))
    };
    let neighbour = if incoming { prev } else { next };
    match neighbour {
        Some(i) => {
            let (name, first, last) = piece(i)?;
            Ok(if incoming {
                (path_ends(ctx, &name, new_clip, at(last)?, true), true)
            } else {
                (path_ends(ctx, new_clip, &name, at(first)?, false), true)
            })
        }
        None => {
            let (_, first, last) = piece(cur)?;
            Ok((vec![at(if incoming { first } else { last })?], false))
        }
    }
}

/// One alternative at the event: its clips (active, responsive or the one clip), the slots'
/// Eq. 4.11 cost tables, whether each slot is a connecting path, and the DP's choice.
struct Alternative {
    clips: Vec<String>,
    /// (character, clip) in `clips` order.
    characters: Vec<usize>,
    /// Per slot: (character, incoming?, is a path).
    slots: Vec<(usize, bool, bool)>,
    costs: rank::replace::CycleCosts,
    best: rank::replace::Choice,
    dp_seconds: f64,
    interaction: Option<rank::splice::NewInteraction>,
}

/// The new pair (`pa`, `pr`) at interaction `k`: targets of the four slots (T^ar at the start,
/// T^r, T^ra at the end, (T^a)⁻¹) from the clips' headings, contact frames `ac`, `rc` and `t_ar`.
#[allow(clippy::too_many_arguments)]
fn pair_alternative(
    ctx: &Ctx,
    scene: &CandidateScene,
    e: usize,
    k: &motion_graph::scene::SceneConstraint,
    pa: &Segment,
    pr: &Segment,
    t_ar: Ground2,
    (ac, rc): (usize, usize),
    interaction: rank::splice::NewInteraction,
) -> anyhow::Result<Option<Alternative>> {
    let fps = ctx.db.fps;
    let xi = rank::similarity::Xi::default();
    let rel = |s: &Segment, f0: usize, f1: usize| -> anyhow::Result<Ground2> {
        Ok(heading(ctx, s, f0)?.relative(&heading(ctx, s, f1)?))
    };
    let (af, al) = (pa.first, pa.last);
    let (rf, rl) = (pr.first, pr.last);
    let t_ar_start = rel(pa, af, ac)?
        .compose(&t_ar)
        .compose(&rel(pr, rf, rc)?.inverse());
    let t_end = rel(pr, rc, rl)?
        .inverse()
        .compose(&t_ar.inverse())
        .compose(&rel(pa, ac, al)?);
    let s = |x: usize, y: usize| (x as f64 - y as f64) / fps;
    let targets = [
        Placement {
            transform: t_ar_start,
            time: s(ac, af) - s(rc, rf),
        },
        Placement {
            transform: rel(pr, rf, rl)?,
            time: s(rl, rf),
        },
        Placement {
            transform: t_end,
            time: s(al, ac) - s(rl, rc),
        },
        Placement {
            transform: rel(pa, af, al)?.inverse(),
            time: -s(al, af),
        },
    ];
    let slots = [
        (k.active, &pa.name, true),
        (k.responsive, &pr.name, true),
        (k.responsive, &pr.name, false),
        (k.active, &pa.name, false),
    ];
    let mut ends = Vec::with_capacity(4);
    let mut kinds = Vec::with_capacity(4);
    for (c, clip, incoming) in slots {
        let (v, is_path) = slot(ctx, scene, c, e, clip, incoming)?;
        if v.is_empty() {
            return Ok(None);
        }
        ends.push(v);
        kinds.push((c, incoming, is_path));
    }
    let costs = rank::replace::econnect_costs(&ends, &targets, &xi)?;
    let t = Instant::now();
    let best = rank::replace::dynamic_program(&costs);
    Ok(Some(Alternative {
        clips: vec![pa.name.clone(), pr.name.clone()],
        characters: vec![k.active, k.responsive],
        slots: kinds,
        costs,
        best,
        dp_seconds: t.elapsed().as_secs_f64(),
        interaction: Some(interaction),
    }))
}

/// A one-character event with clip `seg` for character `c`.
fn solo_alternative(
    ctx: &Ctx,
    scene: &CandidateScene,
    e: usize,
    c: usize,
    seg: &Segment,
) -> anyhow::Result<Option<Alternative>> {
    let fps = ctx.db.fps;
    let xi = rank::similarity::Xi::default();
    let t_a = heading(ctx, seg, seg.first)?.relative(&heading(ctx, seg, seg.last)?);
    let d = (seg.last - seg.first) as f64 / fps;
    let targets = [
        Placement {
            transform: t_a,
            time: d,
        },
        Placement {
            transform: t_a.inverse(),
            time: -d,
        },
    ];
    let (v_in, p_in) = slot(ctx, scene, c, e, &seg.name, true)?;
    let (v_out, p_out) = slot(ctx, scene, c, e, &seg.name, false)?;
    if v_in.is_empty() || v_out.is_empty() {
        return Ok(None);
    }
    let costs = rank::replace::econnect_costs(&[v_in, v_out], &targets, &xi)?;
    let t = Instant::now();
    let best = rank::replace::dynamic_program(&costs);
    Ok(Some(Alternative {
        clips: vec![seg.name.clone()],
        characters: vec![c],
        slots: vec![(c, true, p_in), (c, false, p_out)],
        costs,
        best,
        dp_seconds: t.elapsed().as_secs_f64(),
        interaction: None,
    }))
}

fn read_pairs(ctx: &Ctx) -> anyhow::Result<Vec<InteractionPair>> {
    let pairs_path = ctx.db_dir.join(pipeline::PAIRS_FILE);
    let text = std::fs::read_to_string(&pairs_path)
        .with_context(|| format!("reading '{}'", pairs_path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing '{}'", pairs_path.display()))
}

/// The clips a scene plays at event `e`: (character, clip name).
fn played_at(scene: &CandidateScene, e: usize) -> Vec<(usize, String)> {
    (0..scene.characters.len())
        .flat_map(|c| {
            event_pieces(scene, c)
                .into_iter()
                .filter(move |p| p.0 == e)
                .map(move |p| (c, p.1))
        })
        .collect()
}

/// Applies an alternative to the scene (the DP's paths spliced in, the edit and time warp
/// re-solved) and writes the set with the edited scene to `dir`.
fn write_alternative(
    ctx: &Ctx,
    index: usize,
    e: usize,
    alt: &Alternative,
    dir: &std::path::Path,
) -> anyhow::Result<serde_json::Value> {
    let scene = scene_at(ctx, index)?;
    let mut clips = Vec::new();
    for (&c, name) in alt.characters.iter().zip(&alt.clips) {
        let pick = |incoming: bool| -> Option<usize> {
            alt.slots
                .iter()
                .position(|&(sc, inc, is_path)| sc == c && inc == incoming && is_path)
                .and_then(|i| alt.best.paths.get(i).copied())
        };
        clips.push(rank::splice::ClipSwap {
            character: c,
            segment: name.clone(),
            incoming: pick(true),
            outgoing: pick(false),
        });
    }
    let swap = rank::splice::EventSwap {
        event: e,
        clips,
        interaction: alt.interaction.clone(),
    };
    let edited = rank::splice::apply(
        &ctx.db,
        &ctx.segments,
        &ctx.paths,
        scene,
        &swap,
        &motion_graph::editing::EditOptions::default(),
    )?;
    let summary = json!({
        "dir": dir,
        "index": index,
        "position_residual_m": edited.residuals.position,
        "angle_residual_rad": edited.residuals.angle,
        "time_residual_s": edited.residuals.time,
        "spatial_energy": edited.energies.spatial,
        "temporal_energy": edited.energies.temporal,
        "contact_m": edited.residuals.contact,
    });
    save_with(ctx, index, edited, dir)?;
    Ok(summary)
}

/// Writes the set with scene `index` replaced by `edited` (and the motion-directory link).
fn save_with(
    ctx: &Ctx,
    index: usize,
    edited: CandidateScene,
    dir: &std::path::Path,
) -> anyhow::Result<()> {
    let mut set = ctx.set.clone();
    let slot = set
        .scenes
        .get_mut(index)
        .with_context(|| format!("--index {index}: outside the set"))?;
    *slot = edited;
    set.save(dir)
        .with_context(|| format!("writing the edited set to '{}'", dir.display()))?;
    let db = std::fs::canonicalize(&ctx.db_dir).unwrap_or_else(|_| ctx.db_dir.clone());
    skeleton::atomic::write_atomic(&dir.join(DB_LINK), db.to_string_lossy().as_bytes())
        .with_context(|| format!("writing '{}'", dir.join(DB_LINK).display()))?;
    Ok(())
}

pub fn run_partner(a: &PartnerArgs) -> anyhow::Result<()> {
    let ctx = load(&a.set)?;
    let scene = scene_at(&ctx, a.index)?;
    let e = event_index(&ctx, &a.event)?;
    let played = played_at(scene, e);
    let k = scene
        .constraints
        .iter()
        .find(|k| k.event == e)
        .with_context(|| {
            format!(
                "--event {}: not a two-character event in scene {}",
                a.event, a.index
            )
        })?;
    let name = |c: usize| played.iter().find(|p| p.0 == c).map(|p| p.1.clone());
    let (Some(active), Some(responsive)) = (name(k.active), name(k.responsive)) else {
        bail!(
            "--event {}: scene {} plays no event clips there",
            a.event,
            a.index
        );
    };
    let pairs = read_pairs(&ctx)?;
    let th = rank::partner::PartnerThresholds {
        translation: a.translation,
        angle: a.angle,
        distance: a.distance,
    };
    let verb = |n: &str| {
        ctx.segments
            .iter()
            .find(|s| s.name == n)
            .map(|s| s.verb.clone())
    };
    let (va, vr) = (verb(&active), verb(&responsive));
    // Pairs of the same verbs as this event's pair can swap partners with it.
    let same: Vec<InteractionPair> = pairs
        .iter()
        .filter(|p| verb(&p.active) == va && verb(&p.responsive) == vr)
        .cloned()
        .collect();
    let mut crossings: Vec<_> = rank::partner::partner_changes(&same, &th)
        .into_iter()
        .filter(|c| c.active == active || c.responsive == responsive)
        .collect();
    crossings.sort_by(|x, y| x.mismatch.total_cmp(&y.mismatch));
    // Each crossing connected to the scene by the action-replacement DP.
    let mut connected = Vec::new();
    for c in &crossings {
        let (pa, pr) = (segment(&ctx, &c.active)?, segment(&ctx, &c.responsive)?);
        let alt = pair_alternative(
            &ctx,
            scene,
            e,
            k,
            pa,
            pr,
            c.t_ar,
            (c.contact.active_frame, c.contact.responsive_frame),
            rank::splice::NewInteraction {
                t_ar: c.t_ar,
                active_joint: c.contact.active_joint.clone(),
                responsive_joint: c.contact.responsive_joint.clone(),
            },
        )?;
        connected.push(alt);
    }
    let written = match &a.out {
        None => None,
        Some(dir) => {
            let pick = a.choice.unwrap_or(0);
            let Some(Some(alt)) = connected.get(pick) else {
                bail!(
                    "--out: crossing {pick} of {} is missing or has no connecting paths to the scene",
                    crossings.len()
                );
            };
            Some(write_alternative(&ctx, a.index, e, alt, dir)?)
        }
    };
    if a.json {
        let rows: Vec<_> = crossings
            .iter()
            .zip(&connected)
            .map(|(c, alt)| {
                json!({"crossing": c,
                    "e_connect": alt.as_ref().map(|x| x.best.error),
                    "paths": alt.as_ref().map(|x| x.best.paths.clone())})
            })
            .collect();
        let out = json!({
            "scene": scene.index,
            "event": a.event,
            "active": active,
            "responsive": responsive,
            "pairs_with_same_verbs": same.len(),
            "crossings": rows,
            "written": written,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "event {} of scene {}: {active} × {responsive}; {} new crossing pairs among {} pairs of the same verbs",
            a.event,
            scene.index,
            crossings.len(),
            same.len()
        );
        for (c, alt) in crossings.iter().zip(&connected) {
            println!(
                "  {} × {}  mismatch {:.3}  E_connect {}",
                c.active,
                c.responsive,
                c.mismatch,
                alt.as_ref()
                    .map_or("(no paths)".to_string(), |x| format!("{:.4}", x.best.error))
            );
        }
        if let Some(w) = &written {
            println!("wrote the edited set to {}", w["dir"]);
        }
    }
    Ok(())
}

pub fn run_replace(a: &ReplaceArgs) -> anyhow::Result<()> {
    use rank::replace::brute_force;
    let ctx = load(&a.set)?;
    let scene = scene_at(&ctx, a.index)?;
    let e = event_index(&ctx, &a.event)?;
    let played = played_at(scene, e);
    if played.is_empty() {
        bail!(
            "--event {}: scene {} plays no event clip there (a pseudo idle node?)",
            a.event,
            a.index
        );
    }
    // Alternatives: (active, responsive) interaction pairs of the same verbs, or clips of the
    // same verb for a one-character event.
    let constraint = scene.constraints.iter().find(|k| k.event == e);
    let mut results: Vec<Alternative> = Vec::new();
    let t_all = Instant::now();
    if let Some(k) = constraint {
        let name = |c: usize| played.iter().find(|p| p.0 == c).map(|p| p.1.clone());
        let (Some(cur_a), Some(cur_r)) = (name(k.active), name(k.responsive)) else {
            bail!(
                "--event {}: scene {} lacks one of the pair's clips",
                a.event,
                a.index
            );
        };
        let (sa, sr) = (segment(&ctx, &cur_a)?, segment(&ctx, &cur_r)?);
        for p in &read_pairs(&ctx)? {
            let (Ok(pa), Ok(pr)) = (segment(&ctx, &p.active), segment(&ctx, &p.responsive)) else {
                continue;
            };
            if pa.verb != sa.verb || pr.verb != sr.verb {
                continue;
            }
            let interaction = rank::splice::NewInteraction {
                t_ar: p.t_ar,
                active_joint: p.contact.active_joint.clone(),
                responsive_joint: p.contact.responsive_joint.clone(),
            };
            let frames = (p.contact.active_frame, p.contact.responsive_frame);
            if let Some(alt) =
                pair_alternative(&ctx, scene, e, k, pa, pr, p.t_ar, frames, interaction)?
            {
                results.push(alt);
            }
        }
    } else {
        let (c, cur) = &played[0];
        let sc = segment(&ctx, cur)?;
        for s in ctx
            .segments
            .iter()
            .filter(|s| s.verb == sc.verb && s.is_event())
        {
            if let Some(alt) = solo_alternative(&ctx, scene, e, *c, s)? {
                results.push(alt);
            }
        }
    }
    let all_seconds = t_all.elapsed().as_secs_f64();
    if results.is_empty() {
        bail!(
            "--event {}: no alternative clips with connecting paths to the neighbouring events",
            a.event
        );
    }
    results.sort_by(|x, y| x.best.error.total_cmp(&y.best.error));
    // The clips now played, in the order alternatives list them (active, responsive).
    let mut order: Vec<usize> = played.iter().map(|p| p.0).collect();
    if let Some(k) = constraint {
        order = vec![k.active, k.responsive];
    }
    let current: Vec<String> = order
        .iter()
        .filter_map(|c| played.iter().find(|p| p.0 == *c).map(|p| p.1.clone()))
        .collect();
    let check = if a.check {
        let alt = &results[0];
        let t = Instant::now();
        let bf = brute_force(&alt.costs);
        let bf_s = t.elapsed().as_secs_f64();
        Some(
            json!({"dp_error": alt.best.error, "brute_force_error": bf.error, "dp_seconds": alt.dp_seconds,
                    "brute_force_seconds": bf_s, "equal": (alt.best.error - bf.error).abs() < 1e-9}),
        )
    } else {
        None
    };
    // The alternative written: `--choice` in the listed order, else the best one that is not
    // what the scene plays now.
    let pick = a
        .choice
        .unwrap_or_else(|| results.iter().position(|x| x.clips != current).unwrap_or(0));
    let written = match &a.out {
        None => None,
        Some(dir) => {
            let alt = results
                .get(pick)
                .with_context(|| format!("--choice {pick}: only {} alternatives", results.len()))?;
            Some(write_alternative(&ctx, a.index, e, alt, dir)?)
        }
    };
    let rows: Vec<_> = results
        .iter()
        .take(a.list.max(pick + 1))
        .enumerate()
        .map(|(i, x)| {
            json!({"choice": i, "clips": x.clips, "e_connect": x.best.error, "paths": x.best.paths,
            "slot_is_path": x.slots.iter().map(|s| s.2).collect::<Vec<_>>(),
            "is_current": x.clips == current, "dp_seconds": x.dp_seconds})
        })
        .collect();
    let out = json!({
        "scene": scene.index,
        "event": a.event,
        "current": current,
        "alternatives": results.len(),
        "candidate_paths_per_edge_max": results.iter().flat_map(|x| (0..x.costs.edges()).map(|i| x.costs.count(i))).max(),
        "best": rows,
        "seconds": all_seconds,
        "check": check,
        "written": written.as_ref().map(|w| json!({"choice": pick, "clips": results[pick].clips, "scene": w})),
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "event {} of scene {} (now {}): {} alternatives in {all_seconds:.3} s",
            a.event,
            scene.index,
            current.join(" × "),
            results.len()
        );
        for x in results.iter().take(a.list) {
            println!(
                "  {:<40} E_connect {:.4}  paths {:?}",
                x.clips.join(" × "),
                x.best.error,
                x.best.paths
            );
        }
        if let Some(w) = &written {
            println!(
                "wrote {} at event {} to {}",
                results[pick].clips.join(" × "),
                a.event,
                w["dir"]
            );
        }
    }
    Ok(())
}
