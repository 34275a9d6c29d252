//! A small client/server layer over iceoryx2 request-response in shared memory.
//!
//! A service `<name>` of a run consists of three iceoryx2 services:
//!
//! * `lfc/<run>/<name>`: request-response, request `[u64]` with [`RequestHeader`], response
//!   `[u64]` with [`ResponseHeader`] (see [`crate::protocol`]);
//! * `lfc/<run>/<name>/req`: event; the client notifies it (event id [`EVENT_DATA`]) after
//!   sending a request, the server waits on its listener;
//! * `lfc/<run>/<name>/resp`: event; the server notifies it after responding, the client waits
//!   on its listener.
//!
//! Both event services deliver [`EVENT_DEAD`] to the survivors when a peer's notifier is found
//! dead (after iceoryx2's dead-node cleanup, which both sides run periodically while waiting),
//! and [`EVENT_DROPPED`] when a peer drops its notifier.
//!
//! The services are sized for the pipeline: one server, one client, one active request, one
//! response buffer, slices growing by powers of two from [`INITIAL_SLICE_WORDS`] words.
//!
//! iceoryx2 ports are `!Send`: create a [`Server`] or [`Client`] in the thread that uses it.

use std::marker::PhantomData;
use std::time::{Duration, Instant};

use iceoryx2::active_request::ActiveRequest;
use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::pending_response::PendingResponse;
use iceoryx2::port::client::Client as IoxClient;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::server::Server as IoxServer;
use iceoryx2::prelude::{
    ipc, AllocationStrategy, CallbackProgression, EventId, NodeBuilder, NodeName, PortFactory as _,
    SignalHandlingMode, WaitSetAttachmentId, WaitSetBuilder,
};
use iceoryx2::response::Response as IoxResponse;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::request_response::PortFactory as RrFactory;

use crate::naming::{self, NamingError, RunId};
use crate::protocol::WireKind;
use crate::protocol::{
    ErrorCode, Layout, PayloadReader, PayloadWriter, ProtocolError, RequestHeader, RequestKind,
    ResponseHeader, Section, MAX_SECTIONS, PROTOCOL_VERSION,
};
use crate::supervise::{ChildProcess, SuperviseError};

/// Event id a client sends after a request and a server after a response.
pub const EVENT_DATA: usize = 1;
/// Event id delivered when a peer drops its notifier.
pub const EVENT_DROPPED: usize = 2;
/// Event id delivered when a peer's notifier is found dead (its process died).
pub const EVENT_DEAD: usize = 3;
/// Largest event id of the event services.
pub const EVENT_ID_MAX: usize = 15;

/// Initial slice capacity in words of clients and servers (grows by powers of two).
pub const INITIAL_SLICE_WORDS: usize = 1024;
/// Housekeeping interval of [`Server::serve`] (should_stop check, dead-node cleanup).
pub const SERVE_TICK: Duration = Duration::from_millis(200);
/// Longest single wait of [`Client::call`] between liveness checks.
pub const CALL_SLICE: Duration = Duration::from_millis(50);
/// Environment variable: milliseconds a client polls for its response, and a server for its
/// next request, before blocking (default [`DEFAULT_POLL_MS`]; `0` blocks at once).
pub const POLL_ENV: &str = "LFC_POLL_MS";
/// Default of [`POLL_ENV`]. Waking a blocked process takes longer than most requests take to
/// answer; polling (yielding the processor between polls, so runnable processes are not kept
/// off it) for this long answers the requests of an iteration without those wake-ups. Peers
/// idle for longer block on their listener or WaitSet. `docs/PERFORMANCE.md` has the figures.
pub const DEFAULT_POLL_MS: u64 = 10;

/// The polling window of this process (read once).
pub fn poll_window() -> Duration {
    static WINDOW: std::sync::OnceLock<Duration> = std::sync::OnceLock::new();
    *WINDOW.get_or_init(|| {
        let ms = std::env::var(POLL_ENV)
            .ok()
            .and_then(|v| v.trim().parse::<u64>().ok())
            .unwrap_or(DEFAULT_POLL_MS);
        Duration::from_millis(ms)
    })
}

/// How long a server waits after answering SHUTDOWN for the client to take the answer.
pub const SHUTDOWN_LINGER: Duration = Duration::from_secs(1);

const MAX_NODES: usize = 6;

