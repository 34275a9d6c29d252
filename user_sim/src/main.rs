//! The `user_sim` process: a simulated user with hidden preferences, served over IPC.
//!
//! ```text
//! user_sim --run-id ID --map MAP --downsample N --seed S
//!          [--kind optimal|uniform] [--constraints 25] [--preferences FILE]
//! ```
//!
//! It loads the map and builds the lattice itself, draws its hidden preferences (SPEC §5) from
//! the map's constraint library with the seed (or reads a weight grid file), and serves the user
//! service `lfc/<run-id>/user` (protocol in `docs/USER_PROTOCOL.md`): CORRECT answers a
//! presented path (Assumption 1), SCORE gives relative errors under the hidden weights, HELLO
//! and SHUTDOWN are answered by the rpc layer. It serves until SHUTDOWN or until its parent is
//! gone, then exits 0. Only paths (vertex ids) and relative errors leave the process, never the
//! hidden weights. A bad request gets an error response and the server keeps serving.
//!
//! Exit codes: 0 after SHUTDOWN, when the parent is gone, or after SIGTERM / SIGINT (it
//! stops within a housekeeping tick of 200 ms and releases its shared memory); 2 for bad flags, an unreadable map
//! or preferences file; 1 when the service cannot be created or fails.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use lfc_shared::messages::{correct, score};
use lfc_shared::rpc::{Handler, Reply, Server, ServiceError, StopReason};
use lfc_shared::{
    parent_watch, ErrorCode, Layout, PayloadReader, PayloadWriter, ProtocolError, RequestHeader,
    RequestKind, RunId,
};
use planner::{CostMap, Lattice, PlanError, PrimitiveSet, Task, VertexId};
use user_sim::session::{Kind, Session, Source};
use user_sim::{Answer, UserError};

/// Command line of the user process. The orchestrator appends `--run-id --map --downsample
/// --seed` to any user command; the other flags have defaults.
#[derive(Debug, Parser)]
#[command(
    name = "user_sim",
    version,
    about = "A simulated user with hidden preferences, served over iceoryx2 (docs/USER_PROTOCOL.md)."
)]
struct Cli {
    /// The run id: the user service is `lfc/<run-id>/user`.
    #[arg(long, value_name = "ID")]
    run_id: String,
    /// Map: `campus`, a Moving AI `.map` file or a ROS map_server `.yaml` file.
    #[arg(long, value_name = "MAP")]
    map: String,
    /// Cost cells of N × N map pixels.
    #[arg(long, value_name = "N")]
    downsample: usize,
    /// The trial seed: the hidden weights and the uniform user's random choices derive from it.
    #[arg(long, value_name = "S")]
    seed: u64,
    /// Which simulated user: `optimal` or `uniform`.
    #[arg(long, value_name = "KIND", default_value = "optimal")]
    kind: String,
    /// Areas drawn from the map's constraint library of 60.
    #[arg(long, value_name = "N", default_value_t = 25)]
    constraints: usize,
    /// Hidden cell weights from a weight grid file instead of the constraint library.
    #[arg(long, value_name = "FILE")]
    preferences: Option<PathBuf>,
}

/// What the process was asked to do, checked.
struct Setup {
    run: RunId,
    kind: Kind,
    kind_name: String,
    lattice: Lattice,
    session: Session,
}

/// Turns the flags into a map, a lattice and a session. Every error here is the caller's
/// (exit code 2).
fn setup(cli: &Cli) -> anyhow::Result<Setup> {
    let run = RunId::new(&cli.run_id).with_context(|| format!("--run-id {:?}", cli.run_id))?;
    let kind: Kind = cli
        .kind
        .parse()
        .with_context(|| format!("--kind {}", cli.kind))?;
    if cli.downsample == 0 {
        anyhow::bail!("--downsample 0: expected a whole number of at least 1");
    }
    let map = CostMap::load(&cli.map, cli.downsample)
        .with_context(|| format!("--map {} --downsample {}", cli.map, cli.downsample))?;
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    let source = match &cli.preferences {
        Some(path) => Source::GridFile(path),
        None => Source::Library {
            count: cli.constraints,
        },
    };
    let session =
        Session::new(&map, &lattice, kind, source, cli.seed).with_context(|| {
            match &cli.preferences {
                Some(p) => format!("hidden preferences from --preferences {}", p.display()),
                None => format!(
                    "hidden preferences from --constraints {} with --seed {}",
                    cli.constraints, cli.seed
                ),
            }
        })?;
    Ok(Setup {
        run,
        kind,
        kind_name: cli.kind.clone(),
        lattice,
        session,
    })
}

