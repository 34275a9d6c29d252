//! Tests of the rules with references against every pair planned.

use std::sync::Arc;

use rand::{Rng, SeedableRng};

use super::max_regret::relative_regret;
use super::pricing::{cost_to_goal, InEdges};
use super::tests::borrowed;
use super::{BatchPlanner, BatchPlans, DISAGREEMENT_MARGIN};
use crate::lattice::{Lattice, Task, VertexId};
use crate::search::{PlanError, Planner};
use crate::{draw_tasks, CostMap, PrimitiveSet};

/// The largest regret of each task over the pairs planned (0 when none is).
fn per_task(plans: &BatchPlans, refs: &[f64], tasks: usize) -> Vec<f64> {
    (0..tasks)
        .map(|t| {
            plans
                .iter()
                .enumerate()
                .filter_map(|(v, p)| {
                    let p = p[t].as_ref().unwrap();
                    p.path
                        .as_ref()
                        .map(|_| relative_regret(refs[v * tasks + t], p.cost))
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

/// Each task's path under uniform weights, as a robot's current path.
fn uniform_paths(lattice: &Arc<Lattice>, tasks: &[Task]) -> Vec<Vec<VertexId>> {
    let (w0, u0) = (
        vec![1.0; lattice.cells()],
        vec![1.0; lattice.primitives().len()],
    );
    Planner::shared(Arc::clone(lattice))
        .plan_many(&w0, &u0, tasks)
        .unwrap()
        .into_iter()
        .map(|p| p.unwrap().vertices)
        .collect()
}

/// What pruning left, against planning every pair.
struct Pruning {
    pruned: BatchPlans,
    top: f64,
    left: usize,
    pairs: usize,
    expanded: usize,
    expanded_all: usize,
}

/// The max-regret batch of `vectors` against `current`, checked against every pair
/// planned: every planned pair is optimal, every pruned pair's bound holds and proves it
/// below the largest regret, and every task the selection could choose (within its tie
/// window `1e-12 · max(1, top)` of the largest) has its true largest regret.
fn against_every_pair(
    lattice: &Arc<Lattice>,
    tasks: &[Task],
    current: &[Vec<VertexId>],
    vectors: &[(Vec<f64>, Vec<f64>)],
) -> Pruning {
    let refs: Vec<&[VertexId]> = current.iter().map(|p| p.as_slice()).collect();
    let weights = borrowed(vectors);
    let reference_costs: Vec<f64> = weights
        .iter()
        .flat_map(|(w, u)| {
            current
                .iter()
                .map(|p| lattice.path_features(p).unwrap().cost(w, u))
                .collect::<Vec<_>>()
        })
        .collect();
    let mut batch = BatchPlanner::new(Arc::clone(lattice));
    let all = batch.plan(&weights, tasks).unwrap();
    let pruned = batch.plan_max_regret(&weights, tasks, &refs).unwrap();
    let (exact, found) = (
        per_task(&all, &reference_costs, tasks.len()),
        per_task(&pruned, &reference_costs, tasks.len()),
    );
    let top = exact.iter().copied().fold(0.0, f64::max);
    let window = 1e-12 * top.max(1.0);
    let (mut left, mut expanded, mut expanded_all) = (0, 0, 0);
    for (v, (p, q)) in pruned.iter().zip(&all).enumerate() {
        for (t, (p, q)) in p.iter().zip(q).enumerate() {
            let (p, q) = (p.as_ref().unwrap(), q.as_ref().unwrap());
            expanded += p.expanded;
            expanded_all += q.expanded;
            let r = reference_costs[v * tasks.len() + t];
            match &p.path {
                Some(_) => assert!((p.cost - q.cost).abs() <= 1e-9 * q.cost, "{v}, {t}"),
                None => {
                    left += 1;
                    assert!(p.cost <= q.cost * (1.0 + 1e-12), "{v}, {t}");
                    assert!(relative_regret(r, p.cost) < top - window, "{v}, {t}");
                }
            }
        }
    }
    for (t, (&e, &f)) in exact.iter().zip(&found).enumerate() {
        if e >= top - window {
            assert!(
                (e - f).abs() <= 1e-12 * e.max(1e-300),
                "task {t}: {f} against {e}"
            );
        } else {
            assert!(f <= e * (1.0 + 1e-12), "task {t}");
        }
    }
    assert_eq!(found.iter().copied().fold(0.0, f64::max), top);
    // the answer is the request's alone: again, and on one thread
    assert_eq!(
        batch.plan_max_regret(&weights, tasks, &refs).unwrap(),
        pruned
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut alone = BatchPlanner::new(Arc::clone(lattice));
    let on_one = one.install(|| alone.plan_max_regret(&weights, tasks, &refs).unwrap());
    assert_eq!(on_one, pruned);
    Pruning {
        pruned,
        top,
        left,
        pairs: weights.len() * tasks.len(),
        expanded,
        expanded_all,
    }
}

/// A batch with every vector of `weights` priced (interleaved too with `side_by_side`),
/// and the lattice's edges by their target.
fn priced(
    lattice: &Arc<Lattice>,
    weights: &[(&[f64], &[f64])],
    side_by_side: bool,
) -> (BatchPlanner, Arc<InEdges>) {
    let mut batch = BatchPlanner::new(Arc::clone(lattice));
    let into = batch.in_edges();
    assert!(batch.price(weights, &into, side_by_side));
    (batch, into)
}

/// `h`: `task`'s heuristic as the batch's searches share it (not stopped).
fn shared_heuristic(
    batch: &BatchPlanner,
    into: &InEdges,
    task: &Task,
    h: &mut [f64],
    planner: &mut Planner,
) {
    let (lower, width) = (&batch.lower, batch.width);
    cost_to_goal(into, lower, width, task.goal, h, f64::INFINITY, planner);
}

fn campus_tasks(n: usize) -> (Arc<Lattice>, Vec<Task>) {
    let map = CostMap::load("campus", 1).unwrap();
    let lattice = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
    let mut single = Planner::shared(Arc::clone(&lattice));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let tasks = draw_tasks(&mut single, &mut rng, n, &[]).unwrap();
    (lattice, tasks)
}

#[test]
fn a_proof_of_many_vectors_decides_each_as_its_own_search_does() {
    let (lattice, tasks) = campus_tasks(8);
    let vs = super::tests::vectors(&lattice, 12, 17);
    let weights = borrowed(&vs);
    let (batch, into) = priced(&lattice, &weights, true);
    let mut planner = Planner::shared(Arc::clone(&lattice));
    let mut h = vec![0.0; lattice.num_vertices()];
    let factors = [0.9, 1.0 - 1e-9, 1.0 + 1e-9, 1.02, 1.3, f64::INFINITY];
    let (mut below, mut proven) = (0, 0);
    for task in &tasks {
        shared_heuristic(&batch, &into, task, &mut h, &mut planner);
        let cheapest: Vec<f64> = batch.costs[..weights.len()]
            .iter()
            .map(|c| {
                planner
                    .plan_priced(c, task, &h, f64::INFINITY)
                    .unwrap()
                    .cost
            })
            .collect();
        for shift in 0..factors.len() {
            let caps: Vec<f64> = cheapest
                .iter()
                .enumerate()
                .map(|(v, &c)| c * factors[(v + shift) % factors.len()])
                .collect();
            let proof = planner.prove_lanes(&batch.side_by_side, task, &h, &caps);
            for (v, (&cap, &found)) in caps.iter().zip(&proof.below).enumerate() {
                // a lane without a finite cap is not searched
                let expected = cap.is_finite() && cheapest[v] < cap;
                assert_eq!(found, expected, "vector {v}: {} against {cap}", cheapest[v]);
                // as the vector's own proof decides
                if cap.is_finite() {
                    let own = planner.plan_priced(&batch.costs[v], task, &h, cap).unwrap();
                    assert_eq!(own.path.is_some(), found, "vector {v}");
                }
                below += usize::from(found);
                proven += usize::from(cap.is_finite() && !found);
            }
            assert!(proof.expanded > 0);
        }
    }
    // not a test that cannot fail: both answers were given many times
    assert!(
        below > 100 && proven > 100,
        "{below} below, {proven} proven"
    );
}

#[test]
fn the_disagreement_rule_finds_a_cheaper_path_exactly_where_one_is() {
    let (lattice, tasks) = campus_tasks(12);
    let mut vectors = super::tests::vectors(&lattice, 16, 5);
    // the robot's current paths: the cheapest under vector 0, and so under twice its weights
    let (w0, u0) = vectors[0].clone();
    let double = |x: &Vec<f64>| x.iter().map(|x| 2.0 * x).collect::<Vec<f64>>();
    vectors.push((double(&w0), double(&u0)));
    let current: Vec<Vec<VertexId>> = Planner::shared(Arc::clone(&lattice))
        .plan_many(&w0, &u0, &tasks)
        .unwrap()
        .into_iter()
        .map(|p| p.unwrap().vertices)
        .collect();
    let refs: Vec<&[VertexId]> = current.iter().map(|p| p.as_slice()).collect();
    let weights = borrowed(&vectors);
    let mut batch = BatchPlanner::new(Arc::clone(&lattice));
    let all = batch.plan(&weights, &tasks).unwrap();
    let answered = batch.plan_disagreement(&weights, &tasks, &refs).unwrap();
    let (mut prefer, mut agree, mut expanded, mut expanded_all) = (0, 0, 0, 0);
    for (v, (p, q)) in answered.iter().zip(&all).enumerate() {
        let (w, u) = weights[v];
        for (t, (p, q)) in p.iter().zip(q).enumerate() {
            let (p, q) = (p.as_ref().unwrap(), q.as_ref().unwrap());
            expanded += p.expanded;
            expanded_all += q.expanded;
            let reference = lattice.path_features(&current[t]).unwrap().cost(w, u);
            let cap = reference / (1.0 + DISAGREEMENT_MARGIN);
            match &p.path {
                Some(path) => {
                    assert!(q.cost < cap, "vector {v}, task {t}: no cheaper path");
                    assert_eq!(
                        (path.first(), path.last()),
                        (Some(&tasks[t].start), Some(&tasks[t].goal))
                    );
                    let cost = lattice.path_features(path).unwrap().cost(w, u);
                    assert!((cost - p.cost).abs() <= 1e-9 * cost, "{v}, {t}");
                    assert!(p.cost < cap, "vector {v}, task {t}: {} ≥ {cap}", p.cost);
                    prefer += 1;
                }
                None => {
                    assert!(q.cost >= cap, "vector {v}, task {t}: {} < {cap}", q.cost);
                    assert!(p.cost <= q.cost * (1.0 + 1e-12), "{v}, {t}");
                    agree += 1;
                }
            }
        }
    }
    // vector 0 and its double agree with every current path; not a test that cannot fail
    assert!(agree >= 2 * tasks.len(), "{agree}");
    assert!(prefer > weights.len() * tasks.len() / 2, "{prefer}");
    // the point: a known path or the first found answers most pairs
    assert!(
        2 * expanded < expanded_all,
        "{expanded} against {expanded_all}"
    );
    // the answer is the request's alone: again, and on one thread
    assert_eq!(
        batch.plan_disagreement(&weights, &tasks, &refs).unwrap(),
        answered
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut alone = BatchPlanner::new(Arc::clone(&lattice));
    let on_one = one.install(|| alone.plan_disagreement(&weights, &tasks, &refs).unwrap());
    assert_eq!(on_one, answered);
    // a map too large for the batch's buffers plans every pair one vector at a time, and
    // answers the same question: a path exactly where a cheaper one is
    let mut by_vector = BatchPlanner::new(Arc::clone(&lattice));
    by_vector.stored_costs_max = 0;
    let each = by_vector
        .plan_disagreement(&weights, &tasks, &refs)
        .unwrap();
    for (v, (p, q)) in each.iter().zip(&answered).enumerate() {
        for (t, (p, q)) in p.iter().zip(q).enumerate() {
            let (p, q) = (p.as_ref().unwrap(), q.as_ref().unwrap());
            assert_eq!(p.path.is_some(), q.path.is_some(), "vector {v}, task {t}");
        }
    }
    // a reference that is not a path of its task is refused, naming the task
    let mut bad = current.clone();
    bad[2].swap(1, 2);
    let bad_refs: Vec<&[VertexId]> = bad.iter().map(|p| p.as_slice()).collect();
    let e = batch
        .plan_disagreement(&weights, &tasks, &bad_refs)
        .unwrap_err();
    assert!(e.to_string().contains("task 2"), "{e}");
    let e = batch
        .plan_disagreement(&weights, &tasks, &bad_refs[..3])
        .unwrap_err();
    assert!(e.to_string().contains("expected one per task"), "{e}");
}

#[test]
fn the_regret_rule_finds_the_largest_regret_of_every_pair_planned() {
    let (lattice, tasks) = campus_tasks(16);
    let current = uniform_paths(&lattice, &tasks);
    let vectors = super::tests::vectors(&lattice, 24, 9);
    let p = against_every_pair(&lattice, &tasks, &current, &vectors);
    assert!(
        p.top > 0.05,
        "a test that cannot fail: the largest regret is {}",
        p.top
    );
    // the point: most pairs are cut short
    assert!(
        2 * p.left > p.pairs,
        "{} of {} pairs left unplanned",
        p.left,
        p.pairs
    );
    assert!(
        3 * p.expanded < p.expanded_all,
        "{} against {}",
        p.expanded,
        p.expanded_all
    );
    // a reference that is not a path of its task is refused, naming the task
    let weights = borrowed(&vectors);
    let mut batch = BatchPlanner::new(Arc::clone(&lattice));
    let mut bad = current.clone();
    bad[3].swap(1, 2);
    let bad_refs: Vec<&[VertexId]> = bad.iter().map(|p| p.as_slice()).collect();
    let e = batch
        .plan_max_regret(&weights, &tasks, &bad_refs)
        .unwrap_err();
    assert!(e.to_string().contains("task 3"), "{e}");
    let mut moved = current.clone();
    moved[5].remove(0);
    let moved_refs: Vec<&[VertexId]> = moved.iter().map(|p| p.as_slice()).collect();
    let e = batch
        .plan_max_regret(&weights, &tasks, &moved_refs)
        .unwrap_err();
    assert!(
        e.to_string().contains("task 5") && e.to_string().contains("runs from"),
        "{e}"
    );
}

#[test]
fn capped_and_bucket_searches_plan_the_cheapest_below_their_cap_and_prove_the_rest() {
    let (lattice, tasks) = campus_tasks(12);
    let vs = super::tests::vectors(&lattice, 3, 5);
    let weights = borrowed(&vs);
    let (batch, into) = priced(&lattice, &weights, false);
    assert!(batch.width.is_some(), "campus costs suit the bucket queue");
    let mut planner = Planner::shared(Arc::clone(&lattice));
    let mut h = vec![0.0; lattice.num_vertices()];
    let (mut below, mut proven) = (0, 0);
    for task in &tasks {
        shared_heuristic(&batch, &into, task, &mut h, &mut planner);
        for costs in &batch.costs[..weights.len()] {
            let exact = planner.plan_priced(costs, task, &h, f64::INFINITY).unwrap();
            // below a known path's cost, the bucket search finds a cheapest path too
            for known in [exact.cost, exact.cost * 1.3] {
                let found = planner.plan_priced_below(costs, task, &h, known).unwrap();
                assert!((found.cost - exact.cost).abs() <= 1e-12 * exact.cost);
                let path = found.path.expect("a path below the known cost");
                assert_eq!((path[0], path[path.len() - 1]), (task.start, task.goal));
                let edges = lattice.path_edges(&path).unwrap();
                let sum: f64 = edges.iter().map(|&e| costs[e]).sum();
                assert!((sum - exact.cost).abs() <= 1e-9 * exact.cost);
            }
            for factor in [0.6, 0.95, 1.0 - 1e-12, 1.0, 1.0 + 1e-12, 1.05, 2.0] {
                let cap = exact.cost * factor;
                let capped = planner.plan_priced(costs, task, &h, cap).unwrap();
                if exact.cost < cap {
                    below += 1;
                    assert_eq!(capped.cost.to_bits(), exact.cost.to_bits());
                    let path = capped.path.expect("a path below the cap is planned");
                    let edges = lattice.path_edges(&path).unwrap();
                    let sum: f64 = edges.iter().map(|&e| costs[e]).sum();
                    assert!((sum - exact.cost).abs() <= 1e-9 * exact.cost);
                } else {
                    proven += 1;
                    assert_eq!(capped.path, None, "cap {factor} of the cheapest");
                    assert!(capped.cost <= exact.cost && capped.cost > 0.0);
                }
            }
        }
    }
    assert!(below > 50 && proven > 50, "{below} below, {proven} proven");
}

#[test]
fn regrets_near_zero_keep_every_pair_the_selection_could_tie() {
    // samples a hair apart around uniform weights, against the uniform paths: regrets of
    // about 1e-7, where a margin relative to the largest alone would be below the
    // selection's tie window
    let (lattice, tasks) = campus_tasks(10);
    let current = uniform_paths(&lattice, &tasks);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    let vectors: Vec<(Vec<f64>, Vec<f64>)> = (0..12)
        .map(|_| {
            let w = (0..lattice.cells())
                .map(|_| 1.0 + 1e-7 * rng.random_range(-1.0..1.0))
                .collect();
            (w, vec![1.0; lattice.primitives().len()])
        })
        .collect();
    let p = against_every_pair(&lattice, &tasks, &current, &vectors);
    assert!(
        p.top > 0.0 && p.top < 1e-5,
        "a test that cannot fail: the largest regret is {}",
        p.top
    );
    assert!(p.pruned.iter().flatten().all(|p| p.is_ok()));
}

#[test]
fn a_batch_answers_an_unreachable_task_unreachable() {
    // two rooms split by a wall: the shared heuristic is ∞ at the start
    let obstacle = (0..21).map(|i| i % 7 == 3).collect();
    let map = CostMap::new(7, 3, obstacle).unwrap();
    let lattice = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
    let task = Task {
        start: (7 + 1) * 4,
        goal: (7 + 5) * 4,
    };
    let (w, u) = (
        vec![1.0; lattice.cells()],
        vec![1.0; lattice.primitives().len()],
    );
    let plans = BatchPlanner::new(lattice)
        .plan(&[(&w, &u), (&w, &u)], &[task])
        .unwrap();
    for p in plans.iter().flatten() {
        assert!(matches!(p, Err(PlanError::Unreachable { .. })), "{p:?}");
    }
}
