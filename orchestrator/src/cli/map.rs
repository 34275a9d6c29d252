//! `orchestrator map`: what a map looks like to the planner.

use anyhow::Result;
use planner::{CostMap, Lattice, LatticeFile};

use planner::WorldArgs;

use crate::exit::input;

/// Options of `orchestrator map`.
#[derive(Debug, clap::Args)]
pub struct MapArgs {
    /// Also write the cost map (after downsampling) as a Moving AI `.map` file: `.` free,
    /// `@` obstacle (for tools that read only that format, such as the Python user package).
    #[arg(long, value_name = "FILE")]
    pub export: Option<std::path::PathBuf>,
    /// Also write the lattice (cost cells after downsampling, headings, primitives and their
    /// footprints with exact per-cell lengths) as a lattice file, JSON, version 1 (version 2
    /// for a primitive file's set): the file
    /// the orchestrator gives user commands as `--lattice PATH` (docs/USER_PROTOCOL.md,
    /// "The lattice file").
    #[arg(long, value_name = "FILE")]
    pub export_lattice: Option<std::path::PathBuf>,
    /// The map and the primitive set.
    #[command(flatten)]
    pub world: WorldArgs,
}

/// Load the map named by the flags, as bad input on failure.
pub fn load_map(map: &planner::MapSource, downsample: usize) -> Result<CostMap> {
    CostMap::load(map, downsample).map_err(input)
}

/// Print the map's size, its free cells, the lattice's vertices and edges, and draw it.
pub fn run(args: &MapArgs) -> Result<()> {
    let (map, set) = args.world.load().map_err(input)?;
    let t = std::time::Instant::now();
    let lattice = Lattice::build(&map, &set);
    let build = t.elapsed();
    crate::outln!(
        "map        {} (downsample {})",
        args.world.map,
        args.world.downsample
    )?;
    if !args.world.primitives.is_paper() {
        crate::outln!(
            "primitives {}: {} headings, {} motions in {} classes",
            args.world.primitives,
            set.headings(),
            lattice.times().len(),
            set.len()
        )?;
    }
    crate::outln!(
        "size       {} × {} = {} cells",
        map.width(),
        map.height(),
        map.cells()
    )?;
    crate::outln!(
        "free       {} cells ({:.1} %)",
        map.free_cells(),
        100.0 * map.free_cells() as f64 / map.cells() as f64
    )?;
    crate::outln!("vertices   {}", lattice.num_vertices())?;
    crate::outln!("edges      {}", lattice.num_edges())?;
    crate::outln!("lattice    built in {:.1} ms", build.as_secs_f64() * 1e3)?;
    if let Some(path) = &args.export {
        std::fs::write(path, movingai_text(&map))
            .map_err(|e| input(format!("--export {}: cannot write: {e}", path.display())))?;
        crate::outln!("exported   {}", path.display())?;
    }
    if let Some(path) = &args.export_lattice {
        LatticeFile::new(
            &map,
            &lattice,
            &args.world.map.to_string(),
            args.world.downsample,
        )
        .write(path)
        .map_err(|e| input(format!("--export-lattice {e}")))?;
        crate::outln!("lattice    {}", path.display())?;
    }
    crate::outln!()?;
    crate::out!("{}", draw(&map, 120))?;
    Ok(())
}

/// The cost map as a Moving AI map (`type octile`, `height`, `width`, `map`, rows of `.` / `@`).
pub fn movingai_text(map: &CostMap) -> String {
    let mut s = format!(
        "type octile\nheight {}\nwidth {}\nmap\n",
        map.height(),
        map.width()
    );
    for row in 0..map.height() {
        for col in 0..map.width() {
            s.push(if map.is_obstacle(map.index(col, row)) {
                '@'
            } else {
                '.'
            });
        }
        s.push('\n');
    }
    s
}

/// The map as text (`#` obstacle, `.` free), scaled down to at most `max_cols` columns.
pub fn draw(map: &CostMap, max_cols: usize) -> String {
    let step = map.width().div_ceil(max_cols.max(1)).max(1);
    let mut s = String::new();
    for row in (0..map.height()).step_by(step) {
        for col in (0..map.width()).step_by(step) {
            let blocked = (row..(row + step).min(map.height()))
                .flat_map(|r| (col..(col + step).min(map.width())).map(move |c| (c, r)))
                .filter(|&(c, r)| map.is_obstacle(map.index(c, r)))
                .count();
            let total = step.min(map.width() - col) * step.min(map.height() - row);
            s.push(if 2 * blocked > total { '#' } else { '.' });
        }
        s.push('\n');
    }
    s
}
