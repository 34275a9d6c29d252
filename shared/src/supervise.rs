//! Child processes that die with their parent, are named in every error, and never become
//! zombies; a parent watch for the children; dead-node cleanup of a run.

use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use iceoryx2::node::NodeView;
use iceoryx2::prelude::{ipc, Node, NodeState};

use crate::naming::RunId;

/// Environment variable through which [`ChildProcess`] tells a child its parent's pid
/// (read by [`ParentWatch::new`]).
pub const PARENT_PID_ENV: &str = "LFC_PARENT_PID";

/// Errors of child supervision. The `Display` text always names the process.
#[derive(Debug, thiserror::Error)]
pub enum SuperviseError {
    /// The program could not be started.
    #[error("could not start {name} ({program}): {source}")]
    Spawn {
        /// Name of the child.
        name: String,
        /// Program path.
        program: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The child has exited.
    #[error("{name} (pid {pid}) exited with {status}")]
    Exited {
        /// Name of the child.
        name: String,
        /// Its pid.
        pid: u32,
        /// `"code 2"` or `"signal 9 (SIGKILL)"`.
        status: String,
        /// The exit code, if it exited normally.
        code: Option<i32>,
        /// The signal that ended it, if any.
        signal: Option<i32>,
    },
    /// Waiting for or signalling the child failed.
    #[error("{name} (pid {pid}): {source}")]
    Os {
        /// Name of the child.
        name: String,
        /// Its pid.
        pid: u32,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
}

/// The conventional name of a signal number (`"SIGKILL"` for 9), `"SIG?"` if unknown.
pub fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGHUP => "SIGHUP",
        libc::SIGINT => "SIGINT",
        libc::SIGQUIT => "SIGQUIT",
        libc::SIGILL => "SIGILL",
        libc::SIGTRAP => "SIGTRAP",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGKILL => "SIGKILL",
        libc::SIGUSR1 => "SIGUSR1",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGUSR2 => "SIGUSR2",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGALRM => "SIGALRM",
        libc::SIGTERM => "SIGTERM",
        libc::SIGCHLD => "SIGCHLD",
        libc::SIGCONT => "SIGCONT",
        libc::SIGSTOP => "SIGSTOP",
        libc::SIGTSTP => "SIGTSTP",
        libc::SIGXCPU => "SIGXCPU",
        libc::SIGXFSZ => "SIGXFSZ",
        libc::SIGSYS => "SIGSYS",
        _ => "SIG?",
    }
}

/// Describes an exit status: `"code 2"` or `"signal 9 (SIGKILL)"`.
pub fn describe_status(status: &ExitStatus) -> String {
    if let Some(code) = status.code() {
        format!("code {code}")
    } else if let Some(sig) = status.signal() {
        format!("signal {sig} ({})", signal_name(sig))
    } else {
        format!("{status}")
    }
}

/// A supervised child process.
///
/// Spawned children get `PR_SET_PDEATHSIG = SIGKILL`, so the kernel kills them when the
/// *thread* that spawned them exits (spawn from a thread that lives as long as the child
/// should). Dropping a `ChildProcess` kills it with `SIGKILL` and reaps it.
#[derive(Debug)]
pub struct ChildProcess {
    name: String,
    child: Child,
    status: Option<ExitStatus>,
}

impl ChildProcess {
    /// Starts `program args…` as a child called `name`, with stdin from `/dev/null`, stdout and
    /// stderr inherited, [`PARENT_PID_ENV`] set, and `PR_SET_PDEATHSIG = SIGKILL`.
    pub fn spawn(name: &str, program: &Path, args: &[String]) -> Result<Self, SuperviseError> {
        let mut cmd = Command::new(program);
        cmd.args(args).stdin(Stdio::null());
        Self::spawn_command(name, cmd, true)
    }

    /// Starts a prepared command as a child called `name` (its stdio settings are kept).
    /// [`PARENT_PID_ENV`] is set; `die_with_parent` sets `PR_SET_PDEATHSIG = SIGKILL`.
    pub fn spawn_command(
        name: &str,
        mut cmd: Command,
        die_with_parent: bool,
    ) -> Result<Self, SuperviseError> {
        let parent = std::process::id();
        cmd.env(PARENT_PID_ENV, parent.to_string());
        if die_with_parent {
            // SAFETY: the closure runs between fork and exec and only calls the
            // async-signal-safe functions prctl and getppid.
            unsafe {
                cmd.pre_exec(move || {
                    if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                    // The parent may have died before prctl took effect.
                    if libc::getppid() as u32 != parent {
                        return Err(std::io::Error::other("parent exited during spawn"));
                    }
                    Ok(())
                });
            }
        }
        let program = cmd.get_program().to_string_lossy().into_owned();
        let child = cmd.spawn().map_err(|source| SuperviseError::Spawn {
            name: name.to_string(),
            program,
            source,
        })?;
        Ok(Self {
            name: name.to_string(),
            child,
            status: None,
        })
    }

