//! `choreo`: the command-line tool for computational choreography.

mod bench_cma;
mod bench_conv;
mod bench_shadow;
mod bench_step;
mod convert;
mod demo;
mod flight;
mod flight_correct;
mod flight_rl;
mod flight_skill;
mod flight_visuomotor;
mod info;
mod motion;
mod motion_io;
mod rank;
mod scene;
mod scene_rank;
mod shadow;
mod shadow_animate;
mod shadow_export;
mod shadow_morph;
mod shadow_solve;
mod silhouette;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// Computational choreography of several actors: motion files, skinned bodies, silhouettes.
#[derive(Parser)]
#[command(name = "choreo", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a motion (.bvh, .amc with its .asf) or a mesh (.gltf, .glb).
    Info(info::InfoArgs),
    /// Convert motion files (AMC→BVH, BVH→BVH with another channel order or frame rate,
    /// BVH+body→animated glTF).
    Convert(convert::ConvertArgs),
    /// Render an orthographic silhouette of a (posed) skinned body to PNG on the CPU.
    Silhouette(silhouette::SilhouetteArgs),
    /// The main job on embedded defaults: pose the embedded body, write silhouettes and an
    /// animated two-character glTF.
    Demo(demo::DemoArgs),
    /// Shadow theatre stage tools.
    #[command(subcommand)]
    Shadow(ShadowCommand),
    /// Physically simulated creatures (thesis ch. 5).
    #[command(subcommand)]
    Flight(flight::FlightCommand),
    /// Labelled motion database, motion graph and connecting paths (thesis §4.2–4.3.1).
    Motion(motion::MotionArgs),
    /// PageRank / DivRank over any graph and the event-clip affinity matrix (thesis §4.4).
    #[command(subcommand)]
    Rank(rank::RankCommand),
    /// Candidate scenes from an event graph (thesis §4.3): generate, export, random graphs.
    Scene(scene::SceneArgs),
    /// Benchmarks with machine-readable output (see BENCHMARKS.md).
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Subcommand)]
enum ShadowCommand {
    /// Render posed actors' combined shadow, score it against a target and draw it.
    Render(shadow::ShadowRenderArgs),
    /// Find principal poses of several actors whose combined shadow matches a target (§3.3).
    Solve(shadow_solve::ShadowSolveArgs),
    /// Animate principal poses through a target sequence (§3.4, Alg. 1).
    Animate(shadow_animate::ShadowAnimateArgs),
    /// Make a consistently triangulated target sequence from one silhouette by
    /// as-rigid-as-possible deformation with handle keyframes.
    Morph(shadow_morph::Args),
    /// Export a solution as a glTF scene, one BVH per actor, or a printable STL/OBJ.
    Export(shadow_export::ShadowExportArgs),
}

#[derive(Subcommand)]
enum BenchCommand {
    /// CMA-ES on standard test functions: evaluations to target and strategy overhead.
    Cma(bench_cma::BenchCmaArgs),
    /// Shadow evaluations per second (render + every cost kernel) on the CPU or GPU backend.
    Shadow(bench_shadow::BenchShadowArgs),
    /// Articulated-body physics with aerodynamics: µs per step.
    Flight(flight::BenchFlightArgs),
    /// MLP forward + backward + Adam step: µs and GFLOP/s.
    Mlp(flight_rl::BenchMlpArgs),
    /// Visuomotor convolution stack (64 × 64 depth images) forward + backward + Adam: µs and GFLOP/s.
    Conv(bench_conv::BenchConvArgs),
}

/// A reader that closes the pipe early (`choreo … --json | head`) ends the program quietly,
/// as it ends other Unix tools, instead of a panic in `println!`: Rust ignores SIGPIPE, so a
/// write to the closed pipe fails, and the print macros panic on that.
#[cfg(unix)]
fn end_quietly_on_a_closed_pipe() {
    // SAFETY: sets one signal back to its default action, before any other thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> std::process::ExitCode {
    #[cfg(unix)]
    end_quietly_on_a_closed_pipe();
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error}");
            let mut shown = error.to_string();
            for cause in error.chain().skip(1) {
                let text = cause.to_string();
                if !shown.contains(&text) {
                    eprintln!("  caused by: {text}");
                    shown.push_str(&text);
                }
            }
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Info(args) => info::run(&args),
        Command::Convert(args) => convert::run(&args),
        Command::Silhouette(args) => silhouette::run(&args),
        Command::Demo(args) => demo::run(&args),
        Command::Shadow(ShadowCommand::Render(args)) => shadow::run_render(&args),
        Command::Shadow(ShadowCommand::Solve(args)) => shadow_solve::run(&args),
        Command::Shadow(ShadowCommand::Animate(args)) => shadow_animate::run(&args),
        Command::Motion(args) => motion::run(&args),
        Command::Rank(cmd) => rank::run(&cmd),
        Command::Scene(args) => scene::run(&args),
        Command::Shadow(ShadowCommand::Morph(args)) => shadow_morph::run(&args),
        Command::Shadow(ShadowCommand::Export(args)) => shadow_export::run(&args),
        Command::Bench(BenchCommand::Cma(args)) => bench_cma::run(&args),
        Command::Bench(BenchCommand::Shadow(args)) => bench_shadow::run(&args),
        Command::Flight(cmd) => flight::run(&cmd),
        Command::Bench(BenchCommand::Flight(args)) => flight::bench(&args),
        Command::Bench(BenchCommand::Mlp(args)) => flight_rl::bench_mlp(&args),
        Command::Bench(BenchCommand::Conv(args)) => bench_conv::run(&args),
    }
}
