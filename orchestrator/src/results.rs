//! Results on disk: `config.json`, `iterations.csv` (appended and flushed as iterations end),
//! each trial's state after every iteration (bincode), so a run can be resumed, and any text
//! file (the weight files of `crate::weights`). `docs/RESULTS.md` describes every file.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::exit::InputError;
use crate::trial::{IterationRecord, RecordedAnswer, TrialState};

/// The columns of `iterations.csv`.
pub const CSV_HEADER: &str = "experiment,arm,trial,iteration,task,event,train_error,test_error,corrections,dropped_regressed,solver_ms,planner_ms,user_ms,ipc_ms,total_ms,detail";

/// Which trial a record belongs to.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TrialKey {
    /// Experiment name (`run` for a single trial).
    pub experiment: String,
    /// Arm of the experiment.
    pub arm: String,
    /// Trial number within the arm.
    pub trial: usize,
}

impl TrialKey {
    /// File name stem of this trial's state.
    pub fn stem(&self) -> String {
        format!("{}-{}-{}", self.experiment, self.arm, self.trial)
    }
}

/// One CSV line for a record.
pub fn csv_line(key: &TrialKey, r: &IterationRecord) -> String {
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.9}")).unwrap_or_default();
    let detail = r.detail.replace('"', "'");
    format!(
        "{},{},{},{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{:.4},{:.4},\"{}\"",
        key.experiment,
        key.arm,
        key.trial,
        r.iteration,
        r.task.map(|t| t.to_string()).unwrap_or_default(),
        r.event,
        opt(r.train_error),
        opt(r.test_error),
        r.corrections,
        r.dropped_regressed,
        r.solver_ms,
        r.planner_ms,
        r.user_ms,
        r.ipc_ms,
        r.total_ms,
        detail
    )
}

/// An output folder.
#[derive(Debug, Clone)]
pub struct OutDir {
    root: PathBuf,
}

impl OutDir {
    /// Create (or reuse) the folder.
    pub fn create(root: &Path) -> Result<Self> {
        std::fs::create_dir_all(root.join("state"))
            .with_context(|| format!("creating {}", root.join("state").display()))?;
        Ok(Self {
            root: root.to_path_buf(),
        })
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Write a JSON file in the folder (atomically: to a temporary name, then renamed).
    pub fn write_json<T: serde::Serialize>(&self, name: &str, value: &T) -> Result<()> {
        let text = serde_json::to_string_pretty(value)?;
        self.write_text(Path::new(name), &text)
    }

    /// Write a text file at `rel` inside the folder (atomically; its folders are created).
    pub fn write_text(&self, rel: &Path, text: &str) -> Result<()> {
        let path = self.root.join(rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        atomic_write(&path, text.as_bytes())
    }

    /// The folder of a trial's weight files, relative to the results folder
    /// (`weights/<experiment>-<arm>-<trial>`; `docs/RESULTS.md`).
    pub fn weights_dir(key: &TrialKey) -> PathBuf {
        Path::new("weights").join(key.stem())
    }

    /// Append records to `iterations.csv` (with the header if the file is new) and flush.
    pub fn append_records(&self, key: &TrialKey, records: &[IterationRecord]) -> Result<()> {
        let path = self.root.join("iterations.csv");
        let new = !path.exists();
        let mut f = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .with_context(|| format!("opening {}", path.display()))?;
        let mut text = String::new();
        if new {
            text.push_str(CSV_HEADER);
            text.push('\n');
        }
        for r in records {
            text.push_str(&csv_line(key, r));
            text.push('\n');
        }
        f.write_all(text.as_bytes())
            .and_then(|_| f.flush())
            .with_context(|| format!("writing {}", path.display()))
    }

    /// The file a trial's state is saved in.
    pub fn state_path(&self, key: &TrialKey) -> PathBuf {
        self.root.join("state").join(format!("{}.bin", key.stem()))
    }

    /// The file the user's answers of a trial are written to, one JSON object a line
    /// ([`crate::trial::RecordedAnswer`]).
    pub fn answers_path(&self, key: &TrialKey) -> PathBuf {
        self.root
            .join("answers")
            .join(format!("{}.jsonl", key.stem()))
    }

    /// Write every answer of a trial so far (atomically; the file always matches the state).
    pub fn save_answers(&self, key: &TrialKey, answers: &[RecordedAnswer]) -> Result<()> {
        let path = self.answers_path(key);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let mut text = String::new();
        for a in answers {
            text.push_str(&serde_json::to_string(a)?);
            text.push('\n');
        }
        atomic_write(&path, text.as_bytes())
    }

    /// Save a trial's state (atomically).
    pub fn save_state(&self, key: &TrialKey, state: &TrialState) -> Result<()> {
        let bytes = bincode::serde::encode_to_vec(state, state_config())
            .context("encoding the trial state")?;
        atomic_write(&self.state_path(key), &bytes)
    }

    /// Load a trial's saved state, if there is one; a corrupt file is bad input naming it.
    pub fn load_state(&self, key: &TrialKey) -> Result<Option<TrialState>> {
        let path = self.state_path(key);
        if !path.exists() {
            return Ok(None);
        }
        load_state_file(&path).map(Some)
    }

    /// The CSV rows already written for a trial (to drop them when its iterations are redone).
    pub fn recorded_iterations(&self, key: &TrialKey) -> Result<usize> {
        let path = self.root.join("iterations.csv");
        let Ok(f) = File::open(&path) else {
            return Ok(0);
        };
        let prefix = format!("{},{},{},", key.experiment, key.arm, key.trial);
        Ok(BufReader::new(f)
            .lines()
            .map_while(|l| l.ok())
            .filter(|l| l.starts_with(&prefix))
            .count())
    }
}

/// The bincode configuration of state files. The limit bounds what a corrupt length prefix can
/// make the decoder allocate (found by `tests/tests/fuzz_parsers.rs`: without it a damaged file
/// asked for 2.4 EB and aborted the process).
fn state_config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<{ 1 << 28 }>()
}

/// Read a saved trial state; errors name the file and say what was expected.
pub fn load_state_file(path: &Path) -> Result<TrialState> {
    let bytes = std::fs::read(path).map_err(|e| {
        InputError(format!(
            "{}: cannot read the saved trial state: {e}",
            path.display()
        ))
    })?;
    let (state, used): (TrialState, usize) =
        bincode::serde::decode_from_slice(&bytes, state_config()).map_err(|e| {
            InputError(format!(
                "{}: not a trial state written by this version of the orchestrator ({e})",
                path.display()
            ))
        })?;
    if used != bytes.len() {
        return Err(InputError(format!(
            "{}: {} trailing bytes after the trial state: the file is corrupt",
            path.display(),
            bytes.len() - used
        ))
        .into());
    }
    state.config.validate().map_err(|e| {
        InputError(format!(
            "{}: saved configuration is invalid: {e}",
            path.display()
        ))
    })?;
    Ok(state)
}

fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    {
        let mut f = File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        f.write_all(bytes)
            .and_then(|_| f.sync_data())
            .with_context(|| format!("writing {}", tmp.display()))?;
    }
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}