type Rr = RrFactory<ipc::Service, [u64], RequestHeader, [u64], ResponseHeader>;
type ServerPort = IoxServer<ipc::Service, [u64], RequestHeader, [u64], ResponseHeader>;
type ClientPort = IoxClient<ipc::Service, [u64], RequestHeader, [u64], ResponseHeader>;
type Pending = PendingResponse<ipc::Service, [u64], RequestHeader, [u64], ResponseHeader>;
type Active = ActiveRequest<ipc::Service, [u64], RequestHeader, [u64], ResponseHeader>;

/// Errors of the rpc layer. The `Display` text names the service (and, for a dead child, the
/// process and its exit status).
#[derive(Debug, thiserror::Error)]
pub enum RpcError {
    /// A run id or service name is invalid.
    #[error(transparent)]
    Naming(#[from] NamingError),
    /// An iceoryx2 operation failed.
    #[error("{service}: {context}: {error}")]
    Iceoryx {
        /// Service name.
        service: String,
        /// What was being done.
        context: String,
        /// iceoryx2's error.
        error: String,
    },
    /// The service did not become ready (server and its listener present) in time.
    #[error("{service}: not ready after {after:?}")]
    NotReady {
        /// Service name.
        service: String,
        /// The timeout.
        after: Duration,
    },
    /// No response within the timeout.
    #[error("{service}: no response after {after:?}")]
    Timeout {
        /// Service name.
        service: String,
        /// The timeout.
        after: Duration,
    },
    /// The server is gone (its process died or it dropped the request).
    #[error("{service}: server disconnected ({reason})")]
    Disconnected {
        /// Service name.
        service: String,
        /// How it was noticed.
        reason: String,
    },
    /// The server answered with an error status.
    #[error("{service}: {} (code {code}): {message}", ErrorCode::name_of(*code))]
    Remote {
        /// Service name.
        service: String,
        /// The [`ErrorCode`].
        code: u32,
        /// The server's message.
        message: String,
    },
    /// A message violated the wire format.
    #[error("{service}: malformed message: {error}")]
    Protocol {
        /// Service name.
        service: String,
        /// What was wrong.
        error: ProtocolError,
    },
    /// A supervised process died or could not be started (from a liveness check).
    #[error(transparent)]
    Process(#[from] SuperviseError),
}

impl RpcError {
    /// The error code of a [`RpcError::Remote`] error.
    pub fn remote_code(&self) -> Option<u32> {
        match self {
            RpcError::Remote { code, .. } => Some(*code),
            _ => None,
        }
    }
}

fn iox<E: std::fmt::Debug>(service: &str, context: &str) -> impl FnOnce(E) -> RpcError {
    let service = service.to_string();
    let context = context.to_string();
    move |e| RpcError::Iceoryx {
        service,
        context,
        error: format!("{e:?}"),
    }
}

/// An error a [`Handler`] returns: the response gets this status code and message, and the
/// server keeps serving.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{code} (code {}): {message}", code.code())]
pub struct ServiceError {
    /// Not [`ErrorCode::Ok`].
    pub code: ErrorCode,
    /// Text for the response (truncated to 252 bytes on the wire).
    pub message: String,
}

impl ServiceError {
    /// An error with a code and message.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }
    /// [`ErrorCode::Malformed`].
    pub fn malformed(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::Malformed, message)
    }
    /// [`ErrorCode::UnknownKind`] for a request kind.
    pub fn unknown_kind(kind: u32) -> Self {
        Self::new(
            ErrorCode::UnknownKind,
            format!("unknown request kind {kind}"),
        )
    }
    /// [`ErrorCode::OutOfRange`].
    pub fn out_of_range(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::OutOfRange, message)
    }
    /// [`ErrorCode::InvalidValue`].
    pub fn invalid_value(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::InvalidValue, message)
    }
    /// [`ErrorCode::Infeasible`].
    pub fn infeasible(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::Infeasible, message)
    }
    /// [`ErrorCode::Failed`].
    pub fn failed(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::Failed, message)
    }
    /// [`ErrorCode::Unsupported`].
    pub fn unsupported(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::Unsupported, message)
    }
    /// [`ErrorCode::NoAnswer`].
    pub fn no_answer(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::NoAnswer, message)
    }
}

impl From<ProtocolError> for ServiceError {
    fn from(e: ProtocolError) -> Self {
        Self::new(e.code(), e.to_string())
    }
}