    /// The child's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The child's pid.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The exit status if the child has exited (reaping it), else `None`.
    pub fn try_status(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            if let Ok(Some(st)) = self.child.try_wait() {
                self.status = Some(st);
            }
        }
        self.status
    }

    fn exited_error(&self, st: &ExitStatus) -> SuperviseError {
        SuperviseError::Exited {
            name: self.name.clone(),
            pid: self.child.id(),
            status: describe_status(st),
            code: st.code(),
            signal: st.signal(),
        }
    }

    /// `Ok` while the child runs; once it has exited, an error naming it and its exit status.
    pub fn check_alive(&mut self) -> Result<(), SuperviseError> {
        match self.try_status() {
            None => Ok(()),
            Some(st) => Err(self.exited_error(&st)),
        }
    }

    /// Waits up to `timeout` for the child to exit; returns its status if it did.
    pub fn wait_timeout(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let start = Instant::now();
        loop {
            if let Some(st) = self.try_status() {
                return Some(st);
            }
            if start.elapsed() >= timeout {
                return None;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Sends a signal to the child (no-op once it has been reaped).
    pub fn signal(&mut self, signal: i32) -> Result<(), SuperviseError> {
        if self.try_status().is_some() {
            return Ok(());
        }
        // SAFETY: kill has no memory-safety preconditions; the pid is our unreaped child.
        let rc = unsafe { libc::kill(self.child.id() as libc::pid_t, signal) };
        if rc != 0 {
            return Err(SuperviseError::Os {
                name: self.name.clone(),
                pid: self.child.id(),
                source: std::io::Error::last_os_error(),
            });
        }
        Ok(())
    }

    /// Kills the child with `SIGKILL` and reaps it; returns its exit status.
    pub fn kill(&mut self) -> Result<ExitStatus, SuperviseError> {
        if let Some(st) = self.try_status() {
            return Ok(st);
        }
        let _ = self.child.kill();
        let st = self.child.wait().map_err(|source| SuperviseError::Os {
            name: self.name.clone(),
            pid: self.child.id(),
            source,
        })?;
        self.status = Some(st);
        Ok(st)
    }

    /// Sends `SIGTERM`, waits up to `grace`, then kills with `SIGKILL`; returns the status.
    pub fn terminate(&mut self, grace: Duration) -> Result<ExitStatus, SuperviseError> {
        self.signal(libc::SIGTERM)?;
        match self.wait_timeout(grace) {
            Some(st) => Ok(st),
            None => self.kill(),
        }
    }

    /// Waits up to `timeout` for a normal exit (e.g. after a SHUTDOWN request), killing the
    /// child if it does not exit in time. `Ok` if it exited with code 0 in time.
    pub fn wait_exit(&mut self, timeout: Duration) -> Result<(), SuperviseError> {
        match self.wait_timeout(timeout) {
            Some(st) if st.success() => Ok(()),
            Some(st) => Err(self.exited_error(&st)),
            None => {
                let st = self.kill()?;
                Err(self.exited_error(&st))
            }
        }
    }
}

impl Drop for ChildProcess {
    fn drop(&mut self) {
        let _ = self.kill();
    }
}

/// Tells a child process whether its parent has gone.
///
/// Two checks, as the Python package's server makes them (`python/lfc_user/server.py`):
///
/// * the process's own parent changed (it died and the process was re-parented), and
/// * the orchestrator named by [`PARENT_PID_ENV`], if set, is no longer an ancestor of this
///   process (it died, even before the watch was created, or its pid now belongs to another
///   process).
///
/// So a child started through a wrapper that forks (`sh -c '…; exit $?'`, `conda run`), whose
/// own parent is the wrapper and not the orchestrator, still serves while the orchestrator
/// lives, and stops once the orchestrator or the wrapper is gone. A direct child of the
/// orchestrator costs one `getppid` per check; a wrapped one also reads `/proc/<pid>/stat` of
/// each process between it and the orchestrator.
#[derive(Debug, Clone, Copy)]
pub struct ParentWatch {
    own_parent: u32,
    orchestrator: Option<u32>,
}

impl Default for ParentWatch {
    fn default() -> Self {
        Self::new()
    }
}

/// Longest chain of ancestors [`ParentWatch`] walks looking for the orchestrator.
const MAX_ANCESTORS: usize = 64;

/// The parent pid of `pid` from `/proc/<pid>/stat`, `None` if it cannot be read.
fn parent_of(pid: u32) -> Option<u32> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // `pid (comm) state ppid …`; comm may itself hold spaces and parentheses.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(1)?.parse().ok()
}

/// True while process `pid` exists (kill(2) with signal 0).
fn alive(pid: u32) -> bool {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return false;
    };
    // SAFETY: kill with signal 0 only checks that the process exists; no memory is involved.
    let rc = unsafe { libc::kill(pid, 0) };
    rc == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

impl ParentWatch {
    /// Starts watching the current parent and the orchestrator of [`PARENT_PID_ENV`].
    pub fn new() -> Self {
        let orchestrator = std::env::var(PARENT_PID_ENV)
            .ok()
            .and_then(|v| v.trim().parse::<u32>().ok())
            .filter(|&pid| pid > 1);
        Self {
            own_parent: std::os::unix::process::parent_id(),
            orchestrator,
        }
    }

    /// The parent pid being watched: the orchestrator's if [`PARENT_PID_ENV`] names one, else
    /// the parent's at creation.
    pub fn parent(&self) -> u32 {
        self.orchestrator.unwrap_or(self.own_parent)
    }

    /// True once the parent has gone: the process's own parent changed, or the orchestrator is
    /// no longer among its ancestors.
    pub fn gone(&self) -> bool {
        let parent = std::os::unix::process::parent_id();
        if parent != self.own_parent {
            return true;
        }
        match self.orchestrator {
            None => false,
            Some(pid) if pid == parent => false,
            Some(pid) => !self.is_ancestor(pid, parent),
        }
    }

    /// Whether `pid` is `parent` or one of its ancestors; where `/proc` cannot be read, whether
    /// `pid` is alive.
    fn is_ancestor(&self, pid: u32, parent: u32) -> bool {
        let mut current = parent;
        for _ in 0..MAX_ANCESTORS {
            if current == pid {
                return true;
            }
            if current <= 1 {
                return false;
            }
            match parent_of(current) {
                Some(next) => current = next,
                None => return alive(pid),
            }
        }
        false
    }
}

/// A `should_stop` check for a server's serve loop: true once the parent has gone
/// (see [`ParentWatch`]).
pub fn parent_watch() -> impl FnMut() -> bool {
    let watch = ParentWatch::new();
    move || watch.gone()
}

/// Outcome of [`cleanup_dead_nodes`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead nodes whose resources were removed.
    pub cleaned: usize,
    /// Dead nodes whose cleanup failed (retry later, or remove the run's files).
    pub failed: usize,
    /// Nodes of the run still alive.
    pub alive: usize,
}

