//! A user in Rust: the [`UserModel`] trait and its serve loop, the Rust twin of Python's
//! `lfc_user.serve` (`docs/USER_PROTOCOL.md` sections 8 and 9).
//!
//! A model answers CORRECT ([`UserModel::correct`]: accept or a corrected path) and, if it
//! has a hidden truth, SCORE ([`UserModel::score`]); everything else is done here: the
//! services of the run, HELLO and SHUTDOWN, decoding and validating each request (version,
//! sections, the iteration, the lengths of `w` and `u` and the vertex ranges where the model
//! states its lattice's [`Limits`]), the documented error codes for malformed requests, the
//! time spent in `scalars[0]`, writing the answer in place, and stopping on SIGTERM / SIGINT
//! or when the parent is gone.
//!
//! ```no_run
//! use lfc_shared::{serve_user, Answer, CorrectRequest, UserModel};
//! use lfc_shared::ServiceError;
//!
//! /// Accepts every path.
//! struct Agreeable;
//!
//! impl UserModel for Agreeable {
//!     fn hello(&self) -> String {
//!         "agreeable 0.1".into()
//!     }
//!     fn correct(&mut self, _req: &CorrectRequest<'_>) -> Result<Answer, ServiceError> {
//!         Ok(Answer::Accept)
//!     }
//! }
//!
//! let run = lfc_shared::RunId::new("example").unwrap();
//! serve_user(&run, &mut Agreeable).unwrap();
//! ```

use std::time::Instant;

use crate::messages::{correct, score};
use crate::naming::RunId;
use crate::protocol::{
    ErrorCode, Layout, PayloadReader, PayloadWriter, ProtocolError, RequestHeader, RequestKind,
    PROTOCOL_VERSION,
};
use crate::rpc::{Handler, Reply, RpcError, Server, ServiceError, StopReason};
use crate::supervise::ParentWatch;

pub use crate::messages::correct::Answer;

/// A CORRECT request as the model sees it: decoded and validated by the serve loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectRequest<'a> {
    /// The iteration `k` (`scalars[0]`, a whole number ≥ 0).
    pub iteration: u64,
    /// The task, `(start, goal)` vertex ids.
    pub task: (u32, u32),
    /// The presented path's vertex ids.
    pub presented: &'a [u32],
    /// The cell weights the path was planned with.
    pub w: &'a [f64],
    /// The motion weights it was planned with.
    pub u: &'a [f64],
}

/// What the serve loop checks before a model sees a request, when the model knows it
/// (`None`: not checked, the model checks itself).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Limits {
    /// Cells of the map: the length `w` must have.
    pub cells: Option<usize>,
    /// Motion primitives: the length `u` must have.
    pub primitives: Option<usize>,
    /// Lattice vertices: every task and path vertex id must be below it (`OUT_OF_RANGE`).
    pub vertices: Option<usize>,
}

/// A user: answers CORRECT and, with a hidden truth, SCORE. Errors are answered with their
/// code and message (prefixed by the request kind), and the server keeps serving.
pub trait UserModel {
    /// The text answered to HELLO (`"user_sim optimal 0.1.0"`).
    fn hello(&self) -> String;

    /// The sizes the serve loop checks requests against (default: none).
    fn limits(&self) -> Limits {
        Limits::default()
    }

    /// Accept the presented path or correct it.
    fn correct(&mut self, req: &CorrectRequest<'_>) -> Result<Answer, ServiceError>;

    /// The relative error `C(P_i) / C(P*_i) − 1` of each path for its task under the hidden
    /// truth. The default, for a user without one, answers `UNSUPPORTED`.
    fn score(
        &mut self,
        tasks: &[(u32, u32)],
        paths: &[Vec<u32>],
    ) -> Result<Vec<f64>, ServiceError> {
        let _ = (tasks, paths);
        Err(ServiceError::unsupported(
            "this user has no hidden truth: it does not score paths",
        ))
    }

    /// Corrections so far that fell back to another answer than the model's own (reported in
    /// `scalars[1]` of every answer; informational).
    fn fallbacks(&self) -> u64 {
        0
    }

    /// Called when SHUTDOWN arrives, before it is answered.
    fn on_shutdown(&mut self) {}
}

/// The answer the handler prepared, written by [`Handler::write`].
#[derive(Debug, Default)]
enum Prepared {
    #[default]
    Empty,
    Correct(Answer),
    Errors(Vec<f64>),
}

/// The [`Handler`] of a [`UserModel`]: decodes CORRECT and SCORE, validates them, asks the
/// model and prepares its answer. [`serve_user`] serves it; tests call it directly.
pub struct UserHandler<'m> {
    model: &'m mut dyn UserModel,
    limits: Limits,
    prepared: Prepared,
}

