//! `orchestrator export RESULTS_DIR --nav2 OUT_DIR`: learned weights for the robot's own planner.

use std::path::PathBuf;

use anyhow::Result;

/// Options of `orchestrator export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// A results folder written by `run` or `experiment`.
    pub dir: PathBuf,
    /// Write, per trial, the learned cell weights as a ROS map (YAML + PGM, Nav2's 0–100 cost
    /// scale) and the learned motion weights as Smac planner parameters into this folder.
    #[arg(long, value_name = "OUT_DIR")]
    pub nav2: PathBuf,
    /// The path the primitive file will have on the robot, for `smac_planner.yaml`'s
    /// `lattice_filepath` (the file itself is copied into each trial's folder; without this
    /// flag the path is its name there).
    #[arg(long, value_name = "PATH")]
    pub lattice_path: Option<PathBuf>,
}

/// Export and list the folders written.
pub fn run(args: &ExportArgs) -> Result<()> {
    for dir in crate::results::export_nav2(&args.dir, &args.nav2, args.lattice_path.as_deref())? {
        crate::outln!("wrote {}", dir.display())?;
    }
    Ok(())
}
