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
