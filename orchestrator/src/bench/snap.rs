//! Web user rows: snapping what a person draws to lattice paths on campus, under the learned
//! weights of a real trial (targets: 3 via-points ≤ 5 ms, a stroke ≤ 20 ms).

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Result;
use rand::{Rng, SeedableRng};
use web_user::{Edit, Snapper};

use super::{LearnedTrial, Row};

/// Free cells whose 8 neighbours are free, drawn with `rng`.
fn interior_cell(map: &planner::CostMap, rng: &mut rand_chacha::ChaCha8Rng) -> [i64; 2] {
    loop {
        let col = rng.random_range(1..map.width() as i64 - 1);
        let row = rng.random_range(1..map.height() as i64 - 1);
        if (-1..=1).all(|d| (-1..=1).all(|e| map.is_free(col + e, row + d))) {
            return [col, row];
        }
    }
}

/// The snapping rows: for every training task of the default trial, 3 random via-points and a
/// stroke from the start through a random cell to the goal (sampled every half cell), snapped
/// under the trial's learned weights; each timed `reps` times.
pub fn snap_rows(quick: bool, trial: &LearnedTrial) -> Result<Vec<Row>> {
    let (world, state) = (&trial.world, &trial.state);
    let snapper = Snapper::new(Arc::clone(&world.map), Arc::clone(&world.lattice));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(15);
    let reps = if quick { 3 } else { 15 };
    let centre = |v: u32| {
        let p = world
            .lattice
            .pose(v)
            .expect("a task vertex is a lattice vertex");
        (p.col as f64 + 0.5, p.row as f64 + 0.5)
    };
    let (mut via_times, mut stroke_times) = (Vec::new(), Vec::new());
    let time = |edit: &Edit, task: (u32, u32), out: &mut Vec<Duration>| -> bool {
        let mut ok = true;
        for _ in 0..reps {
            let t = Instant::now();
            ok = snapper.snap(edit, task, &state.w, &state.u).is_ok();
            out.push(t.elapsed());
        }
        ok
    };
    let mut snapped = (0, 0);
    for t in &state.train {
        let task = (t.start, t.goal);
        let via: Vec<[i64; 2]> = (0..3)
            .map(|_| interior_cell(&world.map, &mut rng))
            .collect();
        snapped.0 += time(&Edit::Via(via), task, &mut via_times) as usize;
        let mid = interior_cell(&world.map, &mut rng);
        let mid = (mid[0] as f64 + 0.5, mid[1] as f64 + 0.5);
        let mut stroke = Vec::new();
        for (a, b) in [(centre(t.start), mid), (mid, centre(t.goal))] {
            let n = ((b.0 - a.0).hypot(b.1 - a.1) * 2.0).ceil().max(1.0) as usize;
            stroke.extend((0..n).map(|i| {
                let f = i as f64 / n as f64;
                [a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)]
            }));
        }
        stroke.push([centre(t.goal).0, centre(t.goal).1]);
        snapped.1 += time(&Edit::Stroke(stroke), task, &mut stroke_times) as usize;
    }
    let n = state.train.len();
    let via = Row::timing(
        format!(
            "web user: snap 3 via-points on campus ({} of {n} tasks snapped)",
            snapped.0
        ),
        &via_times,
    )
    .against("target", 5.0);
    let stroke = Row::timing(
        format!(
            "web user: snap a stroke on campus ({} of {n} tasks snapped)",
            snapped.1
        ),
        &stroke_times,
    )
    .against("target", 20.0);
    Ok(vec![via, stroke])
}
