//! The scorer's relative errors (docs/DESIGN.md §8).

mod common;

use planner::{draw_tasks, Planner};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use user_sim::{ConstraintLibrary, HiddenPreferences, MotionPreferences, Scorer, UserError};

#[test]
fn relative_errors_are_zero_for_optimal_paths_and_match_a_direct_computation() {
    let (map, lattice) = common::campus();
    let library = ConstraintLibrary::generate(&map, 11, 60).expect("library");
    let u_star = MotionPreferences::default().weights(lattice.primitives());
    let hidden = HiddenPreferences::from_library(&map, &library, 25, 4, u_star).expect("hidden");
    let (ws, us) = (hidden.w().to_vec(), hidden.u().to_vec());
    let mut planner = Planner::new(lattice.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let tasks = draw_tasks(&mut planner, &mut rng, 20, &[]).expect("tasks");
    let mut scorer = Scorer::new(lattice.clone(), hidden.clone()).expect("scorer");

    let optimal: Vec<Vec<u32>> = tasks
        .iter()
        .map(|t| {
            planner
                .plan(&ws, &us, t.start, t.goal)
                .expect("plan")
                .vertices
        })
        .collect();
    let e = scorer.relative_errors(&tasks, &optimal).expect("errors");
    assert!(e.iter().all(|&x| x == 0.0), "{e:?}");

    // Paths under the uniform prior and random weights.
    for round in 0..2 {
        let (w, u): (Vec<f64>, Vec<f64>) = if round == 0 {
            (vec![1.0; ws.len()], vec![1.0; us.len()])
        } else {
            (
                ws.iter().map(|_| rng.random_range(0.0..4.0)).collect(),
                us.iter().map(|_| rng.random_range(1.0..3.0)).collect(),
            )
        };
        let paths: Vec<_> = tasks
            .iter()
            .map(|t| planner.plan(&w, &u, t.start, t.goal).expect("plan"))
            .collect();
        let vertices: Vec<_> = paths.iter().map(|p| p.vertices.clone()).collect();
        let e = scorer.relative_errors(&tasks, &vertices).expect("errors");
        let mut positive = 0;
        for ((t, p), &e) in tasks.iter().zip(&paths).zip(&e) {
            let star = planner
                .dijkstra(&ws, &us, t.start, t.goal)
                .expect("optimum");
            let direct = p.features.cost(&ws, &us) / star.features.cost(&ws, &us) - 1.0;
            if direct <= 1e-9 {
                assert_eq!(e, 0.0, "an optimal path scores {e}");
            } else {
                positive += 1;
                assert!(e > 0.0);
                assert!(
                    (e - direct).abs() <= 1e-12 * (1.0 + direct),
                    "{e} vs {direct}"
                );
            }
        }
        eprintln!(
            "round {round}: {positive} of {} paths non-optimal, mean error {:.4}",
            tasks.len(),
            e.iter().sum::<f64>() / e.len() as f64
        );
        assert!(
            positive > 0,
            "round {round}: every path optimal, nothing tested"
        );
    }
}

#[test]
fn scorer_rejects_invalid_input() {
    let (map, lattice) = common::campus();
    let u = MotionPreferences::default().weights(lattice.primitives());
    let hidden = HiddenPreferences::new(vec![1.0; map.cells()], u).expect("hidden");
    let mut scorer = Scorer::new(lattice.clone(), hidden).expect("scorer");
    let mut planner = Planner::new(lattice.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let tasks = draw_tasks(&mut planner, &mut rng, 2, &[]).expect("tasks");
    let w = vec![1.0; lattice.cells()];
    let ones = vec![1.0; lattice.primitives().len()];
    let p: Vec<Vec<u32>> = tasks
        .iter()
        .map(|t| {
            planner
                .plan(&w, &ones, t.start, t.goal)
                .expect("plan")
                .vertices
        })
        .collect();
    assert!(matches!(
        scorer.relative_errors(&tasks, &p[..1]),
        Err(UserError::Length { .. })
    ));
    let swapped = vec![p[1].clone(), p[0].clone()];
    assert!(matches!(
        scorer.relative_errors(&tasks, &swapped),
        Err(UserError::PathEnds { .. })
    ));
    let mut broken = p.clone();
    broken[0].remove(1);
    assert!(matches!(
        scorer.relative_errors(&tasks, &broken),
        Err(UserError::Path { .. })
    ));
    assert_eq!(scorer.relative_errors(&tasks, &p).expect("ok").len(), 2);
}
