//! Peer rows: `../shared/peer/peer.py` (networkx A*, cvxpy) measured in the same run.
use std::time::Instant;

use anyhow::{Context, Result};
use planner::{draw_tasks, CostMap, Lattice, Planner, PrimitiveSet};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{repeat, LearnedTrial, Options, Row};

/// The peer rows: `../shared/peer/peer.py` (networkx A*, cvxpy) run in the same run on the same
/// lattice size, beside our figures for the same work.
pub fn peer_rows(opts: &Options, trial: &LearnedTrial) -> Result<Vec<Row>> {
    let script = &opts.peer_script;
    let python = &opts.peer_python;
    let ok = std::process::Command::new(python)
        .args(["-c", "import numpy, scipy, networkx, cvxpy"])
        .stderr(std::process::Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !ok || !script.exists() {
        crate::outln!(
            "peer rows skipped: {} cannot import numpy, scipy, networkx and cvxpy (set up with `python3 -m venv .venv-peer && .venv-peer/bin/pip install numpy scipy networkx cvxpy`, or pass --peer-python)",
            python.display()
        )?;
        return Ok(Vec::new());
    }
    let reps = if opts.quick { "1" } else { "3" };
    let mut cmd = std::process::Command::new(python);
    cmd.arg(script)
        .args(["--reps", reps, "--solvers", "CLARABEL,OSQP"]);
    if opts.quick {
        cmd.arg("--no-seq");
    }
    let out = cmd.output().context("running peer.py")?;
    if !out.status.success() {
        anyhow::bail!(
            "peer.py failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let json = text
        .lines()
        .find_map(|l| l.strip_prefix("JSON "))
        .context("peer.py printed no JSON line")?;
    let v: serde_json::Value = serde_json::from_str(json).context("peer.py's JSON")?;
    let get = |path: &[&str]| -> Option<f64> {
        let mut x = &v;
        for k in path {
            x = x.get(k)?;
        }
        x.as_f64()
    };
    // Ours on the same instance shape: an open 64 × 43 map, peer.py's weight ranges.
    let set = PrimitiveSet::paper();
    let open = CostMap::open(64, 43)?;
    let mut rows = Vec::new();
    let builds = repeat(20, || Lattice::build(&open, &set));
    if let Some(p) = get(&["lattice", "total_s"]) {
        rows.push(
            Row::timing("peer: lattice build, open 64×43", &builds)
                .against("peer.py (numpy/scipy/networkx)", p * 1e3),
        );
    }
    let mut planner = Planner::new(Lattice::build(&open, &set));
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let tasks = draw_tasks(&mut planner, &mut rng, 10, &[])?;
    let mut samples = Vec::new();
    for _ in 0..20 {
        let w: Vec<f64> = (0..open.cells())
            .map(|_| rng.random_range(0.5..1.5))
            .collect();
        let u: Vec<f64> = (0..set.len()).map(|_| rng.random_range(1.0..2.0)).collect();
        let t = Instant::now();
        for p in planner.plan_many(&w, &u, &tasks)? {
            p?;
        }
        samples.push(t.elapsed());
    }
    if let Some(p) = get(&["query", "query_astar_s"]) {
        rows.push(
            Row::timing(
                "peer: query, edge costs + 10 A* searches, open 64×43",
                &samples,
            )
            .against("peer.py (networkx A*)", p * 1e3),
        );
    }
    if let Some(p) = get(&["qp_seq", "total_s"]) {
        let ours = super::qp::qp_rows(true, trial)?.into_iter().next();
        if let Some(ours) = ours {
            rows.push(
                Row {
                    name: "peer: QP 20-step sequence (ours: a real trial's corrections, dual)"
                        .into(),
                    ..ours
                }
                .against("peer.py (cvxpy, default solver)", p * 1e3),
            );
        }
    }
    Ok(rows)
}
