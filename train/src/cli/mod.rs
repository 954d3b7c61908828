//! The subcommands of `pam-train`.

pub mod pose;
pub mod presets;
