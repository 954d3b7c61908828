//! `pam-infer`: run, evaluate and inspect PAM / DenseFusion pose networks.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

const EXAMPLES: &str = "\
Examples:
  # parameter counts of the base network and of PAM at r = 4 ... 64, beside the paper's Table I
  pam-infer params

  # latency per object, estimator + 2 refinement iterations, full-size and CPU-sized networks
  pam-infer bench --points 500,1000 --crop 120 160 --json";

/// Fixed-weight 6D pose estimation with the PAM network (DenseFusion + point-wise attention).
#[derive(Parser, Debug)]
#[command(name = "pam-infer", version, after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Parameter counts of the base network and of PAM at r = 4 ... 64, beside the paper.
    Params(cli::params::ParamsArgs),
    /// Latency per object of the estimator + refinement on fixed inputs.
    Bench(cli::bench::BenchArgs),
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Params(args) => cli::params::run(args),
        Command::Bench(args) => cli::bench::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
