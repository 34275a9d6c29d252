//! Shared pieces of the lfc processes: the language-neutral wire format ([`RequestHeader`],
//! [`Layout`], [`PayloadWriter`], [`PayloadReader`]) and one codec per message ([`messages`]);
//! run ids, service names and file cleanup ([`RunId`], [`service_name`], [`cleanup_run`]); a
//! request-response client and server over iceoryx2 shared memory ([`Client`], [`Server`]); a
//! user's trait and serve loop ([`UserModel`], [`serve_user`]); a child process's life (signals,
//! exit codes, errors: [`child_main`]) and supervision of child processes ([`ChildProcess`],
//! [`parent_watch`]).
//!
//! Read `docs/USER_PROTOCOL.md` (byte layouts) and the module docs before writing a peer in
//! another language.

mod features;
pub mod messages;
mod naming;
mod process;
mod protocol;
mod rpc;
mod shm;
pub mod stats;
mod supervise;
#[cfg(feature = "testkit")]
pub mod testkit;
#[cfg(feature = "transport-bench")]
pub mod transport_bench;
mod user;

pub use features::PathFeatures;
pub use naming::{
    cleanup_run, cleanup_stale_runs, iceoryx_root, request_event_name, response_event_name,
    run_config, run_files, service_name, NamingError, RunId, LEARNER, PLANNER, USER,
};
pub use process::{
    child_main, init_logging, request_stop, serve_until_done, should_stop, stop_requested, Exit,
    LOG_ENV,
};
pub use protocol::{
    ErrorCode, Layout, PayloadReader, PayloadWriter, ProtocolError, RequestHeader, RequestKind,
    ResponseHeader, Section, SectionType, UnknownCode, WireKind, MAX_SECTIONS, MESSAGE_CAPACITY,
    PROTOCOL_VERSION,
};
pub use rpc::{
    prepare_service, wait_ready, Client, Handler, PreparedService, Reply, Response, RpcError,
    Server, ServiceError, StopReason, EVENT_DATA, EVENT_DEAD, EVENT_DROPPED, EVENT_ID_MAX,
    POLL_ENV,
};
pub use shm::{check_room, check_room_with, explain_signal, report_own_sigbus, selection_needs};
pub use supervise::{
    cleanup_dead_nodes, describe_status, parent_watch, ChildProcess, CleanupReport, ParentWatch,
    SuperviseError, PARENT_PID_ENV,
};
pub use user::{
    answer_in_process, serve_user, serve_user_until, Answer, CorrectRequest, InProcessResponse,
    Limits, UserHandler, UserModel,
};

/// One error type for callers that mix the modules; every variant's text names the service or
/// process concerned.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// From the rpc layer.
    #[error(transparent)]
    Rpc(#[from] RpcError),
    /// From child supervision.
    #[error(transparent)]
    Supervise(#[from] SuperviseError),
    /// From the wire format.
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
    /// From naming.
    #[error(transparent)]
    Naming(#[from] NamingError),
    /// An I/O error (e.g. from [`cleanup_run`]).
    #[error(transparent)]
    Io(#[from] std::io::Error),
}
