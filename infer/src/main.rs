//! `pam-infer`: run, evaluate and inspect PAM / DenseFusion pose networks.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

const EXAMPLES: &str = "\
Examples:
  # parameter counts of the base network and of PAM at r = 4 ... 64, beside the paper's Table I
  pam-infer params
  # score a BOP results CSV against LineMod's test split (Table III / IV layouts)
  pam-infer eval --results out/pam_lm-test.csv --dataset data/lm/test --out eval-lm.md
  # draw the estimates and the ground truth of scene 2 over its RGB images
  pam-infer overlay --results out/pam_lm-test.csv --dataset data/lm/test --scene 2 --gt --out overlays";

/// Fixed-weight 6D pose estimation with the PAM network (DenseFusion + point-wise attention).
#[derive(Parser, Debug)]
#[command(name = "pam-infer", version, after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Score a BOP results CSV against a BOP split with ground truth: ADD(-S) accuracy
    /// (LineMod), ADD-S / ADD AUC and ADD-S < 2 cm (YCB-Video), per object, mean and all.
    Eval(cli::eval::EvalArgs),
    /// Draw the poses of a BOP results CSV (model points and 3D boxes) over the RGB images.
    Overlay(cli::overlay::OverlayArgs),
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
    let result: pam_infer::Result<()> = match cli.command {
        Command::Eval(args) => cli::eval::run(args),
        Command::Overlay(args) => cli::overlay::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
