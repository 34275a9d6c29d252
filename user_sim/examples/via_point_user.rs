//! A *via-point user*: an alternative user process, written only against the public libraries
//! (`lfc_shared`, `planner`, `user_sim`) and `docs/USER_PROTOCOL.md`, to show how any user
//! plugs into the orchestrator (`orchestrator run --user-cmd "via_point_user"`).
//!
//! ```text
//! via_point_user --run-id ID --map MAP --downsample N --seed S [--lattice FILE] [--constraints 25]
//! ```
//!
//! With `--lattice` (the orchestrator appends it) the map and lattice come from the run's
//! lattice file (`planner::LatticeFile`), else from `--map` and `--downsample`.
//!
//! Its hidden preferences are built by `user_sim::hidden_preferences`, as `user_sim`
//! builds them (the map's constraint library with `user_sim::LIBRARY_SEED`,
//! `--constraints` areas drawn with `--seed`, the default motion preferences), so the same seed
//! gives the same hidden weights.
//!
//! Shown a path `P` for a task `(s, g)` it
//! 1. accepts when `P` is optimal: `C(P, w*, u*) ≤ C(P*, w*, u*) · (1 + 1e-9)`;
//! 2. else finds the worst stretch of `P`: the window of up to [`WINDOW`] consecutive edges
//!    with the highest hidden cost per unit length, and its middle vertex `m`;
//! 3. picks ONE via-point `v`: the interior vertex of the optimal path `P*` whose cell is
//!    nearest to the cell of `m` ("go through here instead");
//! 4. answers `Q` = shortest path `s → v` followed by the shortest path `v → g` under its hidden
//!    weights, if `Q` satisfies Assumption 1, `C(Q) < C(P) − 1e-9 · C(P*)`; otherwise (or when
//!    `P*` has no interior vertex) it falls back to `P*` and counts the fallback (logged).
//!
//! SCORE is answered with the relative errors under the hidden weights (`user_sim::Scorer`).
//! Everything else (the services, HELLO and SHUTDOWN, decoding and checking requests, signals,
//! the parent watch, exit codes) is `lfc_shared::UserModel`'s serve loop and
//! `lfc_shared::child_main`. Build it with `cargo build --release -p user_sim
//! --examples`; it lands in `target/release/examples/`.

use std::process::ExitCode;

use anyhow::Context as _;
use clap::Parser;
use lfc_shared::RunId;
use lfc_shared::ServiceError;
use lfc_shared::{serve_user_until, Answer, CorrectRequest, Limits, UserModel};
use planner::{CostMap, Lattice, Planner, PrimitiveSet, Task, VertexId};
use user_sim::{hidden_preferences, Source};
use user_sim::{HiddenPreferences, Scorer, OPTIMALITY_TOLERANCE};

/// Edges in the window that measures the worst stretch of a presented path.
const WINDOW: usize = 5;

/// The arguments the orchestrator appends, plus the number of constraint areas.
#[derive(Debug, Parser)]
#[command(
    name = "via_point_user",
    about = "A user that corrects with one via-point."
)]
struct Cli {
    /// The run id: the user service is `lfc/<run-id>/user`.
    #[arg(long)]
    run_id: String,
    /// Map: `campus`, a Moving AI `.map` or a ROS `.yaml` file.
    #[arg(long)]
    map: String,
    /// Cost cells of N × N map pixels.
    #[arg(long)]
    downsample: usize,
    /// The trial seed (hidden weights).
    #[arg(long)]
    seed: u64,
    /// The run's lattice file (appended by the orchestrator); without it, `--map` is loaded.
    #[arg(long)]
    lattice: Option<std::path::PathBuf>,
    /// Areas drawn from the constraint library of 60.
    #[arg(long, default_value_t = 25)]
    constraints: usize,
}

/// The via-point user: hidden preferences, a planner under them, a scorer.
struct ViaPointUser {
    hidden: HiddenPreferences,
    planner: Planner,
    scorer: Scorer,
    fallbacks: u64,
}

fn bad(message: String) -> ServiceError {
    ServiceError::invalid_value(message)
}

impl ViaPointUser {
    fn lattice(&self) -> &Lattice {
        self.planner.lattice()
    }

    /// `C(P, w*, u*)` of a path from the task's start to its goal, validated.
    /// (Vertex ranges are checked by the serve loop, from [`UserModel::limits`].)
    fn cost_of(&self, task: Task, path: &[VertexId]) -> Result<f64, ServiceError> {
        let f = self
            .lattice()
            .path_features(path)
            .map_err(|e| bad(format!("the path is not a lattice path: {e}")))?;
        if path.first() != Some(&task.start) || path.last() != Some(&task.goal) {
            return Err(bad(format!(
                "the path runs from {:?} to {:?}: expected it to start at {} and end at {}",
                path.first(),
                path.last(),
                task.start,
                task.goal
            )));
        }
        Ok(self.hidden.cost(&f))
    }

    /// The shortest path under the hidden weights.
    fn shortest(&mut self, from: VertexId, to: VertexId) -> Result<Vec<VertexId>, ServiceError> {
        let (w, u) = (self.hidden.w(), self.hidden.u());
        self.planner
            .plan(w, u, from, to)
            .map(|p| p.vertices)
            .map_err(|e| ServiceError::infeasible(format!("planning {from} → {to}: {e}")))
    }

