//! Runs with primitive files, and what they give back: a trial with the Nav2 `diff` set
//! records its primitives and resumes with them; its learned weights exported for Nav2 load
//! back with this project's own ROS loader and equal the learned weights within the
//! quantisation step; and the paper's set gives the numbers it gave before primitive files
//! existed, bit for bit.

use std::path::{Path, PathBuf};

use lfc_tests::quiet_run as orchestrator;
use planner::CostMap;

fn ok(args: &[&str]) {
    let out = orchestrator(args);
    assert!(
        out.status.success(),
        "orchestrator {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).expect("read")).expect("json")
}

fn nav2_diff() -> Option<PathBuf> {
    lfc_tests::needs::shared_primitives("nav2_diff_r0.5_res0.05.json")
}

#[test]
fn a_nav2_run_records_its_primitives_and_exports_weights_nav2_loads() {
    let Some(file) = nav2_diff() else { return };
    let file = file.to_string_lossy().into_owned();
    let dir = lfc_tests::fresh_dir("primitive-runs", "nav2");
    let out = dir.join("run");
    let o = out.to_string_lossy().into_owned();
    let small = [
        "--iterations",
        "3",
        "--train",
        "3",
        "--test",
        "2",
        "--seed",
        "4",
    ];
    let mut args = vec!["run", "--in-process", "--primitives", &file, "--out", &o];
    args.extend(small);
    ok(&args);
    let config = json(&out.join("config.json"));
    assert_eq!(config["config"]["primitives"], serde_json::json!(file));
    let learned = json(&out.join("weights/run-run-0/learned_weights.json"));
    let classes = learned["primitives"].as_array().expect("classes");
    assert_eq!(classes.len(), 9, "the diff set's nine motion classes");
    assert!(classes.iter().any(|c| c["turn"] == "in_place"));

    // Nav2 export: the map loads back with planner's ROS loader, values within one step.
    let nav = dir.join("nav2");
    ok(&["export", &o, "--nav2", &nav.to_string_lossy()]);
    let t = nav.join("run-run-0");
    let ros = planner::load_ros_map(&t.join("costmap.yaml")).expect("the exported map loads");
    assert_eq!(ros.yaml.resolution, 0.05, "the primitive file's cells");
    let map = CostMap::campus();
    assert_eq!(
        (ros.grid.width, ros.grid.height),
        (map.width(), map.height())
    );
    let w = user_sim::read_grid_file(
        &out.join("weights/run-run-0/learned_weights.csv"),
        map.width(),
        map.height(),
    )
    .expect("learned weights");
    let mapping = std::fs::read_to_string(t.join("mapping.yaml")).expect("mapping.yaml");
    let scale: f64 = mapping
        .lines()
        .find_map(|l| l.strip_prefix("scale: "))
        .and_then(|s| s.parse().ok())
        .expect("scale");
    let step = 1.0 / scale;
    let mut above_prior = 0;
    for (j, &wj) in w.iter().enumerate() {
        let cost = ros.occupancy[j] * 100.0;
        if map.is_obstacle(j) {
            assert_eq!(cost, 100.0, "cell {j}: an obstacle is lethal");
            continue;
        }
        let back = 1.0 + cost / scale;
        assert!(
            (back - wj.max(1.0)).abs() <= 0.5 * step + 1e-12,
            "cell {j}: learned {wj}, exported {cost} → {back} (step {step})"
        );
        above_prior += usize::from(wj > 1.0 + step);
    }
    assert!(above_prior > 0, "some learned weights lie above the prior");
    let smac = std::fs::read_to_string(t.join("smac_planner.yaml")).expect("smac_planner.yaml");
    for key in [
        "non_straight_penalty:",
        "change_penalty:",
        "reverse_penalty:",
        "rotation_penalty:",
        "lfc_motion_weights:",
        "in place left 1",
    ] {
        assert!(smac.contains(key), "{key} missing:\n{smac}");
    }
    // the primitive file travels with the export, named relatively, or by the robot's path
    let name = "nav2_diff_r0.5_res0.05.json";
    assert!(
        smac.contains(&format!("lattice_filepath: \"{name}\"")),
        "{smac}"
    );
    assert_eq!(
        std::fs::read(t.join(name)).expect("the copied primitive file"),
        std::fs::read(&file).expect("the primitive file")
    );
    let robot = dir.join("nav2-robot");
    ok(&[
        "export",
        &o,
        "--nav2",
        &robot.to_string_lossy(),
        "--lattice-path",
        "/opt/robot/lattice.json",
    ]);
    let smac = std::fs::read_to_string(robot.join("run-run-0/smac_planner.yaml"))
        .expect("smac_planner.yaml");
    assert!(
        smac.contains("lattice_filepath: \"/opt/robot/lattice.json\""),
        "{smac}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_with_a_primitive_file_resumes_with_it() {
    let Some(file) = nav2_diff() else { return };
    let file = file.to_string_lossy().into_owned();
    let dir = lfc_tests::fresh_dir("primitive-runs", "resume");
    let whole = dir.join("whole").to_string_lossy().into_owned();
    let cut = dir.join("cut").to_string_lossy().into_owned();
    let base = [
        "--train",
        "3",
        "--test",
        "2",
        "--seed",
        "5",
        "--primitives",
        &file,
    ];
    let mut a = vec!["run", "--iterations", "4", "--out", &whole];
    a.extend(base);
    ok(&a);
    // two iterations, then the saved state's configuration (its primitives) continues to four
    let mut b = vec!["run", "--iterations", "2", "--out", &cut];
    b.extend(base);
    ok(&b);
    let state = dir.join("cut/state/run-run-0.bin");
    let mut saved = orchestrator::load_state_file(&state).expect("state");
    assert_eq!(
        saved.config.primitives,
        planner::PrimitiveChoice::File(file.clone().into())
    );
    saved.config.iterations = 4;
    let out = orchestrator::OutDir::create(&dir.join("cut")).expect("out");
    out.save_state(&orchestrator::cli::run::run_key(), &saved)
        .expect("save");
    drop(out); // release the folder's lock
    ok(&["run", "--resume", &cut]);
    // the resumed trial ran on the file's lattice: its nine motion classes, iterations 0..4
    let learned = json(&dir.join("cut/weights/run-run-0/learned_weights.json"));
    assert_eq!(learned["primitives"].as_array().map(Vec::len), Some(9));
    let rows = |d: &str| -> Vec<String> {
        std::fs::read_to_string(Path::new(d).join("iterations.csv"))
            .expect("iterations.csv")
            .lines()
            .map(|l| l.split(',').take(8).collect::<Vec<_>>().join(","))
            .collect()
    };
    let (w, c) = (rows(&whole), rows(&cut));
    assert_eq!(c.len(), 1 + 5, "header and iterations 0..4");
    assert_eq!(
        w[..4],
        c[..4],
        "the first iterations as the uninterrupted run's"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_papers_set_gives_the_numbers_it_gave_before() {
    let dir = lfc_tests::fresh_dir("primitive-runs", "paper");
    let o = dir.join("run").to_string_lossy().into_owned();
    ok(&["run", "--in-process", "--out", &o]);
    let s = json(&dir.join("run/summary.json"));
    // The figures of the default run on campus, pinned: any change to what the paper's set
    // computes moves them.
    assert_eq!(s["final_train_error"].as_f64(), Some(0.0918697823187711));
    assert_eq!(s["final_test_error"].as_f64(), Some(0.07235251206309747));
    assert_eq!(
        s["cell_weight_correlation"].as_f64(),
        Some(0.3928038630114063)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
