//! Python-user rows: the requests of one iteration answered by `lazy_user.py` against `user_sim`.
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use planner::{draw_tasks, Planner};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{Options, Row};
use lfc_shared::stats::median_iqr;

/// The Python user rows: the requests of one iteration (CORRECT of a presented path, SCORE of
/// it and the correction, SCORE of all 30 paths of the default trial) answered by the example
/// `python/examples/lazy_user.py` on `lfc_user`, against `user_sim` with the same hidden
/// weights; wall time, and wall time minus what the user reports computing (the cost of the
/// transport and of the user package's reading and writing).
pub fn python_user_rows(opts: &Options) -> Result<Vec<Row>> {
    use crate::config::UserSpec;
    use crate::trial::{PlannerPort, UserAnswer, UserPort};
    let python = &opts.user_python;
    let lazy = PathBuf::from("python/examples/lazy_user.py");
    if !python.exists() || !lazy.exists() {
        crate::outln!(
            "skipping the Python user rows: {} or {} is missing (run from the checkout; the README's test command makes the venv)",
            python.display(),
            lazy.display()
        )?;
        return Ok(Vec::new());
    }
    let config = crate::config::TrialConfig::default();
    let world = crate::trial::World::load(&config)?;
    let (cells, prims) = (world.map.cells(), world.lattice.primitives().len());
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("creating {}", opts.out.display()))?;
    let weights = opts.out.join("python_user_weights.csv");
    let hidden = crate::results::hidden_of(&world, &config)?
        .context("the default trial's simulated user has hidden weights")?;
    user_sim::write_grid_file(&weights, hidden.w(), world.map.width())
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut planner = crate::trial::local::LocalPlanner::new(Planner::shared(
        std::sync::Arc::clone(&world.lattice),
    ));
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut scratch = Planner::shared(std::sync::Arc::clone(&world.lattice));
    let tasks = draw_tasks(&mut scratch, &mut rng, config.train + config.test, &[])
        .context("drawing tasks")?;
    let (w, u) = (vec![1.0; cells], vec![1.0; prims]);
    let paths: Vec<Vec<u32>> = planner
        .plan(&w, &u, &tasks)?
        .into_iter()
        .map(|p| p.vertices)
        .collect();
    let reps = if opts.quick { 30 } else { 200 };
    let mut measured = Vec::new();
    for (label, spec, preferences) in [
        (
            "Python lfc_user (lazy_user.py)",
            UserSpec::Command(format!(
                "{} {} --weights {}",
                python.display(),
                lazy.display(),
                weights.display()
            )),
            None,
        ),
        (
            "Rust user_sim",
            UserSpec::Simulated(user_sim::UserKind::Optimal),
            Some(weights.display().to_string()),
        ),
    ] {
        let mut c = config.clone();
        c.user = spec;
        c.preferences = preferences;
        let mut children = crate::trial::ipc::Children::start(&c, cells, prims)?;
        let mut walls = Vec::with_capacity(reps);
        let mut overheads = Vec::with_capacity(reps);
        for r in 0..reps + 5 {
            let k = r % 20 + 1;
            let task = tasks[k % config.train];
            let presented = &paths[k % config.train];
            let t = Instant::now();
            let answer = children.user.correct(k, task, presented, &w, &u)?;
            let q = match answer {
                Ok(UserAnswer::Correction(q)) => q,
                _ => presented.clone(),
            };
            children
                .user
                .score(&[task, task], &[presented.clone(), q])?;
            children.user.score(&tasks, &paths)?;
            let wall = t.elapsed();
            let compute_ms = children.user.take_compute_ms();
            if r >= 5 {
                // the first iterations warm up (page faults, slice growth, caches)
                walls.push(wall.as_secs_f64() * 1e6);
                overheads.push(wall.as_secs_f64() * 1e6 - compute_ms * 1e3);
            }
        }
        children.shutdown()?;
        measured.push((label, median_iqr(&walls), median_iqr(&overheads)));
    }
    let (py, rust) = (&measured[0], &measured[1]);
    let row = |what: &str, (value, spread): (f64, f64), baseline: f64| {
        Row {
            spread,
            ..Row::quantity(format!("{what}, {}", py.0), value, "µs")
        }
        .against(rust.0, baseline)
    };
    Ok(vec![
        row(
            "user requests of one iteration (CORRECT + 2 SCORE of 30 paths)",
            py.1,
            rust.1 .0,
        ),
        row(
            "  of which transport and protocol (wall minus the user's reported compute)",
            py.2,
            rust.2 .0,
        ),
    ])
}
