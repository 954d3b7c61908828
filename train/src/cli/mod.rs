//! The subcommands of `pam-train`.

pub mod pose;
pub mod presets;
pub mod seg;
