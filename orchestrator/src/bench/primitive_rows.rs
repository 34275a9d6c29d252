//! Rows with a primitive file's set (`bench --primitives`; by default the 16-heading Nav2 `diff`
//! set) on campus, against the targets: lattice build ≤ 50 ms, a 10-task query ≤ 20 ms,
//! one default trial over IPC ≤ 2 s. The scaling rows of the same set are in `super::scaling`.
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use planner::{draw_tasks, CostMap, Lattice, Planner, PrimitiveChoice, PrimitiveSet};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{random_weights, repeat, Row};

/// The Nav2 `diff` file beside the maps folder (`../shared/primitives/`).
pub const NAV2_DIFF: &str = "nav2_diff_r0.5_res0.05.json";

/// The primitive set the set rows measure on.
#[derive(Debug, Clone)]
pub struct BenchSet {
    /// `--primitives` as the trial configuration and the child processes take it.
    pub choice: PrimitiveChoice,
    /// `--angular-speed`.
    pub angular_speed: f64,
    /// The set, loaded.
    pub set: PrimitiveSet,
    /// How the rows name it.
    pub label: String,
}

impl BenchSet {
    /// The flags that give a child (`bench --scaling-case`) this set.
    pub fn args(&self) -> Vec<String> {
        vec![
            "--primitives".into(),
            self.choice.to_string(),
            "--angular-speed".into(),
            self.angular_speed.to_string(),
        ]
    }
}

/// The set of `--primitives`, or without it the Nav2 `diff` file beside `maps` (none, with a
/// message, when `../shared/primitives` is absent). A given set that does not load is bad input.
pub fn bench_set(
    choice: Option<&PrimitiveChoice>,
    angular_speed: f64,
    maps: &Path,
) -> Result<Option<BenchSet>> {
    if !(angular_speed > 0.0 && angular_speed.is_finite()) {
        return Err(crate::exit::input(format!(
            "--angular-speed {angular_speed}: expected a positive number of rad/s"
        )));
    }
    let (choice, label) = match choice {
        Some(c) => (c.clone(), format!("the set {c}")),
        None => {
            let file = maps.join("../primitives").join(NAV2_DIFF);
            if !file.exists() {
                eprintln!(
                    "skipping the Nav2 primitive rows: {} not found",
                    file.display()
                );
                return Ok(None);
            }
            (PrimitiveChoice::File(file), "the Nav2 diff set".to_string())
        }
    };
    let set = choice
        .load(angular_speed)
        .map_err(|e| crate::exit::input(format!("--primitives: {e}")))?;
    Ok(Some(BenchSet {
        choice,
        angular_speed,
        set,
        label,
    }))
}

/// Lattice build, a 10-task query and one default trial over IPC with the set on campus.
pub fn primitive_rows(quick: bool, bench: &BenchSet) -> Result<Vec<Row>> {
    let set = &bench.set;
    let label = &bench.label;
    let campus = CostMap::campus();
    let reps = if quick { 10 } else { 30 };
    let mut rows = vec![Row::timing(
        format!(
            "lattice build, campus with {label} ({} headings, {} vertices)",
            set.headings(),
            campus.cells() * set.headings()
        ),
        &repeat(reps, || Lattice::build(&campus, set)),
    )
    .against("target", 50.0)];
    let mut planner = Planner::new(Lattice::build(&campus, set));
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let tasks = draw_tasks(&mut planner, &mut rng, 10, &[]).context("drawing tasks")?;
    let mut samples = Vec::new();
    for _ in 0..reps {
        let (w, u) = random_weights(&mut rng, campus.cells(), set.len());
        let t = Instant::now();
        for plan in planner.plan_many(&w, &u, &tasks)? {
            plan?;
        }
        samples.push(t.elapsed());
    }
    rows.push(
        Row::timing(
            format!("query: 10 tasks under random weights, campus with {label}"),
            &samples,
        )
        .against("target", 20.0),
    );
    // One default trial (K = 20, 10 train / 20 test) over the three processes, as
    // `orchestrator run --primitives` runs it, with their start-up (each builds its lattice).
    let config = crate::config::TrialConfig {
        primitives: bench.choice.clone(),
        angular_speed: bench.angular_speed,
        ..crate::config::TrialConfig::default()
    };
    let world = crate::trial::World::load(&config)?;
    let trials = if quick { 1 } else { 3 };
    let mut over = Vec::new();
    for t in 0..trials {
        over.push(super::trial_over_ipc(&world, &config, "set-trial", t)?.0);
    }
    rows.push(
        Row::timing(
            format!("full default trial over IPC, with process start-up, campus with {label}"),
            &over,
        )
        .against("target", 2000.0),
    );
    Ok(rows)
}
