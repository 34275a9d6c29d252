//! `orchestrator preferences`: a simulated user's hidden cell weights as a weight grid file.

use std::path::PathBuf;

use anyhow::Result;
use planner::{CostMap, PrimitiveSet};
use user_sim::MotionPreferences;
use user_sim::{hidden_preferences, Source};

use crate::exit::input;

/// Options of `orchestrator preferences`.
#[derive(Debug, clap::Args)]
pub struct PreferencesArgs {
    /// `campus` (the embedded map), a Moving AI `.map` file or a ROS map_server `.yaml` file.
    #[arg(long, default_value_t = planner::MapSource::Campus)]
    pub map: planner::MapSource,
    /// Cost cells of N × N map pixels.
    #[arg(long, default_value_t = 1)]
    pub downsample: usize,
    /// The trial seed the simulated user's areas are drawn with.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Areas drawn from the map's constraint library of 60.
    #[arg(long, default_value_t = 25)]
    pub constraints: usize,
    /// The weight grid file to write (format in `user_sim::grid`, `docs/USER_PROTOCOL.md`).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// The hidden cell weights `w*` that `user_sim` draws for `map` with `seed` and `constraints`
/// areas of the map's constraint library.
pub fn hidden_cell_weights(map: &CostMap, seed: u64, constraints: usize) -> Result<Vec<f64>> {
    let source = Source::Library { count: constraints };
    let hidden = hidden_preferences(map, &PrimitiveSet::paper(), source, seed)
        .map_err(|e| input(format!("--constraints {constraints}: {e}")))?;
    Ok(hidden.w().to_vec())
}

/// Write the hidden cell weights `w*` that `user_sim` draws for this map, seed and number of
/// areas, so that a user of one's own (or `run --preferences`) can start from them.
pub fn run(args: &PreferencesArgs) -> Result<()> {
    let map = super::map::load_map(&args.map, args.downsample)?;
    let w = hidden_cell_weights(&map, args.seed, args.constraints)?;
    user_sim::write_grid_file(&args.out, &w, map.width())
        .map_err(|e| input(format!("--out: {e}")))?;
    let m = MotionPreferences::default();
    crate::outln!(
        "wrote {} ({} × {} cell weights of seed {} with {} areas; motion weights straight / right / left {} / {} / {})",
        args.out.display(),
        map.width(),
        map.height(),
        args.seed,
        args.constraints,
        m.straight,
        m.right,
        m.left,
    )?;
    Ok(())
}
