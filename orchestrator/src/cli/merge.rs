//! `orchestrator merge DIR… --out DIR`: shard folders combined into what one unsharded run
//! writes; `orchestrator status DIR`: how far an experiment is.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;

/// Options of `orchestrator merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The shard folders (`experiment … --shard I/N --out DIR`), all of one experiment.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// The folder of the merged results.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace the results in `--out` if it holds some.
    #[arg(long)]
    pub overwrite: bool,
}

/// Merge the shards and print the tables.
pub fn run(args: &MergeArgs) -> Result<()> {
    let started = Instant::now();
    let (out, merged) = crate::experiment::merge::merge(&args.dirs, &args.out, args.overwrite)?;
    let wall = started.elapsed().as_secs_f64();
    let figures = crate::cli::plot::draw_or_warn(out.root());
    for (exp, arms) in merged.experiments.iter().zip(&merged.summaries) {
        crate::cli::experiment::save_arm_table(&out, &exp.name, arms)?;
    }
    for (exp, arms) in merged.experiments.iter().zip(&merged.summaries) {
        crate::cli::experiment::print_table(&exp.title, &exp.name, arms, wall)?;
    }
    crate::cli::plot::print_drawn(&figures)?;
    crate::outln!(
        "merged {} trials of {} folders in {:.2} s (figures {:.2} s more); results in {}",
        merged.trials,
        args.dirs.len(),
        wall,
        started.elapsed().as_secs_f64() - wall,
        out.root().display()
    )?;
    Ok(())
}

/// Options of `orchestrator status`.
#[derive(Debug, clap::Args)]
pub struct StatusArgs {
    /// A folder `experiment --slurm` wrote, or an experiment's or a shard's folder.
    pub dir: PathBuf,
}

/// Print the status.
pub fn status(args: &StatusArgs) -> Result<()> {
    crate::experiment::status::print(&args.dir)
}
