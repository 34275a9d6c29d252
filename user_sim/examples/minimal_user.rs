//! The smallest complete user in Rust: it dislikes left turns and corrects every path that has
//! too many. Run it with `orchestrator run --user-cmd "target/release/examples/minimal_user"`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Parser;
use lfc_shared::{child_main, serve_user_until, Answer, CorrectRequest, Limits, RunId};
use lfc_shared::{ServiceError, UserModel};
use planner::{LatticeFile, Planner, Turn};

/// The arguments the orchestrator appends to a `--user-cmd` command.
#[derive(Parser)]
#[allow(dead_code)] // --map, --downsample, --seed: the lattice file holds the map; no randomness
struct Args {
    #[arg(long)]
    run_id: String,
    #[arg(long)]
    map: String,
    #[arg(long)]
    downsample: usize,
    #[arg(long)]
    seed: u64,
    /// The run's lattice file: cells, primitives, footprints.
    #[arg(long)]
    lattice: PathBuf,
}

/// My w*, u*, and A* on the run's lattice exactly as the planner searches.
struct MinimalUser {
    w: Vec<f64>,
    u: Vec<f64>,
    planner: Planner,
}

impl UserModel for MinimalUser {
    fn hello(&self) -> String {
        "minimal_user 0.1".into()
    }

    fn limits(&self) -> Limits {
        let lattice = self.planner.lattice();
        Limits {
            cells: Some(lattice.cells()),
            primitives: Some(lattice.primitives().len()),
            vertices: Some(lattice.num_vertices()),
        }
    }

    fn correct(&mut self, req: &CorrectRequest<'_>) -> Result<Answer, ServiceError> {
        let (start, goal) = req.task;
        let best = (self.planner.plan(&self.w, &self.u, start, goal))
            .map_err(|e| ServiceError::infeasible(e.to_string()))?;
        let presented = (self.planner.lattice().path_features(req.presented))
            .map_err(|e| ServiceError::invalid_value(e.to_string()))?;
        if presented.cost(&self.w, &self.u) > best.cost * (1.0 + 1e-9) {
            Ok(Answer::Correct(best.vertices))
        } else {
            Ok(Answer::Accept)
        }
    }
    // No `score`: without a hidden truth to share, SCORE is answered UNSUPPORTED.
}

fn setup(args: Args) -> anyhow::Result<(RunId, MinimalUser)> {
    let run = RunId::new(&args.run_id).context("--run-id")?;
    let file = LatticeFile::read(&args.lattice).context("--lattice")?;
    let (_, lattice) = file.lattice(&args.lattice).context("--lattice")?;
    let w = vec![1.0; lattice.cells()];
    let u = (lattice.primitives().iter())
        .map(|motion| match motion.turn() {
            Turn::Straight => 1.0,
            Turn::Left => 4.0,
            _ => 1.5,
        })
        .collect();
    let planner = Planner::new(lattice);
    Ok((run, MinimalUser { w, u, planner }))
}

fn main() -> ExitCode {
    // The flags, logging, SIGTERM, the parent watch; exit code 2 if `setup` fails, 1 if serving.
    child_main("minimal_user", setup, |(run, mut user), stop| {
        // The services, HELLO, SHUTDOWN and the checks of each request, until SHUTDOWN or SIGTERM.
        serve_user_until(&run, &mut user, stop)
    })
}
