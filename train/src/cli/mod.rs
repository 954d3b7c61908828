//! The subcommands of `pam-train`.

pub mod ablation;
pub mod bench;
pub mod classify;
pub mod export;
pub mod pose;
pub mod pose_seeds;
pub mod presets;
pub mod quickstart;
pub mod report;
pub mod run_args;
pub mod seg;
