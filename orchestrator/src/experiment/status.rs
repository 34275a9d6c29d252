//! `orchestrator status DIR`: how far an experiment is, shard by shard: done, running, stopped
//! (failed or killed, with trials left) or missing (not started). A shard runs while its folder's
//! lock is held (read from `/proc/locks`, so it sees the runs of this machine; on a cluster the
//! Slurm jobs' states are asked of `squeue` as well).

use std::path::{Path, PathBuf};

use anyhow::Result;

use crate::exit::InputError;
use crate::experiment::plan::read_folder_config;
use crate::experiment::shard::{all_pairs, Shard};
use crate::experiment::slurm::{read_jobs, shard_dir, Jobs};
use crate::experiment::{load_record, trial_key};
use crate::results::LOCK_FILE;

/// Where one shard (or one whole run) stands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum State {
    /// Every trial of its share is finished.
    Done,
    /// Its folder is held by a running orchestrator.
    Running,
    /// Not running, with trials left: it failed or was stopped (`--resume` continues it).
    Stopped,
    /// Its folder holds no experiment yet.
    Missing,
}

/// One folder's line of the status.
#[derive(Debug, Clone)]
pub struct FolderStatus {
    /// The folder.
    pub dir: PathBuf,
    /// The shard it is (or is to be).
    pub shard: Option<Shard>,
    /// Where it stands.
    pub state: State,
    /// Its finished trials (of a run folder: its iterations).
    pub done: usize,
    /// Its trials in all (0 when missing; of a run folder: its iterations).
    pub total: usize,
    /// Whether the folder is a single trial's (`orchestrator run`), counted in iterations.
    pub run: bool,
}

/// The status of the experiment in `dir`: a folder `--slurm` wrote (its shards), or one
/// experiment or shard folder.
pub fn status(dir: &Path) -> Result<(Vec<FolderStatus>, Option<Jobs>)> {
    let jobs = read_jobs(dir);
    if let Some(jobs) = &jobs {
        let mut all = Vec::new();
        for i in 1..=jobs.shards {
            let shard = Shard {
                index: i,
                count: jobs.shards,
            };
            all.push(folder_status(&shard_dir(dir, i), Some(shard))?);
        }
        return Ok((all, Some(jobs.clone())));
    }
    if !dir.join("config.json").is_file() {
        return Err(InputError(format!(
            "{}: no experiment here (no config.json, no slurm/jobs.json)",
            dir.display()
        ))
        .into());
    }
    Ok((vec![folder_status(dir, None)?], None))
}

/// Where the folder `dir` stands (`expected`: the shard it should hold).
pub fn folder_status(dir: &Path, expected: Option<Shard>) -> Result<FolderStatus> {
    let missing = FolderStatus {
        dir: dir.to_path_buf(),
        shard: expected,
        state: State::Missing,
        done: 0,
        total: 0,
        run: false,
    };
    let Some(config) = read_folder_config(dir)? else {
        return Ok(missing);
    };
    let Some(plan) = config.experiments else {
        return run_status(dir);
    };
    let experiments = plan.experiments();
    let mut total = 0;
    let mut done = 0;
    for (n, (e, a, t)) in all_pairs(&experiments).into_iter().enumerate() {
        if config.shard.is_some_and(|s| !s.owns(n)) {
            continue;
        }
        total += 1;
        if load_record(dir, &trial_key(&experiments[e], a, t))?.is_some() {
            done += 1;
        }
    }
    let state = if is_locked(&dir.join(LOCK_FILE)) {
        State::Running
    } else if done == total {
        State::Done
    } else {
        State::Stopped
    };
    Ok(FolderStatus {
        dir: dir.to_path_buf(),
        shard: config.shard.or(expected),
        state,
        done,
        total,
        run: false,
    })
}

