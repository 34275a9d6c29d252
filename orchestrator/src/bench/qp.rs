//! QP rows: a real trial's corrections learned by `dual` and by `clarabel`.
use std::time::{Duration, Instant};

use anyhow::Result;

use super::{LearnedTrial, Row};

/// The QP rows: the corrections of a real default trial, learned by `dual` and by `clarabel`
/// (the whole sequence, factorisation included), against the paper's 9 s per solve; and the
/// same sequence by `dual` with soft rows (`--slack C`, exp4's `C`) against the hard `dual`
/// (target: within 2×); and by `dual` on motion weights tied by direction
/// (`--motion-weights per-direction`) against the hard `dual` (target: within 3×).
pub fn qp_rows(quick: bool, trial: &LearnedTrial) -> Result<Vec<Row>> {
    let (world, config) = (&trial.world, &trial.state.config);
    let rows = trial.corrections();
    let n = rows.len();
    let tying = learner::MotionTying::for_set(
        learner::MotionWeights::PerDirection,
        world.lattice.primitives(),
    );
    let sequence_tied = |method: learner::Method,
                         slack: learner::Slack,
                         tying: Option<learner::MotionTying>|
     -> Result<Duration> {
        let t = Instant::now();
        let mut up = learner::new_update_tied(method, world.shape(), config.lambda, slack, tying)?;
        for r in &rows {
            up.push(r)?;
        }
        Ok(t.elapsed())
    };
    let sequence_with =
        |method: learner::Method, slack: learner::Slack| sequence_tied(method, slack, None);
    let sequence = |method: learner::Method| sequence_with(method, learner::Slack::Hard);
    let reps = if quick { 3 } else { 11 };
    let dual: Vec<Duration> = (0..reps)
        .map(|_| sequence(learner::Method::Dual))
        .collect::<Result<_>>()?;
    let clar: Vec<Duration> = (0..reps.min(5))
        .map(|_| sequence(learner::Method::Clarabel))
        .collect::<Result<_>>()?;
    let clar_row = Row::timing(
        format!("QP: {n}-correction sequence of a real trial, clarabel"),
        &clar,
    );
    let dual_row = Row::timing(
        format!("QP: {n}-correction sequence of a real trial, dual"),
        &dual,
    )
    .against("clarabel, same sequence", clar_row.value);
    let per_solve = Row::quantity(
        "QP: one solve with dual (sequence / corrections)",
        dual_row.value / n.max(1) as f64,
        "ms",
    )
    .against("paper's implementation, 9 s per solve", 9_000.0);
    let c = 1.0; // exp4's slack arms (experiments/exp4.yaml)
    let soft: Vec<Duration> = (0..reps)
        .map(|_| sequence_with(learner::Method::Dual, learner::Slack::Penalty(c)))
        .collect::<Result<_>>()?;
    let soft_row = Row::timing(
        format!("QP: {n}-correction sequence of a real trial, dual with --slack {c}"),
        &soft,
    )
    .against("hard dual, same sequence", dual_row.value);
    let tied: Vec<Duration> = (0..reps)
        .map(|_| sequence_tied(learner::Method::Dual, learner::Slack::Hard, tying.clone()))
        .collect::<Result<_>>()?;
    let tied_row = Row::timing(
        format!(
            "QP: {n}-correction sequence of a real trial, dual with --motion-weights per-direction"
        ),
        &tied,
    )
    .against("hard dual, same sequence", dual_row.value);
    Ok(vec![dual_row, clar_row, per_solve, soft_row, tied_row])
}
