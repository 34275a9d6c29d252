//! `planner`: serves shortest paths and path features of one map over IPC.

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use lfc_shared::{RunId, PLANNER};
use planner::PlannerService;
use planner::{load_world, Lattice, Planner, PrimitiveChoice};

/// Serve the lattice planner of a map to the orchestrator of run `--run-id`.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// The run's id (the orchestrator passes it).
    #[arg(long)]
    run_id: String,
    /// `campus`, a Moving AI `.map` file or a ROS map_server `.yaml` file.
    #[arg(long, default_value = "campus")]
    map: String,
    /// Cost cells of N × N map pixels.
    #[arg(long, default_value_t = 1)]
    downsample: usize,
    /// `paper`, or a Nav2 lattice `.json` / SBPL `.mprim` primitive file.
    #[arg(long, default_value = "paper")]
    primitives: PrimitiveChoice,
    /// Angular speed of turns in place, rad/s.
    #[arg(long, default_value_t = planner::DEFAULT_ANGULAR_SPEED)]
    angular_speed: f64,
}

/// The map and lattice from the flags (an error here is bad input, exit 2).
fn setup(args: Args) -> Result<(RunId, PlannerService)> {
    let run = RunId::new(&args.run_id).context("--run-id")?;
    let (map, set) = load_world(
        &args.map,
        args.downsample,
        &args.primitives,
        args.angular_speed,
    )
    .with_context(|| format!("--map {} --primitives {}", args.map, args.primitives))?;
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
