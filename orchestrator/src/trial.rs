//! One trial of the paper's Algorithm 1 (SPEC §8), over any planner, learner and user.

use std::time::Instant;

use anyhow::{bail, Context, Result};
use planner::{draw_tasks, PathFeatures, Planner, Task, VertexId};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::{Selection, TrialConfig};
use crate::exit::{InputError, ProcessError};
use crate::ports::{LearnerPort, PlannedPath, PlannerPort, UserAnswer, UserPort};
use crate::select::{choose, SelectionState};

/// One correction the learner was given: `(P^k, Q^k)` with what the QP needs of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pair {
    /// Iteration `k` that produced it.
    pub iteration: usize,
    /// Index of the task among the candidates: the training tasks, or the `--query-pool` tasks.
    pub task: usize,
    /// The presented path `P^k`.
    pub presented: Vec<VertexId>,
    /// The correction `Q^k`.
    pub corrected: Vec<VertexId>,
    /// `φ(P^k)`, `η(P^k)`.
    pub presented_features: PathFeatures,
    /// `φ(Q^k)`, `η(Q^k)`.
    pub corrected_features: PathFeatures,
    /// `C(P^k, w^k, u^k)` under the weights `P^k` was planned with.
    pub presented_cost: f64,
}

/// What happened in an iteration (the `event` column of `iterations.csv`, in kebab case).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Event {
    /// Iteration 0: the errors of the prior, nothing presented.
    Prior,
    /// The user accepted the presented path: its task leaves play (Algorithm 1, line 7).
    Accepted,
    /// The user corrected the path and the weights were learned from it.
    Corrected,
    /// The correction was refused (not a lattice path, wrong ends, not better, malformed).
    Rejected,
    /// No weights explain the corrections (the QP is infeasible): the weights are kept.
    Infeasible,
    /// Every training task was accepted: nothing is left to present.
    NoTaskLeft,
}

impl Event {
    /// The name written in `iterations.csv` and printed.
    pub fn name(self) -> &'static str {
        match self {
            Event::Prior => "prior",
            Event::Accepted => "accepted",
            Event::Corrected => "corrected",
            Event::Rejected => "rejected",
            Event::Infeasible => "infeasible",
            Event::NoTaskLeft => "no-task-left",
        }
    }
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// How the user answered a presented path (`answer` in `answers/<trial>.jsonl`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AnswerKind {
    /// No correction.
    Accept,
    /// A corrected path.
    Correct,
    /// An answer that could not be read.
    Malformed,
}

/// What happened in one iteration, and the errors after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// `k`; 0 is the prior.
    pub iteration: usize,
    /// The task presented, if any: its index among the candidates (the training tasks, or the
    /// `--query-pool` tasks).
    pub task: Option<usize>,
    /// What happened.
    pub event: Event,
    /// Why a correction was rejected or an update failed.
    pub detail: String,
    /// Mean relative error over all training tasks (None: the user has no hidden truth).
    pub train_error: Option<f64>,
    /// Mean relative error over the test tasks.
    pub test_error: Option<f64>,
    /// Corrections learned from so far.
    pub corrections: usize,
    /// Training tasks dropped (accepted) whose path is no longer optimal.
    pub dropped_regressed: usize,
    /// Time the learner's solver took.
    pub solver_ms: f64,
    /// Wall time of the planner requests.
    pub planner_ms: f64,
    /// Wall time of the user requests.
    pub user_ms: f64,
    /// Time spent in transport: wall time of all requests minus what the processes report
    /// computing.
    pub ipc_ms: f64,
    /// Wall time of the whole iteration.
    pub total_ms: f64,
    /// Whether the user's answer satisfied Assumption 1 under its own score: a correction
    /// strictly better than the presented path, or an accept of a path of relative error 0
    /// (`None`: no answer, or a user without a hidden truth).
    #[serde(default)]
    pub assumption1: Option<bool>,
    /// The rule that chose the task (`random` where the configured one fell back).
    #[serde(default)]
    pub selected_by: Option<Selection>,
    /// Why the rule fell back, or what it saw (`select_note`).
    #[serde(default)]
    pub select_note: String,
    /// Weight samples the rule drew.
    #[serde(default)]
    pub samples: usize,
    /// The samples' mixing diagnostic (`learner::SampleSet::spread`).
    #[serde(default)]
    pub sample_spread: Option<f64>,
    /// The same of the unconstrained perturbations (`learner::SampleSet::prior_spread`).
    #[serde(default)]
    pub sample_prior_spread: Option<f64>,
    /// Wall time of choosing the task (samples, batched plans, scores).
    #[serde(default)]
    pub select_ms: f64,
}