/// Where a folder of `orchestrator run` stands: its iterations done of its `--iterations`.
fn run_status(dir: &Path) -> Result<FolderStatus> {
    let key = crate::results::TrialKey::of_run();
    let path = dir.join("state").join(format!("{}.bin", key.stem()));
    let not_a_run = || {
        InputError(format!(
            "{}: neither an experiment folder (no recorded plan) nor a run folder ({} is missing)",
            dir.display(),
            path.display()
        ))
    };
    if !path.is_file() {
        return Err(not_a_run().into());
    }
    let state = crate::results::load_state_file(&path)?;
    let done = state.records.len().saturating_sub(1);
    let total = state.config.iterations;
    let state = if is_locked(&dir.join(LOCK_FILE)) {
        State::Running
    } else if done >= total {
        State::Done
    } else {
        State::Stopped
    };
    Ok(FolderStatus {
        dir: dir.to_path_buf(),
        shard: None,
        state,
        done,
        total,
        run: true,
    })
}

/// Whether some process of this machine holds a `flock` on `path` (from `/proc/locks`: the lock
/// is not touched, so a run starting meanwhile is never refused because of it).
pub fn is_locked(path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    let Ok(meta) = std::fs::metadata(path) else {
        return false;
    };
    let Ok(locks) = std::fs::read_to_string("/proc/locks") else {
        return false;
    };
    let dev = meta.dev();
    // The kernel's major:minor split of a device number (glibc's gnu_dev_major/minor).
    let major = ((dev >> 8) & 0xfff) | ((dev >> 32) & !0xfff);
    let minor = (dev & 0xff) | ((dev >> 12) & !0xff);
    let want = format!("{major:02x}:{minor:02x}:{}", meta.ino());
    locks
        .lines()
        .any(|l| l.contains("FLOCK") && l.split_whitespace().any(|f| f == want))
}

/// What `squeue` says of the jobs (`id state` lines), if it is there and knows them.
pub fn squeue(jobs: &Jobs) -> Option<String> {
    let squeue = crate::experiment::slurm::on_path("squeue")?;
    let out = std::process::Command::new(squeue)
        .args([
            "-h",
            "-j",
            &format!("{},{}", jobs.array_job, jobs.merge_job),
            "-o",
            "%i %T %r",
        ])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// Print the status of `dir`.
pub fn print(dir: &Path) -> Result<()> {
    let (folders, jobs) = status(dir)?;
    for f in &folders {
        let what = match f.shard {
            Some(s) => format!("shard {s}"),
            None if f.run => "run".to_string(),
            None => "experiment".to_string(),
        };
        let unit = if f.run { "iterations" } else { "trials" };
        let state = match f.state {
            State::Done => format!("done, {} of {} {unit}", f.done, f.total),
            State::Running => format!("running, {} of {} {unit} finished", f.done, f.total),
            State::Stopped => format!(
                "stopped with {} of {} {unit} finished (failed or killed; --resume continues it)",
                f.done, f.total
            ),
            State::Missing => "missing (not started)".to_string(),
        };
        crate::outln!("{what:<12} {state:<40} {}", f.dir.display())?;
    }
    let count = |s: State| folders.iter().filter(|f| f.state == s).count();
    crate::outln!(
        "{} done, {} running, {} stopped, {} missing",
        count(State::Done),
        count(State::Running),
        count(State::Stopped),
        count(State::Missing)
    )?;
    if let Some(jobs) = &jobs {
        crate::outln!(
            "Slurm: array job {}, merge job {}{}",
            jobs.array_job,
            jobs.merge_job,
            match squeue(jobs) {
                Some(q) if !q.is_empty() => format!("; squeue:\n{q}"),
                Some(_) => "; neither is queued or running any more".to_string(),
                None => String::new(),
            }
        )?;
        let merged = dir.join("summary.json").is_file();
        crate::outln!(
            "merged: {}",
            if merged {
                format!("yes, {}", dir.join("summary.json").display())
            } else {
                "not yet".into()
            }
        )?;
    }
    Ok(())
}
