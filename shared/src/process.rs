//! A child process's life, the same for the planner, the learner and every Rust user: logging,
//! signals, the parent watch, one exit-code policy and one error formatter.
//!
//! * **Signals.** iceoryx2 nodes are built with `SignalHandlingMode::Disabled` (the processes
//!   must decide themselves how they end), so [`install_signal_handlers`] puts SIGTERM and
//!   SIGINT on a flag ([`stop_requested`]) that the serve loop's `should_stop` check reads: the
//!   process stops within one housekeeping tick ([`crate::rpc::SERVE_TICK`], 200 ms), drops its
//!   ports and node (its shared-memory files are released) and exits 0.
//! * **Exit codes** ([`Exit`]): 0 after SHUTDOWN, a signal, the parent's or the client's death;
//!   1 when iceoryx2 or the service fails (creating the node, ports, serving); 2 for bad input
//!   (flags, an unreadable map or file, impossible parameters).
//! * **Errors** are printed on one line, `<name>: error: <error>: <cause>: …` ([`one_line`]).
//!
//! [`child_main`] strings these together; a binary's `main` is then one call.

use std::error::Error as StdError;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

use crate::rpc::StopReason;
use crate::supervise::ParentWatch;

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

/// How a child process ends: the exit-code policy of every lfc child process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// 0: stopped as asked (SHUTDOWN, SIGTERM / SIGINT, the parent or the client gone).
    Clean,
    /// 1: iceoryx2 or the service failed (node, ports, serving).
    Failure,
    /// 2: bad input: flags, an unreadable map or file, impossible parameters.
    BadInput,
}

impl Exit {
    /// The process exit code.
    pub fn code(self) -> u8 {
        match self {
            Exit::Clean => 0,
            Exit::Failure => 1,
            Exit::BadInput => 2,
        }
    }
}

impl From<Exit> for ExitCode {
    fn from(exit: Exit) -> Self {
        ExitCode::from(exit.code())
    }
}

