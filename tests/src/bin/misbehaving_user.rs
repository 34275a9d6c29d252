//! A user process that misbehaves on purpose, for the fault tests: it speaks the user protocol
//! (`docs/USER_PROTOCOL.md`) but answers CORRECT in one wrong way chosen by `--mode`.
//!
//! ```text
//! misbehaving_user --mode MODE [--pid-file FILE] --run-id ID --map MAP --downsample N --seed S
//!                  [--lattice FILE (appended by the orchestrator; ignored, the map is loaded)]
//! ```
//!
//! Modes: `hang` (never answers), `out-of-range` (a vertex id off the lattice), `no-edge` (two
//! vertices no edge joins), `wrong-start` (a path that starts elsewhere), `empty` (a correction
//! with no vertices), `no-section` (says "corrected" but sends no path), `costlier` (a real
//! lattice path that costs more than the presented one under its hidden weights), `inconsistent`
//! (no hidden truth; answers with the presented path plus a full circle of four left turns, a
//! "correction" that is worse under every admissible weight, so the QP becomes infeasible),
//! `bad-version` (a raw iceoryx2 server, as a foreign peer would write one, whose CORRECT
//! answers carry protocol version 99), `segfault` (dies of SIGSEGV on its first CORRECT),
//! `fill-shm` (on its first CORRECT fills `/dev/shm`, then writes into shared memory it cannot
//! get and dies of the SIGBUS that raises; it refuses to run on a `/dev/shm` of 64 MiB or more,
//! so that only a test's private small tmpfs is ever filled).

//!
//! The modes that answer well-formed but wrong corrections go through
//! `lfc_shared::UserModel` as any Rust user does; `no-section` (a header that says
//! "corrected" with no section) wraps the model's handler, and `bad-version` is a raw iceoryx2
//! server: those messages cannot be written through the trait. Unknown flags (`--lattice FILE`)
//! are ignored.

use std::process::ExitCode;

use lfc_shared::messages::correct;
use lfc_shared::{parent_watch, RunId, Server, USER};
use lfc_shared::{Answer, CorrectRequest, UserHandler, UserModel};
use lfc_shared::{ErrorCode, PayloadReader, PayloadWriter, RequestHeader, RequestKind};
use lfc_shared::{Handler, Reply, ServiceError};
use planner::{CostMap, Lattice, Planner, PrimitiveSet};

/// How the user misbehaves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Hang,
    OutOfRange,
    NoEdge,
    WrongStart,
    Empty,
    NoSection,
    Costlier,
    Inconsistent,
    BadVersion,
    Segfault,
    FillShm,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "hang" => Mode::Hang,
            "out-of-range" => Mode::OutOfRange,
            "no-edge" => Mode::NoEdge,
            "wrong-start" => Mode::WrongStart,
            "empty" => Mode::Empty,
            "no-section" => Mode::NoSection,
            "costlier" => Mode::Costlier,
            "inconsistent" => Mode::Inconsistent,
            "bad-version" => Mode::BadVersion,
            "segfault" => Mode::Segfault,
            "fill-shm" => Mode::FillShm,
            other => return Err(format!("unknown --mode {other}")),
        })
    }
}

struct Bad {
    mode: Mode,
    planner: Planner,
    hidden_w: Vec<f64>,
    hidden_u: Vec<f64>,
}

impl Bad {
    /// A real path for the task that avoids the presented one's cells (priced very high).
    fn detour(&mut self, task: (u32, u32), presented: &[u32]) -> Result<Vec<u32>, ServiceError> {
        let mut w = vec![1.0; self.planner.lattice().cells()];
        let f = self
            .planner
            .lattice()
            .path_features(presented)
            .map_err(|e| ServiceError::invalid_value(e.to_string()))?;
        for (j, _) in f.env {
            w[j as usize] = 50.0;
        }
        let u = vec![1.0; self.planner.lattice().primitives().len()];
        self.planner
            .plan(&w, &u, task.0, task.1)
            .map(|p| p.vertices)
            .map_err(|e| ServiceError::failed(e.to_string()))
    }

    /// The presented path with a full circle (four `L(1,1)`, back to the same pose) inserted at
    /// the first vertex where it fits.
    fn with_loop(&self, p: &[u32]) -> Option<Vec<u32>> {
        let lat = self.planner.lattice();
        let left = |v: u32| {
            lat.out_edges(v)
                .find(|&(_, _, l)| l == 1)
                .map(|(_, t, _)| t)
        };
        for i in 0..p.len() {
            let v1 = left(p[i]);
            let v2 = v1.and_then(left);
            let v3 = v2.and_then(left);
            if let (Some(a), Some(b), Some(c)) = (v1, v2, v3) {
                if left(c) == Some(p[i]) {
                    let mut q = p[..=i].to_vec();
                    q.extend([a, b, c]);
                    q.extend_from_slice(&p[i..]);
                    return Some(q);
                }
            }
        }
        None
    }