/// The prepared answer of a [`Handler`]: the payload layout and the header fields.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Reply {
    /// Layout of the response payload, written by [`Handler::write`].
    pub layout: Layout,
    /// Scalar results.
    pub scalars: [f64; 4],
    /// Kind-specific flags.
    pub flags: u32,
}

impl Reply {
    /// A reply with a payload layout and no scalars or flags.
    pub fn with_layout(layout: Layout) -> Self {
        Self {
            layout,
            ..Self::default()
        }
    }
    /// A reply with scalars only (empty payload).
    pub fn scalars(scalars: [f64; 4]) -> Self {
        Self {
            scalars,
            ..Self::default()
        }
    }
}

/// Computes answers for a [`Server`], in two phases so the answer is written straight into
/// the loaned shared-memory response.
pub trait Handler {
    /// Computes the answer to a request (version and section bounds already checked).
    /// `Err` gives an error response with that code and text; the server keeps serving.
    fn handle(
        &mut self,
        header: &RequestHeader,
        payload: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError>;

    /// Writes the prepared answer into the loaned payload (laid out as the [`Reply`] said).
    /// Called only right after `handle` returned `Ok` for the same request, never for the
    /// server's own replies (HELLO, SHUTDOWN) nor after an error.
    fn write(&mut self, out: &mut PayloadWriter<'_>);

    /// Called when a SHUTDOWN request arrives, before the server answers it and stops.
    fn on_shutdown(&mut self) {}
}

/// Why [`Server::serve`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// A SHUTDOWN request was answered.
    Shutdown,
    /// The `should_stop` check returned true.
    StopRequested,
    /// The client's process died (its notifier was found dead).
    ClientDied,
}

fn node_for(config: &Config, service: &str, role: &str) -> Result<Node<ipc::Service>, RpcError> {
    let mut builder = NodeBuilder::new()
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled);
    if let Ok(name) = NodeName::new(&format!("lfc-{role}")) {
        builder = builder.name(&name);
    }
    builder
        .create::<ipc::Service>()
        .map_err(iox(service, "create node"))
}

struct Services {
    rr: Rr,
    req: EventFactory<ipc::Service>,
    resp: EventFactory<ipc::Service>,
}

