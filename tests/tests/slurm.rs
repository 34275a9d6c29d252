//! A real Slurm: a one-node cluster (`scripts/slurm-one-node.sh`, Debian's slurm-wlm and munge)
//! runs a small sharded experiment submitted with `experiment --slurm`: one array task is killed
//! with `scancel`, which leaves the merge job waiting and `merge` refusing; `--slurm --resume`
//! submits again, and the merged result equals the same experiment run unsharded.
//!
//! Without `sbatch` (or without root to start the cluster) the test skips with a message, except
//! under `CI=true`, where that is a failure (`.ci/run` installs the packages).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lfc_tests::needs::skip;
use lfc_tests::orchestrator;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn output(cmd: &str, args: &[&str]) -> String {
    let out = Command::new(cmd)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{cmd}: {e}"));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The one-node cluster, stopped when the test ends if the test started it.
struct Cluster {
    script: PathBuf,
    started: bool,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if self.started {
            let _ = Command::new(&self.script).arg("stop").status();
        }
    }
}

static CLUSTER: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Hold this before [`cluster`]: a test that started the cluster stops it when it ends, so the
/// tests that use it run one after the other.
fn one_cluster_test_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    CLUSTER.lock().unwrap_or_else(|p| p.into_inner())
}

fn cluster() -> Option<Cluster> {
    let script = lfc_tests::workspace_root().join("scripts/slurm-one-node.sh");
    if orchestrator::on_path("sbatch").is_none() {
        skip("sbatch is not on the PATH (apt-get install slurm-wlm munge)");
        return None;
    }
    let up = Command::new("sinfo")
        .arg("-h")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if up {
        return Some(Cluster {
            script,
            started: false,
        });
    }
    // SAFETY: geteuid reads the process's effective user id; no memory is involved.
    if unsafe { libc::geteuid() } != 0 {
        skip("starting the one-node cluster needs root");
        return None;
    }
    let status = Command::new(&script).arg("start").status();
    assert!(
        status.as_ref().is_ok_and(|s| s.success()),
        "{} start: {status:?}",
        script.display()
    );
    Some(Cluster {
        script,
        started: true,
    })
}

/// The jobs `squeue` lists of `id` (array tasks as `id_task`), with their states.
fn queued(ids: &str) -> String {
    output("squeue", &["-h", "-j", ids, "-o", "%i %T %r"])
        .trim()
        .to_string()
}

fn wait_until(what: &str, limit: Duration, mut done: impl FnMut() -> bool) {
    let started = Instant::now();
    while !done() {
        assert!(
            started.elapsed() < limit,
            "{what}: not within {limit:?}; squeue:\n{}",
            output("squeue", &[])
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Pause markers (`paused-<stem>`) in `dir`.
fn markers(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name()
                        .is_some_and(|n| n.to_string_lossy().starts_with("paused-"))
                })
                .collect()
        })
        .unwrap_or_default()
}

fn jobs(dir: &Path) -> orchestrator::SlurmJobs {
    orchestrator::read_jobs(dir).expect("slurm/jobs.json")
}

/// Two arms (λ = 0, 0.5) × 2 trials, K = 3: four (arm, trial) pairs, two per shard.
const SMALL: &str = "name: onslurm\ntrials: 2\noptions: {iterations: 3, train: 3, test: 3, seed: 60}\nsweep:\n  lambda: [0, 0.5]\n";

#[test]
#[ignore = "long: starts a one-node Slurm cluster and runs jobs on it; run with --include-ignored"]
fn a_sharded_experiment_on_slurm_survives_a_scancel_and_merges_to_the_unsharded_run() {
    let _one = one_cluster_test_at_a_time();
    let Some(_cluster) = cluster() else { return };
    let dir = lfc_tests::fresh_dir("slurm", "exp");
    let file = dir.join("small.yaml");
    std::fs::write(&file, SMALL).expect("write");
    let whole = dir.join("whole");
    let st = orchestrator()
        .args([
            "--quiet",
            "experiment",
            "--config",
            s(&file),
            "--jobs",
            "1",
            "--out",
            s(&whole),
        ])
        .stdout(Stdio::null())
        .status()
        .expect("the unsharded run");
    assert!(st.success());

    let out = dir.join("cluster");
    let submit = |resume: bool, pause: bool| {
        let mut cmd = orchestrator();
        cmd.args([
            "--quiet",
            "experiment",
            "--config",
            s(&file),
            "--slurm",
            "--shards",
            "2",
            "--jobs",
            "1",
            "--out",
            s(&out),
        ]);
        if resume {
            cmd.arg("--resume");
        }
        // sbatch hands the submitter's environment to the jobs: every trial then pauses after
        // its last iteration, before its record is written, until the test lets it go.
        if pause {
            cmd.env(orchestrator::PAUSE_ENV, "3");
        } else {
            cmd.env_remove(orchestrator::PAUSE_ENV);
        }
        let o = cmd.output().expect("submit");
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(
            o.status.success(),
            "submit: {}\n{text}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            text.contains("submitted the array job") && text.contains("orchestrator status"),
            "{text}"
        );
    };
    submit(false, true);
    let first = jobs(&out);
    let shard = |i: usize| orchestrator::shard_dir(&out, i);
    // Shard 1 is let through; shard 2 is cancelled at its first pause.
    let mut cancelled = false;
    wait_until("the array to end", Duration::from_secs(180), || {
        for m in markers(&shard(1)) {
            let _ = std::fs::remove_file(m);
        }
        if !cancelled && !markers(&shard(2)).is_empty() {
            let task = format!("{}_1", first.array_job);
            let st = Command::new("scancel").arg(&task).status();
            assert!(st.is_ok_and(|s| s.success()), "scancel {task}");
            cancelled = true;
        }
        cancelled && queued(&first.array_job).is_empty()
    });
    for m in markers(&shard(2)) {
        let _ = std::fs::remove_file(m);
    }
    // The merge job never runs after a failed array; merge by hand refuses, naming what is missing.
    let q = queued(&first.merge_job);
    assert!(q.is_empty() || q.contains("PENDING"), "merge job: {q}");
    assert!(!out.join("summary.json").exists(), "nothing merged");
    let o = orchestrator()
        .args([
            "--quiet",
            "merge",
            s(&shard(1)),
            s(&shard(2)),
            "--out",
            s(&dir.join("m")),
        ])
        .output()
        .expect("merge");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("2 of the 4")
            && err.contains("(onslurm, lambda=0, trial 1)")
            && err.contains("shard 2/2"),
        "{err}"
    );
    let status = String::from_utf8_lossy(
        &orchestrator()
            .args(["status", s(&out)])
            .output()
            .expect("status")
            .stdout,
    )
    .into_owned();
    assert!(
        status.contains("1 done")
            && status.contains("1 stopped")
            && status.contains("merged: not yet"),
        "{status}"
    );

    // Submitted again: the tasks continue their shards, and the merge runs.
    submit(true, false);
    let second = jobs(&out);
    assert_ne!(second.array_job, first.array_job);
    wait_until("the merge", Duration::from_secs(180), || {
        queued(&format!("{},{}", second.array_job, second.merge_job)).is_empty()
    });
    assert!(
        queued(&first.merge_job).is_empty(),
        "the stale merge job is cancelled"
    );
    let log = std::fs::read_to_string(out.join("slurm/merge.out")).unwrap_or_default();
    assert!(
        out.join("summary.json").exists(),
        "merged; merge.out:\n{log}"
    );
    lfc_tests::assert_merged_equals_whole(&out, &whole);
    let status = String::from_utf8_lossy(
        &orchestrator()
            .args(["status", s(&out)])
            .output()
            .expect("status")
            .stdout,
    )
    .into_owned();
    assert!(
        status.contains("2 done") && status.contains("merged: yes"),
        "{status}"
    );
}