/// The answer prepared by [`Handler::handle`] and written by [`Handler::write`].
#[derive(Debug, Default)]
enum Prepared {
    /// Nothing to write (accept, or an error).
    #[default]
    Empty,
    /// A correction: vertex ids.
    Path(Vec<VertexId>),
    /// Relative errors, one per task.
    Errors(Vec<f64>),
}

/// Serves CORRECT and SCORE from a [`Session`].
struct UserHandler {
    session: Session,
    cells: usize,
    primitives: usize,
    vertices: usize,
    prepared: Prepared,
}

/// The error code of a user error caused by the request.
fn user_error(context: &str, e: UserError) -> ServiceError {
    let code = match &e {
        UserError::Path {
            source: planner::PathError::OutOfRange { .. },
            ..
        } => ErrorCode::OUT_OF_RANGE,
        UserError::Plan(PlanError::OutOfRange { .. }) => ErrorCode::OUT_OF_RANGE,
        UserError::Plan(PlanError::Unreachable { .. } | PlanError::Blocked { .. }) => {
            ErrorCode::INFEASIBLE
        }
        UserError::Path { .. }
        | UserError::PathEnds { .. }
        | UserError::Weights(_)
        | UserError::Plan(PlanError::Weights(_))
        | UserError::Degenerate { .. } => ErrorCode::INVALID_VALUE,
        UserError::Length { .. } => ErrorCode::MALFORMED,
        _ => ErrorCode::FAILED,
    };
    ServiceError::new(code, format!("{context}: {e}"))
}

/// A protocol error of a named section.
fn section_error(context: &str, what: &str, e: ProtocolError) -> ServiceError {
    ServiceError::new(e.code(), format!("{context}: {what}: {e}"))
}

impl UserHandler {
    fn check_vertex(&self, context: &str, what: &str, v: u32) -> Result<(), ServiceError> {
        if v as usize >= self.vertices {
            return Err(ServiceError::out_of_range(format!(
                "{context}: {what} vertex {v} is out of range: the lattice has {} vertices",
                self.vertices
            )));
        }
        Ok(())
    }

    fn check_path(&self, context: &str, path: &[VertexId]) -> Result<(), ServiceError> {
        if let Some((i, &v)) = path
            .iter()
            .enumerate()
            .find(|(_, &v)| v as usize >= self.vertices)
        {
            return Err(ServiceError::out_of_range(format!(
                "{context}: path vertex {v} at position {i} is out of range: the lattice has {} vertices",
                self.vertices
            )));
        }
        Ok(())
    }