fn event_builder(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<iceoryx2::service::builder::event::Builder<ipc::Service>, RpcError> {
    Ok(node
        .service_builder(&naming::iox_service_name(name)?)
        .event()
        .max_listeners(2)
        .max_notifiers(2)
        .max_nodes(MAX_NODES)
        .event_id_max_value(EVENT_ID_MAX)
        .notifier_dropped_event(EventId::new(EVENT_DROPPED))
        .notifier_dead_event(EventId::new(EVENT_DEAD)))
}

fn open_or_create_services(
    node: &Node<ipc::Service>,
    run: &RunId,
    service: &str,
) -> Result<Services, RpcError> {
    let name = naming::service_name(run, service)?;
    let rr = node
        .service_builder(&naming::iox_service_name(&name)?)
        .request_response::<[u64], [u64]>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .max_servers(1)
        .max_clients(1)
        .max_nodes(MAX_NODES)
        .max_active_requests_per_client(1)
        .max_loaned_requests(1)
        .max_response_buffer_size(1)
        .max_borrowed_responses_per_pending_response(1)
        .enable_fire_and_forget_requests(false)
        .open_or_create()
        .map_err(iox(&name, "open or create request-response service"))?;
    let req_name = naming::request_event_name(run, service)?;
    let req = event_builder(node, &req_name)?
        .open_or_create()
        .map_err(iox(&req_name, "open or create event service"))?;
    let resp_name = naming::response_event_name(run, service)?;
    let resp = event_builder(node, &resp_name)?
        .open_or_create()
        .map_err(iox(&resp_name, "open or create event service"))?;
    Ok(Services { rr, req, resp })
}

/// A listener on `listen` and a notifier on `notify` (default event id [`EVENT_DATA`]), in this
/// order: a server listens on the request event and notifies the response event, a client the
/// other way round.
fn event_ports(
    listen: &EventFactory<ipc::Service>,
    notify: &EventFactory<ipc::Service>,
    name: &str,
) -> Result<(Listener<ipc::Service>, Notifier<ipc::Service>), RpcError> {
    let listener = listen
        .listener_builder()
        .create()
        .map_err(iox(name, "create listener"))?;
    let notifier = notify
        .notifier_builder()
        .default_event_id(EventId::new(EVENT_DATA))
        .create()
        .map_err(iox(name, "create notifier"))?;
    Ok((listener, notifier))
}

enum OpenOutcome {
    Open(Box<Services>),
    Missing,
}

fn open_services(
    node: &Node<ipc::Service>,
    run: &RunId,
    service: &str,
) -> Result<OpenOutcome, RpcError> {
    use iceoryx2::service::builder::event::EventOpenError;
    use iceoryx2::service::builder::request_response::RequestResponseOpenError;
    let name = naming::service_name(run, service)?;
    let rr = match node
        .service_builder(&naming::iox_service_name(&name)?)
        .request_response::<[u64], [u64]>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .open()
    {
        Ok(v) => v,
        Err(RequestResponseOpenError::DoesNotExist)
        | Err(RequestResponseOpenError::IsMarkedForDestruction)
        | Err(RequestResponseOpenError::ServiceInCorruptedState) => {
            return Ok(OpenOutcome::Missing)
        }
        Err(e) => return Err(iox(&name, "open request-response service")(e)),
    };
    let open_event = |ev_name: String| -> Result<Option<EventFactory<ipc::Service>>, RpcError> {
        match node
            .service_builder(&naming::iox_service_name(&ev_name)?)
            .event()
            .open()
        {
            Ok(v) => Ok(Some(v)),
            Err(EventOpenError::DoesNotExist)
            | Err(EventOpenError::IsMarkedForDestruction)
            | Err(EventOpenError::ServiceInCorruptedState) => Ok(None),
            Err(e) => Err(iox(&ev_name, "open event service")(e)),
        }
    };
    let Some(req) = open_event(naming::request_event_name(run, service)?)? else {
        return Ok(OpenOutcome::Missing);
    };
    let Some(resp) = open_event(naming::response_event_name(run, service)?)? else {
        return Ok(OpenOutcome::Missing);
    };
    Ok(OpenOutcome::Open(Box::new(Services { rr, req, resp })))
}

fn is_ready(s: &Services) -> bool {
    s.rr.dynamic_config().number_of_servers() >= 1
        && s.req.dynamic_config().number_of_listeners() >= 1
}

fn ready_services(
    node: &Node<ipc::Service>,
    run: &RunId,
    service: &str,
) -> Result<Option<Services>, RpcError> {
    match open_services(node, run, service)? {
        OpenOutcome::Open(s) if is_ready(&s) => Ok(Some(*s)),
        _ => Ok(None),
    }
}

/// Waits until service `service` of `run` exists with at least one server and the server's
/// event listener exists (a notification sent before that would be lost), calling
/// `liveness()` between polls (every 5 ms).
pub fn wait_ready(
    run: &RunId,
    service: &str,
    timeout: Duration,
    liveness: &mut dyn FnMut() -> Result<(), RpcError>,
) -> Result<(), RpcError> {
    let name = naming::service_name(run, service)?;
    let node = node_for(&run.config(), &name, "wait-ready")?;
    let start = Instant::now();
    loop {
        if ready_services(&node, run, service)?.is_some() {
            return Ok(());
        }
        liveness()?;
        if start.elapsed() >= timeout {
            return Err(RpcError::NotReady {
                service: name,
                after: timeout,
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Keeps the three iceoryx2 services of a service alive without a server, so that a peer in
/// another language can open them (iceoryx2 recommends the Rust side creates the services and
/// their event services, with the dead-notifier event id, before it starts a Python peer).
pub struct PreparedService {
    _services: Services,
    _node: Node<ipc::Service>,
}

impl std::fmt::Debug for PreparedService {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PreparedService")
    }
}

/// Creates (or opens) the services of `service` in `run` and keeps them alive until the
/// returned value is dropped. Use before starting a server that is not built on this crate.
pub fn prepare_service(run: &RunId, service: &str) -> Result<PreparedService, RpcError> {
    let name = naming::service_name(run, service)?;
    let node = node_for(&run.config(), &name, "prepare")?;
    let services = open_or_create_services(&node, run, service)?;
    Ok(PreparedService {
        _services: services,
        _node: node,
    })
}

/// The server side of a service.
pub struct Server {
    name: String,
    role: String,
    info: String,
    server: ServerPort,
    listener: Listener<ipc::Service>,
    notifier: Notifier<ipc::Service>,
    services: Services,
    _node: Node<ipc::Service>,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server").field("name", &self.name).finish()
    }
}

impl Server {
    /// Creates (or opens, if prepared) the services of `service` in `run`, then its listener,
    /// notifier and server port, in this order (so a visible server implies its listener).
    pub fn create(run: &RunId, service: &str) -> Result<Self, RpcError> {
        let name = naming::service_name(run, service)?;
        let node = node_for(&run.config(), &name, &format!("{service}-server"))?;
        let services = open_or_create_services(&node, run, service)?;
        let (listener, notifier) = event_ports(&services.req, &services.resp, &name)?;
        let server = services
            .rr
            .server_builder()
            .initial_max_slice_len(INITIAL_SLICE_WORDS)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_responses_per_request(1)
            .create()
            .map_err(iox(&name, "create server"))?;
        let info = format!(
            "{service} pid={} protocol={PROTOCOL_VERSION} lfc-shared={}",
            std::process::id(),
            env!("CARGO_PKG_VERSION")
        );
        Ok(Self {
            name,
            role: service.to_string(),
            info,
            server,
            listener,
            notifier,
            services,
            _node: node,
        })
    }

    /// The full service name, `lfc/<run>/<service>`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The role (the service part of the name).
    pub fn role(&self) -> &str {
        &self.role
    }

    /// Sets the text answered to HELLO (default: `"<service> pid=… protocol=1 lfc-shared=…"`).
    pub fn set_info(&mut self, info: impl Into<String>) {
        self.info = info.into();
    }

    /// Serves requests until a SHUTDOWN request (answered first), until `should_stop()`
    /// returns true (checked every `SERVE_TICK` and after each request), or until the client's
    /// process is found dead. Blocks on a WaitSet (listener + interval); no busy polling.
    /// HELLO and SHUTDOWN are answered by the server itself.
    pub fn serve(
        &mut self,
        handler: &mut dyn Handler,
        should_stop: &mut dyn FnMut() -> bool,
    ) -> Result<StopReason, RpcError> {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(iox(&self.name, "create waitset"))?;
        let listener_guard = waitset
            .attach_notification(&self.listener)
            .map_err(iox(&self.name, "attach listener"))?;
        let tick_guard = waitset
            .attach_interval(SERVE_TICK)
            .map_err(iox(&self.name, "attach interval"))?;
        loop {
            if let Some(reason) = self.process_requests(handler)? {
                return Ok(reason);
            }
            if should_stop() {
                return Ok(StopReason::StopRequested);
            }
            let polled = Instant::now();
            let mut pending = false;
            while polled.elapsed() < poll_window() {
                if self.server.has_requests().unwrap_or(false) {
                    pending = true;
                    break;
                }
                std::thread::yield_now();
            }
            if pending {
                continue;
            }
            let mut dead = false;
            let mut tick = false;
            let listener = &self.listener;
            waitset
                .wait_and_process_once(|id: WaitSetAttachmentId<ipc::Service>| {
                    if id.has_event_from(&listener_guard) {
                        let _ = listener.try_wait(|a| {
                            if a.id.as_value() == EVENT_DEAD {
                                dead = true;
                            }
                        });
                    }
                    if id.has_event_from(&tick_guard) {
                        tick = true;
                    }
                    CallbackProgression::Continue
                })
                .map_err(iox(&self.name, "wait"))?;
            if tick {
                // Runs iceoryx2's dead-node cleanup, which delivers EVENT_DEAD for a dead client.
                let _ = self.services.req.try_cleanup_dead_nodes();
            }
            if dead {
                // Answer whatever is still queued, then stop.
                if let Some(reason) = self.process_requests(handler)? {
                    return Ok(reason);
                }
                return Ok(StopReason::ClientDied);
            }
        }
    }

    fn process_requests(&self, handler: &mut dyn Handler) -> Result<Option<StopReason>, RpcError> {
        let mut stop = None;
        while let Some(active) = self
            .server
            .receive()
            .map_err(iox(&self.name, "receive request"))?
        {
            let header = *active.user_header();
            let outcome = self.answer(&active, &header, handler);
            if header.request_kind() == Ok(RequestKind::Shutdown)
                && header.version == PROTOCOL_VERSION
            {
                stop = Some(StopReason::Shutdown);
            }
            if let Err(e) = &outcome {
                tracing::warn!("{}: could not answer request: {e}", self.name);
            }
            let _ = self.notifier.notify();
            if stop.is_some() && outcome.is_ok() {
                // A client drops the responses of a server port that is gone before it read
                // them: keep the port until the client has taken the answer (it then drops
                // its pending response) or SHUTDOWN_LINGER has passed.
                let start = Instant::now();
                while active.is_connected() && start.elapsed() < SHUTDOWN_LINGER {
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
            drop(active);
            if stop.is_some() {
                break;
            }
        }
        Ok(stop)
    }

    fn answer(
        &self,
        active: &Active,
        header: &RequestHeader,
        handler: &mut dyn Handler,
    ) -> Result<(), RpcError> {
        // Who writes the payload: the handler only for a reply its own `handle` just made. A
        // reply of the server itself (HELLO, SHUTDOWN) never reaches `Handler::write`, so what a
        // failed or earlier request left in the handler cannot be written into it.
        let mut from_handler = false;
        let result = if header.version != PROTOCOL_VERSION {
            Err(ServiceError::from(ProtocolError::BadVersion {
                got: header.version,
            }))
        } else {
            match PayloadReader::new(active.payload(), &header.sections) {
                Err(e) => Err(ServiceError::from(e)),
                Ok(reader) => match header.request_kind() {
                    Ok(RequestKind::Hello) => Ok(Reply {
                        layout: Layout::new(),
                        scalars: [PROTOCOL_VERSION as f64, std::process::id() as f64, 0.0, 0.0],
                        flags: 0,
                    }),
                    Ok(RequestKind::Shutdown) => {
                        handler.on_shutdown();
                        Ok(Reply::default())
                    }
                    _ => {
                        from_handler = true;
                        handler.handle(header, &reader)
                    }
                },
            }
        };
        let mut response_header = ResponseHeader {
            kind: header.kind,
            sequence: header.sequence,
            ..ResponseHeader::default()
        };
        match result {
            Ok(reply) => {
                response_header.scalars = reply.scalars;
                response_header.flags = reply.flags;
                response_header.sections = reply.layout.sections();
                if header.request_kind() == Ok(RequestKind::Hello) {
                    response_header.set_message(&self.info);
                }
                let words = reply.layout.total_words();
                match active.loan_slice_uninit(words) {
                    Ok(mut loan) => {
                        *loan.user_header_mut() = response_header;
                        // SAFETY: the payload lies in iceoryx2's shared-memory data segment,
                        // memory mapped from the OS (zero-filled when created) and only ever
                        // written with plain u64 data, so every byte is initialized; all bit
                        // patterns are valid u64.
                        let mut response = unsafe { loan.assume_init() };
                        match PayloadWriter::new(response.payload_mut(), &reply.layout) {
                            Ok(mut writer) if from_handler => handler.write(&mut writer),
                            Ok(_) => {}
                            Err(e) => {
                                drop(response);
                                return self.send_error(active, header, &ServiceError::from(e));
                            }
                        }
                        response.send().map_err(iox(&self.name, "send response"))
                    }
                    Err(e) => {
                        let err = ServiceError::failed(format!(
                            "could not loan a response of {words} words: {e:?}"
                        ));
                        self.send_error(active, header, &err)
                    }
                }
            }
            Err(err) => self.send_error(active, header, &err),
        }
    }

    fn send_error(
        &self,
        active: &Active,
        header: &RequestHeader,
        err: &ServiceError,
    ) -> Result<(), RpcError> {
        let mut response_header = ResponseHeader {
            kind: header.kind,
            sequence: header.sequence,
            status: if err.code == ErrorCode::Ok {
                ErrorCode::Failed.code()
            } else {
                err.code.code()
            },
            ..ResponseHeader::default()
        };
        response_header.set_message(&err.message);
        let mut loan = active
            .loan_slice_uninit(0)
            .map_err(iox(&self.name, "loan error response"))?;
        *loan.user_header_mut() = response_header;
        // SAFETY: a zero-length slice has no elements to initialize.
        let response = unsafe { loan.assume_init() };
        response
            .send()
            .map_err(iox(&self.name, "send error response"))
    }
}

/// A received response; borrows the client until dropped (one request at a time) and reads
/// the payload in place from shared memory.
pub struct Response<'c> {
    response: IoxResponse<ipc::Service, [u64], ResponseHeader>,
    _pending: Pending,
    sections: [Section; MAX_SECTIONS],
    _client: PhantomData<&'c mut Client>,
}

impl std::fmt::Debug for Response<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Response")
            .field("header", self.header())
            .finish()
    }
}

impl Response<'_> {
    /// The response header (in shared memory).
    pub fn header(&self) -> &ResponseHeader {
        self.response.user_header()
    }

    /// The scalar results.
    pub fn scalars(&self) -> [f64; 4] {
        self.header().scalars
    }

    /// The flags.
    pub fn flags(&self) -> u32 {
        self.header().flags
    }

    /// The message text (HELLO info).
    pub fn message(&self) -> String {
        self.header().message()
    }

    /// A reader over the payload, in place (no copy); its sections were validated on receipt.
    pub fn payload(&self) -> PayloadReader<'_> {
        match PayloadReader::new(self.response.payload(), &self.sections) {
            Ok(r) => r,
            // The sections were validated against this same payload when it was received.
            Err(_) => PayloadReader::empty(),
        }
    }
}

/// The client side of a service.
pub struct Client {
    name: String,
    sequence: u64,
    client: ClientPort,
    notifier: Notifier<ipc::Service>,
    listener: Listener<ipc::Service>,
    services: Services,
    _node: Node<ipc::Service>,
}

impl std::fmt::Debug for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client").field("name", &self.name).finish()
    }
}

