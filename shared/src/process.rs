//! What every process of the pipeline does the same way at start-up.

/// Environment variable with the log filter of every lfc process (`warn`, `info`, `debug`, or
/// any `tracing` filter directive); the orchestrator's children inherit it.
pub const LOG_ENV: &str = "LFC_LOG";

/// Log to stderr, filtered by `LFC_LOG`, else at `default` (e.g. `"warn"` for a child process,
/// whose routine messages would drown the orchestrator's).
pub fn init_logging(default: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_env(LOG_ENV)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init();
}