impl std::fmt::Debug for UserHandler<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UserHandler")
            .field("limits", &self.limits)
            .finish()
    }
}

/// Largest iteration that is exact in f64 (2^53).
const MAX_EXACT: f64 = 9_007_199_254_740_992.0;

impl<'m> UserHandler<'m> {
    /// A handler of `model` (its [`UserModel::limits`] read once).
    pub fn new(model: &'m mut dyn UserModel) -> Self {
        let limits = model.limits();
        Self {
            model,
            limits,
            prepared: Prepared::Empty,
        }
    }

    fn check_vertex(&self, context: &str, what: &str, v: u32) -> Result<(), ServiceError> {
        match self.limits.vertices {
            Some(n) if v as usize >= n => Err(ServiceError::out_of_range(format!(
                "{context}: {what} vertex {v} is out of range: the lattice has {n} vertices"
            ))),
            _ => Ok(()),
        }
    }

    fn check_path(&self, context: &str, path: &[u32]) -> Result<(), ServiceError> {
        let Some(n) = self.limits.vertices else {
            return Ok(());
        };
        match path.iter().enumerate().find(|(_, &v)| v as usize >= n) {
            Some((i, v)) => Err(ServiceError::out_of_range(format!(
                "{context}: path vertex {v} at position {i} is out of range: the lattice has {n} vertices"
            ))),
            None => Ok(()),
        }
    }

