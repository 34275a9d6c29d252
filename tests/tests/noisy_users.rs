//! The users who are not perfect and the soft update over the real processes: each
//! noisy user with `--slack` runs a trial over iceoryx2 that ends exactly where the same trial
//! in process does (so `--beta`, `--p` and `--slack` reach the user and learner processes), the
//! hard QP keeps the weights when a mistaken user's corrections contradict each other, and bad
//! values of the new flags exit with code 2 naming the flag.

use std::process::Command;

use orchestrator::{find_binary, run_in_process, run_over_ipc, start_state, World};
use orchestrator::{Event, TrialConfig, TrialKey, UserSpec};
use user_sim::{NoiseParams, UserKind};

fn key() -> TrialKey {
    TrialKey {
        experiment: "test".into(),
        arm: "noisy".into(),
        trial: 0,
    }
}

fn config(user: UserKind, noise: NoiseParams, slack: learner::Slack, seed: u64) -> TrialConfig {
    TrialConfig {
        iterations: 8,
        train: 4,
        test: 4,
        user: UserSpec::Simulated(user),
        noise,
        slack,
        seed,
        ..TrialConfig::default()
    }
}

#[test]
fn noisy_users_over_ipc_match_the_in_process_trial() {
    let noise = NoiseParams { beta: 1.0, p: 0.5 };
    for (i, user) in [UserKind::Partial, UserKind::Boltzmann, UserKind::Mistaken]
        .into_iter()
        .enumerate()
    {
        let config = config(user, noise, learner::Slack::Penalty(0.3), 40 + i as u64);
        let world = World::load(&config).expect("world");
        let mut ipc = start_state(&world, &config, &key(), None, false).expect("state");
        run_over_ipc(&world, &mut ipc, &key(), None).expect("trial over IPC");
        let mut local = start_state(&world, &config, &key(), None, false).expect("state");
        run_in_process(&world, &mut local, &key(), None).expect("trial in process");
        assert_eq!(ipc.answers, local.answers, "{user}: the answers differ");
        let events = |s: &orchestrator::TrialState| -> Vec<Event> {
            s.records.iter().map(|r| r.event).collect()
        };
        assert_eq!(events(&ipc), events(&local), "{user}");
        let diff = ipc
            .w
            .iter()
            .zip(&local.w)
            .chain(ipc.u.iter().zip(&local.u))
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(diff <= 1e-12, "{user}: final weights differ by {diff:.2e}");
        assert!(
            ipc.records[1..]
                .iter()
                .filter(|r| r.task.is_some())
                .all(|r| r.assumption1.is_some()),
            "{user}: an answered iteration has no assumption1"
        );
        assert!(
            ipc.records.iter().all(|r| r.event != Event::Infeasible),
            "{user}: a soft update was infeasible"
        );
        if user == UserKind::Partial {
            assert!(ipc.records.iter().all(|r| r.assumption1 != Some(false)));
        }
    }
}

#[test]
fn the_hard_qp_keeps_the_weights_when_two_people_contradict_each_other() {
    // exp4's trial 8 of `mist0.2_hard` (seed 9): the hard QP is infeasible at iteration 11;
    // the soft update of the same trial learns from every correction
    let noise = NoiseParams { beta: 5.0, p: 0.2 };
    let hard = TrialConfig {
        iterations: 12,
        ..config(UserKind::Mistaken, noise, learner::Slack::Hard, 9)
    };
    let (train, test) = (TrialConfig::default().train, TrialConfig::default().test);
    let hard = TrialConfig {
        train,
        test,
        ..hard
    };
    let world = World::load(&hard).expect("world");
    let mut state = start_state(&world, &hard, &key(), None, false).expect("state");
    run_in_process(&world, &mut state, &key(), None).expect("trial");
    let at = state
        .records
        .iter()
        .position(|r| r.event == Event::Infeasible)
        .expect("an infeasible update in exp4's trial");
    assert_eq!(
        state.records[at].corrections,
        state.records[at - 1].corrections,
        "the infeasible correction was not kept"
    );
    assert!(state.records[at].detail.starts_with("weights kept"));
    let soft = TrialConfig {
        slack: learner::Slack::Penalty(1.0),
        ..hard
    };
    let mut s = start_state(&world, &soft, &key(), None, false).expect("state");
    run_in_process(&world, &mut s, &key(), None).expect("trial");
    assert!(s.records.iter().all(|r| r.event != Event::Infeasible));
    assert!(s.pairs.len() > state.pairs.len());
}

