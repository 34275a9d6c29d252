//! Small full trials over the real processes, with every method and both user kinds; and a
//! resumed trial ends exactly where an uninterrupted one does.

use orchestrator::{run_in_process, run_over_ipc, start_state, World};
use orchestrator::{OutDir, TrialKey};
use orchestrator::{TrialConfig, UserSpec};
use planner::{Lattice, Planner, PrimitiveSet};

fn small(method: learner::Method, user: user_sim::UserKind, seed: u64) -> TrialConfig {
    TrialConfig {
        iterations: 6,
        train: 4,
        test: 4,
        method,
        user: UserSpec::Simulated(user),
        seed,
        ..TrialConfig::default()
    }
}

fn key() -> TrialKey {
    TrialKey {
        experiment: "test".into(),
        arm: "a".into(),
        trial: 0,
    }
}

#[test]
fn small_trials_over_ipc_satisfy_every_correction() {
    use learner::Method;
    for (i, &method) in [Method::Dual, Method::Clarabel, Method::Naive]
        .iter()
        .enumerate()
    {
        for user in [user_sim::UserKind::Optimal, user_sim::UserKind::Uniform] {
            let config = small(method, user, 10 + i as u64);
            let world = World::load(&config).unwrap();
            let mut state = start_state(&world, &config, &key(), None, false).unwrap();
            run_over_ipc(&world, &mut state, &key(), None).unwrap();
            assert_eq!(state.records.len(), 7);
            assert!(state
                .records
                .iter()
                .all(|r| r.train_error.is_some() && r.test_error.is_some()));
            let lattice = Lattice::build(&world.map, &PrimitiveSet::paper());
            let mut planner = Planner::new(lattice);
            for pair in &state.pairs {
                if method != Method::Naive {
                    // eq. (10) holds for every correction under the final weights
                    let d = pair.corrected_features.cost(&state.w, &state.u)
                        - pair.presented_features.cost(&state.w, &state.u);
                    assert!(
                        d <= -3.0 + 1e-6,
                        "{method}/{user}: row of iteration {} violated by {d}",
                        pair.iteration
                    );
                    // so the presented path is never optimal again (Proposition 1)
                    let t = state.train[pair.task];
                    let now = planner.plan(&state.w, &state.u, t.start, t.goal).unwrap();
                    assert_ne!(
                        now.vertices, pair.presented,
                        "{method}/{user}: P^{} planned again",
                        pair.iteration
                    );
                }
                assert!(
                    state.w.iter().all(|&x| x >= 0.0) && state.u.iter().all(|&x| x >= 1.0 - 1e-12)
                );
            }
            assert!(
                !state.pairs.is_empty(),
                "{method}/{user}: no correction at all"
            );
        }
    }
}

#[test]
fn ipc_and_in_process_trials_agree_and_resume_continues_exactly() {
    let config = small(learner::Method::Dual, user_sim::UserKind::Uniform, 3);
    let world = World::load(&config).unwrap();
    let mut a = start_state(&world, &config, &key(), None, false).unwrap();
    run_in_process(&world, &mut a, &key(), None).unwrap();
    let mut b = start_state(&world, &config, &key(), None, false).unwrap();
    run_over_ipc(&world, &mut b, &key(), None).unwrap();
    assert_eq!(a.pairs, b.pairs);
    let diff =
        a.w.iter()
            .zip(&b.w)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
    assert!(diff < 1e-9, "in-process and IPC weights differ by {diff}");
    let errors = |s: &orchestrator::TrialState| {
        s.records
            .iter()
            .map(|r| (r.train_error, r.test_error))
            .collect::<Vec<_>>()
    };
    assert_eq!(errors(&a), errors(&b));

    // interrupt after iteration 3 (as a crash would), then resume from disk over IPC
    let dir = std::env::temp_dir().join(format!("lfc-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = OutDir::create(&dir).unwrap();
    let mut c = start_state(&world, &config, &key(), Some(&out), false).unwrap();
    let full = c.config.iterations;
    c.config.iterations = 3;
    run_over_ipc(&world, &mut c, &key(), Some(&out)).unwrap();
    c.config.iterations = full;
    out.save_state(&key(), &c).unwrap();
    let mut resumed = start_state(&world, &config, &key(), Some(&out), true).unwrap();
    assert_eq!(resumed.records.len(), 4);
    run_over_ipc(&world, &mut resumed, &key(), Some(&out)).unwrap();
    assert_eq!(resumed.pairs, b.pairs);
    assert_eq!(errors(&resumed), errors(&b));
    let csv = std::fs::read_to_string(dir.join("iterations.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + full + 1,
        "one header and one row per iteration:\n{csv}"
    );
}

#[test]
fn tied_motion_weights_over_ipc_equal_the_library_and_keep_every_correction() {
    let config = TrialConfig {
        motion_weights: learner::MotionWeights::PerDirection,
        ..small(learner::Method::Dual, user_sim::UserKind::Optimal, 5)
    };
    let world = World::load(&config).unwrap();
    let mut a = start_state(&world, &config, &key(), None, false).unwrap();
    run_in_process(&world, &mut a, &key(), None).unwrap();
    let mut b = start_state(&world, &config, &key(), None, false).unwrap();
    run_over_ipc(&world, &mut b, &key(), None).unwrap();
    assert!(!b.pairs.is_empty(), "no correction at all");
    assert_eq!(
        a.pairs, b.pairs,
        "the learner process ties the weights as the library"
    );
    let diff =
        a.w.iter()
            .chain(&a.u)
            .zip(b.w.iter().chain(&b.u))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
    assert!(diff < 1e-9, "in-process and IPC weights differ by {diff}");
    // one weight per direction: straight, the three left turns, the three right turns
    assert_eq!((b.u[1], b.u[1]), (b.u[2], b.u[3]));
    assert_eq!((b.u[4], b.u[4]), (b.u[5], b.u[6]));
    for pair in &b.pairs {
        let d = pair.corrected_features.cost(&b.w, &b.u) - pair.presented_features.cost(&b.w, &b.u);
        assert!(
            d <= -3.0 + 1e-6,
            "row of iteration {} violated by {d}",
            pair.iteration
        );
    }
}
