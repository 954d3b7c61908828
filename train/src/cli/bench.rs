//! `pam-train bench`: training samples per second, base and PAM, on synthetic samples.

use clap::Args;
use pam_infer::bench::NetSize;
use pam_train::Result;
use pam_train::bench::{PamVariant, TrainBenchConfig, run_train_bench};

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Network size(s) to measure (--pam decides the attention modules).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [NetSize::Full, NetSize::Cpu])]
    config: Vec<NetSize>,
    /// With and/or without the attention modules.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [PamVariant::Base, PamVariant::Pam])]
    pam: Vec<PamVariant>,
    /// Points per sample, N (repeat or comma-separate for several).
    #[arg(long, value_delimiter = ',', default_values_t = [500])]
    points: Vec<usize>,
    /// Crop height and width in pixels, before the network's crop scale.
    #[arg(long, num_args = 2, value_names = ["H", "W"], default_values_t = [120, 160])]
    crop: Vec<usize>,
    /// Samples per forward pass (the trainer's batch_size). Above 1, the Adam step comes
    /// every 8 samples or every 2 batches, whichever is more, in whole batches.
    #[arg(long, default_value_t = 1)]
    batch_size: usize,
    /// Timed samples per row (the median is reported).
    #[arg(long, default_value_t = 10)]
    repeats: usize,
    /// Untimed samples first (default: one accumulation cycle).
    #[arg(long, default_value_t = 8)]
    warmup: usize,
    /// Also time forward / loss / backward / Adam apart (doubles the run time).
    #[arg(long)]
    split: bool,
    /// Seed of the weights and the synthetic samples.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Backend: flex (default), ndarray, or wgpu / wgpu:N (N-th discrete GPU) / wgpu:cpu
    /// (a CPU Vulkan driver), where compiled in.
    #[arg(long)]
    device: Option<String>,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
}

pub fn run(args: BenchArgs) -> Result<()> {
    let device = match args.device.as_deref() {
        Some(name) => Some(pam_infer::backend::device(Some(name))?.autodiff()),
        None => None,
    };
    let config = TrainBenchConfig {
        sizes: args.config,
        variants: args.pam,
        points: args.points,
        crop_hw: [args.crop[0], args.crop[1]],
        batch_size: args.batch_size,
        repeats: args.repeats,
        warmup: args.warmup,
        split: args.split,
        seed: args.seed,
        device,
        // The adapter a wgpu name runs on goes into the report beside the name.
        backend: args
            .device
            .as_deref()
            .map(pam_infer::backend::named_with_adapter),
        ..TrainBenchConfig::default()
    };
    let report = run_train_bench(&config)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&report).expect("report serialises")
        );
    } else {
        print!("{}", report.to_table());
    }
    Ok(())
}
