//! The web user's command line and start-up: the lattice, the listening socket, the token,
//! the line with the address to open.

use std::io::Write;
use std::net::{IpAddr, SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;

use lfc_shared::{ParentWatch, RunId};
use user_sim::{HiddenArgs, SetupError, WorldArgs};

use crate::model::WebUser;
use crate::page::Board;
use crate::picture::map_png;
use crate::record::Recorder;
use crate::server::{self, App, Token, DEFAULT_BIND, DEFAULT_PORT};
use crate::session::Session;
use crate::snap::Snapper;
use crate::study::Study;

/// Command line of the web user. The orchestrator appends `--run-id --map --downsample --seed
/// --lattice` to any user command; `orchestrator run --user web` adds `--bind`, `--port`,
/// `--iterations`, `--record` and `--final-weights` (and, with `--show-preferences`,
/// `--constraints` or `--preferences`).
#[derive(Debug, Clone, clap::Parser)]
#[command(
    name = "web_user",
    version,
    about = "A person as the user: the user protocol over iceoryx2 on one side, a web page on the other (docs/WEB_USER.md)."
)]
pub struct WebArgs {
    /// The run, the map, the lattice and the seed (shared with `user_sim`).
    #[command(flatten)]
    pub world: WorldArgs,
    /// Study mode: show the person the hidden preferences of the simulated trial of this seed
    /// (its penalty and reward areas on the map, its motion costs as text) as the instruction
    /// to follow, and answer SCORE with them, so the run records errors.
    #[arg(long)]
    pub show_preferences: bool,
    /// Where the hidden preferences shown with `--show-preferences` come from.
    #[command(flatten)]
    pub hidden: HiddenArgs,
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
    /// The weight grid file in which the orchestrator leaves the final learned cell weights
    /// `w^K` before it shuts the user down; the end-of-run summary shows them.
    #[arg(long, value_name = "FILE")]
    pub final_weights: Option<PathBuf>,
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
    let (run, map, lattice) = args.world.load()?;
    let study = if args.show_preferences {
        let hidden = args.hidden.hidden(&map, &lattice, args.world.seed)?;
        Some(
            Study::new(&map, &lattice, hidden)
                .map_err(SetupError::at("the hidden preferences to show"))?,
        )
    } else {
        None
    };
    let (map, lattice) = (Arc::new(map), Arc::new(lattice));
    let recorder = match &args.record {
        Some(p) => {
            Some(Recorder::open(p).map_err(SetupError::at(format!("--record {}", p.display())))?)
        }
        None => None,
    };
    let listener = server::bind(args.bind, args.port).map_err(SetupError::at(format!(
        "--bind {} --port {}",
        args.bind, args.port
    )))?;
    let addr = listener.local_addr().map_err(SetupError::at(format!(
        "--bind {} --port {}",
        args.bind, args.port
    )))?;
    let token = Token::random();
    let png = map_png(&map).map_err(SetupError::at("the map image"))?;
    let session = Arc::new(Session::new(recorder));
    let board = Board {
        map: Arc::clone(&map),
        lattice: Arc::clone(&lattice),
        snapper: Snapper::new(Arc::clone(&map), Arc::clone(&lattice)),
        iterations: args.iterations,
        instruction: study.as_ref().map(|s| s.instruction.clone()),
    };
    let mut app = App::new(Arc::clone(&session), board, token.clone(), png);
    let mut scorer = None;
    if let Some(study) = study {
        app = app.with_preferences(study.png);
        scorer = Some(study.scorer);
    }
    let app = Arc::new(app);
    if !args.bind.is_loopback() {
        tracing::warn!(
            "web_user listens on {addr}: reachable from the network (the token is still needed)"
        );
    }
    let mut out = std::io::stdout().lock();
    writeln!(out, "open {}", server::open_url(addr, &token))
        .and_then(|()| out.flush())
        .map_err(SetupError::at("printing the address to open"))?;
    let mut model = WebUser::new(session, map, lattice, watch);
    if let Some(scorer) = scorer {
        model = model.with_scorer(scorer);
    }
    if let Some(path) = &args.final_weights {
        model = model.with_final_weights(path.clone());
    }
    Ok(WebSetup {
        run,
        model,
        listener,
        addr,
        app,
    })
}