    fn correct(
        &mut self,
        header: &RequestHeader,
        payload: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError> {
        const CX: &str = "CORRECT";
        let it = header.scalars[0];
        if !(it.is_finite() && it >= 0.0 && it.fract() == 0.0 && it <= MAX_EXACT) {
            return Err(ServiceError::invalid_value(format!(
                "{CX}: scalars[0] (the iteration) is {it}: expected a whole number ≥ 0"
            )));
        }
        let req = correct::read_request(payload, self.limits.cells, self.limits.primitives)
            .map_err(|e| ServiceError::new(e.code(), format!("{CX}: {e}")))?;
        self.check_vertex(CX, "task start", req.task.0)?;
        self.check_vertex(CX, "task goal", req.task.1)?;
        self.check_path(CX, req.presented)?;
        let request = CorrectRequest {
            iteration: it as u64,
            task: req.task,
            presented: req.presented,
            w: req.w,
            u: req.u,
        };
        let answer = self
            .model
            .correct(&request)
            .map_err(|e| ServiceError::new(e.code, format!("{CX}: {}", e.message)))?;
        tracing::debug!(
            iteration = request.iteration,
            start = request.task.0,
            goal = request.task.1,
            presented = request.presented.len(),
            "CORRECT: {}",
            match &answer {
                Answer::Accept => "accept".to_string(),
                Answer::Correct(q) => format!("correction of {} vertices", q.len()),
            }
        );
        let layout = correct::response_layout(&answer)
            .map_err(|e| ServiceError::failed(format!("{CX}: {e}")))?;
        let flags = answer.flags();
        self.prepared = Prepared::Correct(answer);
        Ok(Reply {
            layout,
            flags,
            ..Reply::default()
        })
    }

    fn score(&mut self, payload: &PayloadReader<'_>) -> Result<Reply, ServiceError> {
        const CX: &str = "SCORE";
        let (tasks, paths) = score::read_request(payload).map_err(|e| {
            ServiceError::new(
                e.code(),
                format!("{CX}: tasks (slot 0), path offsets (slot 1) or vertices (slot 2): {e}"),
            )
        })?;
        for (k, (t, p)) in tasks.iter().zip(&paths).enumerate() {
            let cx = format!("{CX}: task {k}");
            self.check_vertex(&cx, "start", t.0)?;
            self.check_vertex(&cx, "goal", t.1)?;
            self.check_path(&cx, p)?;
        }
        let errors = self
            .model
            .score(&tasks, &paths)
            .map_err(|e| ServiceError::new(e.code, format!("{CX}: {}", e.message)))?;
        if errors.len() != tasks.len() {
            return Err(ServiceError::failed(format!(
                "{CX}: the user gave {} errors for {} tasks",
                errors.len(),
                tasks.len()
            )));
        }
        let layout = score::response_layout(errors.len())
            .map_err(|e| ServiceError::failed(format!("{CX}: {e}")))?;
        tracing::debug!(tasks = tasks.len(), "SCORE");
        self.prepared = Prepared::Errors(errors);
        Ok(Reply::with_layout(layout))
    }
}

impl Handler for UserHandler<'_> {
    fn handle(
        &mut self,
        header: &RequestHeader,
        payload: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError> {
        self.prepared = Prepared::Empty;
        let start = Instant::now();
        let mut reply = match header.request_kind() {
            Ok(RequestKind::Correct) => self.correct(header, payload),
            Ok(RequestKind::Score) => self.score(payload),
            _ => Err(ServiceError::new(
                ErrorCode::UnknownKind,
                format!(
                    "a user answers CORRECT ({}) and SCORE ({}), not kind {} ({})",
                    RequestKind::Correct.code(),
                    RequestKind::Score.code(),
                    header.kind,
                    RequestKind::name_of(header.kind)
                ),
            )),
        };
        match &mut reply {
            Ok(r) => {
                // scalars[0]: milliseconds spent on this answer; scalars[1]: fallbacks so far.
                r.scalars[0] = start.elapsed().as_secs_f64() * 1e3;
                r.scalars[1] = self.model.fallbacks() as f64;
            }
            Err(e) => {
                self.prepared = Prepared::Empty;
                // A user without a hidden truth answers every SCORE so, and a person's skipped
                // path is reported by the orchestrator: those are routine, the rest is not.
                if matches!(e.code, ErrorCode::Unsupported | ErrorCode::NoAnswer) {
                    tracing::debug!("{e}");
                } else {
                    tracing::warn!("{e}");
                }
            }
        }
        reply
    }

    fn write(&mut self, out: &mut PayloadWriter<'_>) {
        match &self.prepared {
            Prepared::Empty => {}
            Prepared::Correct(answer) => correct::write_response(out, answer),
            Prepared::Errors(errors) => score::write_response(out, errors),
        }
    }

    fn on_shutdown(&mut self) {
        tracing::info!(
            fallbacks = self.model.fallbacks(),
            "SHUTDOWN received; stopping"
        );
        self.model.on_shutdown();
    }
}

/// A response computed without any transport by [`answer_in_process`].
#[derive(Debug, Clone, PartialEq)]
pub struct InProcessResponse {
    /// The reply's flags, scalars and layout.
    pub reply: Reply,
    /// The payload, as it would be written into shared memory.
    pub words: Vec<u64>,
}

/// Answers one request as [`serve_user`] would, without the transport: the version and section
/// checks of the rpc layer, then the [`UserHandler`] (HELLO and SHUTDOWN get an empty reply).
/// For tests and fuzzing of a model and of the decoding.
pub fn answer_in_process(
    handler: &mut UserHandler<'_>,
    header: &RequestHeader,
    words: &[u64],
) -> Result<InProcessResponse, ServiceError> {
    if header.version != PROTOCOL_VERSION {
        return Err(ProtocolError::BadVersion {
            got: header.version,
        }
        .into());
    }
    let reader = PayloadReader::new(words, &header.sections)?;
    let reply = match header.request_kind() {
        Ok(RequestKind::Hello | RequestKind::Shutdown) => Reply::with_layout(Layout::new()),
        _ => handler.handle(header, &reader)?,
    };
    let mut out = vec![0u64; reply.layout.total_words()];
    let mut writer = PayloadWriter::new(&mut out, &reply.layout)?;
    handler.write(&mut writer);
    Ok(InProcessResponse { reply, words: out })
}

/// Serves `model` as the user of `run` until SHUTDOWN, SIGTERM / SIGINT, the client's death or
/// the parent's ([`ParentWatch`]), then releases the run's ports and node; returns why it
/// stopped. Installs the signal handlers of `crate::process`.
pub fn serve_user(run: &RunId, model: &mut dyn UserModel) -> Result<StopReason, RpcError> {
    let mut should_stop = crate::process::should_stop(ParentWatch::new());
    serve_user_until(run, model, &mut should_stop)
}

/// [`serve_user`] with an explicit `should_stop` check (checked every
/// `crate::rpc::SERVE_TICK` and after each request), e.g. the one
/// [`crate::process::child_main`] passes.
pub fn serve_user_until(
    run: &RunId,
    model: &mut dyn UserModel,
    should_stop: &mut dyn FnMut() -> bool,
) -> Result<StopReason, RpcError> {
    let mut server = Server::create(run, crate::USER)?;
    server.set_info(model.hello());
    tracing::info!(service = server.name(), limits = ?model.limits(), "serving");
    let mut handler = UserHandler::new(model);
    let reason = server.serve(&mut handler, should_stop)?;
    tracing::debug!("user stops: {reason:?}");
    Ok(reason)
}
