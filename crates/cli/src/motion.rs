//! `choreo motion`: the labelled fight-motion database, motion graph and connecting-path table
//! (thesis §4.2–4.3.1): build, stats, walk, annotate.

use anyhow::{Context, bail};
use motion_graph::db::DbOptions;
use motion_graph::pipeline::{self, BuildOptions};
use std::path::PathBuf;

#[derive(Debug, Clone, clap::Args)]
pub struct MotionArgs {
    #[command(subcommand)]
    pub command: MotionCommand,
}

#[derive(Debug, Clone, clap::Subcommand)]
pub enum MotionCommand {
    /// Build (or load from cache) the database, motion graph and connecting-path table.
    Build(BuildArgs),
    /// Print the figures of a built directory.
    Stats(StatsArgs),
    /// A seeded random walk through the motion graph, written as BVH.
    Walk(WalkArgs),
    /// Propose label segments for one trial and draw its timeline PNG.
    Annotate(AnnotateArgs),
}

#[derive(Debug, Clone, clap::Args)]
pub struct BuildArgs {
    /// Data directory (else CHOREO_DATA, ./data, ../shared/assets).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Label file.
    #[arg(long, default_value = "assets/labels/cmu_fight.json")]
    pub labels: PathBuf,
    /// Output directory for the caches.
    #[arg(long)]
    pub out: PathBuf,
    /// Database frame rate.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Only these trials (comma separated ids like cmu/13_17).
    #[arg(long, value_delimiter = ',')]
    pub only: Option<Vec<String>>,
    /// Transition threshold (mean squared point distance, m²).
    #[arg(long)]
    pub threshold: Option<f64>,
    /// Threshold factor for branches that reconnect event clips left outside the component.
    #[arg(long)]
    pub repair_factor: Option<f64>,
    /// Most branches of a connecting path.
    #[arg(long, default_value_t = 6)]
    pub max_branches: usize,
    /// Print the figures as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, clap::Args)]
pub struct StatsArgs {
    /// A directory written by `choreo motion build`.
    pub db_dir: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, clap::Args)]
pub struct WalkArgs {
    pub db_dir: PathBuf,
    #[arg(long, default_value_t = 60.0)]
    pub seconds: f64,
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Chance of taking a branch where one leaves (per frame).
    #[arg(long, default_value_t = 0.1)]
    pub branch_probability: f64,
}

#[derive(Debug, Clone, clap::Args)]
pub struct AnnotateArgs {
    /// Trial id, e.g. cmu/13_17 or other/Boxing_Toes.
    pub trial: String,
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Where to write `<trial>.proposal.json` and `<trial>.timeline.png`.
    #[arg(long)]
    pub out: PathBuf,
    /// Draw these labels (the shipped file) on the timeline too.
    #[arg(long)]
    pub labels: Option<PathBuf>,
}

pub fn run(args: &MotionArgs) -> anyhow::Result<()> {
    match &args.command {
        MotionCommand::Build(a) => build(a),
        MotionCommand::Stats(a) => stats(a),
        MotionCommand::Walk(a) => walk(a),
        MotionCommand::Annotate(a) => annotate(a),
    }
}

/// Peak resident memory of this process (Linux `VmHWM`), in MiB.
fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn build(a: &BuildArgs) -> anyhow::Result<()> {
    if !(a.fps.is_finite() && a.fps > 0.0) {
        bail!("--fps: expected a positive frame rate, got {}", a.fps);
    }
    let data = skeleton::data::resolve_data_dir(a.data.as_deref())?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("creating output directory '{}'", a.out.display()))?;
    let mut opts = BuildOptions {
        db: DbOptions {
            fps: a.fps,
            only: a.only.clone(),
        },
        ..Default::default()
    };
    opts.paths.max_branches = a.max_branches;
    if let Some(r) = a.repair_factor {
        opts.graph.repair_factor = r;
    }
    if let Some(t) = a.threshold {
        opts.graph.threshold = t;
    }
    let bar = indicatif::ProgressBar::new(5);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{pos}/{len} {msg} {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut stage = 0;
    // Peak resident memory when each stage ends (the high-water mark only grows).
    let mut peaks: Vec<(String, Option<f64>)> = Vec::new();
    let mut current = String::new();
    let built = pipeline::build(&data, &a.labels, &a.out, &opts, &mut |name| {
        if !current.is_empty() {
            peaks.push((std::mem::take(&mut current), peak_memory_mib()));
        }
        current = name.to_string();
        bar.set_position(stage);
        bar.set_message(name.to_string());
        stage += 1;
    })?;
    peaks.push((current, peak_memory_mib()));
    bar.finish_and_clear();
    let mut value = serde_json::to_value(&built.report)?;
    if let Some(obj) = value.as_object_mut() {
        obj.insert(
            "peak_memory_mib".into(),
            serde_json::json!(peak_memory_mib()),
        );
        let stages: serde_json::Map<String, serde_json::Value> = peaks
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::json!(v)))
            .collect();
        obj.insert("peak_memory_mib_after_stage".into(), stages.into());
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        print_report(&built.report);
        if let Some(m) = peak_memory_mib() {
            println!("peak memory       {m:.0} MiB");
        }
    }
    Ok(())
}

