//! `pam-infer`: run, evaluate and inspect PAM / DenseFusion pose networks.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

const EXAMPLES: &str = "\
Examples:
  # parameter counts of the base network and of PAM at r = 4 ... 64, beside the paper's Table I
  pam-infer params";

/// Fixed-weight 6D pose estimation with the PAM network (DenseFusion + point-wise attention).
#[derive(Parser, Debug)]
#[command(name = "pam-infer", version, after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result: pam_infer::Result<()> = match cli.command {};
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
