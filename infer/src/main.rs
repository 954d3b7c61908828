//! `pam-infer`: run, evaluate and inspect PAM / DenseFusion pose networks.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

const EXAMPLES: &str = "\
Examples:
  # DenseFusion's released LineMod checkpoints -> a weights folder
  pam-infer import-densefusion --pose pose_model_9_0.01310.pth \\
            --refine pose_refine_model_493_0.006761.pth --benchmark lm --out weights/df-lm

  # estimate every annotated object of a BOP split (ground-truth visible masks) -> BOP CSV
  pam-infer run --weights weights/df-lm --dataset data/lm/test --out out/pam_lm-test.csv

  # parameter counts of the base network and of PAM at r = 4 ... 64, beside the paper's Table I
  pam-infer params

  # latency per object, estimator + 2 refinement iterations, full-size and CPU-sized networks
  pam-infer bench --points 500,1000 --crop 120 160 --json

  # the GPU adapter a wgpu build runs on (wgpu:0 = first discrete GPU, wgpu:cpu = lavapipe)
  pam-infer devices --backend wgpu

  # score a BOP results CSV against LineMod's test split (Table III / IV layouts)
  pam-infer eval --results out/pam_lm-test.csv --dataset data/lm/test --out eval-lm.md

  # score a weights folder's SegNet on a split: per-class IoU, mean IoU, instances found
  pam-infer seg-eval --weights weights/df-lm --split data/lm/test --out seg-lm.md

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
    /// Estimate the poses in a BOP split and write a BOP results CSV.
    Run(cli::run::RunArgs),
    /// Convert DenseFusion's PyTorch checkpoints into a weights folder.
    ImportDensefusion(cli::import::ImportArgs),
    /// Parameter counts of the base network and of PAM at r = 4 ... 64, beside the paper.
    Params(cli::params::ParamsArgs),
    /// Latency per object of the estimator + refinement on fixed inputs.
    Bench(cli::bench::BenchArgs),
    /// The backends of this build; with --backend, the adapter that name runs on.
    Devices(cli::devices::DevicesArgs),
    /// Score a BOP results CSV against a BOP split with ground truth: ADD(-S) accuracy
    /// (LineMod), ADD-S / ADD AUC and ADD-S < 2 cm (YCB-Video), per object, mean and all.
    Eval(cli::eval::EvalArgs),
    /// Score a weights folder's SegNet against a BOP split's visible masks: per-class IoU,
    /// mean IoU over the object classes, pixel accuracy and instances found.
    #[command(after_help = cli::seg_eval::EXAMPLES)]
    SegEval(cli::seg_eval::SegEvalArgs),
    /// Draw the poses of a BOP results CSV (model points and 3D boxes) over the RGB images.
    Overlay(cli::overlay::OverlayArgs),
    /// Write an evaluation as an HTML page: the figures, accuracy-threshold curves per
    /// object, rotation and translation error histograms and the worst estimates.
    #[command(after_help = cli::report::EXAMPLES)]
    Report(cli::report::ReportArgs),
}

fn main() -> ExitCode {
    scenes::logging::init_cli();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => cli::run::run(args),
        Command::ImportDensefusion(args) => cli::import::run(args),
        Command::Params(args) => cli::params::run(args),
        Command::Bench(args) => cli::bench::run(args),
        Command::Devices(args) => cli::devices::run(args),
        Command::Eval(args) => cli::eval::run(args),
        Command::SegEval(args) => cli::seg_eval::run(args),
        Command::Overlay(args) => cli::overlay::run(args),
        Command::Report(args) => cli::report::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