fn print_report(r: &pipeline::BuildReport) {
    println!(
        "database          {} trials, {} frames at {} fps ({:.1} min)",
        r.trials, r.frames, r.fps, r.minutes
    );
    for s in &r.skipped_trials {
        println!("  skipped         {s}");
    }
    let verbs: Vec<String> = r
        .clips_per_verb
        .iter()
        .map(|(v, n)| format!("{v} {n}"))
        .collect();
    println!(
        "labels            {} event clips: {}",
        r.event_clips,
        verbs.join(", ")
    );
    println!(
        "motion graph      {} nodes ({:.1} min), {} edges, {} transitions, mean branching {:.3}",
        r.graph_nodes, r.scc_minutes, r.graph_edges, r.graph_transitions, r.mean_branching
    );
    if !r.lost_event_clips.is_empty() {
        println!("  lost            {}", r.lost_event_clips.join(", "));
    }
    println!(
        "connecting paths  {} paths over {} ordered pairs",
        r.path_count, r.path_pairs
    );
    if !r.isolated_event_clips.is_empty() {
        println!("  isolated        {}", r.isolated_event_clips.join(", "));
    }
    println!("interaction pairs {}", r.interaction_pairs);
    println!(
        "seconds           database {:.2}, labels {:.2}, graph {:.2}, paths {:.2}, pairs {:.2}",
        r.seconds.database,
        r.seconds.labels,
        r.seconds.motion_graph,
        r.seconds.connecting_paths,
        r.seconds.interaction_pairs
    );
    if !r.cached.is_empty() {
        println!("from cache        {}", r.cached.join(", "));
    }
}

fn stats(a: &StatsArgs) -> anyhow::Result<()> {
    let (db, segments, graph, paths) = pipeline::load(&a.db_dir)?;
    let events = segments.iter().filter(|s| s.is_event()).count();
    let value = serde_json::json!({
        "trials": db.clips.len(),
        "frames": db.total_frames(),
        "minutes": db.minutes(),
        "event_clips": events,
        "graph": graph.stats,
        "path_pairs": paths.entries.len(),
        "path_count": paths.path_count(),
        "isolated_event_clips": paths.isolated,
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        println!(
            "{} trials, {} frames ({:.1} min), {} event clips",
            db.clips.len(),
            db.total_frames(),
            db.minutes(),
            events
        );
        println!(
            "graph: {} frames in the component ({:.1} min), {} transitions, mean branching {:.3}",
            graph.stats.scc_frames,
            graph.stats.scc_minutes,
            graph.stats.scc_transitions,
            graph.stats.mean_branching
        );
        println!(
            "paths: {} over {} ordered pairs; isolated: {}",
            paths.path_count(),
            paths.entries.len(),
            if paths.isolated.is_empty() {
                "none".to_string()
            } else {
                paths.isolated.join(", ")
            }
        );
    }
    Ok(())
}

fn walk(a: &WalkArgs) -> anyhow::Result<()> {
    if !(a.seconds.is_finite() && a.seconds > 0.0) {
        bail!("--seconds: expected a positive duration");
    }
    let (db, _, graph, _) = pipeline::load(&a.db_dir)?;
    let steps = (a.seconds * db.fps).round() as usize;
    let walk = motion_graph::synth::random_walk(&graph, steps, a.branch_probability, a.seed);
    let motion = motion_graph::synth::assemble(&db, &walk.nodes, graph.options.window);
    skeleton::bvh::write_bvh_file(&a.out, &motion, &Default::default())
        .with_context(|| format!("writing '{}'", a.out.display()))?;
    println!(
        "{} frames ({:.1} s), {} branches -> {}",
        motion.frame_count(),
        motion.duration(),
        walk.branch_steps.len(),
        a.out.display()
    );
    Ok(())
}

fn annotate(a: &AnnotateArgs) -> anyhow::Result<()> {
    let data = skeleton::data::resolve_data_dir(a.data.as_deref())?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("creating output directory '{}'", a.out.display()))?;
    let report =
        motion_graph::annotate::annotate_trial(&data, &a.trial, a.labels.as_deref(), &a.out)?;
    println!(
        "{} proposed segments -> {}\ntimeline -> {}",
        report.proposals,
        report.json.display(),
        report.png.display()
    );
    Ok(())
}