    /// `C(P)` under its hidden truth, NaN for a path that is not a lattice path.
    fn cost(&self, p: &[u32]) -> f64 {
        self.planner
            .lattice()
            .path_features(p)
            .map(|f| f.cost(&self.hidden_w, &self.hidden_u))
            .unwrap_or(f64::NAN)
    }
}

impl UserModel for Bad {
    fn hello(&self) -> String {
        format!("misbehaving_user {:?}", self.mode)
    }

    fn correct(&mut self, req: &CorrectRequest<'_>) -> Result<Answer, ServiceError> {
        let (task, presented) = (req.task, req.presented);
        Ok(Answer::Correct(match self.mode {
            Mode::Segfault => {
                // dies as a crashing user does: of SIGSEGV, with its ports open
                // Rust's runtime handles SIGSEGV (to report stack overflows): restore the
                // default action first, so the signal ends the process as a crash does.
                // SAFETY: signal(2) and raise(2) with valid signal numbers; the process ends.
                unsafe {
                    libc::signal(libc::SIGSEGV, libc::SIG_DFL);
                    libc::raise(libc::SIGSEGV);
                }
                unreachable!("SIGSEGV ends the process")
            }
            Mode::FillShm => fill_shm_and_touch(),
            Mode::Hang => loop {
                std::thread::sleep(std::time::Duration::from_secs(3600));
            },
            Mode::OutOfRange => vec![task.0, 99_999_999, task.1],
            Mode::NoEdge => vec![task.0, task.1],
            Mode::WrongStart => presented.get(1..).unwrap_or_default().to_vec(),
            Mode::Empty => Vec::new(),
            Mode::Costlier => {
                let q = self.detour(task, presented)?;
                if self.cost(&q) > self.cost(presented) {
                    q
                } else {
                    // the detour happens to be better: nothing costlier at hand, so accept
                    return Ok(Answer::Accept);
                }
            }
            Mode::Inconsistent => self
                .with_loop(presented)
                .unwrap_or_else(|| presented.to_vec()),
            // answered by `NoSection` and `raw_bad_version`, never here
            Mode::NoSection | Mode::BadVersion => {
                return Err(ServiceError::failed(format!(
                    "{:?} has a raw path",
                    self.mode
                )))
            }
        }))
    }

    fn score(
        &mut self,
        tasks: &[(u32, u32)],
        paths: &[Vec<u32>],
    ) -> Result<Vec<f64>, ServiceError> {
        if self.mode == Mode::Inconsistent {
            return Err(ServiceError::new(
                ErrorCode::Unsupported,
                "this user has no hidden truth",
            ));
        }
        let mut errors = Vec::with_capacity(tasks.len());
        for (&(s, g), p) in tasks.iter().zip(paths) {
            let c = self
                .planner
                .lattice()
                .path_features(p)
                .map(|f| f.cost(&self.hidden_w, &self.hidden_u))
                .map_err(|e| ServiceError::invalid_value(e.to_string()))?;
            let best = self
                .planner
                .plan(&self.hidden_w, &self.hidden_u, s, g)
                .map_err(|e| ServiceError::failed(e.to_string()))?
                .cost;
            errors.push(c / best - 1.0);
        }
        Ok(errors)
    }
}

/// The raw path of `no-section`: CORRECT is answered "corrected" with no section at all (the
/// trait always sends the section of a correction); everything else goes to the model.
struct NoSection<'m>(UserHandler<'m>);

impl Handler for NoSection<'_> {
    fn handle(
        &mut self,
        header: &RequestHeader,
        r: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError> {
        if header.kind == RequestKind::Correct {
            return Ok(Reply {
                flags: correct::CORRECTED,
                ..Reply::default()
            });
        }
        self.0.handle(header, r)
    }

    fn write(&mut self, out: &mut PayloadWriter<'_>) {
        self.0.write(out)
    }
}

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let (Some(mode), Some(run), Some(map)) = (
        arg(&args, "--mode"),
        arg(&args, "--run-id"),
        arg(&args, "--map"),
    ) else {
        eprintln!("misbehaving_user: --mode, --run-id and --map are required");
        return ExitCode::from(2);
    };
    let mode: Mode = match mode.parse() {
        Ok(m) => m,
        Err(e) => {
            eprintln!("misbehaving_user: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(f) = arg(&args, "--pid-file") {
        let _ = std::fs::write(f, std::process::id().to_string());
    }
    let factor = arg(&args, "--downsample")
        .and_then(|d| d.parse().ok())
        .unwrap_or(1);
    let (Ok(run), Ok(map)) = (RunId::new(&run), CostMap::load(&map, factor)) else {
        eprintln!("misbehaving_user: bad --run-id or --map");
        return ExitCode::from(2);
    };
    let lattice = Lattice::build(&map, &PrimitiveSet::paper());
    // its hidden truth: a penalty on the left half of the map, the paper's motion preferences
    let hidden_w = (0..map.cells())
        .map(|j| {
            if j % map.width() < map.width() / 2 {
                3.0
            } else {
                1.0
            }
        })
        .collect();
    let hidden_u = vec![1.0, 4.0, 4.0, 4.0, 1.5, 1.5, 1.5];
    let mut model = Bad {
        mode,
        planner: Planner::new(lattice),
        hidden_w,
        hidden_u,
    };
    let mut gone = parent_watch();
    let result = match mode {
        Mode::BadVersion => raw_bad_version(&run, &mut gone),
        Mode::NoSection => Server::create(&run, USER)
            .and_then(|mut server| {
                server.serve(&mut NoSection(UserHandler::new(&mut model)), &mut gone)
            })
            .map(|_| ())
            .map_err(Into::into),
        _ => lfc_shared::serve_user_until(&run, &mut model, &mut gone)
            .map(|_| ())
            .map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("misbehaving_user: {e}");
            ExitCode::from(1)
        }
    }
}

