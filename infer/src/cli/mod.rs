//! One module per `pam-infer` subcommand: its clap arguments and its `run`.

pub mod bench;
pub mod devices;
pub mod eval;
pub mod import;
pub mod overlay;
pub mod params;
pub mod report;
pub mod run;
pub mod seg_eval;
