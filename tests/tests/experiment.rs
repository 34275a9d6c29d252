//! Experiments are reproducible (the same numbers with one or two trials at a time), figures are
//! drawn from saved results, and a user process given by command line runs a whole trial.

use orchestrator::OutDir;
use orchestrator::{preset as preset_with, run_experiment, summarise, Experiment, RunOptions};
use orchestrator::{run_over_ipc, start_state, World};
use orchestrator::{TrialConfig, UserSpec};

/// A preset with the shared options these tests use (K = 4, 4 test tasks, trial 0's seed 21).
fn preset(name: &str, trials: usize) -> Experiment {
    let given = serde_yaml_ng::from_str("{iterations: 4, test: 4, seed: 21}").unwrap();
    let mut exp = preset_with(name, &given).unwrap().remove(0);
    exp.trials = trials;
    exp
}

fn temp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("lfc-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn one_or_two_jobs_give_the_same_numbers() {
    let mut exp = preset("exp2", 3);
    for arm in &mut exp.arms {
        arm.config.train = 3;
    }
    let mut curves = Vec::new();
    for jobs in [1, 2] {
        let dir = temp(&format!("jobs{jobs}"));
        let out = OutDir::create(&dir).unwrap();
        let opts = RunOptions {
            jobs,
            only: None,
            in_process: false,
            resume: false,
            progress: false,
        };
        let states = run_experiment(&exp, &out, &opts).unwrap();
        let s: Vec<_> = exp
            .arms
            .iter()
            .zip(&states)
            .map(|(a, s)| summarise("exp2", a, s))
            .collect();
        curves.push(
            s.iter()
                .map(|a| {
                    (
                        a.train_curve_median.clone(),
                        a.test_curve_median.clone(),
                        a.share_train_zero,
                        a.motion_order_right_share,
                        a.trial_weights.clone(),
                    )
                })
                .collect::<Vec<_>>(),
        );
        // each trial's weights are compared with the hidden ones and written beside them
        for a in &s {
            assert_eq!(a.trial_weights.len(), 3, "{}", a.arm);
            assert!(a
                .trial_weights
                .iter()
                .all(|t| t.comparison.cells_compared > 0));
            for t in 0..3 {
                for f in [
                    "learned_weights.csv",
                    "learned_weights.json",
                    "hidden_weights.csv",
                ] {
                    let p = dir.join(format!("weights/exp2-{}-{t}/{f}", a.arm));
                    assert!(p.is_file(), "{} missing", p.display());
                }
            }
        }
        assert_eq!(
            s[0].motion_order_right_share,
            Some(0.0),
            "the naive update leaves the motion weights at the prior"
        );
        let csv = std::fs::read_to_string(dir.join("iterations.csv")).unwrap();
        assert_eq!(
            csv.lines().count(),
            1 + 2 * 3 * 5,
            "header + 2 arms × 3 trials × (K + 1) rows"
        );
    }
    assert_eq!(curves[0], curves[1]);
    // the arms differ (the naive update is not the QP), so the comparison has teeth
    assert_ne!(curves[0][0], curves[0][1]);
}

#[test]
fn figures_are_drawn_from_saved_results() {
    if !std::path::Path::new(orchestrator::DEFAULT_FONT).exists()
        && std::env::var_os("LFC_FONT").is_none()
    {
        lfc_tests::needs::skip(&format!(
            "no font for figures: {} is missing and LFC_FONT is not set (apt-get install fonts-dejavu-core)",
            orchestrator::DEFAULT_FONT
        ));
        return;
    }
    let exp = preset("exp3", 2);
    let dir = temp("figures");
    let out = OutDir::create(&dir).unwrap();
    let opts = RunOptions {
        jobs: 2,
        only: None,
        in_process: true,
        resume: false,
        progress: false,
    };
    let states = run_experiment(&exp, &out, &opts).unwrap();
    let arms: Vec<_> = exp
        .arms
        .iter()
        .zip(&states)
        .map(|(a, s)| summarise("exp3", a, s))
        .collect();
    out.write_json("summary.json", &serde_json::json!({ "arms": arms }))
        .unwrap();
    let files = orchestrator::cli::plot::draw_all(&dir).unwrap();
    for name in [
        "curves_exp3.png",
        "curves_exp3.svg",
        "map_weights.png",
        "map_weights.svg",
    ] {
        let f = dir.join(name);
        assert!(files.contains(&f), "{name} not drawn: {files:?}");
        let len = std::fs::metadata(&f).unwrap().len();
        assert!(len > 10_000, "{name} is only {len} bytes");
    }
    let png = std::fs::read(dir.join("map_weights.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // The iteration axis counts whole iterations: labels `0`, `1`, …, never `2.0` (the error
    // axis has `0.0`, and stays below 1).
    let svg = std::fs::read_to_string(dir.join("curves_exp3.svg")).unwrap();
    let labels: Vec<&str> = svg
        .split("</text>")
        .filter_map(|t| t.rsplit('>').next())
        .map(str::trim)
        .collect();
    let k = exp.arms[0].config.iterations;
    for i in 0..=k {
        assert!(
            labels.contains(&i.to_string().as_str()),
            "no tick {i}: {labels:?}"
        );
        // (the error axis has its own `0.0`, and stays below 1)
        assert!(
            i == 0 || !labels.contains(&format!("{i}.0").as_str()),
            "tick {i}.0: {labels:?}"
        );
    }
}

#[test]
fn the_via_point_example_user_runs_a_whole_trial_by_command_line() {
    let Some(user) = lfc_tests::needs::example(
        "via_point_user",
        "cargo build --release -p user_sim --examples",
    ) else {
        return;
    };
    let config = TrialConfig {
        iterations: 6,
        train: 4,
        test: 4,
        user: UserSpec::Command(user.display().to_string()),
        ..TrialConfig::default()
    };
    let world = World::load(&config).unwrap();
    let key = orchestrator::TrialKey {
        experiment: "t".into(),
        arm: "via".into(),
        trial: 0,
    };
    let mut state = start_state(&world, &config, &key, None, false).unwrap();
    run_over_ipc(&world, &mut state, &key, None).unwrap();
    assert_eq!(state.records.len(), 7);
    assert!(
        state
            .records
            .iter()
            .all(|r| r.event != orchestrator::Event::Rejected),
        "{:?}",
        state.records
    );
    assert!(!state.pairs.is_empty());
    assert!(
        state.last().unwrap().train_error.is_some(),
        "the via-point user scores paths"
    );
}
