//! Run ids, service names, the iceoryx2 [`Config`] of a run, and removal of a run's files.
//!
//! Every run has a [`RunId`]; all its services are named `lfc/<run-id>/<service>` and all its
//! iceoryx2 files carry the prefix `lfc.<run-id>.` (see [`RunId::prefix`]), so that parallel
//! runs never meet and the files of a run can be listed ([`run_files`]) and removed
//! ([`cleanup_run`]). The run id has no `.`, so the prefix of one run is never the prefix of
//! another run's prefix.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{SystemTime, UNIX_EPOCH};

use iceoryx2::config::Config;
use iceoryx2::prelude::{AllocationStrategy, FileName, SemanticString, ServiceName};

/// Maximum length of a run id.
pub const RUN_ID_MAX_LEN: usize = 24;

/// Service name of the planner.
pub const PLANNER: &str = "planner";
/// Service name of the learner.
pub const LEARNER: &str = "learner";
/// Service name of the user process.
pub const USER: &str = "user";

/// Directory where shared-memory segments live on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// Errors of naming.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NamingError {
    /// A run id is empty, too long, or has characters outside `[A-Za-z0-9_-]`.
    #[error("invalid run id {0:?}: must be 1-{RUN_ID_MAX_LEN} characters of [A-Za-z0-9_-]")]
    InvalidRunId(String),
    /// A service name is empty or has characters outside `[A-Za-z0-9_-]`.
    #[error("invalid service name {0:?}: must be 1-64 characters of [A-Za-z0-9_-]")]
    InvalidServiceName(String),
    /// iceoryx2 refused a name.
    #[error("iceoryx2 rejected the name {name:?}: {reason}")]
    Rejected {
        /// The name.
        name: String,
        /// iceoryx2's reason.
        reason: String,
    },
}

/// The id of one run: 1–24 characters of `[A-Za-z0-9_-]`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RunId(String);

fn valid_chars(s: &str) -> bool {
    s.bytes()
        .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

impl RunId {
    /// Validates a run id.
    pub fn new(id: &str) -> Result<Self, NamingError> {
        if id.is_empty() || id.len() > RUN_ID_MAX_LEN || !valid_chars(id) {
            return Err(NamingError::InvalidRunId(id.to_string()));
        }
        Ok(Self(id.to_string()))
    }

    /// A run id unique per process and call: `<pid hex>-<counter hex>-<time µs hex, 24 bits>`.
    pub fn fresh() -> Self {
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let micros = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_micros());
        let t = (micros & 0xff_ffff) as u32;
        let id = format!("{:x}-{:x}-{:x}", std::process::id(), n, t);
        // pid ≤ 8 hex digits, counter ≤ 8, time ≤ 6, two dashes: at most 24.
        Self(id)
    }

    /// The id as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The iceoryx2 global prefix of this run, `lfc.<run-id>.`: every file of the run in
    /// `/dev/shm` and in iceoryx2's directories starts with it.
    pub fn prefix(&self) -> String {
        format!("lfc.{}.", self.0)
    }

    /// The iceoryx2 configuration of this run: the run's prefix, no config file read, small
    /// default buffers and power-of-two growth for slices (see [`run_config`]).
    pub fn config(&self) -> Config {
        run_config(self)
    }
}

