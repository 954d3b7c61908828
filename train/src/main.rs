//! `pam-train`: fit the PAM pose network, its refiner and the segmentation decoder.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

const EXAMPLES: &str = "\
Examples:
  # everything on built-in defaults: render, train, estimate, evaluate, draw (12-15 min)
  pam-train quickstart --out quickstart

  # render a dataset of the built-in objects, then train the CPU-sized network on it (~1 h)
  pam-render --preset builtin --out datasets/demo --scenes 400
  pam-train pose --data datasets/demo/train_pbr --val datasets/demo/test --preset quick \\
            --out runs/demo

  # continue that run after an interruption, from its last checkpoint
  pam-train pose --out runs/demo --resume --data datasets/demo/train_pbr --val datasets/demo/test

  # two seeds side by side (a core each); the one that validates best is copied to best/
  pam-train pose --data datasets/demo/train_pbr --val datasets/demo/test --preset quick \\
            --seeds 0,1 --out runs/demo-seeds

  # DenseFusion's LineMod schedule on real meshes (a GPU build: --features wgpu)
  pam-train pose --data lm/train --val lm/test --models lm/models --preset linemod \\
            --device wgpu --out runs/lm

  # data-parallel on two GPUs: each takes its own batch, one optimiser step for both
  pam-train pose --data lm/train --val lm/test --models lm/models --preset linemod \\
            --devices wgpu:0,wgpu:1 --out runs/lm-2gpu

  # no dataset on disk: frames rendered on the fly by background threads
  pam-train pose --format online --frames 20000 --preset quick --out runs/online

  # real data: YCB-Video's native layout (poses moved into the YCB meshes' frame)
  pam-train pose --format ycbv --data YCB_Video_Dataset --val YCB_Video_Dataset \
            --models ycbv/models --preset ycb --out runs/ycbv

  # the same network without attention modules (the paper's base), for comparison
  pam-train pose --data datasets/demo/train_pbr --val datasets/demo/test --preset quick \\
            --no-pam --out runs/demo-base

  # the segmentation decoder, added to the pose run's weights folder
  pam-train seg --data datasets/demo/train_pbr --val datasets/demo/test --preset quick \\
            --out runs/demo-seg --into runs/demo/best

  # the paper's Table II and the reduction sweep, one run per variant, one table
  pam-train ablation --data datasets/demo/train_pbr --val datasets/demo/test --preset quick \
            --out runs/ablation

  # training samples/s of the base network and PAM, full-size and CPU-sized, on 2 threads
  RAYON_NUM_THREADS=2 pam-train bench --config full,cpu --points 500 --repeats 10

  # real YCB-Video frames as a BOP split (poses in the meshes' frame), then scored with
  # a model trained on rendered frames (sim-to-real)
  pam-train export --format ycbv --data YCB_Video_Dataset --list keyframe \
            --models ycbv_meshes --out real_bop
  pam-infer run --weights runs/ycbv/best --dataset real_bop/test --out real.csv
  pam-infer eval --results real.csv --dataset real_bop/test

  # PointNet + PAM on ModelNet40, the paper's schedule (250 epochs), then DGCNN + PAM on a
  # 2-core CPU (12 epochs); --resume continues either after an interruption
  pam-train classify --data ModelNet40 --model pointnet --pam --out runs/pointnet-pam
  pam-train classify --data ModelNet40 --model dgcnn --pam --preset quick --out runs/dgcnn-pam

  # ms per batch of 32 x 1024 points: PointNet and DGCNN, with and without PAM
  RAYON_NUM_THREADS=2 pam-train classify-bench

  # print a preset's full config (edit it and pass it back with --config)
  pam-train presets --preset quick --objects 3";

/// Offline training of the PAM pose network (DenseFusion + point-wise attention).
#[derive(Parser, Debug)]
#[command(name = "pam-train", version, after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render, train, estimate, evaluate, draw and report on built-in defaults (about 11
    /// minutes on a 2-core CPU): the whole path in one command.
    Quickstart(cli::quickstart::QuickstartArgs),
    /// Train the estimator (and the refiner, once its margin is reached) on BOP splits.
    Pose(Box<cli::pose::PoseArgs>),
    /// Train the segmentation decoder (SegNet) on the visible masks of BOP splits.
    #[command(after_help = cli::seg::EXAMPLES)]
    Seg(Box<cli::seg::SegArgs>),
    /// The paper's ablation: base, CAP, GAP, CAP + GAP at r = 16 and r = 4 ... 64, one table.
    Ablation(Box<cli::ablation::AblationArgs>),
    /// Rewrite a YCB-Video or Linemod_preprocessed dataset as a BOP split with its models.
    Export(Box<cli::export::ExportArgs>),
    /// Print a preset's training config as JSON.
    Presets(cli::presets::PresetsArgs),
    /// Training samples per second, base and PAM, on synthetic samples.
    Bench(cli::bench::BenchArgs),
    /// Train PointNet or DGCNN (with or without PAMs) on a point-cloud classification set.
    Classify(Box<cli::classify::ClassifyArgs>),
    /// Milliseconds per batch of PointNet and DGCNN, with and without PAMs.
    ClassifyBench(cli::classify::ClassifyBenchArgs),
    /// Write a training run as an HTML page: its curves, every epoch and its config.
    #[command(after_help = cli::report::EXAMPLES)]
    Report(cli::report::ReportArgs),
}

fn main() -> ExitCode {
    scenes::logging::init_cli();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Quickstart(args) => cli::quickstart::run(args),
        Command::Report(args) => cli::report::run(args),
        Command::Pose(args) if !args.seeds.is_empty() => cli::pose_seeds::run(&args),
        Command::Pose(args) => cli::pose::run(*args),
        Command::Seg(args) => cli::seg::run(*args),
        Command::Ablation(args) => cli::ablation::run(*args),
        Command::Export(args) => cli::export::run(*args),
        Command::Presets(args) => cli::presets::run(args),
        Command::Bench(args) => cli::bench::run(args),
        Command::Classify(args) => cli::classify::run(*args),
        Command::ClassifyBench(args) => cli::classify::bench(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
