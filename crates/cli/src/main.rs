use clap::{Parser, Subcommand};

mod bench_cma;

/// The choreo command-line tool.
#[derive(Debug, Parser)]
#[command(name = "choreo", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Benchmarks.
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// CMA-ES on standard test functions.
    Cma(bench_cma::BenchCmaArgs),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Bench(BenchCommand::Cma(args)) => bench_cma::run(&args),
    }
}