/// Removes the stale resources of every dead iceoryx2 node of a run (processes that were killed
/// or crashed), retrying for up to `timeout` per node. Call it at start and after a child died.
pub fn cleanup_dead_nodes(run: &RunId, timeout: Duration) -> CleanupReport {
    let config = run.config();
    let mut report = CleanupReport::default();
    let mut dead = Vec::new();
    let _ = Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => report.alive += 1,
            NodeState::Dead(view) => dead.push(view),
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => report.failed += 1,
        }
        iceoryx2::prelude::CallbackProgression::Continue
    });
    for view in dead {
        let id = *view.id();
        match view.blocking_remove_stale_resources(timeout) {
            Ok(()) => report.cleaned += 1,
            Err(e) => {
                tracing::debug!("cleanup of dead node {id:?} failed: {e:?}");
                report.failed += 1;
            }
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    fn watch(orchestrator: Option<u32>) -> ParentWatch {
        ParentWatch {
            own_parent: std::os::unix::process::parent_id(),
            orchestrator,
        }
    }

    #[test]
    fn a_living_ancestor_behind_a_wrapper_is_not_gone() {
        let parent = std::os::unix::process::parent_id();
        assert!(!watch(None).gone());
        assert!(!watch(Some(parent)).gone());
        // The test's grandparent stands for an orchestrator behind a wrapper (the parent).
        if let Some(grandparent) = parent_of(parent).filter(|&g| g > 1) {
            assert!(
                !watch(Some(grandparent)).gone(),
                "grandparent {grandparent}"
            );
        }
    }

    #[test]
    fn a_dead_orchestrator_or_one_that_is_no_ancestor_is_gone() {
        let mut child = std::process::Command::new("true")
            .spawn()
            .expect("spawn true");
        let dead = child.id();
        child.wait().expect("reap");
        assert!(watch(Some(dead)).gone(), "dead pid {dead}");
        // Alive, but not an ancestor: this process itself.
        assert!(watch(Some(std::process::id())).gone());
        // The own parent changed.
        let moved = ParentWatch {
            own_parent: std::os::unix::process::parent_id() + 1,
            orchestrator: None,
        };
        assert!(moved.gone());
    }

    #[test]
    fn parent_of_reads_proc_stat() {
        assert_eq!(
            parent_of(std::process::id()),
            Some(std::os::unix::process::parent_id())
        );
        assert_eq!(parent_of(u32::MAX), None);
    }
}
