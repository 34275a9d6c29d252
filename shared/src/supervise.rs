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

    /// A liveness check for [`crate::rpc::Client::call`]: fails once the child has exited.
    pub fn liveness(&mut self) -> impl FnMut() -> Result<(), crate::rpc::RpcError> + '_ {
        move || self.check_alive().map_err(crate::rpc::RpcError::from)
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

/// Tells a child process whether its parent has gone (its parent pid changed).
///
/// The expected parent is [`PARENT_PID_ENV`] if set (so a parent that died before the watch
/// was created is still noticed), else the parent pid at creation.
#[derive(Debug, Clone, Copy)]
pub struct ParentWatch {
    parent: u32,
}

impl Default for ParentWatch {
    fn default() -> Self {
        Self::new()
    }
}

impl ParentWatch {
    /// Starts watching the current parent.
    pub fn new() -> Self {
        let parent = std::env::var(PARENT_PID_ENV)
            .ok()
            .and_then(|v| v.parse::<u32>().ok())
            .unwrap_or_else(std::os::unix::process::parent_id);
        Self { parent }
    }

    /// The parent pid being watched.
    pub fn parent(&self) -> u32 {
        self.parent
    }

    /// True once the parent has exited (the process was re-parented).
    pub fn gone(&self) -> bool {
        std::os::unix::process::parent_id() != self.parent
    }
}

/// A `should_stop` check for [`crate::rpc::Server::serve`]: true once the parent has gone.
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
