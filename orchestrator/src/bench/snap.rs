//! Web user rows: snapping what a person draws to lattice paths on campus, under the learned
//! weights of a real trial (targets: 3 via-points ≤ 5 ms, a stroke ≤ 20 ms); and random edits,
//! via-points and strokes, on campus and on a real 256² map, with the median, 95th percentile
//! and largest time of each (targets: p95 ≤ 100 ms, max ≤ 1 s).

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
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

/// The real map the edit rows snap on besides campus (Moving AI, 256², in `--maps`).
const BERLIN: &str = "Berlin_1_256.map";

/// The edit rows: random via-point edits and random strokes, each snapped once and timed, for
/// every task of the set in turn, with the median (± IQR), the 95th percentile and the
/// largest time of each (targets: p95 ≤ 100 ms, max ≤ 1 s): on campus under the default
/// trial's learned weights and under uniform ones, and on the Berlin map (`--maps`; skipped
/// with a note without it) under uniform and random weights. 200 edits of each kind, 50 with
/// `quick`.
pub fn snap_edit_rows(quick: bool, trial: &LearnedTrial, maps: &Path) -> Result<Vec<Row>> {
    let edits = if quick { 50 } else { 200 };
    let (world, state) = (&trial.world, &trial.state);
    let campus = Board::new(Arc::clone(&world.map), Arc::clone(&world.lattice));
    let tasks: Vec<(u32, u32)> = state.train.iter().map(|t| (t.start, t.goal)).collect();
    let uniform =
        |lat: &planner::Lattice| (vec![1.0; lat.cells()], vec![1.0; lat.primitives().len()]);
    let mut rows = Vec::new();
    let learned = (state.w.clone(), state.u.clone());
    rows.extend(campus.rows("campus, learned", &tasks, &learned, edits, 31));
    rows.extend(campus.rows(
        "campus, uniform",
        &tasks,
        &uniform(&world.lattice),
        edits,
        32,
    ));
    let berlin = maps.join(BERLIN);
    if !berlin.is_file() {
        crate::outln!(
            "web user rows on {BERLIN} skipped: {} is missing (give the folder of the real maps with --maps)",
            berlin.display()
        )?;
        return Ok(rows);
    }
    let map = planner::CostMap::load(berlin.display().to_string(), 1)
        .with_context(|| format!("loading {}", berlin.display()))?;
    let lattice = planner::Lattice::build(&map, &planner::PrimitiveSet::paper());
    let board = Board::new(Arc::new(map), Arc::new(lattice));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(33);
    let mut planner = planner::Planner::shared(Arc::clone(&board.lattice));
    let tasks: Vec<(u32, u32)> = planner::draw_tasks(&mut planner, &mut rng, 20, &[])
        .context("drawing tasks on the Berlin map")?
        .iter()
        .map(|t| (t.start, t.goal))
        .collect();
    let random = super::random_weights(
        &mut rng,
        board.lattice.cells(),
        board.lattice.primitives().len(),
    );
    rows.extend(board.rows(
        "Berlin 256², uniform",
        &tasks,
        &uniform(&board.lattice),
        edits,
        34,
    ));
    rows.extend(board.rows("Berlin 256², random", &tasks, &random, edits, 35));
    Ok(rows)
}

/// A map, its lattice and its snapper.
struct Board {
    map: Arc<planner::CostMap>,
    lattice: Arc<planner::Lattice>,
    snapper: Snapper,
}

impl Board {
    fn new(map: Arc<planner::CostMap>, lattice: Arc<planner::Lattice>) -> Self {
        let snapper = Snapper::new(Arc::clone(&map), Arc::clone(&lattice));
        Self {
            map,
            lattice,
            snapper,
        }
    }

