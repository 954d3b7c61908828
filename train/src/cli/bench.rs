//! `pam-train bench`: training samples per second, base and PAM, on synthetic samples.

use clap::Args;
use pam_infer::bench::NetSize;
use pam_train::Result;
use pam_train::bench::{PamVariant, TrainBenchConfig, run_train_bench};

/// `--config`, as [`NetSize`].
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum NetSizeArg {
    /// DenseFusion's widths.
    Full,
    /// The CPU-sized configuration.
    Cpu,
}

impl From<NetSizeArg> for NetSize {
    fn from(n: NetSizeArg) -> Self {
        match n {
            NetSizeArg::Full => NetSize::Full,
            NetSizeArg::Cpu => NetSize::Cpu,
        }
    }
}

/// `--pam`, as [`PamVariant`].
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum PamArg {
    /// DenseFusion's network, no attention.
    Base,
    /// PAM in Layout A with the config's reduction (r = 16).
    Pam,
}

impl From<PamArg> for PamVariant {
    fn from(p: PamArg) -> Self {
        match p {
            PamArg::Base => PamVariant::Base,
            PamArg::Pam => PamVariant::Pam,
        }
    }
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Network size(s) to measure (--pam decides the attention modules).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [NetSizeArg::Full, NetSizeArg::Cpu])]
    config: Vec<NetSizeArg>,
    /// With and/or without the attention modules.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [PamArg::Base, PamArg::Pam])]
    pam: Vec<PamArg>,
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
        sizes: args.config.into_iter().map(NetSize::from).collect(),
        variants: args.pam.into_iter().map(PamVariant::from).collect(),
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
