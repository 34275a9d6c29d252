//! What every process of the pipeline does the same way at start-up.

/// Environment variable with the log filter of every lfc process (`warn`, `info`, `debug`, or
/// any `tracing` filter directive); the orchestrator's children inherit it.
pub const LOG_ENV: &str = "LFC_LOG";

/// Log to stderr, filtered by `LFC_LOG`, else at `default` (e.g. `"warn"` for a child process,
/// whose routine messages would drown the orchestrator's).
///
/// iceoryx2's own log is set one step quieter than ours (errors only at `warn` and `info`,
/// warnings from `debug`, information from `trace`; `IOX2_LOG_LEVEL` overrides it): its
/// warnings are expected where a peer crashed ("Detected dead node … Trying to cleanup stale
/// resources"), and there they only bury the one line that says what happened.
pub fn init_logging(default: &str) {
    let level = std::env::var(LOG_ENV).unwrap_or_else(|_| default.to_string());
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2_level(&level));
    let filter = tracing_subscriber::EnvFilter::try_from_env(LOG_ENV)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(false)
        .try_init();
}

/// iceoryx2's log level for our log filter `level` (see [`init_logging`]).
fn iceoryx2_level(level: &str) -> iceoryx2::prelude::LogLevel {
    use iceoryx2::prelude::LogLevel;
    let level = level.to_ascii_lowercase();
    if level.contains("trace") {
        LogLevel::Info
    } else if level.contains("debug") {
        LogLevel::Warn
    } else {
        LogLevel::Error
    }
}

/// Create `service` of `run`, announce `info` in HELLO answers, and serve `handler` until the
/// orchestrator sends SHUTDOWN or goes away: the life of every child process.
pub fn serve_until_done(
    run: &crate::RunId,
    service: &str,
    info: String,
    handler: &mut dyn crate::Handler,
) -> Result<crate::StopReason, crate::RpcError> {
    let mut server = crate::Server::create(run, service)?;
    server.set_info(info);
    let mut gone = crate::parent_watch();
    let reason = server.serve(handler, &mut gone)?;
    tracing::debug!("{service} stops: {reason:?}");
    Ok(reason)
}

/// The exit of a child process: success, or the error on one line (with its causes, `{:#}`) and
/// exit code 2.
pub fn exit_code<E: std::fmt::Display>(
    name: &str,
    result: Result<(), E>,
) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