impl std::fmt::Display for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::str::FromStr for RunId {
    type Err = NamingError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

/// The request-response service name of `service` in `run`: `lfc/<run-id>/<service>`.
pub fn service_name(run: &RunId, service: &str) -> Result<String, NamingError> {
    if service.is_empty() || service.len() > 64 || !valid_chars(service) {
        return Err(NamingError::InvalidServiceName(service.to_string()));
    }
    Ok(format!("lfc/{}/{}", run.as_str(), service))
}

/// The event service a client notifies after sending a request: `lfc/<run-id>/<service>/req`.
pub fn request_event_name(run: &RunId, service: &str) -> Result<String, NamingError> {
    Ok(format!("{}/req", service_name(run, service)?))
}

/// The event service a server notifies after responding: `lfc/<run-id>/<service>/resp`.
pub fn response_event_name(run: &RunId, service: &str) -> Result<String, NamingError> {
    Ok(format!("{}/resp", service_name(run, service)?))
}

/// Converts a name into an iceoryx2 [`ServiceName`].
pub fn iox_service_name(name: &str) -> Result<ServiceName, NamingError> {
    ServiceName::new(name).map_err(|e| NamingError::Rejected {
        name: name.to_string(),
        reason: format!("{e:?}"),
    })
}

/// The iceoryx2 [`Config`] of a run.
///
/// Starts from `Config::default()` (reads no config file), sets `global.prefix` to
/// [`RunId::prefix`], keeps iceoryx2's root directory, and lowers the request-response
/// defaults to one active request and small buffers with power-of-two slice growth (the
/// default limits preallocate GiBs for large slices).
pub fn run_config(run: &RunId) -> Config {
    let mut config = Config::default();
    // The prefix is `lfc.` + [A-Za-z0-9_-]{1,24} + `.`: always a valid file name.
    if let Ok(prefix) = FileName::new(run.prefix().as_bytes()) {
        config.global.prefix = prefix;
    }
    let rr = &mut config.defaults.request_response;
    rr.max_active_requests_per_client = 1;
    rr.max_response_buffer_size = 1;
    rr.max_servers = 1;
    rr.max_clients = 1;
    rr.max_borrowed_responses_per_pending_response = 1;
    rr.max_loaned_requests = 1;
    rr.server_max_loaned_responses_per_request = 1;
    rr.client_expired_connection_buffer = 2;
    rr.server_expired_connection_buffer = 2;
    rr.enable_fire_and_forget_requests = false;
    rr.client_allocation_strategy = AllocationStrategy::PowerOfTwo;
    rr.server_allocation_strategy = AllocationStrategy::PowerOfTwo;
    let ev = &mut config.defaults.event;
    ev.max_listeners = 2;
    ev.max_notifiers = 2;
    ev.max_nodes = 4;
    ev.event_id_max_value = 15;
    config
}

/// iceoryx2's root directory for a config (node and service files live below it).
pub fn iceoryx_root(config: &Config) -> PathBuf {
    PathBuf::from(config.global.root_path().to_string())
}

fn collect_prefixed(dir: &Path, prefix: &str, recurse: bool, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with(prefix) {
            out.push(path);
        } else if recurse && entry.file_type().is_ok_and(|t| t.is_dir()) {
            collect_prefixed(&path, prefix, recurse, out);
        }
    }
}

/// All files and directories of a run left in `/dev/shm` and in iceoryx2's directories
/// (everything whose name starts with the run's prefix). Empty after [`cleanup_run`].
pub fn run_files(run: &RunId) -> Vec<PathBuf> {
    let prefix = run.prefix();
    let mut out = Vec::new();
    collect_prefixed(Path::new(SHM_DIR), &prefix, false, &mut out);
    collect_prefixed(&iceoryx_root(&run_config(run)), &prefix, true, &mut out);
    out.sort();
    out
}

/// Removes every file and directory of a run (see [`run_files`]) and returns how many entries
/// were removed. Call it when every process of the run has ended: iceoryx2 leaves one
/// `…global_mgmt` segment per prefix behind by design, and crashed processes leave more.
pub fn cleanup_run(run: &RunId) -> std::io::Result<usize> {
    let mut removed = 0;
    let mut first_error = None;
    let nodes_dir = PathBuf::from(run_config(run).global.node_dir().to_string());
    for path in run_files(run) {
        let result = match std::fs::symlink_metadata(&path) {
            Ok(m) if m.is_dir() => std::fs::remove_dir_all(&path),
            Ok(_) => std::fs::remove_file(&path),
            Err(e) => Err(e),
        };
        // A crashed node leaves `nodes/<node id>/` holding only its prefixed files: remove the
        // directory once empty (remove_dir fails on a non-empty one, which is then kept).
        if let Some(parent) = path.parent() {
            if parent.parent() == Some(nodes_dir.as_path()) {
                let _ = std::fs::remove_dir(parent);
            }
        }
        match result {
            Ok(()) => removed += 1,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    match first_error {
        Some(e) => Err(e),
        None => Ok(removed),
    }
}

/// The pid of the process that made a run id with [`RunId::fresh`], if it is one.
pub fn owner_pid(run: &RunId) -> Option<u32> {
    let head = run.as_str().split('-').next()?;
    u32::from_str_radix(head, 16).ok()
}

/// Remove the leftover files of runs whose owner process is gone (an orchestrator that was
/// killed leaves its run's files behind; nothing else removes them). Runs whose id was not made
/// by [`RunId::fresh`] are left alone. Returns the runs cleaned.
pub fn cleanup_stale_runs() -> Vec<RunId> {
    let mut runs: Vec<RunId> = Vec::new();
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
        return runs;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix("lfc.") else {
            continue;
        };
        let Some(id) = rest.split('.').next() else {
            continue;
        };
        let Ok(run) = RunId::new(id) else { continue };
        if runs.contains(&run) {
            continue;
        }
        let Some(pid) = owner_pid(&run) else { continue };
        // SAFETY: kill with signal 0 only asks whether the process exists.
        let alive = unsafe { libc::kill(pid as libc::pid_t, 0) } == 0
            || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM);
        if !alive {
            runs.push(run);
        }
    }
    for run in &runs {
        let _ = cleanup_run(run);
    }
    runs
}
