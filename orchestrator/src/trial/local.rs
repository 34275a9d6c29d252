//! The planner, learner and user called in this process: the same trial without IPC (for
//! benchmarks that measure the IPC share, and for tests of the loop itself).

use std::time::Instant;

use anyhow::Result;
use learner::{Correction, Margin, QpShape, Sampler, WeightUpdate};
use lfc_shared::ErrorCode;
use planner::{BatchPlanner, PathFeatures, Planner, Task, VertexId};

use super::ports::{
    BatchPath, BatchRule, LearnedWeights, LearnerPort, PlannedPath, PlannerPort, Refusable, Refusal,
};

/// The planner library as a port.
pub struct LocalPlanner {
    planner: Planner,
    batch: BatchPlanner,
    compute_ms: f64,
}

impl LocalPlanner {
    /// Wrap a planner.
    pub fn new(planner: Planner) -> Self {
        Self {
            batch: BatchPlanner::new(std::sync::Arc::clone(planner.lattice_arc())),
            planner,
            compute_ms: 0.0,
        }
    }
}

impl PlannerPort for LocalPlanner {
    fn plan(&mut self, w: &[f64], u: &[f64], tasks: &[Task]) -> Result<Vec<PlannedPath>> {
        let t = Instant::now();
        let plans = self.planner.plan_many(w, u, tasks)?;
        let out = plans
            .into_iter()
            .map(|p| {
                p.map(|p| PlannedPath {
                    vertices: p.vertices,
                    features: p.features,
                    cost: p.cost,
                })
                .map_err(anyhow::Error::from)
            })
            .collect();
        self.compute_ms += t.elapsed().as_secs_f64() * 1e3;
        out
    }

    fn features(
        &mut self,
        path: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Refusable<(PathFeatures, f64)> {
        let t = Instant::now();
        let r = self
            .planner
            .lattice()
            .path_features(path)
            .map(|f| {
                let c = f.cost(w, u);
                (f, c)
            })
            .map_err(|e| Refusal::new(ErrorCode::OutOfRange, e.to_string()));
        self.compute_ms += t.elapsed().as_secs_f64() * 1e3;
        Ok(r)
    }

    fn plan_batch(
        &mut self,
        weights: &[(&[f64], &[f64])],
        tasks: &[Task],
        rule: BatchRule,
        references: &[&[VertexId]],
    ) -> Result<Vec<Vec<BatchPath>>> {
        let t = Instant::now();
        let plans = match rule {
            BatchRule::EveryPair => self.batch.plan(weights, tasks)?,
            BatchRule::MaxRegret => self.batch.plan_max_regret(weights, tasks, references)?,
            BatchRule::Disagreement => self.batch.plan_disagreement(weights, tasks, references)?,
        };
        let out = plans
            .into_iter()
            .map(|vector| {
                vector
                    .into_iter()
                    .map(|p| p.map(BatchPath::from).map_err(anyhow::Error::from))
                    .collect()
            })
            .collect();
        self.compute_ms += t.elapsed().as_secs_f64() * 1e3;
        out
    }

    fn take_compute_ms(&mut self) -> f64 {
        std::mem::take(&mut self.compute_ms)
    }
}

/// The learner library as a port.
pub struct LocalLearner {
    update: Box<dyn WeightUpdate>,
    margin: Margin,
    sampler: Sampler,
    compute_ms: f64,
}

impl LocalLearner {
    /// A learner of `method` for a map of `shape`, with soft rows when `slack` says so
    /// (`--slack C`) and motion weights tied by `tying` (`--motion-weights`).
    pub fn new(
        method: learner::Method,
        shape: QpShape,
        lambda: f64,
        margin: Margin,
        slack: learner::Slack,
        tying: Option<learner::MotionTying>,
    ) -> Result<Self> {
        let update = learner::new_update_tied(method, shape, lambda, slack, tying.clone())
            .map_err(crate::exit::input)?;
        Ok(Self {
            update,
            margin,
            sampler: Sampler::new(shape, lambda).with_tying(tying),
            compute_ms: 0.0,
        })
    }

    fn answer(
        &mut self,
        r: Result<learner::Update, learner::LearnError>,
    ) -> std::result::Result<LearnedWeights, Refusal> {
        r.map(|up| {
            self.compute_ms += up.solve_time.as_secs_f64() * 1e3;
            LearnedWeights {
                w: up.w,
                u: up.u,
                status: up.status,
                iterations: up.iterations,
                solve_ms: up.solve_time.as_secs_f64() * 1e3,
            }
        })
        .map_err(|e| Refusal::new(learner::update_error_code(&e), e.to_string()))
    }
}

impl LearnerPort for LocalLearner {
    fn update(
        &mut self,
        presented: &PathFeatures,
        corrected: &PathFeatures,
        presented_cost: f64,
    ) -> Refusable<LearnedWeights> {
        let c = Correction::new(
            presented.clone(),
            corrected.clone(),
            self.margin.of(presented, corrected, presented_cost),
        );
        let r = self.update.push(&c);
        if r.is_ok() {
            self.sampler.push(&c);
        }
        Ok(self.answer(r))
    }

    fn reset(&mut self, pairs: &[(PathFeatures, PathFeatures, f64)]) -> Refusable<LearnedWeights> {
        let rows: Vec<Correction> = pairs
            .iter()
            .map(|(p, q, cost)| Correction::new(p.clone(), q.clone(), self.margin.of(p, q, *cost)))
            .collect();
        let r = self.update.reset(&rows);
        if r.is_ok() {
            self.sampler.reset(&rows);
        }
        Ok(self.answer(r))
    }

    fn sample(&mut self, count: usize, seed: u64, scale: f64) -> Refusable<learner::SampleSet> {
        let t = Instant::now();
        let r = self
            .sampler
            .sample(count, seed, scale)
            .map_err(|e| Refusal::new(learner::sample_error_code(&e), e.to_string()));
        self.compute_ms += t.elapsed().as_secs_f64() * 1e3;
        Ok(r)
    }

    fn take_compute_ms(&mut self) -> f64 {
        std::mem::take(&mut self.compute_ms)
    }
}

/// A simulated user as a port.
pub struct LocalUser {
    session: user_sim::Session,
    compute_ms: f64,
}

impl LocalUser {
    /// Wrap a simulated user.
    pub fn new(session: user_sim::Session) -> Self {
        Self {
            session,
            compute_ms: 0.0,
        }
    }
}

impl super::ports::UserPort for LocalUser {
    fn correct(
        &mut self,
        iteration: usize,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Refusable<super::ports::UserAnswer> {
        let t = Instant::now();
        let r = self
            .session
            .correct(iteration as u64, task, presented, w, u)
            .map(|a| match a {
                user_sim::Answer::Accept => super::ports::UserAnswer::Accept,
                user_sim::Answer::Correction(q) => super::ports::UserAnswer::Correction(q),
            })
            .map_err(|e| {
                let refused = user_sim::user_error(e);
                Refusal::new(refused.code, refused.message)
            });
        self.compute_ms += t.elapsed().as_secs_f64() * 1e3;
        Ok(r)
    }

    fn score(&mut self, tasks: &[Task], paths: &[Vec<VertexId>]) -> Result<Option<Vec<f64>>> {
        let t = Instant::now();
        let r = self.session.score(tasks, paths)?;
        self.compute_ms += t.elapsed().as_secs_f64() * 1e3;
        Ok(Some(r))
    }

    fn take_compute_ms(&mut self) -> f64 {
        std::mem::take(&mut self.compute_ms)
    }
}