    /// The median, p95 and max rows of `edits` random via-point edits and as many random
    /// strokes over `tasks` under `(w, u)`.
    fn rows(
        &self,
        what: &str,
        tasks: &[(u32, u32)],
        (w, u): &(Vec<f64>, Vec<f64>),
        edits: usize,
        seed: u64,
    ) -> Vec<Row> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut rows = Vec::new();
        for kind in ["via", "stroke"] {
            let mut times = Vec::with_capacity(edits);
            let mut snapped = 0;
            for i in 0..edits {
                let task = tasks[i % tasks.len()];
                let edit = if kind == "via" {
                    self.random_via(&mut rng)
                } else {
                    self.random_stroke(&mut rng, task)
                };
                let t = Instant::now();
                snapped += self.snapper.snap(&edit, task, w, u).is_ok() as usize;
                times.push(t.elapsed());
            }
            let name = match kind {
                "via" => format!("web user: {edits} via edits ({snapped} snap), {what}"),
                _ => format!("web user: {edits} strokes ({snapped} snap), {what}"),
            };
            let mut ms: Vec<f64> = times.iter().map(|d| d.as_secs_f64() * 1e3).collect();
            ms.sort_by(f64::total_cmp);
            let p95 = ms[((ms.len() - 1) as f64 * 0.95).round() as usize];
            let max = ms[ms.len() - 1];
            rows.push(Row::timing(format!("{name}: median"), &times));
            rows.push(Row::quantity(format!("{name}: p95"), p95, "ms").against("target", 100.0));
            rows.push(Row::quantity(format!("{name}: max"), max, "ms").against("target", 1000.0));
        }
        rows
    }

    /// A free cell; with `wall`, one with an obstacle (or the map's edge) among its 8
    /// neighbours.
    fn free_cell(&self, rng: &mut rand_chacha::ChaCha8Rng, wall: bool) -> [i64; 2] {
        let map = &self.map;
        loop {
            let col = rng.random_range(0..map.width() as i64);
            let row = rng.random_range(0..map.height() as i64);
            let beside = (-1..=1).any(|d| (-1..=1).any(|e| !map.is_free(col + e, row + d)));
            if map.is_free(col, row) && (beside || !wall) {
                return [col, row];
            }
        }
    }

    /// 1 to 5 via-points: half of them next to a wall, one in ten any cell (an obstacle, too).
    fn random_via(&self, rng: &mut rand_chacha::ChaCha8Rng) -> Edit {
        let n = rng.random_range(1..=5);
        Edit::Via(
            (0..n)
                .map(|_| match rng.random_range(0..10) {
                    0 => [
                        rng.random_range(0..self.map.width() as i64),
                        rng.random_range(0..self.map.height() as i64),
                    ],
                    1..=5 => self.free_cell(rng, true),
                    _ => self.free_cell(rng, false),
                })
                .collect(),
        )
    }

    /// A stroke from the task's start cell or a random free cell to its goal cell or another,
    /// drawn straight (over buildings too), through a random cell, out and back twice, or
    /// looping around a circle; sampled every half cell as a pointer would.
    fn random_stroke(&self, rng: &mut rand_chacha::ChaCha8Rng, (start, goal): (u32, u32)) -> Edit {
        let lat = &self.lattice;
        let (width, height) = (self.map.width() as f64, self.map.height() as f64);
        let centre = |c: [i64; 2]| (c[0] as f64 + 0.5, c[1] as f64 + 0.5);
        let at = |v: u32| lat.pose(v).map_or([0, 0], |p| [p.col as i64, p.row as i64]);
        let a = centre(if rng.random_bool(0.5) {
            at(start)
        } else {
            self.free_cell(rng, false)
        });
        let b = centre(if rng.random_bool(0.5) {
            at(goal)
        } else {
            self.free_cell(rng, false)
        });
        let mut corners = vec![a];
        match rng.random_range(0..4) {
            0 => {}
            1 => corners.push((rng.random_range(0.0..width), rng.random_range(0.0..height))),
            2 => {
                let m = centre(self.free_cell(rng, false));
                corners.extend([m, a, m]);
            }
            _ => {
                let m = centre(self.free_cell(rng, false));
                let r = rng.random_range(3.0..20.0);
                corners.extend((0..=24).map(|i| {
                    let t = i as f64 / 24.0 * std::f64::consts::TAU;
                    (
                        (m.0 + r * t.cos()).clamp(0.0, width),
                        (m.1 + r * t.sin()).clamp(0.0, height),
                    )
                }));
            }
        }
        corners.push(b);
        let mut points = Vec::new();
        for s in corners.windows(2) {
            let n = ((s[1].0 - s[0].0).hypot(s[1].1 - s[0].1) * 2.0)
                .ceil()
                .max(1.0) as usize;
            points.extend((0..n).map(|i| {
                let f = i as f64 / n as f64;
                [
                    s[0].0 + f * (s[1].0 - s[0].0),
                    s[0].1 + f * (s[1].1 - s[0].1),
                ]
            }));
        }
        points.push([b.0, b.1]);
        Edit::Stroke(points)
    }
}
