//! Many weight vectors at once: every task planned under each of a set of weight vectors (the
//! active selection's candidates under the learner's samples, `PLAN_BATCH`). Each vector's edge
//! costs are computed once ([`Planner::plan_many`]); the vectors are spread over rayon's threads,
//! each thread with planners of its own.

use std::sync::Arc;

use rayon::prelude::*;

use crate::lattice::Lattice;
use crate::search::{Plan, PlanError, Planner};
use crate::tasks::Task;

/// Plans of every task under every vector: `plans[v][t]` is task `t` under vector `v`.
pub type BatchPlans = Vec<Vec<Result<Plan, PlanError>>>;

/// A planner of many weight vectors; it keeps one search buffer per thread between requests.
#[derive(Debug, Clone)]
pub struct BatchPlanner {
    lattice: Arc<Lattice>,
    planners: Vec<Planner>,
}

impl BatchPlanner {
    /// A batch planner on `lattice`.
    pub fn new(lattice: Arc<Lattice>) -> Self {
        Self {
            lattice,
            planners: Vec::new(),
        }
    }

    /// Plan every task under every weight vector `(w_v, u_v)`. A vector with weights that do
    /// not fit the lattice fails the whole batch, naming the vector.
    pub fn plan(
        &mut self,
        weights: &[(&[f64], &[f64])],
        tasks: &[Task],
    ) -> Result<BatchPlans, PlanError> {
        if weights.is_empty() {
            return Ok(Vec::new());
        }
        let threads = rayon::current_num_threads().clamp(1, weights.len());
        while self.planners.len() < threads {
            self.planners
                .push(Planner::shared(Arc::clone(&self.lattice)));
        }
        let chunk = weights.len().div_ceil(threads);
        let parts: Vec<Result<BatchPlans, PlanError>> = self.planners[..threads]
            .par_iter_mut()
            .zip(weights.par_chunks(chunk))
            .enumerate()
            .map(|(c, (planner, part))| {
                part.iter()
                    .enumerate()
                    .map(|(i, (w, u))| {
                        planner.plan_many(w, u, tasks).map_err(|e| {
                            PlanError::Weights(format!("weight vector {}: {e}", c * chunk + i))
                        })
                    })
                    .collect()
            })
            .collect();
        let mut out = Vec::with_capacity(weights.len());
        for p in parts {
            out.extend(p?);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{draw_tasks, CostMap, PrimitiveSet};
    use rand::SeedableRng;

    #[test]
    fn a_batch_plans_exactly_as_one_request_per_vector() {
        let map = CostMap::load("campus", 1).unwrap();
        let lattice = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
        let mut single = Planner::shared(Arc::clone(&lattice));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let tasks = draw_tasks(&mut single, &mut rng, 4, &[]).unwrap();
        let vectors: Vec<(Vec<f64>, Vec<f64>)> = (0..5)
            .map(|v| {
                let w = (0..lattice.cells())
                    .map(|j| 0.5 + ((j * 7 + v * 13) % 11) as f64 / 5.0)
                    .collect();
                (w, vec![1.0 + v as f64 / 4.0; lattice.primitives().len()])
            })
            .collect();
        let weights: Vec<(&[f64], &[f64])> = vectors
            .iter()
            .map(|(w, u)| (w.as_slice(), u.as_slice()))
            .collect();
        let batch = BatchPlanner::new(Arc::clone(&lattice))
            .plan(&weights, &tasks)
            .unwrap();
        assert_eq!(batch.len(), 5);
        for (v, (w, u)) in weights.iter().enumerate() {
            let one = single.plan_many(w, u, &tasks).unwrap();
            assert_eq!(batch[v], one, "vector {v}");
        }
        let mut bad = vectors[0].0.clone();
        bad[3] = -1.0;
        let e = BatchPlanner::new(lattice)
            .plan(&[weights[1], (&bad, weights[0].1)], &tasks)
            .unwrap_err();
        assert!(e.to_string().contains("weight vector 1"), "{e}");
    }
}
