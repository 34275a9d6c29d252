//! `planner`: serves shortest paths and path features of one map over IPC.

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use lfc_shared::{RunId, PLANNER};
use planner::PlannerService;
use planner::{Lattice, Planner, WorldArgs};

/// Serve the lattice planner of a map to the orchestrator of run `--run-id`.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// The run's id (the orchestrator passes it).
    #[arg(long)]
    run_id: String,
    /// The map and the primitive set.
    #[command(flatten)]
    world: WorldArgs,
}

/// The map and lattice from the flags (an error here is bad input, exit 2).
fn setup(args: Args) -> Result<(RunId, PlannerService)> {
    let run = RunId::new(&args.run_id).context("--run-id")?;
    let world = &args.world;
    let (map, set) = world
        .load()
        .with_context(|| format!("--map {} --primitives {}", world.map, world.primitives))?;
    let lattice = Lattice::build(&map, &set);
    Ok((run, PlannerService::new(Planner::new(lattice))))
}

/// Exit codes and signals: `lfc_shared::process` (0 clean, also after SIGTERM / SIGINT; 1
/// iceoryx2 failure; 2 bad input).
fn main() -> ExitCode {
    lfc_shared::child_main("planner", setup, |(run, mut handler), should_stop| {
        lfc_shared::serve_until_done(
            &run,
            PLANNER,
            format!("planner {}", env!("CARGO_PKG_VERSION")),
            &mut handler,
            should_stop,
        )
        .with_context(|| format!("serving the planner of run {run}"))
    })
}
