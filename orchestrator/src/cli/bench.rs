//! `orchestrator bench`: parse the options, run the benchmarks (`crate::bench`).

use std::path::PathBuf;

use anyhow::Result;

/// Options of `orchestrator bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Fewer repetitions and sizes (under a minute).
    #[arg(long)]
    pub quick: bool,
    /// Folder for `bench.json`.
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
    /// Folder of the real maps the scaling rows use (`Berlin_1_256.map`), relative to the
    /// working directory; without it those rows are skipped with a message.
    #[arg(long, default_value = "../shared/maps")]
    pub maps: PathBuf,
    /// The Python peer the peer rows run.
    #[arg(long, default_value = "../shared/peer/peer.py")]
    pub peer_script: PathBuf,
    /// Python with numpy, scipy, networkx and cvxpy for the peer comparison
    /// (`../shared/peer/peer.py`); without it the peer rows are skipped with a message.
    #[arg(long, default_value = ".venv-peer/bin/python")]
    pub peer_python: PathBuf,
    /// Python with the `lfc_user` package (`python/`) for the Python-user rows; without it they
    /// are skipped with a message.
    #[arg(long, default_value = "python/.venv/bin/python")]
    pub user_python: PathBuf,
    /// The primitive set of the rows that measure one against the targets (lattice
    /// build, 10-task query and one trial over IPC on campus) and of a second series of the
    /// scaling rows: `paper`, a Nav2 `.json` or an SBPL `.mprim` file [default: the Nav2 `diff`
    /// file `nav2_diff_r0.5_res0.05.json` in `../primitives` beside `--maps`; without it those
    /// rows are skipped with a message]. Every other row uses the paper's set.
    #[arg(long, value_name = "paper|FILE.json|FILE.mprim")]
    pub primitives: Option<planner::PrimitiveChoice>,
    /// Angular speed ω of that set's turns in place, rad/s.
    #[arg(long, value_name = "RAD/S", default_value_t = planner::DEFAULT_ANGULAR_SPEED)]
    pub angular_speed: f64,
    /// Only the rows of that primitive set (on campus and its scaling series), not the table.
    #[arg(long)]
    pub set_rows_only: bool,
    /// Internal: measure one size of the scaling benchmark in this process and print it as JSON
    /// (the parent runs each size in its own process, so each peak memory is its own).
    #[arg(long, hide = true)]
    pub scaling_case: Option<usize>,
    /// Internal: serve the iceoryx2 side of the transport benchmark for this run id.
    #[arg(long, hide = true)]
    pub iox_server: Option<String>,
    /// Internal: serve the Unix-socket side of the transport benchmark at this path.
    #[arg(long, hide = true)]
    pub uds_server: Option<PathBuf>,
}

/// Run the benchmarks (or one of the internal child modes).
pub fn run(args: &BenchArgs) -> Result<()> {
    if let Some(side) = args.scaling_case {
        // the paper's set unless a set is given (the parent gives the set series' one)
        let set = args
            .primitives
            .clone()
            .unwrap_or_default()
            .load(args.angular_speed)
            .map_err(crate::exit::input)?;
        return crate::bench::scaling_case(side, &args.maps, &set);
    }
    if let Some(run) = &args.iox_server {
        let run = lfc_shared::RunId::new(run).map_err(crate::exit::input)?;
        return lfc_shared::transport_bench::iox_server(&run).map_err(|e| anyhow::anyhow!("{e}"));
    }
    if let Some(path) = &args.uds_server {
        return lfc_shared::transport_bench::uds_server(path).map_err(|e| anyhow::anyhow!("{e}"));
    }
    crate::bench::run(&crate::bench::Options {
        quick: args.quick,
        out: args.out.clone(),
        maps: args.maps.clone(),
        peer_python: args.peer_python.clone(),
        peer_script: args.peer_script.clone(),
        user_python: args.user_python.clone(),
        primitives: args.primitives.clone(),
        angular_speed: args.angular_speed,
        set_rows_only: args.set_rows_only,
    })
}
