//! Choosing what to show (`--select`, `--query-pool`): each rule picks what it says, the pool
//! leaves the training and test tasks as they were, the sampling rules run over the real
//! learner and planner processes (SAMPLE, PLAN_BATCH), and bad flags exit with code 2.

use std::sync::Arc;

use orchestrator::{run_in_process, run_over_ipc, start_state, World};
use orchestrator::{Selection, TrialConfig, TrialKey, TrialState, UserSpec};
use planner::Planner;

fn key() -> TrialKey {
    TrialKey {
        experiment: "select".into(),
        arm: "a".into(),
        trial: 0,
    }
}

fn config(select: Selection, pool: Option<usize>) -> TrialConfig {
    TrialConfig {
        iterations: 4,
        train: 5,
        test: 3,
        seed: 31,
        select,
        query_pool: pool,
        samples: 6,
        ..TrialConfig::default()
    }
}

fn run(config: &TrialConfig, ipc: bool) -> (World, TrialState) {
    let world = World::load(config).unwrap();
    let mut state = start_state(&world, config, &key(), None, false).unwrap();
    if ipc {
        run_over_ipc(&world, &mut state, &key(), None).unwrap();
    } else {
        run_in_process(&world, &mut state, &key(), None).unwrap();
    }
    assert_eq!(state.records.len(), config.iterations + 1);
    (world, state)
}

/// The candidates' paths under the prior `w = 1, u = 1`: what iteration 1 chooses among.
fn prior_paths(world: &World, tasks: &[planner::Task]) -> Vec<planner::Plan> {
    let mut planner = Planner::shared(Arc::clone(&world.lattice));
    let w = vec![1.0; world.lattice.cells()];
    let u = vec![1.0; world.lattice.primitives().len()];
    planner
        .plan_many(&w, &u, tasks)
        .unwrap()
        .into_iter()
        .map(Result::unwrap)
        .collect()
}

#[test]
fn the_oracle_and_coverage_pick_what_they_say_and_round_robin_goes_in_turn() {
    let (world, state) = run(&config(Selection::Oracle, None), false);
    let paths = prior_paths(&world, &state.train);
    let mut user = user_sim::Session::new(
        &world.map,
        &world.lattice,
        user_sim::UserKind::Optimal,
        state.config.preference_source(),
        state.config.seed,
    )
    .unwrap();
    let vertices: Vec<Vec<u32>> = paths.iter().map(|p| p.vertices.clone()).collect();
    let errors = user.score(&state.train, &vertices).unwrap();
    let worst = errors.iter().copied().fold(0.0, f64::max);
    let first = state.records[1].task.unwrap();
    assert_eq!(
        errors[first], worst,
        "the oracle shows the worst path first"
    );
    assert!(state.records[1..]
        .iter()
        .all(|r| r.selected_by == Some(Selection::Oracle)));

    let (world, state) = run(&config(Selection::Coverage, None), false);
    let paths = prior_paths(&world, &state.train);
    let most = paths.iter().map(|p| p.features.env.len()).max().unwrap();
    let first = state.records[1].task.unwrap();
    assert_eq!(
        paths[first].features.env.len(),
        most,
        "nothing is covered yet"
    );
    assert_eq!(
        state.records[1].select_note,
        format!("{most} cells not shown before")
    );

    let (_, state) = run(&config(Selection::RoundRobin, None), false);
    // The next task in play after the one shown last, wrapping around; an accepted task leaves.
    let mut in_play = vec![true; state.train.len()];
    let mut last: Option<usize> = None;
    for r in &state.records[1..] {
        let open: Vec<usize> = (0..in_play.len()).filter(|&i| in_play[i]).collect();
        let expected = last
            .and_then(|l| open.iter().copied().find(|&i| i > l))
            .unwrap_or(open[0]);
        assert_eq!(r.task, Some(expected), "iteration {}", r.iteration);
        if r.event == orchestrator::Event::Accepted {
            in_play[expected] = false;
        }
        last = r.task;
    }
}

#[test]
fn a_pool_keeps_the_training_and_test_tasks_and_the_sampling_rules_run_over_ipc() {
    let (_, plain) = run(&config(Selection::Random, None), false);
    for rule in [Selection::MaxRegret, Selection::Disagreement] {
        let (_, state) = run(&config(rule, Some(6)), true);
        assert_eq!((&state.train, &state.test), (&plain.train, &plain.test));
        assert_eq!(state.pool.len(), 6);
        assert!(state
            .pool
            .iter()
            .all(|t| !state.test.contains(t) && !state.train.contains(t)));
        for r in &state.records[1..] {
            assert!(r.task.is_some_and(|t| t < 6), "{r:?}");
            assert_eq!(r.samples, 6, "{r:?}");
            let (spread, prior) = (r.sample_spread.unwrap(), r.sample_prior_spread.unwrap());
            assert!(spread > 0.0 && spread <= prior + 1e-9, "{r:?}");
            // the rule chose, or fell back to random and said why
            match r.selected_by {
                Some(Selection::Disagreement) if rule == Selection::Disagreement => {
                    // how many of the 6 samples prefer another path to the chosen task's
                    let n: usize = r
                        .select_note
                        .strip_suffix(" samples prefer another path")
                        .and_then(|n| n.parse().ok())
                        .unwrap_or_else(|| panic!("{r:?}"));
                    assert!((1..=6).contains(&n), "{r:?}");
                }
                Some(s) if s == rule => {}
                Some(Selection::Random) => assert!(r.select_note.starts_with("fallback"), "{r:?}"),
                other => panic!("selected by {other:?}"),
            }
            assert!(r.select_ms > 0.0);
        }
        // the training tasks are never shown, so none was dropped
        assert!(state.in_play.iter().all(|&p| p));
        // the planner process chooses as the planner in-process does (max-regret's pruned
        // batch depends on the request alone)
        let (_, local) = run(&config(rule, Some(6)), false);
        let chosen = |s: &TrialState| -> Vec<_> {
            s.records
                .iter()
                .map(|r| (r.task, r.select_note.clone()))
                .collect()
        };
        assert_eq!(chosen(&state), chosen(&local), "{rule:?}");
    }
    // The default rule: random.
    assert!(plain.records[1..]
        .iter()
        .all(|r| r.selected_by == Some(Selection::Random) && r.samples == 0));
}

#[test]
fn bad_selection_flags_exit_2_saying_why() {
    for (args, needle) in [
        (
            vec!["--select", "best"],
            "possible values: random, round-robin, disagreement, max-regret, coverage, oracle",
        ),
        (
            vec!["--select", "oracle", "--user-cmd", "python3 my_user.py"],
            "has none",
        ),
        (vec!["--query-pool", "0"], "--query-pool 0"),
        (vec!["--query-pool", "-3"], "-3"),
        (vec!["--samples", "0"], "--samples 0"),
    ] {
        let out = lfc_tests::orchestrator()
            .args(["run", "--in-process", "--iterations", "1"])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    // An old configuration without the new fields still loads: random, no pool, 32 samples.
    let old = r#"{"map":"campus","downsample":1,"iterations":20,"train":10,"test":20,
        "constraints":25,"lambda":0.5,"margin":{"Absolute":3.0},"method":"dual",
        "user":{"Simulated":"optimal"},"preferences":null,"seed":1,"timeout_s":30.0,
        "max_rejections":5,"save_weights":"final"}"#;
    let c: TrialConfig = serde_json::from_str(old).unwrap();
    assert_eq!(
        (c.select, c.query_pool, c.samples),
        (Selection::Random, None, 32)
    );
    assert_eq!(c.user, UserSpec::Simulated(user_sim::UserKind::Optimal));
}
