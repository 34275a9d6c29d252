//! Shared pieces of the lfc processes: the language-neutral wire format ([`protocol`]), run ids,
//! service names and file cleanup ([`naming`]), a request-response client/server over iceoryx2
//! shared memory ([`rpc`]), a user's trait and serve loop ([`user`]), a child process's life
//! (signals, exit codes, errors: [`process`]) and supervision of child processes
//! ([`supervise`]).
//!
//! Read `docs/USER_PROTOCOL.md` (byte layouts) and the module docs before writing a peer in
//! another language.

pub mod features;
pub mod messages;
pub mod naming;
pub mod process;
pub mod protocol;
pub mod rpc;
pub mod shm;
pub mod supervise;
#[cfg(feature = "testkit")]
pub mod testkit;
#[cfg(feature = "transport-bench")]
pub mod transport_bench;
pub mod user;

pub use naming::{
    cleanup_run, cleanup_stale_runs, run_config, run_files, service_name, NamingError, RunId,
    LEARNER, PLANNER, USER,
};
pub use protocol::{
    ErrorCode, Layout, PayloadReader, PayloadWriter, ProtocolError, RequestHeader, RequestKind,
    ResponseHeader, Section, SectionType, MAX_SECTIONS, MESSAGE_CAPACITY, PROTOCOL_VERSION,
};
pub use rpc::{
    prepare_service, wait_ready, Client, Handler, PreparedService, Reply, Response, RpcError,
    Server, ServiceError, StopReason,
};
pub use supervise::{
    cleanup_dead_nodes, parent_watch, ChildProcess, CleanupReport, ParentWatch, SuperviseError,
};
pub use user::{serve_user, serve_user_until, Answer, CorrectRequest, Limits, UserModel};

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
