//! The subcommands of `pam-train`.

pub mod bench;
pub mod pose;
pub mod presets;