/// One answer of the user to `CORRECT`, exactly as it arrived: what `answers/<trial>.jsonl`
/// holds, one JSON object a line, so that a session (with a real person, say) can be replayed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedAnswer {
    /// Iteration `k` of the request.
    pub iteration: usize,
    /// The task's `[start, goal]` vertex ids.
    pub task: [VertexId; 2],
    /// The presented path `P^k`.
    pub presented: Vec<VertexId>,
    /// How the user answered.
    pub answer: AnswerKind,
    /// The corrected path as the user sent it (empty unless `answer` is `correct`).
    pub path: Vec<VertexId>,
    /// What the orchestrator made of it: `learned`, `infeasible`, `rejected: <why>`, or empty
    /// for an accept.
    pub outcome: String,
}

/// Everything a trial has done so far; saved after every iteration, enough to resume it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialState {
    /// The configuration.
    pub config: TrialConfig,
    /// Training tasks.
    pub train: Vec<Task>,
    /// Test tasks.
    pub test: Vec<Task>,
    /// Training tasks still in play (not yet accepted).
    pub in_play: Vec<bool>,
    /// Current cell weights `w^k`.
    pub w: Vec<f64>,
    /// Current motion weights `u^k`.
    pub u: Vec<f64>,
    /// Every correction learned from.
    pub pairs: Vec<Pair>,
    /// One record per finished iteration, from 0 (the prior).
    pub records: Vec<IterationRecord>,
    /// Rejected corrections in a row.
    pub rejections_in_row: usize,
    /// Every answer the user gave to `CORRECT`, in order.
    pub answers: Vec<RecordedAnswer>,
    /// The candidate tasks of `--query-pool` (empty: the training tasks are the candidates).
    #[serde(default)]
    pub pool: Vec<Task>,
    /// What the selection of tasks remembers.
    #[serde(default)]
    pub selection: SelectionState,
}

impl TrialState {
    /// A fresh trial: draw the tasks from the seed.
    pub fn new(config: TrialConfig, planner: &mut Planner) -> Result<Self> {
        config.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let train = draw_tasks(planner, &mut rng, config.train, &[])
            .map_err(|e| InputError(format!("--train {}: {e}", config.train)))?;
        let test = draw_tasks(planner, &mut rng, config.test, &train)
            .map_err(|e| InputError(format!("--test {}: {e}", config.test)))?;
        // Drawn after the others, so that the training and test tasks are those of a trial
        // without a pool (paired comparisons).
        let pool = match config.query_pool {
            Some(n) => {
                let drawn: Vec<Task> = train.iter().chain(&test).copied().collect();
                draw_tasks(planner, &mut rng, n, &drawn)
                    .map_err(|e| InputError(format!("--query-pool {n}: {e}")))?
            }
            None => Vec::new(),
        };
        let lat = planner.lattice();
        Ok(Self {
            selection: SelectionState {
                pool_in_play: vec![true; pool.len()],
                covered: Vec::new(),
            },
            pool,
            in_play: vec![true; train.len()],
            w: vec![1.0; lat.cells()],
            u: vec![1.0; lat.primitives().len()],
            train,
            test,
            pairs: Vec::new(),
            records: Vec::new(),
            rejections_in_row: 0,
            answers: Vec::new(),
            config,
        })
    }

    /// The next iteration to run.
    pub fn next_iteration(&self) -> usize {
        self.records.len()
    }

    /// Whether all `K` iterations (and the prior) are recorded.
    pub fn finished(&self) -> bool {
        self.records.len() > self.config.iterations
    }

    /// The final record.
    pub fn last(&self) -> Option<&IterationRecord> {
        self.records.last()
    }

    /// The tasks the presented one is chosen from, and which of them are in play: the
    /// `--query-pool` tasks, else the training tasks.
    pub fn candidates(&self) -> (&[Task], &[bool]) {
        if self.pool.is_empty() {
            (&self.train, &self.in_play)
        } else {
            (&self.pool, &self.selection.pool_in_play)
        }
    }

    fn leave_play(&mut self, i: usize) {
        if self.pool.is_empty() {
            self.in_play[i] = false;
        } else {
            self.selection.pool_in_play[i] = false;
        }
    }
}

