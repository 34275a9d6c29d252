//! Slurm: an experiment as an array job, one shard per task, and a merge job that runs after
//! every task succeeded (`--dependency=afterok`). The scripts assume a shared filesystem: the
//! orchestrator's binaries, the experiment file and the results folder are at the same paths on
//! every node, and the tasks start in the folder `--slurm` was given in.
//!
//! Layout of the results folder `DIR`: `DIR/slurm/array.sh`, `merge.sh`, the tasks' logs
//! (`task-<id>.out`, `merge.out`), `jobs.json` (the job ids); `DIR/shards/shard-<I>` (one shard's
//! results each); and the merged results at the top of `DIR`, as one unsharded run writes them.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use crate::exit::InputError;
use crate::experiment::shard::all_pairs;
use crate::experiment::Experiment;
use crate::results::{fresh_out_dir, DEFAULT_OUT_PARENT};

/// The Slurm options of `orchestrator experiment`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SlurmArgs {
    /// Write an array-job script (one shard per task) and a merge job after it, and submit both
    /// with `sbatch` (a shared filesystem is assumed).
    #[arg(long, conflicts_with = "shard")]
    pub slurm: bool,
    /// Slurm partition of both jobs [default: the cluster's default].
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// At most K array tasks running at once (`--array=…%K`).
    #[arg(long, value_name = "K", requires = "slurm")]
    pub array_max: Option<usize>,
    /// Shards, i.e. array tasks (each runs `--jobs` trials at a time on as many CPUs).
    #[arg(long, value_name = "N", default_value_t = 4, requires = "slurm")]
    pub shards: usize,
    /// Only write the scripts (and print how to submit them).
    #[arg(long)]
    pub dry_run: bool,
    /// What both jobs ask of the cluster; over the experiment file's `slurm` section.
    #[command(flatten)]
    pub resources: SlurmResources,
}

/// What the jobs of `--slurm` ask of the cluster: as flags, and as the experiment file's
/// `slurm` section (`time: "2:00:00"`, `sbatch-args: ["--constraint=avx2"]`, …), a flag winning
/// over the file. Slurm checks them (`sbatch --test-only`) before anything is submitted.
#[derive(Debug, Clone, Default, PartialEq, clap::Args, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct SlurmResources {
    /// Time limit of each task and of the merge job (`--time`, Slurm's forms: `MM`,
    /// `HH:MM:SS`, `D-HH`, …).
    #[arg(long, value_name = "TIME", requires = "slurm")]
    #[serde(default)]
    pub time: Option<String>,
    /// Memory of each task and of the merge job (`--mem`, e.g. `4G`).
    #[arg(long, value_name = "MEM", requires = "slurm")]
    #[serde(default)]
    pub mem: Option<String>,
    /// CPUs of each task [default: `--jobs`, the trials a task runs at once].
    #[arg(long, value_name = "N", requires = "slurm")]
    #[serde(default)]
    pub cpus_per_task: Option<usize>,
    /// Account the jobs are charged to (`--account`).
    #[arg(long, value_name = "ACCOUNT", requires = "slurm")]
    #[serde(default)]
    pub account: Option<String>,
    /// Quality of service (`--qos`).
    #[arg(long, value_name = "QOS", requires = "slurm")]
    #[serde(default)]
    pub qos: Option<String>,
    /// Any other `sbatch` option, as sbatch takes it (`--sbatch-arg=--constraint=avx2`), for
    /// both jobs; repeatable, after the experiment file's.
    #[arg(
        long = "sbatch-arg",
        value_name = "ARG",
        requires = "slurm",
        allow_hyphen_values = true
    )]
    #[serde(default)]
    pub sbatch_args: Vec<String>,
}

impl SlurmResources {
    /// These flags over `file`'s: a flag given wins, the extra arguments add up.
    pub fn over(&self, file: &SlurmResources) -> SlurmResources {
        SlurmResources {
            time: self.time.clone().or_else(|| file.time.clone()),
            mem: self.mem.clone().or_else(|| file.mem.clone()),
            cpus_per_task: self.cpus_per_task.or(file.cpus_per_task),
            account: self.account.clone().or_else(|| file.account.clone()),
            qos: self.qos.clone().or_else(|| file.qos.clone()),
            sbatch_args: file
                .sbatch_args
                .iter()
                .chain(&self.sbatch_args)
                .cloned()
                .collect(),
        }
    }

