//! Soak: a long experiment and many runs at once leave nothing behind and do not grow. 1,000
//! trials in one `experiment` (the exp2 preset, 500 trials per arm, short trials); the
//! orchestrator's open file descriptors, resident memory and the run's entries in `/dev/shm`
//! are sampled while it runs and compared between the first and the last hundred trials. Then 8
//! `run`s at once. The figures are printed (`cargo test --release -p lfc-tests --test soak --
//! --nocapture` shows them).

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use lfc_tests::orchestrator;

fn count_dir(path: impl AsRef<Path>) -> usize {
    std::fs::read_dir(path).map(|d| d.count()).unwrap_or(0)
}

/// Entries of `/dev/shm` of the runs of the orchestrator with `pid` (its run ids start with
/// its pid in hex).
fn shm_entries_of(pid: u32) -> usize {
    let prefix = format!("lfc.{pid:x}-");
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                .count()
        })
        .unwrap_or(0)
}

fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// One sample while the experiment runs.
#[derive(Debug, Clone, Copy)]
struct Sample {
    trials_started: usize,
    fds: usize,
    rss_kib: u64,
    shm: usize,
}

/// The largest of each figure over the samples whose trial count lies in `range`.
fn peak(samples: &[Sample], range: std::ops::Range<usize>) -> (usize, u64, usize, usize) {
    let inside: Vec<&Sample> = samples
        .iter()
        .filter(|s| range.contains(&s.trials_started))
        .collect();
    (
        inside.iter().map(|s| s.fds).max().unwrap_or(0),
        inside.iter().map(|s| s.rss_kib).max().unwrap_or(0),
        inside.iter().map(|s| s.shm).max().unwrap_or(0),
        inside.len(),
    )
}

#[test]
#[ignore = "long: 1,000 trials and 8 parallel runs; run with --include-ignored"]
fn a_thousand_trials_and_eight_parallel_runs_leak_nothing() {
    let dir = lfc_tests::fresh_dir("soak", "exp2");
    let out = dir.join("out");
    let started = Instant::now();
    let mut child = orchestrator()
        .args([
            "--quiet",
            "experiment",
            "--preset",
            "exp2",
            "--trials",
            "500",
        ])
        .args(["--iterations", "3", "--test", "2", "--jobs", "2", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start the experiment");
    let pid = child.id();
    let mut samples = Vec::new();
    let status = loop {
        if let Some(st) = child.try_wait().expect("wait") {
            break st;
        }
        let fds = count_dir(format!("/proc/{pid}/fd"));
        if let Some(rss_kib) = rss_kib(pid) {
            samples.push(Sample {
                trials_started: count_dir(out.join("state")),
                fds,
                rss_kib,
                shm: shm_entries_of(pid),
            });
        }
        if started.elapsed() > Duration::from_secs(900) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the soak experiment took over 15 minutes");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let wall = started.elapsed();
    assert!(status.success(), "the experiment failed: {status}");
    assert_eq!(count_dir(out.join("state")), 1000, "1,000 trials");
    let first = peak(&samples, 0..100);
    let last = peak(&samples, 900..1000);
    println!(
        "soak: 1,000 trials in {:.0} s, {} samples; first / last hundred trials: open fds {} / {}, resident memory {} / {} KiB, /dev/shm entries {} / {} ({} / {} samples)",
        wall.as_secs_f64(),
        samples.len(),
        first.0,
        last.0,
        first.1,
        last.1,
        first.2,
        last.2,
        first.3,
        last.3
    );
    assert!(
        first.3 >= 5 && last.3 >= 5,
        "too few samples: {first:?} {last:?}"
    );
    // Peaks over a window vary with where the two trials in flight are; a leak of one file,
    // one mapping or one kilobyte a trial would add hundreds over the 900 trials between.
    assert!(
        last.0 <= first.0 + 16,
        "open fds grew: {first:?} → {last:?}"
    );
    assert!(
        last.1 <= first.1 + first.1 / 10 + 2048,
        "resident memory grew: {first:?} → {last:?}"
    );
    assert!(
        last.2 <= first.2 + 8,
        "/dev/shm entries grew: {first:?} → {last:?}"
    );
    assert_eq!(
        shm_entries_of(pid),
        0,
        "the experiment left files in /dev/shm"
    );

    // Eight runs at once, each with its own processes: all finish, nothing is left.
    let t = Instant::now();
    let runs: Vec<_> = (0..8)
        .map(|i| {
            orchestrator()
                .args([
                    "--quiet",
                    "run",
                    "--iterations",
                    "6",
                    "--train",
                    "4",
                    "--test",
                    "4",
                ])
                .args(["--seed", &(100 + i).to_string(), "--out"])
                .arg(dir.join(format!("run{i}")))
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("start a run")
        })
        .collect();
    let pids: Vec<u32> = runs.iter().map(|c| c.id()).collect();
    for (i, c) in runs.into_iter().enumerate() {
        let o = c.wait_with_output().expect("wait for a run");
        assert!(
            o.status.success(),
            "run {i}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(dir.join(format!("run{i}/summary.json")).exists());
    }
    let left: usize = pids.iter().map(|&p| shm_entries_of(p)).sum();
    println!(
        "soak: 8 runs at once finished in {:.1} s; /dev/shm entries left {left}",
        t.elapsed().as_secs_f64()
    );
    assert_eq!(left, 0, "parallel runs left files in /dev/shm");
    // 1,000 trials' results are about 100 MB: a passing run does not keep them.
    let _ = std::fs::remove_dir_all(&dir);
}