/// The three parts a trial talks to.
pub struct Ports<'a> {
    /// Shortest paths and features.
    pub planner: &'a mut dyn PlannerPort,
    /// Weight updates.
    pub learner: &'a mut dyn LearnerPort,
    /// Corrections and scores.
    pub user: &'a mut dyn UserPort,
}

/// Wall and reported compute time of the requests of one iteration.
#[derive(Default)]
pub(crate) struct Clock {
    pub(crate) planner_ms: f64,
    pub(crate) user_ms: f64,
    pub(crate) learner_ms: f64,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Bring a resumed learner up to the state's corrections.
pub fn restore_learner(state: &mut TrialState, ports: &mut Ports<'_>) -> Result<()> {
    if state.pairs.is_empty() {
        return Ok(());
    }
    let rows: Vec<_> = state
        .pairs
        .iter()
        .map(|p| {
            (
                p.presented_features.clone(),
                p.corrected_features.clone(),
                p.presented_cost,
            )
        })
        .collect();
    match ports.learner.reset(&rows)? {
        Ok(lw) => {
            let drift =
                lw.w.iter()
                    .zip(&state.w)
                    .chain(lw.u.iter().zip(&state.u))
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
            if drift > 1e-6 {
                tracing::warn!("resumed learner's weights differ from the saved ones by {drift:.2e}; using the learner's");
            }
            state.w = lw.w;
            state.u = lw.u;
            Ok(())
        }
        Err(e) => bail!(ProcessError(format!(
            "the learner could not rebuild the saved corrections: {e}"
        ))),
    }
}

/// The errors of the current weights, and the training paths they give.
struct Evaluation {
    train: Option<f64>,
    test: Option<f64>,
    regressed: usize,
    train_paths: Vec<PlannedPath>,
}

/// Evaluate the current weights on all tasks: the record's errors, and the time spent.
/// Also returns the candidates' paths under the current weights (the training tasks', or the
/// pool's): the next iteration presents one of them, planned under the same weights, so it need
/// not ask the planner again.
fn evaluate(state: &TrialState, ports: &mut Ports<'_>, clock: &mut Clock) -> Result<Evaluation> {
    let all: Vec<Task> = state
        .train
        .iter()
        .chain(&state.test)
        .chain(&state.pool)
        .copied()
        .collect();
    let scored = state.train.len() + state.test.len();
    let tasks = &all[..scored];
    let t = Instant::now();
    let mut paths = ports.planner.plan(&state.w, &state.u, &all)?;
    clock.planner_ms += ms(t);
    let vertices: Vec<Vec<VertexId>> = paths[..scored].iter().map(|p| p.vertices.clone()).collect();
    if state.pool.is_empty() {
        paths.truncate(state.train.len());
    } else {
        paths = paths.split_off(scored);
    }
    let t = Instant::now();
    let scores = ports.user.score(tasks, &vertices)?;
    clock.user_ms += ms(t);
    let Some(errors) = scores else {
        return Ok(Evaluation {
            train: None,
            test: None,
            regressed: 0,
            train_paths: paths,
        });
    };
    if errors.len() != tasks.len() {
        bail!(ProcessError(format!(
            "the user scored {} paths, expected {}",
            errors.len(),
            tasks.len()
        )));
    }
    let n = state.train.len();
    let mean = |xs: &[f64]| {
        if xs.is_empty() {
            None
        } else {
            Some(xs.iter().sum::<f64>() / xs.len() as f64)
        }
    };
    let regressed = (0..n)
        .filter(|&i| !state.in_play[i] && errors[i] > 1e-9)
        .count();
    Ok(Evaluation {
        train: mean(&errors[..n]),
        test: mean(&errors[n..]),
        regressed,
        train_paths: paths,
    })
}

/// Run the trial's remaining iterations, calling `saved(state)` after each one (to write it to
/// disk). Returns when all `K` iterations are done.
pub fn run_trial(
    state: &mut TrialState,
    ports: &mut Ports<'_>,
    mut saved: impl FnMut(&TrialState) -> Result<()>,
) -> Result<()> {
    // The training paths under the current weights, from the last evaluation (none yet after a
    // resume: then the presented path is planned afresh, which gives the same path).
    let mut planned: Option<Vec<PlannedPath>> = None;
    while !state.finished() {
        let k = state.next_iteration();
        let started = Instant::now();
        let mut clock = Clock::default();
        let mut record = IterationRecord {
            iteration: k,
            task: None,
            event: Event::Prior,
            detail: String::new(),
            train_error: None,
            test_error: None,
            corrections: state.pairs.len(),
            dropped_regressed: 0,
            solver_ms: 0.0,
            planner_ms: 0.0,
            user_ms: 0.0,
            ipc_ms: 0.0,
            total_ms: 0.0,
            assumption1: None,
            selected_by: None,
            select_note: String::new(),
            samples: 0,
            sample_spread: None,
            sample_prior_spread: None,
            select_ms: 0.0,
        };
        if k > 0 {
            step(state, ports, k, &mut record, &mut clock, planned.take())?;
            if let Some(answer) = state.answers.last_mut().filter(|a| a.iteration == k) {
                answer.outcome = match record.event {
                    Event::Accepted => String::new(),
                    Event::Corrected => "learned".into(),
                    Event::Rejected => format!("rejected: {}", record.detail),
                    other => other.name().to_string(),
                };
            }
        }
        let eval = evaluate(state, ports, &mut clock)?;
        record.train_error = eval.train;
        record.test_error = eval.test;
        record.dropped_regressed = eval.regressed;
        planned = Some(eval.train_paths);
        record.corrections = state.pairs.len();
        record.planner_ms = clock.planner_ms;
        record.user_ms = clock.user_ms;
        record.total_ms = ms(started);
        let wall = clock.planner_ms + clock.user_ms + clock.learner_ms;
        let compute = ports.planner.take_compute_ms()
            + ports.learner.take_compute_ms()
            + ports.user.take_compute_ms();
        record.ipc_ms = (wall - compute).max(0.0);
        log_record(&record);
        state.records.push(record);
        saved(state).context("saving the trial's state")?;
        if state.rejections_in_row >= state.config.max_rejections {
            bail!(ProcessError(format!(
                "the user's last {} corrections were all rejected (--max-rejections {}); last: {}",
                state.rejections_in_row,
                state.config.max_rejections,
                state
                    .records
                    .last()
                    .map(|r| r.detail.as_str())
                    .unwrap_or("")
            )));
        }
    }
    Ok(())
}

fn log_record(r: &IterationRecord) {
    let err = |e: Option<f64>| e.map(|x| format!("{x:.4}")).unwrap_or_else(|| "-".into());
    tracing::info!(
        "iteration {:>2}: {:<11} task {:<4} train {} test {} corrections {} solver {:.2} ms{}",
        r.iteration,
        r.event,
        r.task.map(|t| t.to_string()).unwrap_or_else(|| "-".into()),
        err(r.train_error),
        err(r.test_error),
        r.corrections,
        r.solver_ms,
        if r.detail.is_empty() {
            String::new()
        } else {
            format!(" ({})", r.detail)
        }
    );
}

/// Lines 3–10 of Algorithm 1 for iteration `k`.
fn step(
    state: &mut TrialState,
    ports: &mut Ports<'_>,
    k: usize,
    record: &mut IterationRecord,
    clock: &mut Clock,
    planned: Option<Vec<PlannedPath>>,
) -> Result<()> {
    let (candidates, in_play) = state.candidates();
    let candidates = candidates.to_vec();
    let open: Vec<usize> = (0..candidates.len()).filter(|&i| in_play[i]).collect();
    if open.is_empty() {
        record.event = Event::NoTaskLeft;
        return Ok(());
    }
    // The candidates' paths under the current weights: the last evaluation's, or (after a
    // resume) planned afresh, which gives the same paths.
    let mut paths = match planned.filter(|p| p.len() == candidates.len()) {
        Some(p) => p,
        None => {
            let t = Instant::now();
            let p = ports.planner.plan(&state.w, &state.u, &candidates)?;
            clock.planner_ms += ms(t);
            if p.len() != candidates.len() {
                bail!(ProcessError(format!(
                    "the planner returned {} paths for {} tasks",
                    p.len(),
                    candidates.len()
                )));
            }
            p
        }
    };
    // The rule's random choices depend only on the seed and k, so a resumed trial picks the same.
    let t = Instant::now();
    let choice = choose(state, ports, clock, k, &open, &candidates, &paths)?;
    record.select_ms = ms(t);
    let i = choice.index;
    record.selected_by = Some(choice.by);
    record.select_note = choice.note;
    record.samples = choice.samples;
    record.sample_spread = choice.spread;
    record.sample_prior_spread = choice.prior_spread;
    let task = candidates[i];
    record.task = Some(i);
    let presented = paths.swap_remove(i);
    let cells = state.w.len();
    state.selection.cover(&presented.features, cells);
    let t = Instant::now();
    let answer = ports
        .user
        .correct(k, task, &presented.vertices, &state.w, &state.u)?;
    clock.user_ms += ms(t);
    let mut recorded = RecordedAnswer {
        iteration: k,
        task: [task.start, task.goal],
        presented: presented.vertices.clone(),
        answer: AnswerKind::Accept,
        path: Vec::new(),
        outcome: String::new(),
    };
    let q = match answer {
        Ok(UserAnswer::Accept) => {
            // an accept satisfies Assumption 1 when the path is optimal under the user's score
            let t = Instant::now();
            let scored = ports
                .user
                .score(&[task], std::slice::from_ref(&presented.vertices))?;
            clock.user_ms += ms(t);
            record.assumption1 = scored.and_then(|e| e.first().map(|&e| e == 0.0));
            state.answers.push(recorded);
            state.leave_play(i);
            state.rejections_in_row = 0;
            record.event = Event::Accepted;
            return Ok(());
        }
        Ok(UserAnswer::Correction(q)) => {
            recorded.answer = AnswerKind::Correct;
            recorded.path = q.clone();
            q
        }
        Err(e) => {
            recorded.answer = AnswerKind::Malformed;
            state.answers.push(recorded);
            return reject(state, record, format!("malformed answer: {e}"));
        }
    };
    state.answers.push(recorded);
    if let Some(why) = endpoints_problem(&q, task) {
        return reject(state, record, why);
    }
    let t = Instant::now();
    let checked = ports.planner.features(&q, &state.w, &state.u)?;
    clock.planner_ms += ms(t);
    let (q_features, _) = match checked {
        Ok(f) => f,
        Err(e) => return reject(state, record, format!("not a lattice path: {e}")),
    };
    state.selection.cover(&q_features, cells);
    if q == presented.vertices {
        return reject(
            state,
            record,
            "the correction equals the presented path".into(),
        );
    }
    // Assumption 1 under the user's own score, where it has one: C(Q, w*, u*) < C(P, w*, u*).
    // Both are scored for the same task, so their relative errors compare like their costs.
    let t = Instant::now();
    let scored = ports
        .user
        .score(&[task, task], &[presented.vertices.clone(), q.clone()])?;
    clock.user_ms += ms(t);
    if let Some(e) = &scored {
        if e.len() == 2 {
            record.assumption1 = Some(e[1] < e[0]);
        }
    }
    if let Some(e) = scored.filter(|_| state.config.user.rejects_worse_corrections()) {
        if e.len() == 2 && e[1] >= e[0] {
            return reject(
                state,
                record,
                format!(
                    "the correction is not better than the presented path under the user's own score (relative errors {:.6} vs {:.6})",
                    e[1], e[0]
                ),
            );
        }
    }
    let t = Instant::now();
    let learned = ports
        .learner
        .update(&presented.features, &q_features, presented.cost)?;
    clock.learner_ms += ms(t);
    match learned {
        Ok(lw) => {
            record.solver_ms = lw.solve_ms;
            record.event = Event::Corrected;
            record.detail = format!("{} in {} iterations", lw.status, lw.iterations);
            state.w = lw.w;
            state.u = lw.u;
            state.pairs.push(Pair {
                iteration: k,
                task: i,
                presented: presented.vertices,
                corrected: q,
                presented_features: presented.features,
                corrected_features: q_features,
                presented_cost: presented.cost,
            });
            state.rejections_in_row = 0;
        }
        Err(e) => {
            record.event = Event::Infeasible;
            record.detail = format!("weights kept: {e}");
            tracing::warn!(
                "iteration {k}: the learner could not update ({e}); keeping the previous weights"
            );
        }
    }
    Ok(())
}

fn endpoints_problem(q: &[VertexId], task: Task) -> Option<String> {
    match (q.first(), q.last()) {
        (None, _) | (_, None) => Some(
            "the correction is empty, expected a path from the task's start to its goal".into(),
        ),
        (Some(&s), _) if s != task.start => Some(format!(
            "the correction starts at vertex {s}, expected the task's start {}",
            task.start
        )),
        (_, Some(&g)) if g != task.goal => Some(format!(
            "the correction ends at vertex {g}, expected the task's goal {}",
            task.goal
        )),
        _ => None,
    }
}

fn reject(state: &mut TrialState, record: &mut IterationRecord, why: String) -> Result<()> {
    tracing::warn!("iteration {}: correction rejected: {why}", record.iteration);
    state.rejections_in_row += 1;
    record.event = Event::Rejected;
    record.detail = why;
    Ok(())
}