/// A Slurm controller that cannot be reached (the real `sbatch`, pointed at a port nothing
/// listens on): Slurm's own message and exit code 3, a fault of the cluster, not of the program.
#[test]
#[ignore = "long: sbatch retries a controller that is down for about ten seconds; run with --include-ignored"]
fn a_slurm_controller_that_is_down_gives_slurms_message_and_exit_code_3() {
    if orchestrator::on_path("sbatch").is_none() {
        skip("sbatch is not on the PATH (apt-get install slurm-wlm munge)");
        return;
    }
    let dir = lfc_tests::fresh_dir("slurm", "down");
    let conf = std::env::var_os("SLURM_CONF")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/etc/slurm/slurm.conf"));
    let Ok(text) = std::fs::read_to_string(&conf) else {
        skip(&format!("no Slurm configuration at {}", conf.display()));
        return;
    };
    let mut down: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("SlurmctldPort"))
        .map(|l| format!("{l}\n"))
        .collect();
    down.push_str("SlurmctldPort=1\n");
    let down_conf = dir.join("slurm.conf");
    std::fs::write(&down_conf, down).expect("write the configuration");
    let file = dir.join("small.yaml");
    std::fs::write(
        &file,
        "name: down\ntrials: 1\noptions:\n  iterations: 1\nsweep:\n  lambda: [0, 0.5]\n",
    )
    .expect("write the experiment");
    let out = lfc_tests::orchestrator()
        .args([
            "experiment",
            "--config",
            s(&file),
            "--slurm",
            "--shards",
            "2",
        ])
        .arg("--out")
        .arg(dir.join("out"))
        .env("SLURM_CONF", &down_conf)
        .output()
        .expect("run orchestrator");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.contains("sbatch") && last.contains("Unable to contact slurm controller"),
        "{last}"
    );
}

/// The jobs' resources reach Slurm (`--time` and an extra `--sbatch-arg` as `scontrol` shows
/// the submitted job), and an option sbatch does not know is refused with its message, exit
/// code 2, nothing submitted.
#[test]
#[ignore = "long: starts a one-node Slurm cluster and submits jobs to it; run with --include-ignored"]
fn slurm_options_reach_the_job_and_one_sbatch_refuses_submits_nothing() {
    let _one = one_cluster_test_at_a_time();
    let Some(_cluster) = cluster() else { return };
    let dir = lfc_tests::fresh_dir("slurm", "options");
    let file = dir.join("small.yaml");
    std::fs::write(&file, SMALL).expect("write");
    let submit = |out: &Path, extra: &[&str]| {
        orchestrator()
            .args([
                "experiment",
                "--config",
                s(&file),
                "--slurm",
                "--shards",
                "1",
            ])
            .args(extra)
            .arg("--out")
            .arg(out)
            .output()
            .expect("run orchestrator")
    };
    let refused = dir.join("refused");
    let o = submit(&refused, &["--sbatch-arg=--no-such-option=1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.contains("nothing was submitted")
            && last.contains("unrecognized option '--no-such-option=1'"),
        "{last}"
    );
    assert!(
        orchestrator::read_jobs(&refused).is_none(),
        "nothing submitted"
    );
    let taken = dir.join("taken");
    let o = submit(&taken, &["--time", "5", "--sbatch-arg=--comment=lfc-check"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = jobs(&taken);
    let shown = output("scontrol", &["show", "job", &j.array_job]);
    let _ = Command::new("scancel")
        .args([&j.array_job, &j.merge_job])
        .status();
    assert!(
        shown.contains("TimeLimit=00:05:00") && shown.contains("Comment=lfc-check"),
        "{shown}"
    );
}
