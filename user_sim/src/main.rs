//! The `user_sim` process: a simulated user with hidden preferences, served over IPC.
//!
//! ```text
//! user_sim --run-id ID --map MAP --downsample N --seed S
//!          [--kind optimal|uniform|partial|boltzmann|mistaken] [--beta 5] [--p 0.2]
//!          [--constraints 25] [--preferences FILE]
//! ```
//!
//! It loads the map and builds the lattice itself, draws its hidden preferences (DESIGN §5) from
//! the map's constraint library with the seed (or reads a weight grid file), and serves the user
//! service `lfc/<run-id>/user` (protocol in `docs/USER_PROTOCOL.md`) with
//! [`user_sim::SimulatedUser`] on `lfc_shared::serve_user_until`, the one serve loop of
//! every Rust user. A bad request gets an error response and the server keeps serving.
//!
//! Exit codes and signals as every child process (`lfc_shared::process`): 0 after SHUTDOWN,
//! when the parent is gone, or after SIGTERM / SIGINT (it stops within a housekeeping tick of
//! 200 ms and releases its shared memory); 1 when the service cannot be created or fails; 2
//! for bad flags, an unreadable map or preferences file.

use std::process::ExitCode;

use anyhow::Context as _;
use lfc_shared::child_main;
use lfc_shared::serve_user_until;
use user_sim::{setup, UserArgs};

fn main() -> ExitCode {
    child_main(
        "user_sim",
        |args: UserArgs| setup(&args),
        |(run, mut user), should_stop| {
            serve_user_until(&run, &mut user, should_stop)
                .with_context(|| format!("serving the user of run {run}"))
        },
    )
}
