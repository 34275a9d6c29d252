//! Tests of the plain batch: pricing and optimality under every vector.

use std::sync::Arc;

use rand::{Rng, SeedableRng};

use super::BatchPlanner;
use crate::lattice::{Lattice, Task, VertexId};
use crate::search::{price_edges_side_by_side, BatchPlan, PlanError, Planner};
use crate::{draw_tasks, CostMap, PrimitiveSet};

/// Weight vectors as a batch takes them.
pub(super) fn borrowed(vectors: &[(Vec<f64>, Vec<f64>)]) -> Vec<(&[f64], &[f64])> {
    vectors
        .iter()
        .map(|(w, u)| (w.as_slice(), u.as_slice()))
        .collect()
}

/// Weight vectors around a common centre, as the learner's samples are: every cell and
/// motion weight perturbed independently (some cells down to 0).
pub(super) fn vectors(lattice: &Lattice, n: usize, seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let w = (0..lattice.cells())
                .map(|j| (1.0 + (j % 7) as f64 / 4.0 + rng.random_range(-1.0..1.0)).max(0.0))
                .collect();
            let u = (0..lattice.primitives().len())
                .map(|_| rng.random_range(1.0..3.0))
                .collect();
            (w, u)
        })
        .collect()
}

#[test]
fn pricing_every_vector_at_once_gives_each_its_own_costs_and_their_least() {
    let map = CostMap::load("campus", 1).unwrap();
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    let vs = vectors(&lattice, 5, 3);
    let weights = borrowed(&vs);
    // buffers of another length first, as a batch planner keeps them between requests
    let mut costs = vec![vec![7.0; 3]; 5];
    let mut least = vec![7.0; lattice.num_edges() + 9];
    crate::price_edges_many(&lattice, &weights, &mut costs, &mut least);
    let mut one = Vec::new();
    let mut expected_least = vec![f64::INFINITY; lattice.num_edges()];
    for ((w, u), c) in &weights.iter().zip(&costs).collect::<Vec<_>>() {
        crate::price_edges(&lattice, w, u, &mut one);
        assert!(one
            .iter()
            .zip(c.iter())
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!(c.len(), lattice.num_edges());
        for (l, &x) in expected_least.iter_mut().zip(&one) {
            *l = l.min(x);
        }
    }
    assert_eq!(least, expected_least);
    // side by side as well: the same numbers, interleaved by vector
    let mut side = vec![7.0; 3];
    let (mut again, mut least_again) = (vec![Vec::new(); 5], Vec::new());
    price_edges_side_by_side(
        &lattice,
        &weights,
        &mut again,
        &mut least_again,
        Some(&mut side),
    );
    assert_eq!((&again, &least_again), (&costs, &least));
    assert_eq!(side.len(), 5 * lattice.num_edges());
    for (e, per_edge) in side.chunks(5).enumerate() {
        for (v, &c) in per_edge.iter().enumerate() {
            assert_eq!(c.to_bits(), costs[v][e].to_bits(), "edge {e}, vector {v}");
        }
    }
}

#[test]
fn every_batched_plan_is_optimal_under_its_vector() {
    let map = CostMap::load("campus", 1).unwrap();
    let lattice = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
    let mut single = Planner::shared(Arc::clone(&lattice));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let tasks = draw_tasks(&mut single, &mut rng, 12, &[]).unwrap();
    let vectors = vectors(&lattice, 9, 5);
    let weights = borrowed(&vectors);
    let mut shared_bound = BatchPlanner::new(Arc::clone(&lattice));
    let mut by_vector = BatchPlanner::new(Arc::clone(&lattice));
    by_vector.stored_costs_max = 0;
    let (batch, each) = (
        shared_bound.plan(&weights, &tasks).unwrap(),
        by_vector.plan(&weights, &tasks).unwrap(),
    );
    assert_eq!(batch.len(), 9);
    let (mut expanded, mut expanded_each) = (0, 0);
    for (v, (w, u)) in weights.iter().enumerate() {
        // the other way is exactly the planner's own, one vector at a time
        let own: Vec<_> = single
            .plan_many(w, u, &tasks)
            .unwrap()
            .into_iter()
            .map(|p| p.map(BatchPlan::from))
            .collect();
        assert_eq!(each[v], own, "vector {v}");
        for (t, task) in tasks.iter().enumerate() {
            let (p, q) = (batch[v][t].as_ref().unwrap(), each[v][t].as_ref().unwrap());
            let (path, _) = (p.path.as_ref().unwrap(), q.path.as_ref().unwrap());
            let d = single.dijkstra(w, u, task.start, task.goal).unwrap();
            assert!(
                (p.cost - d.cost).abs() <= 1e-9 * d.cost.max(1.0),
                "vector {v} task {t}: {} against Dijkstra's {}",
                p.cost,
                d.cost
            );
            assert_eq!((path[0], *path.last().unwrap()), (task.start, task.goal));
            let recomputed: f64 = path
                .windows(2)
                .map(|e| {
                    let l = lattice.edge_between(e[0], e[1]).expect("a lattice edge");
                    lattice.edge_cost(e[0], l, w, u)
                })
                .sum();
            assert!((recomputed - p.cost).abs() <= 1e-9 * p.cost.max(1.0));
            expanded += p.expanded;
            expanded_each += q.expanded;
        }
    }
    // the shared bound is the point: far fewer vertices expanded than with the distance
    assert!(
        2 * expanded < expanded_each,
        "{expanded} vertices expanded against {expanded_each}"
    );
    // a task off the lattice is refused for that task alone, as one vector at a time
    let off = Task {
        start: tasks[0].start,
        goal: lattice.num_vertices() as VertexId + 5,
    };
    let with_off = [tasks[0], off];
    let (a, b) = (
        shared_bound.plan(&weights, &with_off).unwrap(),
        by_vector.plan(&weights, &with_off).unwrap(),
    );
    assert!(a[0][0].is_ok() && matches!(a[0][1], Err(PlanError::OutOfRange { .. })));
    assert_eq!(a[0][1], b[0][1]);
    let refs: Vec<&[VertexId]> = vec![&[]; 2];
    assert!(matches!(
        shared_bound.plan_max_regret(&weights, &with_off, &refs[..1]),
        Err(PlanError::Reference(_))
    ));
    let mut bad = vectors[0].0.clone();
    bad[3] = -1.0;
    for mut planner in [shared_bound, by_vector] {
        let e = planner
            .plan(&[weights[1], (&bad, weights[0].1)], &tasks)
            .unwrap_err();
        assert!(e.to_string().contains("weight vector 1"), "{e}");
    }
}
