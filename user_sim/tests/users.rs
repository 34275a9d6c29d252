//! Simulated users against Assumption 1 (paper §III-A, docs/DESIGN.md §6).

mod common;

use planner::{draw_tasks, Lattice, Planner, Task};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use user_sim::{
    Answer, ConstraintLibrary, HiddenPreferences, MotionPreferences, OptimalUser, UniformUser,
    User, UserError,
};

fn hidden_for(map: &planner::CostMap, lattice: &Lattice, seed: u64) -> HiddenPreferences {
    let library = ConstraintLibrary::generate(map, 7, 60).expect("library");
    let u = MotionPreferences::default().weights(lattice.primitives());
    HiddenPreferences::from_library(map, &library, 25, seed, u).expect("hidden")
}

/// Check one answer against Assumption 1; returns the correction, if any.
fn check_answer(
    who: &str,
    lattice: &Lattice,
    hidden: &HiddenPreferences,
    task: Task,
    c_p: f64,
    c_star: f64,
    answer: Answer,
) -> Option<Vec<u32>> {
    common::check_assumption_1(who, lattice, hidden, task, c_p, c_star, &answer);
    match answer {
        Answer::Accept => None,
        Answer::Correction(q) => Some(q),
    }
}

#[test]
fn users_satisfy_assumption_1_on_200_presented_paths() {
    let (map, lattice) = common::campus();
    let mut planner = Planner::new(lattice.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let (mut cases, mut accepts, mut corrections, mut differ) = (0, 0, 0, 0);
    let (mut draws, mut fallbacks) = (0, 0);
    for trial in 0..4u64 {
        let hidden = hidden_for(&map, &lattice, 100 + trial);
        let (ws, us) = (hidden.w().to_vec(), hidden.u().to_vec());
        let mut optimal = OptimalUser::new(lattice.clone(), hidden.clone()).expect("user");
        let mut uniform = UniformUser::new(lattice.clone(), hidden.clone(), trial).expect("user");
        assert_eq!((optimal.name(), uniform.name()), ("optimal", "uniform"));
        let tasks = draw_tasks(&mut planner, &mut rng, 50, &[]).expect("tasks");
        for (i, &task) in tasks.iter().enumerate() {
            // C(P*) by Dijkstra, independent of the users' A*.
            let star = planner
                .dijkstra(&ws, &us, task.start, task.goal)
                .expect("optimum");
            let c_star = hidden.cost(&star.features);

            // P planned under w* itself: both users accept.
            let p_star = planner.plan(&ws, &us, task.start, task.goal).expect("plan");
            for user in [&mut optimal as &mut dyn User, &mut uniform] {
                let a = user
                    .correct(task, &p_star.vertices, &ws, &us)
                    .expect("answer");
                assert_eq!(
                    a,
                    Answer::Accept,
                    "{} corrected the optimal path",
                    user.name()
                );
            }

            // A random presented path: weights far from w* for even tasks, close to it for odd.
            let (w, u): (Vec<f64>, Vec<f64>) = if i % 2 == 0 {
                (
                    ws.iter().map(|_| rng.random_range(0.2..3.0)).collect(),
                    us.iter().map(|_| rng.random_range(1.0..5.0)).collect(),
                )
            } else {
                (
                    ws.iter()
                        .map(|&x| x * rng.random_range(0.85..1.15))
                        .collect(),
                    us.iter()
                        .map(|&x| (x * rng.random_range(0.85..1.15)).max(1.0))
                        .collect(),
                )
            };
            let p = planner.plan(&w, &u, task.start, task.goal).expect("plan");
            let c_p = hidden.cost(&p.features);
            cases += 1;
            let qo = optimal.correct(task, &p.vertices, &w, &u).expect("answer");
            let qo = check_answer("optimal", &lattice, &hidden, task, c_p, c_star, qo);
            let qu = uniform.correct(task, &p.vertices, &w, &u).expect("answer");
            let qu = check_answer("uniform", &lattice, &hidden, task, c_p, c_star, qu);
            assert_eq!(
                qo.is_none(),
                qu.is_none(),
                "the users disagree on acceptance"
            );
            match (qo, qu) {
                (Some(qo), Some(qu)) => {
                    corrections += 1;
                    assert_ne!(
                        qu, p.vertices,
                        "the uniform correction is the presented path"
                    );
                    if qo != qu {
                        differ += 1;
                    }
                }
                _ => accepts += 1,
            }
        }
        draws += uniform.draws();
        fallbacks += uniform.fallbacks();
    }
    assert_eq!(cases, 200);
    let share = differ as f64 / corrections as f64;
    eprintln!(
        "{cases} presented paths: {accepts} accepted, {corrections} corrected; uniform ≠ optimal correction in {differ} ({:.1} %); uniform draws {draws}, fallbacks {fallbacks}",
        100.0 * share
    );
    assert!(
        accepts > 0,
        "no random presented path was optimal: the check of Accept is untested"
    );
    assert!(corrections > 0);
    assert!(
        share > 0.0,
        "the uniform user always gave the optimal correction"
    );
}

#[test]
fn uniform_user_is_reproducible_from_its_seed() {
    let (map, lattice) = common::campus();
    let hidden = hidden_for(&map, &lattice, 5);
    let mut planner = Planner::new(lattice.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let tasks = draw_tasks(&mut planner, &mut rng, 10, &[]).expect("tasks");
    let w = vec![1.0; lattice.cells()];
    let u = vec![1.0; lattice.primitives().len()];
    let answers = |seed| {
        let mut user = UniformUser::new(lattice.clone(), hidden.clone(), seed).expect("user");
        let mut planner = Planner::new(lattice.clone());
        tasks
            .iter()
            .map(|t| {
                let p = planner.plan(&w, &u, t.start, t.goal).expect("plan");
                user.correct(*t, &p.vertices, &w, &u).expect("answer")
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(answers(1), answers(1));
}

#[test]
fn users_reject_invalid_paths_and_weights() {
    let (map, lattice) = common::campus();
    let hidden = hidden_for(&map, &lattice, 1);
    let mut planner = Planner::new(lattice.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let tasks = draw_tasks(&mut planner, &mut rng, 2, &[]).expect("tasks");
    let (t0, t1) = (tasks[0], tasks[1]);
    let w = vec![1.0; lattice.cells()];
    let u = vec![1.0; lattice.primitives().len()];
    let p0 = planner
        .plan(&w, &u, t0.start, t0.goal)
        .expect("plan")
        .vertices;
    let mut users: Vec<Box<dyn User>> = vec![
        Box::new(OptimalUser::new(lattice.clone(), hidden.clone()).expect("user")),
        Box::new(UniformUser::new(lattice.clone(), hidden.clone(), 0).expect("user")),
    ];
    for user in users.iter_mut() {
        // The path of another task.
        let e = user.correct(t1, &p0, &w, &u).expect_err("wrong ends");
        assert!(matches!(e, UserError::PathEnds { .. }), "{e}");
        assert!(e.to_string().contains("expected it to start at"), "{e}");
        // Not a lattice path: a vertex skipped.
        let mut broken = p0.clone();
        broken.remove(p0.len() / 2);
        let e = user.correct(t0, &broken, &w, &u).expect_err("no edge");
        assert!(matches!(e, UserError::Path { .. }), "{e}");
        let e = user.correct(t0, &[], &w, &u).expect_err("empty");
        assert!(matches!(e, UserError::Path { .. }), "{e}");
        let e = user
            .correct(t0, &[u32::MAX], &w, &u)
            .expect_err("out of range");
        assert!(matches!(e, UserError::Path { .. }), "{e}");
        // Weights that do not fit the lattice.
        let e = user.correct(t0, &p0, &w[1..], &u).expect_err("short w");
        assert!(e.to_string().contains("expected"), "{e}");
        let mut bad = w.clone();
        bad[0] = f64::NAN;
        assert!(user.correct(t0, &p0, &bad, &u).is_err());
        // The valid path is still answered.
        assert!(user.correct(t0, &p0, &w, &u).is_ok());
    }
    // Preferences that do not fit the lattice.
    let small = HiddenPreferences::new(vec![1.0; 10], vec![1.0; 7]).expect("prefs");
    assert!(matches!(
        OptimalUser::new(lattice.clone(), small.clone()),
        Err(UserError::Length { .. })
    ));
    assert!(UniformUser::new(lattice, small, 0).is_err());
}
