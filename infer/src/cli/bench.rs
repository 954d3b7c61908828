//! `pam-infer bench`.

use clap::Args;
use pam_infer::bench::{BenchConfig, NetSize, run_bench};

/// `--config`, as [`NetSize`].
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum NetSizeArg {
    /// DenseFusion's widths with PAM (Layout A, r = 16).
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

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Points per object (repeat or comma-separate for several).
    #[arg(long, value_delimiter = ',', default_values_t = [500, 1000])]
    points: Vec<usize>,
    /// Crop height and width in pixels.
    #[arg(long, num_args = 2, value_names = ["H", "W"], default_values_t = [120, 160])]
    crop: Vec<usize>,
    /// Network size(s) to measure.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [NetSizeArg::Full, NetSizeArg::Cpu])]
    config: Vec<NetSizeArg>,
    /// Refinement iterations after the estimator.
    #[arg(long, default_value_t = 2)]
    iterations: usize,
    /// Timed repetitions per configuration (the median is reported).
    #[arg(long, default_value_t = 10)]
    repeats: usize,
    /// Backend: flex (default), ndarray, or wgpu / wgpu:N (N-th discrete GPU) / wgpu:cpu
    /// (a CPU Vulkan driver), where compiled in.
    #[arg(long)]
    backend: Option<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: BenchArgs) -> pam_infer::Result<()> {
    let device = pam_infer::backend::device(args.backend.as_deref())?;
    let backend = args
        .backend
        .as_deref()
        .map(pam_infer::backend::named_with_adapter)
        .unwrap_or_else(|| format!("{device:?}"));
    let config = BenchConfig {
        points: args.points,
        crop_hw: [args.crop[0], args.crop[1]],
        sizes: args.config.into_iter().map(NetSize::from).collect(),
        refine_iterations: args.iterations,
        repeats: args.repeats,
        ..BenchConfig::default()
    };
    let report = run_bench(&config, &device, &backend);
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
