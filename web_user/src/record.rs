//! What the person did, one JSON line per answer (`--record FILE`, which `orchestrator run
//! --user web` sets to `<out>/web/actions.jsonl`): besides the run's `answers/*.jsonl` (which
//! holds the corrected paths), this keeps how each answer was made — the via-points or the
//! stroke, the previews asked for, the time from display to submit — so a study can be
//! analysed and replayed (`docs/WEB_USER.md`).

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use planner::VertexId;
use serde::{Deserialize, Serialize};

use crate::session::Presented;
use crate::snap::Edit;

/// How the person answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Action {
    /// Accepted the presented path.
    Accept,
    /// Corrected it with via-points.
    Via,
    /// Corrected it with a stroke.
    Stroke,
    /// Gave no answer within `--answer-timeout`: the path was skipped.
    Timeout,
}

/// One answer of the person, as written to the record file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionRecord {
    /// The iteration `k` of the CORRECT request.
    pub iteration: u64,
    /// The task: start and goal vertex ids.
    pub task: (VertexId, VertexId),
    /// The presented path `P^k`.
    pub presented: Vec<VertexId>,
    /// Accept, via-points, a stroke, or no answer in time.
    pub action: Action,
    /// The edit as the person left it (`null` for an accept or a timeout).
    pub edit: Option<Edit>,
    /// The snapped correction `Q^k` sent to the orchestrator (`null` for an accept).
    pub correction: Option<Vec<VertexId>>,
    /// `C(Q^k, w^k, u^k)` and `C(P^k, w^k, u^k)` under the presented weights.
    pub correction_cost: Option<f64>,
    /// `C(P^k, w^k, u^k)`.
    pub presented_cost: f64,
    /// Previews (snaps) the page asked for while the person edited this answer.
    pub previews: u64,
    /// When the path was first shown, milliseconds since the Unix epoch.
    pub shown_unix_ms: u128,
    /// When the answer arrived, milliseconds since the Unix epoch.
    pub answered_unix_ms: u128,
    /// Milliseconds from display to submit as the server saw them.
    pub display_to_submit_ms: f64,
    /// The same as the page measured it, from the first time any tab of this browser showed
    /// the path (kept across reloads and tab takeovers), when it said.
    pub page_display_to_submit_ms: Option<f64>,
    /// Times the page was (re)opened while this path was presented.
    pub page_opens: u64,
}

impl ActionRecord {
    /// The record of an answer to `p` made now: `correction` is the snapped `Q^k` and its
    /// cost, `previews` and `opens` the session's counts while `p` was presented.
    pub fn answered(
        p: &Presented,
        action: Action,
        edit: Option<Edit>,
        correction: Option<(Vec<VertexId>, f64)>,
        page_ms: Option<f64>,
        (previews, opens): (u64, u64),
    ) -> Self {
        let (correction, correction_cost) = match correction {
            Some((q, c)) => (Some(q), Some(c)),
            None => (None, None),
        };
        Self {
            iteration: p.iteration,
            task: p.task,
            presented: p.vertices.clone(),
            action,
            edit,
            correction,
            correction_cost,
            presented_cost: p.cost,
            previews,
            shown_unix_ms: p.shown_unix_ms,
            answered_unix_ms: crate::session::now_unix_ms(),
            display_to_submit_ms: p.shown.elapsed().as_secs_f64() * 1e3,
            page_display_to_submit_ms: page_ms.filter(|x| x.is_finite() && *x >= 0.0),
            page_opens: opens,
        }
    }
}

/// Why the record file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("recording to {path}: {source}")]
pub struct RecordError {
    path: PathBuf,
    #[source]
    source: std::io::Error,
}

/// Appends [`ActionRecord`]s to a JSON-lines file (a resumed run appends to the same file).
#[derive(Debug)]
pub struct Recorder {
    path: PathBuf,
    file: File,
}

impl Recorder {
    /// Open (create, or append to) `path`, making its folder.
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let err = |source| RecordError {
            path: path.to_path_buf(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(err)?;
        Ok(Self {
            path: path.to_path_buf(),
            file,
        })
    }

    /// Append one record and flush it to the file.
    pub fn append(&mut self, record: &ActionRecord) -> Result<(), RecordError> {
        let err = |source| RecordError {
            path: self.path.clone(),
            source,
        };
        let mut line = serde_json::to_string(record).map_err(|e| err(std::io::Error::other(e)))?;
        line.push('\n');
        self.file.write_all(line.as_bytes()).map_err(err)?;
        self.file.sync_data().map_err(err)
    }

    /// The file it writes.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Read a record file back (for analysis and tests); a bad line names the file and line.
pub fn read_records(path: &Path) -> Result<Vec<ActionRecord>, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("reading {}: {e}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| format!("{} line {}: {e}", path.display(), i + 1))
        })
        .collect()
}
