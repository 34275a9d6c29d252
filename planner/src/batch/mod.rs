//! Many weight vectors at once: every task planned under each of a set of weight vectors (the
//! active selection's candidates under the learner's samples, `PLAN_BATCH`).
//!
//! Each vector's edge costs are computed once, every vector side by side
//! ([`crate::price_edges_many`]). Every search of a task then shares one heuristic: the exact
//! cost to the task's goal under the least cost of each edge over the vectors (one backward
//! Dijkstra per task, over a bucket queue when the costs suit one). No vector's edge costs less
//! than that least cost, so the bound is admissible and consistent for every vector's search,
//! and tighter than the distance (on campus, under the learner's samples, a search expands half
//! as many vertices). Tasks are spread over rayon's threads; each takes a planner from the
//! batch's pool for the task it works on. When the costs of every vector would not fit in
//! [`STORED_COSTS_MAX`] entries (a large map), the vectors are planned one at a time with the
//! distance heuristic ([`Planner::plan_many`]) instead.
//!
//! [`BatchPlanner::plan_max_regret`] answers the `max-regret` rule's question with less work:
//! given each task's reference path (the robot's current path), only the pairs that could have
//! the largest relative regret of it need their cheapest cost (branch and bound). Two paths of
//! each task, priced under every vector, give each pair a regret it has at least: the cheapest
//! path under the least costs (walked down the heuristic) and the path of the task's pair of
//! the largest upper bound on its regret, planned first. Then every other pair's search, in
//! order of those, gives up as soon as it proves its regret below the largest found so far
//! (a proof search over buckets of `f`, [`Planner::plan_priced`]). After the first round of
//! those, the pairs left of each task are proven at once, one lane per vector
//! ([`Planner::prove_lanes`]): the proofs of a task's vectors cover much the same vertices.
//!
//! [`BatchPlanner::plan_disagreement`] answers the `disagreement` rule's question: whether each
//! vector has a path cheaper than the task's reference path. A walk down the heuristic under
//! the vector's own costs, or a path already known to the task, answers most pairs; the others

mod descent;
mod disagreement;
mod max_regret;
mod planner;
mod pool;
mod pricing;
mod references;
#[cfg(test)]
mod rule_tests;
#[cfg(test)]
mod tests;

pub use disagreement::DISAGREEMENT_MARGIN;
pub use max_regret::{relative_regret, REGRET_FLOOR, REGRET_MARGIN};
pub use planner::{BatchPlanner, BatchPlans};
