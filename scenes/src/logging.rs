//! Log output for the pam command-line tools: `tracing` events to standard error.

/// Sends `tracing` events to standard error, at the level `RUST_LOG` asks for (default
/// `info`), with colour codes only on a terminal so that redirected logs stay plain text.
/// Call once, at the start of a binary's `main`.
pub fn init_cli() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
}