    /// The middle vertex of the window of edges of `path` with the highest hidden cost per
    /// unit length (the earliest such window on ties).
    fn worst_vertex(&self, path: &[VertexId]) -> VertexId {
        let lat = self.lattice();
        let (w, u) = (self.hidden.w(), self.hidden.u());
        // Hidden cost and swept length of each edge (the path is already validated).
        let edges: Vec<(f64, f64)> = path
            .windows(2)
            .filter_map(|e| {
                let l = lat.edge_between(e[0], e[1])?;
                let len: f64 = lat.edge_cells(e[0], l).map(|(_, len)| len).sum();
                Some((lat.edge_cost(e[0], l, w, u), len))
            })
            .collect();
        let k = WINDOW.min(edges.len()).max(1);
        let mut best = (f64::NEG_INFINITY, 0);
        for start in 0..=edges.len().saturating_sub(k) {
            let (c, len) = edges[start..(start + k).min(edges.len())]
                .iter()
                .fold((0.0, 0.0), |(c, l), &(ec, el)| (c + ec, l + el));
            let ratio = if len > 0.0 { c / len } else { 0.0 };
            if ratio > best.0 {
                best = (ratio, start + k / 2);
            }
        }
        path[best.1.min(path.len() - 1)]
    }

    /// The answer to `presented` for `task`: steps 1–4 of the module's description.
    fn answer(&mut self, task: Task, presented: &[VertexId]) -> Result<Answer, ServiceError> {
        let c_p = self.cost_of(task, presented)?;
        let optimal = self.shortest(task.start, task.goal)?;
        let c_star = self.cost_of(task, &optimal)?;
        if c_p <= c_star * (1.0 + OPTIMALITY_TOLERANCE) {
            return Ok(Answer::Accept);
        }
        let lat = self.lattice();
        let m = lat.cell_of(self.worst_vertex(presented));
        let (mc, mr) = ((m % lat.width()) as f64, (m / lat.width()) as f64);
        let via = optimal
            .iter()
            .skip(1)
            .take(optimal.len().saturating_sub(2))
            .min_by(|&&a, &&b| {
                let d = |v: VertexId| {
                    let c = lat.cell_of(v);
                    ((c % lat.width()) as f64 - mc).hypot((c / lat.width()) as f64 - mr)
                };
                d(a).total_cmp(&d(b))
            })
            .copied();
        if let Some(v) = via {
            let mut q = self.shortest(task.start, v)?;
            let rest = self.shortest(v, task.goal)?;
            q.extend_from_slice(&rest[1..]);
            if let Ok(c_q) = self.cost_of(task, &q) {
                if c_q < c_p - OPTIMALITY_TOLERANCE * c_star {
                    tracing::debug!(via = v, c_p, c_q, "correction through a via-point");
                    return Ok(Answer::Correct(q));
                }
            }
        }
        self.fallbacks += 1;
        tracing::warn!(
            fallbacks = self.fallbacks,
            "the via-point correction does not satisfy Assumption 1: falling back to the optimal path"
        );
        Ok(Answer::Correct(optimal))
    }
}

impl UserModel for ViaPointUser {
    fn hello(&self) -> String {
        format!("via_point_user {}", env!("CARGO_PKG_VERSION"))
    }

    fn limits(&self) -> Limits {
        let lat = self.lattice();
        Limits {
            cells: Some(lat.cells()),
            primitives: Some(lat.primitives().len()),
            vertices: Some(lat.num_vertices()),
        }
    }

    fn correct(&mut self, req: &CorrectRequest<'_>) -> Result<Answer, ServiceError> {
        let (start, goal) = req.task;
        self.answer(Task { start, goal }, req.presented)
    }

    fn score(
        &mut self,
        tasks: &[(u32, u32)],
        paths: &[Vec<u32>],
    ) -> Result<Vec<f64>, ServiceError> {
        let tasks: Vec<Task> = tasks
            .iter()
            .map(|&(start, goal)| Task { start, goal })
            .collect();
        for (k, (t, p)) in tasks.iter().zip(paths).enumerate() {
            self.cost_of(*t, p)
                .map_err(|e| ServiceError::new(e.code, format!("task {k}: {}", e.message)))?;
        }
        self.scorer
            .relative_errors(&tasks, paths)
            .map_err(|e| ServiceError::failed(e.to_string()))
    }

    fn fallbacks(&self) -> u64 {
        self.fallbacks
    }
}

fn build(cli: &Cli) -> anyhow::Result<(RunId, ViaPointUser)> {
    let run = RunId::new(&cli.run_id).context("--run-id")?;
    let (map, lattice) = match &cli.lattice {
        Some(path) => planner::LatticeFile::read(path)
            .and_then(|f| f.lattice(path))
            .context("--lattice")?,
        None => {
            let map = CostMap::load(&cli.map, cli.downsample).context("--map / --downsample")?;
            let lattice = Lattice::build(&map, &PrimitiveSet::paper());
            (map, lattice)
        }
    };
    let source = Source::Library {
        count: cli.constraints,
    };
    let hidden = hidden_preferences(&map, lattice.primitives(), source, cli.seed)
        .context("--constraints / --seed")?;
    let scorer = Scorer::new(lattice.clone(), hidden.clone())?;
    Ok((
        run,
        ViaPointUser {
            hidden,
            planner: Planner::new(lattice),
            scorer,
            fallbacks: 0,
        },
    ))
}

fn main() -> ExitCode {
    lfc_shared::child_main(
        "via_point_user",
        |cli: Cli| build(&cli),
        |(run, mut user), stop| serve_user_until(&run, &mut user, stop).context("serving"),
    )
}
