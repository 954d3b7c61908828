//! The flags every training subcommand shares (`pose`, `seg`, `classify`), flattened into each
//! one's arguments: where the run goes, whether it continues, the overrides every config has,
//! and the device.

use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// The run folder (config.json, metrics.jsonl, checkpoints/, best/).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Override the config's epochs (on --resume, the one thing that may change).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Override the config's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Backend: flex (default), ndarray, or wgpu / wgpu:N (N-th discrete GPU) / wgpu:cpu
    /// (a CPU Vulkan driver), where compiled in.
    #[arg(long)]
    pub device: Option<String>,
}
