//! A child that dies mid-run is reported promptly, naming it and its exit status.

use std::time::{Duration, Instant};

use orchestrator::Children;
use orchestrator::PlannerPort;
use orchestrator::TrialConfig;
use planner::{draw_tasks, Planner};
use rand::SeedableRng;

#[test]
fn a_killed_planner_is_reported_within_two_seconds_with_its_signal() {
    let config = TrialConfig::default();
    let (_, lattice) = lfc_tests::campus();
    let (n, m) = (lattice.cells(), lattice.primitives().len());
    let mut local = Planner::new(lattice);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let tasks = draw_tasks(&mut local, &mut rng, 3, &[]).unwrap();
    let mut children = Children::start(&config, n, m).unwrap();
    let run = children.run.clone();
    let (w, u) = (vec![1.0; n], vec![1.0; m]);
    children.planner.plan(&w, &u, &tasks).unwrap();
    let [planner_pid, _, _] = children.pids();
    // SAFETY: sending a signal to our own child process by pid.
    assert_eq!(unsafe { libc::kill(planner_pid as i32, libc::SIGKILL) }, 0);
    let t = Instant::now();
    let err = children.planner.plan(&w, &u, &tasks).unwrap_err();
    let took = t.elapsed();
    let text = format!("{err:#}");
    assert!(took < Duration::from_secs(2), "reported after {took:?}");
    assert!(
        text.contains("planner") && text.contains("SIGKILL"),
        "{text}"
    );
    assert!(
        err.chain().any(|c| c.is::<orchestrator::ProcessError>()),
        "exit code 3 expected: {text}"
    );
    drop(children);
    assert!(
        lfc_shared::run_files(&run).is_empty(),
        "{:?}",
        lfc_shared::run_files(&run)
    );
}