#[test]
fn bad_noise_and_slack_flags_exit_2_naming_the_flag() {
    let orchestrator = find_binary("orchestrator").expect("orchestrator binary");
    let dir = lfc_tests::fresh_dir("noisy", "flags");
    for (args, flag) in [
        (&["--slack", "0"][..], "--slack"),
        (&["--slack=-1"][..], "--slack"),
        (&["--slack", "1", "--method", "naive"][..], "--slack"),
        (&["--user", "boltzmann", "--beta", "0"][..], "--beta"),
        (&["--user", "boltzmann", "--beta=-2"][..], "--beta"),
        (&["--user", "mistaken", "--p", "1.5"][..], "--p"),
        (&["--user", "mistaken", "--p=-0.1"][..], "--p"),
        (&["--beta", "5"][..], "--beta"),
        (&["--user", "boltzmann", "--p", "0.5"][..], "--p"),
        (&["--margin-loss", "0"][..], "--margin-loss"),
        (&["--margin-loss=-0.5"][..], "--margin-loss"),
        (
            &["--margin-loss", "0.2", "--epsilon", "3"][..],
            "--margin-loss",
        ),
        (&["--confidence", "adaptive"][..], "--confidence adaptive"),
        (&["--confidence", "adaptive", "--slack", "0"][..], "--slack"),
    ] {
        let out = Command::new(&orchestrator)
            .args([
                "--quiet",
                "run",
                "--in-process",
                "--iterations",
                "1",
                "--out",
            ])
            .arg(dir.join("out"))
            .args(args)
            .output()
            .expect("run orchestrator");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(flag), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(!dir.join("out/state").exists(), "{args:?} wrote results");
    }
    let user_sim = find_binary("user_sim").expect("user_sim binary");
    for (args, flag) in [(["--beta", "0"], "--beta"), (["--p", "2"], "--p")] {
        let out = Command::new(&user_sim)
            .args([
                "--run-id",
                "noisyflags",
                "--map",
                "campus",
                "--downsample",
                "1",
                "--seed",
                "1",
            ])
            .args(args)
            .output()
            .expect("run user_sim");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "user_sim {args:?}: {stderr}");
        assert!(stderr.contains(flag), "user_sim {args:?}: {stderr}");
    }
    let learner = find_binary("learner").expect("learner binary");
    for (args, flag) in [
        (&["--slack", "0"][..], "--slack"),
        (&["--margin-loss", "0"][..], "--margin-loss"),
        (&["--confidence", "adaptive"][..], "--confidence adaptive"),
    ] {
        let out = Command::new(&learner)
            .args(["--run-id", "noisyflags"])
            .args(args)
            .output()
            .expect("run learner");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "learner {args:?}: {stderr}");
        assert!(stderr.contains(flag), "learner {args:?}: {stderr}");
    }
}

#[test]
fn margin_loss_and_adaptive_confidence_over_ipc_match_the_in_process_trial() {
    // `--margin-loss` and `--confidence adaptive` reach the learner process: the trial over
    // iceoryx2 ends where the in-process one does, and both differ from the default trial
    let noise = NoiseParams { beta: 5.0, p: 0.5 };
    let base = config(UserKind::Mistaken, noise, learner::Slack::Adaptive(1.0), 44);
    let config = TrialConfig {
        margin: learner::Margin::Loss(0.2),
        ..base.clone()
    };
    let world = World::load(&config).expect("world");
    let mut ipc = start_state(&world, &config, &key(), None, false).expect("state");
    run_over_ipc(&world, &mut ipc, &key(), None).expect("trial over IPC");
    let mut local = start_state(&world, &config, &key(), None, false).expect("state");
    run_in_process(&world, &mut local, &key(), None).expect("trial in process");
    assert_eq!(ipc.answers, local.answers);
    let diff = |a: &orchestrator::TrialState, b: &orchestrator::TrialState| {
        a.w.iter()
            .zip(&b.w)
            .chain(a.u.iter().zip(&b.u))
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
    };
    assert!(diff(&ipc, &local) <= 1e-12, "{:.2e}", diff(&ipc, &local));
    for other in [
        base.clone(),
        TrialConfig {
            slack: learner::Slack::Penalty(1.0),
            ..config.clone()
        },
    ] {
        let mut s = start_state(&world, &other, &key(), None, false).expect("state");
        run_in_process(&world, &mut s, &key(), None).expect("trial");
        assert!(diff(&s, &local) > 1e-6, "the option changed nothing");
    }
}
