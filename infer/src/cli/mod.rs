//! One module per `pam-infer` subcommand: its clap arguments and its `run`.
