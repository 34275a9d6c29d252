//! The web user's command line and start-up: the lattice, the listening socket, the token,
//! the line with the address to open.

use std::io::Write;
use std::net::{IpAddr, SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;

use lfc_shared::{ParentWatch, RunId};
use planner::{CostMap, Lattice, PrimitiveSet};

use crate::model::WebUser;
use crate::page::Board;
use crate::picture::map_png;
use crate::record::Recorder;
use crate::server::{self, App, Token, DEFAULT_BIND, DEFAULT_PORT};
use crate::session::Session;
use crate::snap::Snapper;

/// Command line of the web user. The orchestrator appends `--run-id --map --downsample --seed
/// --lattice` to any user command; `orchestrator run --user web` adds `--bind`, `--port`,
/// `--iterations` and `--record`.
#[derive(Debug, Clone, clap::Parser)]
#[command(
    name = "web_user",
    version,
    about = "A person as the user: the user protocol over iceoryx2 on one side, a web page on the other (docs/WEB_USER.md)."
)]
pub struct WebArgs {
    /// The run id: the user service is `lfc/<run-id>/user`.
    #[arg(long, value_name = "ID")]
    pub run_id: String,
    /// Map: `campus`, a Moving AI `.map` file or a ROS map_server `.yaml` file (used when no
    /// `--lattice` is given).
    #[arg(long, value_name = "MAP")]
    pub map: String,
    /// Cost cells of N × N map pixels.
    #[arg(long, value_name = "N")]
    pub downsample: usize,
    /// The trial seed (informational: a person has no random choices).
    #[arg(long, value_name = "S")]
    pub seed: u64,
    /// The run's lattice file: the map and the lattice come from it.
    #[arg(long, value_name = "FILE")]
    pub lattice: Option<PathBuf>,
    /// Address to listen on; anything but loopback makes the page reachable from the network
    /// (it still needs the token).
    #[arg(long, value_name = "ADDR", default_value_t = DEFAULT_BIND)]
    pub bind: IpAddr,
    /// Port to listen on (0: any free port).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_PORT)]
    pub port: u16,
    /// The run's iterations K, shown as "iteration k of K".
    #[arg(long, value_name = "K")]
    pub iterations: Option<u64>,
    /// Append what the person did, one JSON line per answer, to this file.
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
}

/// Why the web user could not start (all bad input: exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{what}")]
pub struct SetupError {
    /// The flag or file concerned.
    pub what: String,
    /// What was wrong.
    #[source]
    pub source: Box<dyn std::error::Error + Send + Sync + 'static>,
}

fn at<E: Into<Box<dyn std::error::Error + Send + Sync + 'static>>>(
    what: impl Into<String>,
) -> impl FnOnce(E) -> SetupError {
    let what = what.into();
    move |e| SetupError {
        what,
        source: e.into(),
    }
}

/// Everything the web user serves: the run, the model, the socket and the server's state.
#[derive(Debug)]
pub struct WebSetup {
    /// The run.
    pub run: RunId,
    /// The model the iceoryx2 side serves.
    pub model: WebUser,
    /// The bound socket.
    pub listener: TcpListener,
    /// Where it listens.
    pub addr: SocketAddr,
    /// The server's state.
    pub app: Arc<App>,
}

/// Load the lattice, bind the socket, make the token and the session, and print the line
/// with the address to open (`open http://…/?token=…`) on stdout.
pub fn setup(args: &WebArgs) -> Result<WebSetup, SetupError> {
    let watch = ParentWatch::new();
    let run = RunId::new(&args.run_id).map_err(at(format!("--run-id {:?}", args.run_id)))?;
    if args.downsample == 0 {
        return Err(at("--downsample 0")(
            "expected a whole number of at least 1",
        ));
    }
    let (map, lattice) = match &args.lattice {
        Some(path) => planner::LatticeFile::read(path)
            .and_then(|f| f.lattice(path))
            .map_err(at(format!("--lattice {}", path.display())))?,
        None => {
            let map = CostMap::load(&args.map, args.downsample).map_err(at(format!(
                "--map {} --downsample {}",
                args.map, args.downsample
            )))?;
            let lattice = Lattice::build(&map, &PrimitiveSet::paper());
            (map, lattice)
        }
    };
    let (map, lattice) = (Arc::new(map), Arc::new(lattice));
    let recorder = match &args.record {
        Some(p) => Some(Recorder::open(p).map_err(at(format!("--record {}", p.display())))?),
        None => None,
    };
    let listener = server::bind(args.bind, args.port)
        .map_err(at(format!("--bind {} --port {}", args.bind, args.port)))?;
    let addr = listener
        .local_addr()
        .map_err(at(format!("--bind {} --port {}", args.bind, args.port)))?;
    let token = Token::random();
    let png = map_png(&map).map_err(at("the map image"))?;
    let session = Arc::new(Session::new(recorder));
    let board = Board {
        map: Arc::clone(&map),
        lattice: Arc::clone(&lattice),
        snapper: Snapper::new(Arc::clone(&map), Arc::clone(&lattice)),
        iterations: args.iterations,
    };
    let app = Arc::new(App::new(Arc::clone(&session), board, token.clone(), png));
    if !args.bind.is_loopback() {
        tracing::warn!(
            "web_user listens on {addr}: reachable from the network (the token is still needed)"
        );
    }
    let mut out = std::io::stdout().lock();
    writeln!(out, "open {}", server::open_url(addr, &token))
        .and_then(|()| out.flush())
        .map_err(at("printing the address to open"))?;
    let model = WebUser::new(session, map, lattice, watch);
    Ok(WebSetup {
        run,
        model,
        listener,
        addr,
        app,
    })
}
