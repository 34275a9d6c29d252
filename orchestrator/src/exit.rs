//! Exit codes and the error kinds that choose them.

use std::io::Write;
use std::process::ExitCode;

/// Bad input: a flag, a file or a parameter is not what was expected (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// A child process died, hung or broke the protocol beyond recovery (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ProcessError(pub String);

/// Exit code for bad input.
pub const EXIT_INPUT: u8 = 2;
/// Exit code for a failed child process.
pub const EXIT_PROCESS: u8 = 3;

/// Print `err` as one line (with its causes) and choose the exit code by its kind.
/// A write to a reader that went away (`orchestrator map | head -1`) ends quietly with exit
/// code 0.
pub fn report(err: &anyhow::Error) -> ExitCode {
    if crate::output::is_broken_pipe(err) {
        return ExitCode::SUCCESS;
    }
    let mut line = format!("error: {err}");
    for cause in err.chain().skip(1) {
        line.push_str(&format!(": {cause}"));
    }
    // Not eprintln!: a closed stderr must not turn an error into a panic.
    let _ = writeln!(std::io::stderr(), "{line}");
    if err.chain().any(|c| c.is::<InputError>()) {
        ExitCode::from(EXIT_INPUT)
    } else if err.chain().any(|c| c.is::<ProcessError>()) {
        ExitCode::from(EXIT_PROCESS)
    } else {
        ExitCode::FAILURE
    }
}

/// Wrap any error as bad input.
pub fn input<E: std::fmt::Display>(e: E) -> anyhow::Error {
    InputError(e.to_string()).into()
}
