//! Printing to standard output that ends quietly when the reader goes away.
//!
//! `println!` panics when stdout is a closed pipe (`orchestrator map | head -1`). The commands
//! print with [`outln!`] and [`out!`] instead, which return the write's `io::Result`; a broken
//! pipe travels up as an error like any other, and [`crate::exit::report`] ends the process
//! with exit code 0 and no message for it, as ripgrep does.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static QUIET: AtomicBool = AtomicBool::new(false);

/// `--quiet`: commands print their results' location and nothing else they can leave out.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// Whether `--quiet` was given.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// Writes formatted text to standard output (no newline added).
pub fn write_out(args: std::fmt::Arguments<'_>) -> std::io::Result<()> {
    std::io::stdout().lock().write_fmt(args)
}

/// `true` when `err` (or any of its causes) is a write to a reader that went away.
pub fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// `println!` that returns `std::io::Result<()>` instead of panicking on a closed stdout.
#[macro_export]
macro_rules! outln {
    () => {
        $crate::output::write_out(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::output::write_out(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `print!` that returns `std::io::Result<()>` instead of panicking on a closed stdout.
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::output::write_out(format_args!($($arg)*))
    };
}
