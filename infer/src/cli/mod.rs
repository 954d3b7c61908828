//! One module per `pam-infer` subcommand: its clap arguments and its `run`.

pub mod eval;
pub mod overlay;
