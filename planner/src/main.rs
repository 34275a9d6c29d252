//! `planner`: serves shortest paths and path features of one map over IPC.

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use lfc_shared::{parent_watch, RunId, Server, PLANNER};
use planner::service::PlannerService;
use planner::{CostMap, Lattice, Planner, PrimitiveSet};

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
}

fn run(args: Args) -> Result<()> {
    let run = RunId::new(&args.run_id).context("--run-id")?;
    let map =
        CostMap::load(&args.map, args.downsample).with_context(|| format!("--map {}", args.map))?;
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    let mut server = Server::create(&run, PLANNER).context("creating the planner service")?;
    server.set_info(format!("planner {}", env!("CARGO_PKG_VERSION")));
    let mut handler = PlannerService::new(Planner::new(lattice));
    let mut gone = parent_watch();
    let reason = server.serve(&mut handler, &mut gone).context("serving")?;
    tracing::debug!("planner stops: {reason:?}");
    Ok(())
}

fn main() -> ExitCode {
    lfc_shared::process::init_logging("warn");
    let args = Args::parse();
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("planner: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