    fn handle_correct(
        &mut self,
        header: &RequestHeader,
        payload: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError> {
        const CX: &str = "CORRECT";
        let it = header.scalars[0];
        if !(it.is_finite() && it >= 0.0 && it.fract() == 0.0 && it <= 9_007_199_254_740_992.0) {
            return Err(ServiceError::invalid_value(format!(
                "{CX}: scalars[0] (the iteration) is {it}: expected a whole number ≥ 0"
            )));
        }
        let iteration = it as u64;
        let task = payload
            .u32_exact(correct::TASK, 2)
            .map_err(|e| section_error(CX, "task (slot 0, u32 start, goal)", e))?;
        let path = payload
            .u32(correct::PATH)
            .map_err(|e| section_error(CX, "path (slot 1, u32 vertex ids)", e))?;
        let w = payload.f64_exact(correct::W, self.cells).map_err(|e| {
            section_error(
                CX,
                &format!("w (slot 2, f64, one per cell: {})", self.cells),
                e,
            )
        })?;
        let u = payload
            .f64_exact(correct::U, self.primitives)
            .map_err(|e| {
                section_error(
                    CX,
                    &format!("u (slot 3, f64, one per primitive: {})", self.primitives),
                    e,
                )
            })?;
        let task = Task {
            start: task[0],
            goal: task[1],
        };
        self.check_vertex(CX, "task start", task.start)?;
        self.check_vertex(CX, "task goal", task.goal)?;
        self.check_path(CX, path)?;
        let answer = self
            .session
            .correct(iteration, task, path, w, u)
            .map_err(|e| user_error(CX, e))?;
        tracing::debug!(
            iteration,
            start = task.start,
            goal = task.goal,
            presented = path.len(),
            "CORRECT: {}",
            match &answer {
                Answer::Accept => "accept".to_string(),
                Answer::Correction(q) => format!("correction of {} vertices", q.len()),
            }
        );
        match answer {
            Answer::Accept => {
                self.prepared = Prepared::Empty;
                Ok(Reply {
                    layout: Layout::new(),
                    scalars: [0.0; 4],
                    flags: correct::ACCEPT,
                })
            }
            Answer::Correction(q) => {
                let layout = Layout::new()
                    .try_add(correct::CORRECTION, lfc_shared::SectionType::U32, q.len())
                    .map_err(|e| ServiceError::failed(format!("{CX}: {e}")))?;
                self.prepared = Prepared::Path(q);
                Ok(Reply {
                    layout,
                    scalars: [0.0; 4],
                    flags: correct::CORRECTED,
                })
            }
        }
    }

    fn handle_score(&mut self, payload: &PayloadReader<'_>) -> Result<Reply, ServiceError> {
        const CX: &str = "SCORE";
        let (tasks, paths) = score::read_request(payload).map_err(|e| {
            section_error(
                CX,
                "tasks (slot 0), path offsets (slot 1) or vertices (slot 2)",
                e,
            )
        })?;
        let tasks: Vec<Task> = tasks
            .into_iter()
            .map(|(start, goal)| Task { start, goal })
            .collect();
        for (k, (t, p)) in tasks.iter().zip(&paths).enumerate() {
            let cx = format!("{CX}: task {k}");
            self.check_vertex(&cx, "start", t.start)?;
            self.check_vertex(&cx, "goal", t.goal)?;
            self.check_path(&cx, p)?;
        }
        let mut errors = Vec::with_capacity(tasks.len());
        for k in 0..tasks.len() {
            let e = self
                .session
                .score(&tasks[k..=k], &paths[k..=k])
                .map_err(|e| user_error(&format!("{CX}: task {k}"), e))?;
            errors.extend(e);
        }
        let layout = Layout::new()
            .try_add(score::ERRORS, lfc_shared::SectionType::F64, errors.len())
            .map_err(|e| ServiceError::failed(format!("{CX}: {e}")))?;
        tracing::debug!(tasks = tasks.len(), "SCORE");
        self.prepared = Prepared::Errors(errors);
        Ok(Reply::with_layout(layout))
    }
}

impl Handler for UserHandler {
    fn handle(
        &mut self,
        header: &RequestHeader,
        payload: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError> {
        self.prepared = Prepared::Empty;
        let start = Instant::now();
        let mut reply = match header.kind {
            RequestKind::CORRECT => self.handle_correct(header, payload),
            RequestKind::SCORE => self.handle_score(payload),
            other => Err(ServiceError::new(
                ErrorCode::UNKNOWN_KIND,
                format!(
                    "user_sim answers CORRECT ({}) and SCORE ({}), not kind {other} ({})",
                    RequestKind::CORRECT,
                    RequestKind::SCORE,
                    RequestKind::name(other)
                ),
            )),
        };
        match &mut reply {
            Ok(r) => {
                // scalars[0]: milliseconds spent on this answer; scalars[1]: fallbacks so far.
                r.scalars[0] = start.elapsed().as_secs_f64() * 1e3;
                r.scalars[1] = self.session.fallbacks() as f64;
            }
            Err(e) => tracing::warn!("{e}"),
        }
        reply
    }

    fn write(&mut self, out: &mut PayloadWriter<'_>) {
        match &self.prepared {
            Prepared::Empty => {}
            Prepared::Path(q) => {
                if let Ok(dst) = out.try_u32_mut(correct::CORRECTION) {
                    dst.copy_from_slice(q);
                }
            }
            Prepared::Errors(e) => {
                if let Ok(dst) = out.try_f64_mut(score::ERRORS) {
                    dst.copy_from_slice(e);
                }
            }
        }
    }

    fn on_shutdown(&mut self) {
        tracing::info!(
            fallbacks = self.session.fallbacks(),
            "SHUTDOWN received; stopping"
        );
    }
}

/// Set by SIGTERM and SIGINT: the server stops at its next housekeeping tick and exits cleanly
/// (its iceoryx2 resources released), as after SHUTDOWN.
static TERMINATE: AtomicBool = AtomicBool::new(false);

extern "C" fn on_terminate(_signal: libc::c_int) {
    TERMINATE.store(true, Ordering::SeqCst);
}

/// Installs [`on_terminate`] for SIGTERM and SIGINT.
fn install_signal_handlers() {
    for signal in [libc::SIGTERM, libc::SIGINT] {
        // SAFETY: the handler only stores to an atomic (async-signal-safe); the sigaction
        // struct is zero-initialised (a valid empty mask and no flags) before the handler is set.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_terminate as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            if libc::sigaction(signal, &action, std::ptr::null_mut()) != 0 {
                tracing::warn!("could not install the handler of signal {signal}");
            }
        }
    }
}