    /// The `#SBATCH` lines of both jobs (not the CPUs, which differ).
    fn header_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        for (flag, value) in [
            ("time", &self.time),
            ("mem", &self.mem),
            ("account", &self.account),
            ("qos", &self.qos),
        ] {
            if let Some(v) = value {
                lines.push(format!("#SBATCH --{flag}={v}"));
            }
        }
        lines.extend(self.sbatch_args.iter().map(|a| format!("#SBATCH {a}")));
        lines
    }
}

/// The job ids of a submitted experiment (`DIR/slurm/jobs.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Jobs {
    /// The array job.
    pub array_job: String,
    /// The merge job.
    pub merge_job: String,
    /// Shards (array tasks).
    pub shards: usize,
}

/// The folder of the scripts, logs and job ids.
pub const SLURM_DIR: &str = "slurm";
/// The folder of the shards' folders.
pub const SHARDS_DIR: &str = "shards";

/// The folder of shard `i` (from 1) of a Slurm experiment in `dir`.
pub fn shard_dir(dir: &Path, i: usize) -> PathBuf {
    dir.join(SHARDS_DIR).join(format!("shard-{i}"))
}

/// Read `DIR/slurm/jobs.json`, if the folder holds a submitted experiment.
pub fn read_jobs(dir: &Path) -> Option<Jobs> {
    let text = std::fs::read_to_string(dir.join(SLURM_DIR).join("jobs.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// Where `program` is on the PATH.
pub fn on_path(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// What `experiment --slurm` submits, as the command line gives it.
#[derive(Debug, Clone)]
pub struct Submission<'a> {
    /// The Slurm flags.
    pub slurm: &'a SlurmArgs,
    /// The results folder (`--out`); a fresh one under `out/` without it.
    pub out: Option<&'a Path>,
    /// Submit the unfinished shards of an experiment submitted before (`--resume`).
    pub resume: bool,
    /// The experiment file (`--config`), copied beside the scripts; `None` for a preset.
    pub config: Option<&'a Path>,
    /// Trials each task runs at the same time (`--jobs`): the CPUs it asks for.
    pub jobs: usize,
    /// The rest of the `experiment` command line, which every task runs as given.
    pub forwarded_args: Vec<String>,
}

/// Write the scripts of `experiments` (as `args` gives them) and, unless `--dry-run`, submit
/// them; print the job ids and how to follow them.
pub fn submit(args: &Submission<'_>, experiments: &[Experiment]) -> Result<()> {
    let s = args.slurm;
    let pairs = all_pairs(experiments).len();
    if s.shards == 0 || s.shards > pairs {
        return Err(InputError(format!(
            "--shards {}: expected 1 to {pairs} (the experiment's (arm, trial) pairs)",
            s.shards
        ))
        .into());
    }
    if s.array_max == Some(0) {
        return Err(InputError("--array-max 0: expected at least 1".into()).into());
    }
    let sbatch = if s.dry_run {
        None
    } else {
        Some(on_path("sbatch").ok_or_else(|| {
            InputError(
                "--slurm: `sbatch` is not on the PATH (install Slurm's client commands, or give --dry-run to only write the scripts)".into(),
            )
        })?)
    };
    let dir = match args.out {
        Some(d) => d.to_path_buf(),
        None => fresh_out_dir(Path::new(DEFAULT_OUT_PARENT), "slurm")?,
    };
    let old = read_jobs(&dir);
    if !args.resume && (dir.join(SLURM_DIR).exists() || dir.join(SHARDS_DIR).exists()) {
        return Err(InputError(format!(
            "{} holds an experiment submitted to Slurm already: `--resume` submits its unfinished shards again, or give another --out",
            dir.display()
        ))
        .into());
    }
    let scripts = dir.join(SLURM_DIR);
    std::fs::create_dir_all(&scripts).with_context(|| format!("creating {}", scripts.display()))?;
    let dir = dir
        .canonicalize()
        .with_context(|| format!("resolving {}", dir.display()))?;
    let scripts = dir.join(SLURM_DIR);
    // Every task continues its shard's folder (`--resume`), the first time too: the folders
    // exist from the submission on.
    for i in 1..=s.shards {
        let shard = shard_dir(&dir, i);
        std::fs::create_dir_all(&shard).with_context(|| format!("creating {}", shard.display()))?;
    }
    let cwd = std::env::current_dir().context("the working directory")?;
    let exe = std::env::current_exe().context("the orchestrator's own path")?;

    // The experiment as the tasks run it: a copy of the file (a later edit of it does not change
    // a submitted experiment), or the preset, and every other flag as given.
    let mut forwarded = args.forwarded_args.clone();
    if let Some(file) = args.config {
        let copy = scripts.join("experiment.yaml");
        std::fs::copy(file, &copy)
            .map_err(|e| InputError(format!("--config {}: cannot copy it: {e}", file.display())))?;
        forwarded.push("--config".into());
        forwarded.push(copy.display().to_string());
    }
    let n = s.shards;
    // the file's section (the first experiment's, for several) under the flags
    let file_resources = experiments
        .first()
        .map(|e| e.slurm.clone())
        .unwrap_or_default();
    let resources = s.resources.over(&file_resources);
    if resources.cpus_per_task == Some(0) {
        return Err(InputError("--cpus-per-task 0: expected at least 1".into()).into());
    }
    let cpus = resources.cpus_per_task.unwrap_or(args.jobs);
    // Each submission keeps its own logs: a resubmitted task does not overwrite the first
    // one's.
    let submission = (1..)
        .find(|k| !scripts.join(format!("submission-{k}")).exists())
        .unwrap_or(1);
    let logs = scripts.join(format!("submission-{submission}"));
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let mut head = vec![
        "#!/bin/bash".to_string(),
        format!("# Array job of `orchestrator experiment`: task i runs shard i+1 of {n} into {}/shard-<i+1>.", dir.join(SHARDS_DIR).display()),
        "# It assumes a shared filesystem: the binaries, the experiment and the results folder are at".into(),
        "# the same paths on every node. Submitted again (`experiment … --slurm --resume`), each task".into(),
        "# continues its shard: only trials without a record run.".into(),
        format!("#SBATCH --job-name=lfc-{}", job_name(experiments)),
        format!("#SBATCH --array=0-{}{}", n - 1, s.array_max.map(|k| format!("%{k}")).unwrap_or_default()),
        format!("#SBATCH --cpus-per-task={cpus}"),
        format!("#SBATCH --output={}/task-%a.out", logs.display()),
    ];
    if let Some(p) = &s.partition {
        head.push(format!("#SBATCH --partition={p}"));
    }
    head.extend(resources.header_lines());
    let array = format!(
        "{}\nset -euo pipefail\ncd {}\n: \"${{SLURM_ARRAY_TASK_ID:?submit this script with sbatch, as an array job}}\"\n# The shard count is the one the experiment was split into (SLURM_ARRAY_TASK_COUNT when the\n# whole array runs; a task submitted again on its own still runs its own shard of {n}).\nN={n}\nif [ \"${{SLURM_ARRAY_TASK_COUNT:-$N}}\" != \"$N\" ]; then echo \"note: SLURM_ARRAY_TASK_COUNT is ${{SLURM_ARRAY_TASK_COUNT}}; running shard $((SLURM_ARRAY_TASK_ID + 1)) of $N\" >&2; fi\nI=$((SLURM_ARRAY_TASK_ID + 1))\nexec {} {} --shard \"$I/$N\" --out {}/shard-\"$I\" --resume\n",
        head.join("\n"),
        quote(&cwd.display().to_string()),
        quote(&exe.display().to_string()),
        forwarded.iter().map(|a| quote(a)).collect::<Vec<_>>().join(" "),
        quote(&dir.join(SHARDS_DIR).display().to_string()),
    );
    let shard_dirs: Vec<String> = (1..=n)
        .map(|i| quote(&shard_dir(&dir, i).display().to_string()))
        .collect();
    let mut merge_head = vec![
        "#!/bin/bash".to_string(),
        format!("# Merge job: after every task of the array succeeded, the {n} shards into {} (shared filesystem assumed).", dir.display()),
        format!("#SBATCH --job-name=lfc-{}-merge", job_name(experiments)),
        "#SBATCH --cpus-per-task=1".into(),
        format!("#SBATCH --output={}/merge.out", logs.display()),
    ];
    if let Some(p) = &s.partition {
        merge_head.push(format!("#SBATCH --partition={p}"));
    }
    merge_head.extend(resources.header_lines());
    let merge = format!(
        "{}\nset -euo pipefail\ncd {}\nexec {} merge {} --out {} --overwrite\n",
        merge_head.join("\n"),
        quote(&cwd.display().to_string()),
        quote(&exe.display().to_string()),
        shard_dirs.join(" "),
        quote(&dir.display().to_string()),
    );
    let array_path = scripts.join("array.sh");
    let merge_path = scripts.join("merge.sh");
    write_script(&array_path, &array)?;
    write_script(&merge_path, &merge)?;
    crate::outln!(
        "wrote {} and {}",
        array_path.display(),
        merge_path.display()
    )?;
    let Some(sbatch) = sbatch else {
        crate::outln!(
            "--dry-run: submit them with\n  ID=$(sbatch --parsable {})\n  sbatch --parsable --dependency=afterok:${{ID%%;*}} {}",
            array_path.display(),
            merge_path.display()
        )?;
        return Ok(());
    };
    // Slurm checks the jobs first: an option it refuses submits nothing.
    test_only(&sbatch, &array_path)?;
    if let Some(old) = &old {
        // The merge job of the earlier submission waits on an array that failed: it never runs.
        if let Some(scancel) = on_path("scancel") {
            let _ = Command::new(scancel).arg(&old.merge_job).status();
        }
    }
    let array_job = run_sbatch(&sbatch, &[array_path.display().to_string()])?;
    let merge_job = run_sbatch(
        &sbatch,
        &[
            format!("--dependency=afterok:{array_job}"),
            merge_path.display().to_string(),
        ],
    )?;
    let jobs = Jobs {
        array_job: array_job.clone(),
        merge_job: merge_job.clone(),
        shards: n,
    };
    std::fs::write(
        scripts.join("jobs.json"),
        serde_json::to_string_pretty(&jobs)?,
    )
    .with_context(|| format!("writing {}", scripts.join("jobs.json").display()))?;
    crate::outln!(
        "submitted the array job {array_job} ({n} shards) and the merge job {merge_job} (after every shard succeeded)\nfollow them with `orchestrator status {}` or `squeue -j {array_job},{merge_job}`; the merged results will be in {}",
        dir.display(),
        dir.display()
    )?;
    Ok(())
}

/// What a Slurm command wrote, on one line (an error is one line, `docs/FAULTS.md`).
fn one_line(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// `sbatch --test-only SCRIPT`: whether Slurm would take the job. A refusal of the job's
/// options is bad input (exit code 2), a controller that cannot be reached a fault of the
/// cluster (exit code 3); either way with Slurm's message, and nothing submitted.
fn test_only(sbatch: &Path, script: &Path) -> Result<()> {
    let out = Command::new(sbatch)
        .arg("--test-only")
        .arg(script)
        .output()
        .with_context(|| format!("running {}", sbatch.display()))?;
    if out.status.success() {
        return Ok(());
    }
    let said = one_line(&out.stderr);
    let message = format!(
        "sbatch refused the job of {} ({}), nothing was submitted: {said}",
        script.display(),
        out.status
    );
    if said.contains("Unable to contact slurm controller") {
        Err(crate::exit::ProcessError(message).into())
    } else {
        Err(InputError(message).into())
    }
}

/// `sbatch --parsable ARGS`: the job id it prints.
fn run_sbatch(sbatch: &Path, args: &[String]) -> Result<String> {
    let out = Command::new(sbatch)
        .arg("--parsable")
        .args(args)
        .output()
        .with_context(|| format!("running {}", sbatch.display()))?;
    if !out.status.success() {
        // The jobs passed `--test-only`: a refusal now is a fault of the cluster (the
        // controller went away, the queue is full), exit code 3, with Slurm's own message.
        return Err(crate::exit::ProcessError(format!(
            "sbatch {} failed ({}): {}",
            args.join(" "),
            out.status,
            one_line(&out.stderr)
        ))
        .into());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    // `--parsable` prints `id` or `id;cluster`.
    let id = text
        .trim()
        .split(';')
        .next()
        .unwrap_or_default()
        .to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(crate::exit::ProcessError(format!(
            "sbatch printed no job id: {}",
            text.trim()
        ))
        .into());
    }
    Ok(id)
}

/// A name for the jobs: the experiments' names.
fn job_name(experiments: &[Experiment]) -> String {
    experiments
        .iter()
        .map(|e| e.name.as_str())
        .collect::<Vec<_>>()
        .join("+")
}

/// `s` as one word of a POSIX shell.
fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-=+:,%".contains(c))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn write_script(path: &Path, text: &str) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755))
        .with_context(|| format!("making {} executable", path.display()))
}
