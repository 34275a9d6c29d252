//! Rows with a primitive file's set: the 16-heading Nav2 `diff` set on campus (issue targets:
//! lattice build ≤ 50 ms, a 10-task query ≤ 20 ms).
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use planner::{draw_tasks, CostMap, Lattice, Planner};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{random_weights, repeat, Row};

/// The Nav2 `diff` file beside the maps folder (`../shared/primitives/`).
pub const NAV2_DIFF: &str = "nav2_diff_r0.5_res0.05.json";

/// Lattice build and a 10-task query with the Nav2 `diff` set on campus; none (with a message)
/// when `../shared/primitives` is absent.
pub fn primitive_rows(quick: bool, maps: &Path) -> Result<Vec<Row>> {
    let file = maps.join("../primitives").join(NAV2_DIFF);
    if !file.exists() {
        eprintln!(
            "skipping the Nav2 primitive rows: {} not found",
            file.display()
        );
        return Ok(Vec::new());
    }
    let set = planner::load_primitive_file(&file, planner::DEFAULT_ANGULAR_SPEED)
        .with_context(|| format!("loading {}", file.display()))?;
    let campus = CostMap::campus();
    let reps = if quick { 10 } else { 30 };
    let mut rows = vec![Row::timing(
        format!(
            "lattice build, campus with the Nav2 diff set ({} headings, {} vertices)",
            set.headings(),
            campus.cells() * set.headings()
        ),
        &repeat(reps, || Lattice::build(&campus, &set)),
    )
    .against("target", 50_000.0)];
    let mut planner = Planner::new(Lattice::build(&campus, &set));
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
            "query: 10 tasks under random weights, campus with the Nav2 diff set",
            &samples,
        )
        .against("target", 20_000.0),
    );
    Ok(rows)
}
