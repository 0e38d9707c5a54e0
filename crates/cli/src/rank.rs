//! `choreo rank`: ranking tools that do not need candidate scenes (thesis §4.4): PageRank and
//! DivRank over any graph given as edge rows, and the event-clip affinity matrix of a built
//! motion database.

use anyhow::{Context, bail};
use motion_graph::CacheStatus;
use rank::divrank::{DivRankOptions, Reinforcement, divrank};
use rank::graph::{parse_edges, top_k};
use rank::pagerank::{PageRankOptions, pagerank};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Clone, clap::Subcommand)]
pub enum RankCommand {
    /// Score every node of a graph given as `source,target[,weight]` rows.
    Graph(GraphArgs),
    /// The event-clip affinity matrix (DTW over relational features) of a directory built by
    /// `choreo motion build`, cached there as affinity.bin.
    Affinity(AffinityArgs),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum GraphMethod {
    Pagerank,
    Divrank,
    DivrankCumulative,
}

#[derive(Debug, Clone, clap::Args)]
pub struct GraphArgs {
    /// CSV of edges: `source,target` or `source,target,weight` (header and # comments allowed).
    #[arg(long)]
    pub edges: PathBuf,
    /// The third column is the edge weight (else every row counts 1).
    #[arg(long)]
    pub weighted: bool,
    /// Edges go one way only (else each row links both ways).
    #[arg(long)]
    pub directed: bool,
    #[arg(long, value_enum, default_value = "pagerank")]
    pub method: GraphMethod,
    /// DivRank's organic-walk probability α.
    #[arg(long, default_value_t = 0.25)]
    pub alpha: f64,
    /// Probability of following the walk rather than jumping to the prior (PageRank's d,
    /// DivRank's λ).
    #[arg(long, default_value_t = 0.85)]
    pub damping: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, clap::Args)]
pub struct AffinityArgs {
    /// A directory written by `choreo motion build`.
    #[arg(long)]
    pub motion: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(cmd: &RankCommand) -> anyhow::Result<()> {
    match cmd {
        RankCommand::Graph(a) => run_graph(a),
        RankCommand::Affinity(a) => run_affinity(a),
    }
}

fn run_graph(a: &GraphArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&a.edges)
        .with_context(|| format!("reading edges '{}'", a.edges.display()))?;
    let g = parse_edges(&text, &a.edges, a.weighted, a.directed)?;
    if g.names.is_empty() {
        bail!("'{}': no edges", a.edges.display());
    }
    let t = Instant::now();
    let scores = match a.method {
        GraphMethod::Pagerank => pagerank(
            &g.graph,
            None,
            &PageRankOptions {
                damping: a.damping,
                ..Default::default()
            },
        )?,
        GraphMethod::Divrank | GraphMethod::DivrankCumulative => divrank(
            &g.graph,
            None,
            &DivRankOptions {
                alpha: a.alpha,
                damping: a.damping,
                reinforcement: if a.method == GraphMethod::Divrank {
                    Reinforcement::Pointwise
                } else {
                    Reinforcement::Cumulative
                },
                ..Default::default()
            },
        )?,
    };
    let seconds = t.elapsed().as_secs_f64();
    let order = top_k(&scores, scores.len());
    let method = match a.method {
        GraphMethod::Pagerank => "pagerank",
        GraphMethod::Divrank => "divrank",
        GraphMethod::DivrankCumulative => "divrank-cumulative",
    };
    if a.json {
        let nodes: Vec<_> = order
            .iter()
            .enumerate()
            .map(|(r, &i)| json!({"id": g.names[i], "score": scores[i], "rank": r + 1}))
            .collect();
        let out = json!({
            "method": method,
            "nodes": g.names.len(),
            "alpha": a.alpha,
            "damping": a.damping,
            "scores": nodes,
            "seconds": seconds,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("{method} over {} nodes ({seconds:.4} s)", g.names.len());
        for (r, &i) in order.iter().enumerate() {
            println!("{:>4}  {:<20} {:.6}", r + 1, g.names[i], scores[i]);
        }
    }
    Ok(())
}

fn run_affinity(a: &AffinityArgs) -> anyhow::Result<()> {
    let (db, segments, _, _) = motion_graph::pipeline::load(&a.motion)
        .with_context(|| format!("loading the motion build '{}'", a.motion.display()))?;
    let events = rank::affinity::event_clips(&segments);
    let t = Instant::now();
    let (aff, status) = rank::affinity::load_or_build(&db, &events, &a.motion)?;
    let seconds = t.elapsed().as_secs_f64();
    let n = aff.len();
    let event_frames: usize = aff.events.iter().map(|e| e.last + 1 - e.first).sum();
    let off: Vec<f64> = (0..n * n)
        .filter(|k| k / n != k % n)
        .map(|k| aff.d[k])
        .collect();
    let mean = off.iter().sum::<f64>() / off.len().max(1) as f64;
    let scale = 78_502.0 / aff.frames.max(1) as f64;
    let out = json!({
        "file": a.motion.join(rank::affinity::AFFINITY_FILE),
        "cached": status == CacheStatus::Loaded,
        "event_clips": n,
        "event_clip_frames": event_frames,
        "database_frames": aff.frames,
        "feature_seconds": aff.feature_seconds,
        "dtw_seconds": aff.dtw_seconds,
        "seconds": seconds,
        "threads": std::thread::available_parallelism().map_or(1, usize::from),
        "per_78502_frames_linear_s": (aff.feature_seconds + aff.dtw_seconds) * scale,
        "per_78502_frames_quadratic_dtw_s": aff.feature_seconds * scale + aff.dtw_seconds * scale * scale,
        "thesis_s": 10.6 * 60.0,
        "mean_dissimilarity": mean,
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{n} event clips ({event_frames} frames) of {} database frames: features {:.2} s, DTW {:.2} s{}",
            aff.frames,
            aff.feature_seconds,
            aff.dtw_seconds,
            if status == CacheStatus::Loaded {
                " (loaded from cache)"
            } else {
                ""
            }
        );
    }
    Ok(())
}