/// A server written against iceoryx2 directly (the services are created by
/// `lfc_shared::prepare_service` with the documented settings), answering CORRECT with a response
/// header whose version is 99 and SCORE with UNSUPPORTED; SHUTDOWN ends it.
fn raw_bad_version(
    run: &RunId,
    gone: &mut dyn FnMut() -> bool,
) -> Result<(), Box<dyn std::error::Error>> {
    use iceoryx2::prelude::*;
    use lfc_shared::ResponseHeader;
    let _prepared = lfc_shared::prepare_service(run, USER)?;
    let node = NodeBuilder::new()
        .config(&run.config())
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()?;
    let name = lfc_shared::service_name(run, USER)?;
    let rr = node
        .service_builder(&name.as_str().try_into()?)
        .request_response::<[u64], [u64]>()
        .request_user_header::<RequestHeader>()
        .response_user_header::<ResponseHeader>()
        .open()?;
    let req_name = lfc_shared::request_event_name(run, USER)?;
    let resp_name = lfc_shared::response_event_name(run, USER)?;
    let req = node
        .service_builder(&req_name.as_str().try_into()?)
        .event()
        .open()?;
    let resp = node
        .service_builder(&resp_name.as_str().try_into()?)
        .event()
        .open()?;
    let _listener = req.listener_builder().create()?;
    let notifier = resp.notifier_builder().create()?;
    let server = rr
        .server_builder()
        .initial_max_slice_len(16)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()?;
    loop {
        if gone() {
            return Ok(());
        }
        while let Some(active) = server.receive()? {
            let kind = active.user_header().kind;
            let mut header = ResponseHeader {
                version: 99,
                kind,
                sequence: active.user_header().sequence,
                ..ResponseHeader::default()
            };
            if kind != RequestKind::Correct {
                // only the corrections are malformed; it has no hidden truth to score with
                header.version = lfc_shared::PROTOCOL_VERSION;
                header.status = if kind == RequestKind::Shutdown {
                    ErrorCode::Ok.code()
                } else {
                    ErrorCode::Unsupported.code()
                };
            }
            let mut loan = active.loan_slice_uninit(0)?;
            *loan.user_header_mut() = header;
            let response = loan.write_from_fn(|_| 0u64);
            response.send()?;
            notifier.notify()?;
            if kind == RequestKind::Shutdown {
                return Ok(());
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

/// Fills `/dev/shm` with a file, then writes into a fresh shared mapping there: the kernel has no
/// page for it and raises SIGBUS, as it does in any process of a run when `/dev/shm` is full.
fn fill_shm_and_touch() -> ! {
    use std::io::Write;
    use std::os::fd::AsRawFd;
    // SAFETY: statfs(2) into a zeroed struct of its type, with a valid C string.
    let total = unsafe {
        let mut st: libc::statfs = std::mem::zeroed();
        if libc::statfs(c"/dev/shm".as_ptr(), &mut st) != 0 {
            std::process::exit(2);
        }
        st.f_blocks as u64 * st.f_bsize as u64
    };
    if total >= 64 << 20 {
        eprintln!("misbehaving_user: fill-shm runs only on a small private /dev/shm");
        std::process::exit(2);
    }
    let pid = std::process::id();
    if let Ok(mut f) = std::fs::File::create(format!("/dev/shm/lfc-test-filler-{pid}")) {
        let chunk = [0xA5u8; 4096];
        while f.write_all(&chunk).is_ok() {}
    }
    let Ok(f) = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(true)
        .open(format!("/dev/shm/lfc-test-touch-{pid}"))
    else {
        std::process::exit(2);
    };
    let len = 1 << 20;
    if f.set_len(len as u64).is_err() {
        std::process::exit(2);
    }
    // SAFETY: a shared mapping of a file we own, `len` bytes, written once at its start; the
    // write faults (SIGBUS) because tmpfs has no page left to back it.
    unsafe {
        let p = libc::mmap(
            std::ptr::null_mut(),
            len,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_SHARED,
            f.as_raw_fd(),
            0,
        );
        if p == libc::MAP_FAILED {
            std::process::exit(2);
        }
        std::ptr::write_volatile(p.cast::<u8>(), 1);
    }
    eprintln!("misbehaving_user: fill-shm: the write into a full /dev/shm did not fault");
    std::process::exit(2)
}