/// Set by SIGTERM and SIGINT once [`install_signal_handlers`] ran.
static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_stop_signal(_signal: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Makes SIGTERM and SIGINT set the flag [`stop_requested`] reads instead of ending the process
/// at once, so the serve loop stops at its next check and the process releases its iceoryx2
/// resources. Idempotent.
pub fn install_signal_handlers() {
    static INSTALL: Once = Once::new();
    INSTALL.call_once(|| {
        for signal in [libc::SIGTERM, libc::SIGINT] {
            // SAFETY: the handler only stores to an atomic (async-signal-safe); the sigaction
            // struct is zero-initialised (no flags) and its mask emptied before use.
            unsafe {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction =
                    on_stop_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
                libc::sigemptyset(&mut action.sa_mask);
                if libc::sigaction(signal, &action, std::ptr::null_mut()) != 0 {
                    tracing::warn!(
                        "could not install the handler of signal {signal}: {}",
                        std::io::Error::last_os_error()
                    );
                }
            }
        }
    });
}

/// True once SIGTERM or SIGINT arrived (after `install_signal_handlers`) or
/// [`request_stop`] was called.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Asks the serve loop to stop as a SIGTERM would (for tests and embedding programs).
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// The `should_stop` check of a child process's serve loop: a stop signal arrived or the
/// parent is gone ([`ParentWatch`]). Installs the signal handlers.
pub fn should_stop(watch: ParentWatch) -> impl FnMut() -> bool {
    install_signal_handlers();
    move || stop_requested() || watch.gone()
}

/// An error and its causes on one line: `error: cause: cause`, leaving out a cause whose text
/// the previous one already shows (many errors print their source as part of their own text),
/// whitespace (newlines too) collapsed to single spaces.
pub fn one_line(error: &(dyn StdError + 'static)) -> String {
    let mut out = String::new();
    let mut last = String::new();
    let mut cause = Some(error);
    while let Some(e) = cause {
        let text = e.to_string();
        if !last.contains(&text) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&text);
        }
        last = text;
        cause = e.source();
    }
    out.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Prints `<name>: error: <one line>` to stderr and returns the exit code of `exit`.
pub fn fail(name: &str, exit: Exit, error: &(dyn StdError + 'static)) -> ExitCode {
    eprintln!("{name}: error: {}", one_line(error));
    exit.into()
}

/// clap's error text (several lines, then usage) as one line.
fn clap_one_line(text: &str) -> String {
    let head = text.split("\n\nUsage:").next().unwrap_or(text);
    let head = head.split("For more information").next().unwrap_or(head);
    let head = head.trim();
    let head = head.strip_prefix("error:").unwrap_or(head);
    head.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Parses the command line: `Ok` with the arguments, or `Err` with the exit code after
/// printing help or the version (0) or the usage error on one line (2, `<name>: error: … (try
/// --help)`).
pub fn parse_args<A: clap::Parser>(name: &str) -> Result<A, ExitCode> {
    match A::try_parse() {
        Ok(args) => Ok(args),
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                print!("{e}");
                return Err(Exit::Clean.into());
            }
            eprintln!(
                "{name}: error: {} (try --help)",
                clap_one_line(&e.to_string())
            );
            Err(Exit::BadInput.into())
        }
    }
}

/// The whole life of a child process called `name`: watch the parent from the start, log at
/// `warn` (or `LFC_LOG`), take SIGTERM / SIGINT as a request to stop, parse the arguments `A`,
/// `setup` from them (an error is bad input, exit 2), then `serve` with the `should_stop` check
/// (an error is a failure, exit 1). Every way `serve` returns `Ok` exits 0.
pub fn child_main<A, S, E1, E2>(
    name: &str,
    setup: impl FnOnce(A) -> Result<S, E1>,
    serve: impl FnOnce(S, &mut dyn FnMut() -> bool) -> Result<StopReason, E2>,
) -> ExitCode
where
    A: clap::Parser,
    E1: Into<Box<dyn StdError + Send + Sync + 'static>>,
    E2: Into<Box<dyn StdError + Send + Sync + 'static>>,
{
    // First: a parent that exits while the map loads is noticed too.
    let watch = ParentWatch::new();
    init_logging("warn");
    let mut stop = should_stop(watch);
    let args = match parse_args::<A>(name) {
        Ok(args) => args,
        Err(code) => return code,
    };
    let state = match setup(args) {
        Ok(state) => state,
        Err(e) => return fail(name, Exit::BadInput, &*e.into()),
    };
    match serve(state, &mut stop) {
        Ok(reason) => {
            match reason {
                StopReason::Shutdown => tracing::debug!("{name}: SHUTDOWN answered; stopping"),
                StopReason::StopRequested if stop_requested() => {
                    tracing::info!("{name}: terminated by a signal; stopping")
                }
                StopReason::StopRequested => {
                    tracing::info!("{name}: the parent process is gone; stopping")
                }
                StopReason::ClientDied => {
                    tracing::warn!("{name}: the client's process died; stopping")
                }
            }
            Exit::Clean.into()
        }
        Err(e) => fail(name, Exit::Failure, &*e.into()),
    }
}

/// Create `service` of `run`, announce `info` in HELLO answers, and serve `handler` until the
/// orchestrator sends SHUTDOWN, goes away, or `should_stop` says so.
pub fn serve_until_done(
    run: &crate::RunId,
    service: &str,
    info: String,
    handler: &mut dyn crate::Handler,
    should_stop: &mut dyn FnMut() -> bool,
) -> Result<StopReason, crate::RpcError> {
    let mut server = crate::Server::create(run, service)?;
    server.set_info(info);
    let reason = server.serve(handler, should_stop)?;
    tracing::debug!("{service} stops: {reason:?}");
    Ok(reason)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("outer: {0}")]
    struct Outer(#[source] Inner);

    #[derive(Debug, thiserror::Error)]
    #[error("inner\nfailure")]
    struct Inner;

    #[derive(Debug, thiserror::Error)]
    #[error("reading x")]
    struct Context(#[source] Inner);

    #[test]
    fn one_line_joins_causes_and_skips_repeated_text() {
        assert_eq!(one_line(&Outer(Inner)), "outer: inner failure");
        assert_eq!(one_line(&Context(Inner)), "reading x: inner failure");
    }

    #[test]
    fn exit_codes_follow_the_policy() {
        assert_eq!(Exit::Clean.code(), 0);
        assert_eq!(Exit::Failure.code(), 1);
        assert_eq!(Exit::BadInput.code(), 2);
    }

    #[test]
    fn clap_errors_become_one_line() {
        let text = "error: unexpected argument '--bogus' found\n\n  tip: …\n\nUsage: x [OPTIONS]\n\nFor more information, try '--help'.\n";
        assert_eq!(
            clap_one_line(text),
            "unexpected argument '--bogus' found tip: …"
        );
    }
}