/// Serves until SHUTDOWN, until the parent is gone, or until SIGTERM / SIGINT.
fn serve(setup: Setup, mut parent_gone: impl FnMut() -> bool) -> anyhow::Result<StopReason> {
    let Setup {
        run,
        kind,
        kind_name,
        lattice,
        session,
    } = setup;
    let mut server = Server::create(&run, lfc_shared::USER)
        .with_context(|| format!("creating the user service of run {run}"))?;
    server.set_info(format!(
        "user_sim {kind_name} {}",
        env!("CARGO_PKG_VERSION")
    ));
    let mut handler = UserHandler {
        session,
        cells: lattice.cells(),
        primitives: lattice.primitives().len(),
        vertices: lattice.num_vertices(),
        prepared: Prepared::Empty,
    };
    tracing::info!(
        service = server.name(),
        ?kind,
        cells = handler.cells,
        vertices = handler.vertices,
        "serving"
    );
    install_signal_handlers();
    let mut should_stop = move || TERMINATE.load(Ordering::SeqCst) || parent_gone();
    let reason = server
        .serve(&mut handler, &mut should_stop)
        .with_context(|| format!("serving {}", server.name()))?;
    Ok(reason)
}

/// An error and its causes on one line, leaving out a cause whose text the previous one
/// already shows (many errors here print their source as part of their own text).
fn one_line(e: &anyhow::Error) -> String {
    let mut out = String::new();
    let mut last = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !last.contains(&text) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&text);
        }
        last = text;
    }
    out.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// clap's error text (several lines, then usage) as one line.
fn clap_one_line(text: &str) -> String {
    let head = text.split("\n\nUsage:").next().unwrap_or(text);
    let head = head.split("For more information").next().unwrap_or(head);
    let head = head.trim().strip_prefix("error:").unwrap_or(head);
    head.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn main() -> ExitCode {
    // Watch the parent from the very start: one that exits while the map loads is noticed too.
    let parent_gone = parent_watch();
    lfc_shared::process::init_logging("warn");

    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                print!("{e}");
                return ExitCode::SUCCESS;
            }
            eprintln!("user_sim: {} (try --help)", clap_one_line(&e.to_string()));
            return ExitCode::from(2);
        }
    };
    let setup = match setup(&cli) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("user_sim: {}", one_line(&e));
            return ExitCode::from(2);
        }
    };
    match serve(setup, parent_gone) {
        Ok(StopReason::Shutdown) => ExitCode::SUCCESS,
        Ok(StopReason::StopRequested) => {
            if TERMINATE.load(Ordering::SeqCst) {
                tracing::info!("terminated by a signal; stopping");
            } else {
                tracing::info!("the parent process is gone; stopping");
            }
            ExitCode::SUCCESS
        }
        Ok(StopReason::ClientDied) => {
            tracing::warn!("the client's process died; stopping");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("user_sim: {}", one_line(&e));
            ExitCode::from(1)
        }
    }
}