impl Client {
    /// Connects to service `service` of `run`, waiting up to `timeout` for it to be ready.
    pub fn connect(run: &RunId, service: &str, timeout: Duration) -> Result<Self, RpcError> {
        Self::connect_with(run, service, timeout, &mut || Ok(()))
    }

    /// Like [`Client::connect`], calling `liveness()` while waiting (e.g. the child's
    /// [`crate::supervise::ChildProcess::check_alive`]).
    pub fn connect_with(
        run: &RunId,
        service: &str,
        timeout: Duration,
        liveness: &mut dyn FnMut() -> Result<(), RpcError>,
    ) -> Result<Self, RpcError> {
        let name = naming::service_name(run, service)?;
        let node = node_for(&run.config(), &name, &format!("{service}-client"))?;
        let start = Instant::now();
        let services = loop {
            if let Some(s) = ready_services(&node, run, service)? {
                break s;
            }
            liveness()?;
            if start.elapsed() >= timeout {
                return Err(RpcError::NotReady {
                    service: name,
                    after: timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let (listener, notifier) = event_ports(&services.resp, &services.req, &name)?;
        let client = services
            .rr
            .client_builder()
            .initial_max_slice_len(INITIAL_SLICE_WORDS)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_active_requests(1)
            .create()
            .map_err(iox(&name, "create client"))?;
        Ok(Self {
            name,
            sequence: 0,
            client,
            notifier,
            listener,
            services,
            _node: node,
        })
    }

    /// The full service name, `lfc/<run>/<service>`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Sends a request and waits for its response.
    ///
    /// The payload is laid out by `layout` and written in place into the loaned shared memory by
    /// `fill` (which must write every section). Waits on the response listener in slices of at
    /// most `CALL_SLICE`, calling `liveness()` between slices; fails with
    /// [`RpcError::Timeout`] after `timeout`, [`RpcError::Disconnected`] if the server goes
    /// away, [`RpcError::Remote`] if it answers with an error status.
    pub fn call<F>(
        &mut self,
        kind: impl WireKind,
        scalars: [f64; 4],
        layout: &Layout,
        fill: F,
        timeout: Duration,
        liveness: &mut dyn FnMut() -> Result<(), RpcError>,
    ) -> Result<Response<'_>, RpcError>
    where
        F: FnOnce(&mut PayloadWriter<'_>),
    {
        let kind = kind.wire();
        self.sequence += 1;
        let sequence = self.sequence;
        let mut loan = self
            .client
            .loan_slice_uninit(layout.total_words())
            .map_err(iox(&self.name, "loan request"))?;
        *loan.user_header_mut() = RequestHeader::new(kind, sequence, scalars, layout.sections());
        // SAFETY: the payload lies in iceoryx2's shared-memory data segment, memory mapped from
        // the OS (zero-filled when created) and only ever written with plain u64 data, so every
        // byte is initialized; all bit patterns are valid u64.
        let mut request = unsafe { loan.assume_init() };
        {
            let mut writer =
                PayloadWriter::new(request.payload_mut(), layout).map_err(|error| {
                    RpcError::Protocol {
                        service: self.name.clone(),
                        error,
                    }
                })?;
            fill(&mut writer);
        }
        let pending = request.send().map_err(iox(&self.name, "send request"))?;
        if pending.number_of_server_connections() == 0 {
            return Err(RpcError::Disconnected {
                service: self.name.clone(),
                reason: "no server connected".into(),
            });
        }
        self.notifier
            .notify()
            .map_err(iox(&self.name, "notify server"))?;

        let start = Instant::now();
        while start.elapsed() < poll_window().min(timeout) {
            if let Some(response) = pending
                .receive()
                .map_err(iox(&self.name, "receive response"))?
            {
                return self.accept(response, pending, kind, sequence);
            }
            std::thread::yield_now();
        }
        let mut slices = 0u32;
        loop {
            if let Some(response) = pending
                .receive()
                .map_err(iox(&self.name, "receive response"))?
            {
                return self.accept(response, pending, kind, sequence);
            }
            if !pending.is_connected() {
                if let Some(response) = pending
                    .receive()
                    .map_err(iox(&self.name, "receive response"))?
                {
                    return self.accept(response, pending, kind, sequence);
                }
                return Err(RpcError::Disconnected {
                    service: self.name.clone(),
                    reason: "the server dropped the request".into(),
                });
            }
            liveness()?;
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Err(RpcError::Timeout {
                    service: self.name.clone(),
                    after: timeout,
                });
            }
            let wait = CALL_SLICE.min(timeout - elapsed);
            let mut dead = false;
            self.listener
                .timed_wait(
                    |a| {
                        if a.id.as_value() == EVENT_DEAD {
                            dead = true;
                        }
                    },
                    wait,
                )
                .map_err(iox(&self.name, "wait for response"))?;
            slices += 1;
            if slices.is_multiple_of(4) {
                // Runs iceoryx2's dead-node cleanup, which delivers EVENT_DEAD for a dead server.
                let _ = self.services.resp.try_cleanup_dead_nodes();
            }
            if dead && pending.receive().ok().flatten().is_none() {
                return Err(RpcError::Disconnected {
                    service: self.name.clone(),
                    reason: "the server's process died".into(),
                });
            }
        }
    }

    fn accept(
        &self,
        response: IoxResponse<ipc::Service, [u64], ResponseHeader>,
        pending: Pending,
        kind: u32,
        sequence: u64,
    ) -> Result<Response<'_>, RpcError> {
        let header = *response.user_header();
        let protocol = |error| RpcError::Protocol {
            service: self.name.clone(),
            error,
        };
        if header.version != PROTOCOL_VERSION {
            return Err(protocol(ProtocolError::BadVersion {
                got: header.version,
            }));
        }
        if header.status != ErrorCode::Ok.code() {
            return Err(RpcError::Remote {
                service: self.name.clone(),
                code: header.status,
                message: header.message(),
            });
        }
        if header.sequence != sequence || header.kind != kind {
            return Err(protocol(ProtocolError::Unexpected {
                what: format!(
                    "response to kind {} seq {} for request kind {kind} seq {sequence}",
                    header.kind, header.sequence
                ),
            }));
        }
        PayloadReader::new(response.payload(), &header.sections).map_err(protocol)?;
        Ok(Response {
            response,
            _pending: pending,
            sections: header.sections,
            _client: PhantomData,
        })
    }

    /// Sends HELLO; returns the server's info text.
    pub fn hello(&mut self, timeout: Duration) -> Result<String, RpcError> {
        let r = self.call(
            RequestKind::Hello,
            [0.0; 4],
            &Layout::new(),
            |_| {},
            timeout,
            &mut || Ok(()),
        )?;
        Ok(r.message())
    }

    /// Sends SHUTDOWN and waits for its answer.
    pub fn shutdown(
        &mut self,
        timeout: Duration,
        liveness: &mut dyn FnMut() -> Result<(), RpcError>,
    ) -> Result<(), RpcError> {
        self.call(
            RequestKind::Shutdown,
            [0.0; 4],
            &Layout::new(),
            |_| {},
            timeout,
            liveness,
        )
        .map(|_| ())
    }
}
impl ChildProcess {
    /// A liveness check for [`Client::call`]: fails once the child has exited. (It lives with
    /// the client it serves, so supervision does not depend on the transport.)
    pub fn liveness(&mut self) -> impl FnMut() -> Result<(), RpcError> + '_ {
        move || self.check_alive().map_err(RpcError::from)
    }
}
