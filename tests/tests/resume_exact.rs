//! A finished trial whose `iterations` is raised and that is then resumed (as `run --resume` and
//! `experiment --resume` do: a fresh learner brought up to the saved corrections) continues
//! exactly as an uninterrupted trial of that many iterations: the same events, errors and
//! corrections, and the same final weights to the last bit.

use orchestrator::{run_in_process, start_state, Selection, TrialConfig, TrialKey, World};

fn key() -> TrialKey {
    TrialKey {
        experiment: "resume".into(),
        arm: "exact".into(),
        trial: 0,
    }
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Run `config` whole, and cut after `cut` iterations, raised to the whole count and resumed.
fn check(name: &str, config: TrialConfig, cut: usize) {
    let world = World::load(&config).expect("world");
    let mut whole = start_state(&world, &config, &key(), None, false).expect("state");
    run_in_process(&world, &mut whole, &key(), None).expect("whole run");
    let short = TrialConfig {
        iterations: cut,
        ..config.clone()
    };
    let mut resumed = start_state(&world, &short, &key(), None, false).expect("state");
    run_in_process(&world, &mut resumed, &key(), None).expect("cut run");
    assert!(resumed.finished());
    resumed.config.iterations = config.iterations;
    run_in_process(&world, &mut resumed, &key(), None).expect("resumed run");
    let outline = |s: &orchestrator::TrialState| -> Vec<_> {
        s.records
            .iter()
            .map(|r| (r.iteration, r.task, r.event, r.train_error, r.test_error))
            .collect()
    };
    assert_eq!(outline(&resumed), outline(&whole), "{name}: the records");
    assert!(
        whole.pairs.len() > cut / 2,
        "{name}: the trial learned from corrections after the cut"
    );
    assert_eq!(
        resumed.pairs.len(),
        whole.pairs.len(),
        "{name}: the corrections"
    );
    for (a, b) in resumed.pairs.iter().zip(&whole.pairs) {
        assert_eq!(
            (&a.presented, &a.corrected),
            (&b.presented, &b.corrected),
            "{name}: the paths of iteration {}",
            b.iteration
        );
        assert_eq!(
            a.presented_cost.to_bits(),
            b.presented_cost.to_bits(),
            "{name}: the presented cost of iteration {} ({} against {})",
            b.iteration,
            a.presented_cost,
            b.presented_cost
        );
        assert_eq!(a, b, "{name}: the correction of iteration {}", b.iteration);
    }
    assert_eq!(bits(&resumed.w), bits(&whole.w), "{name}: the final w");
    assert_eq!(bits(&resumed.u), bits(&whole.u), "{name}: the final u");
}

#[test]
fn raising_the_iterations_of_a_finished_trial_continues_it_exactly() {
    check(
        "the paper's set",
        TrialConfig {
            iterations: 16,
            ..TrialConfig::default()
        },
        5,
    );
    // a selection rule that samples weights (its sampler is rebuilt from the corrections too)
    check(
        "max-regret",
        TrialConfig {
            iterations: 7,
            select: Selection::MaxRegret,
            samples: 4,
            ..TrialConfig::default()
        },
        3,
    );
    // motion weights tied by direction, with a rule that samples (the tied sampler too)
    check(
        "per-direction",
        TrialConfig {
            iterations: 9,
            motion_weights: learner::MotionWeights::PerDirection,
            select: Selection::MaxRegret,
            samples: 4,
            ..TrialConfig::default()
        },
        4,
    );
    if let Some(nav2) = lfc_tests::needs::shared_primitives("nav2_diff_r0.5_res0.05.json") {
        check(
            "the Nav2 diff set",
            TrialConfig {
                iterations: 9,
                primitives: planner::PrimitiveChoice::File(nav2),
                ..TrialConfig::default()
            },
            4,
        );
    }
}
