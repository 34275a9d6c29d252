//! `orchestrator experiment`: the paper's experiments with their arms and many trials.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use serde_json::json;

use crate::commands::run::RunArgs;
use crate::experiment::{preset, run_experiment, summarise, ArmSummary, RunOptions};
use crate::results::{fresh_out_dir, OutDir, DEFAULT_OUT_PARENT};
use crate::runner::World;

/// Options of `orchestrator experiment`.
#[derive(Debug, clap::Args)]
pub struct ExperimentArgs {
    /// `exp1` (λ), `exp2` (naive vs QP), `exp3` (user types), `exp5` (active selection) or
    /// `all` (the paper's three).
    #[arg(long, default_value = "all")]
    pub preset: String,
    /// Trials per arm.
    #[arg(long, default_value_t = 24)]
    pub trials: usize,
    /// Trials run at the same time (each with its own processes and run id).
    #[arg(long, default_value_t = 2)]
    pub jobs: usize,
    /// Continue the saved trials in `--out` instead of starting over.
    #[arg(long)]
    pub resume: bool,
    /// Shared settings (map, iterations, test tasks, constraints, ε, seed of trial 0, timeout,
    /// `--in-process`, `--out`); each arm sets its own λ, method, user and training tasks.
    #[command(flatten)]
    pub base: RunArgs,
}

/// Run the experiments and print their tables.
pub fn run(args: &ExperimentArgs) -> Result<()> {
    if args.trials == 0 {
        return Err(crate::exit::InputError("--trials 0: expected at least 1 trial".into()).into());
    }
    if args.jobs == 0 {
        return Err(crate::exit::InputError("--jobs 0: expected at least 1".into()).into());
    }
    let base = args.base.config();
    base.validate()?;
    let experiments = preset(&args.preset, &base)?;
    let out = match (&args.base.out, args.resume) {
        (Some(dir), true) => OutDir::create(dir)?,
        (Some(dir), false) => OutDir::create_new(dir, args.base.overwrite)?,
        (None, true) => {
            return Err(crate::exit::InputError(
                "--resume: give the folder of the experiment to continue with --out DIR".into(),
            )
            .into())
        }
        (None, false) => OutDir::create_new(
            &fresh_out_dir(Path::new(DEFAULT_OUT_PARENT), "experiment")?,
            false,
        )?,
    };
    let world = World::load(&base)?;
    out.write_json(
        "config.json",
        &json!({
            "preset": args.preset,
            "trials": args.trials,
            "jobs": args.jobs,
            "seed_of_trial_0": base.seed,
            "base": base,
            "arms": experiments.iter().map(|e| json!({
                "experiment": e.name,
                "title": e.title,
                "arms": e.arms.iter().map(|a| json!({"arm": a.name, "config": a.config})).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "orchestrator_version": env!("CARGO_PKG_VERSION"),
            "transport": if args.base.in_process { "in-process" } else { "iceoryx2" },
        }),
    )?;
    let opts = RunOptions {
        trials: args.trials,
        jobs: args.jobs,
        seed: base.seed,
        in_process: args.base.in_process,
        resume: args.resume,
        progress: true,
    };
    let mut all: Vec<ArmSummary> = Vec::new();
    let mut walls = Vec::new();
    let started = Instant::now();
    for exp in &experiments {
        let t = Instant::now();
        let trials = run_experiment(exp, &world, &out, &opts)?;
        let wall = t.elapsed().as_secs_f64();
        let summaries: Vec<ArmSummary> = exp
            .arms
            .iter()
            .zip(&trials)
            .map(|(arm, s)| summarise(&exp.name, arm, s))
            .collect();
        walls.push(json!({"experiment": exp.name, "wall_s": wall}));
        all.extend(summaries.iter().cloned());
        // Saved before it is printed: a reader that goes away ends the printing, not the results.
        out.write_json(
            "summary.json",
            &json!({ "arms": all, "wall": walls, "total_wall_s": started.elapsed().as_secs_f64() }),
        )?;
        print_table(&exp.title, &exp.name, &summaries, wall)?;
    }
    let figures = crate::commands::plot::draw_or_warn(out.root());
    crate::commands::plot::print_drawn(&figures)?;
    crate::outln!(
        "all done in {:.1} s; results in {}",
        started.elapsed().as_secs_f64(),
        out.root().display()
    )?;
    Ok(())
}

/// Print one experiment's table.
pub fn print_table(
    title: &str,
    name: &str,
    arms: &[ArmSummary],
    wall_s: f64,
) -> std::io::Result<()> {
    crate::outln!("\n{name}: {title}  ({:.1} s)", wall_s)?;
    crate::outln!(
        "{:<12} {:>6} {:>15} {:>22} {:>22} {:>8} {:>9} {:>8}   paper (train / test)",
        "arm",
        "trials",
        "k=0 train/test",
        "final train [q1, q3]",
        "final test [q1, q3]",
        "train=0",
        "L>R>S u",
        "median r"
    )?;
    let share = |x: Option<f64>| x.map_or("-".into(), |v| format!("{:.0} %", 100.0 * v));
    let r = |x: Option<f64>| x.map_or("-".into(), |v| format!("{v:.3}"));
    for a in arms {
        crate::outln!(
            "{:<12} {:>6} {:>7.3}/{:<7.3} {:>7.3} [{:.3}, {:.3}] {:>7.3} [{:.3}, {:.3}] {:>7.0} % {:>9} {:>8}   {}",
            a.arm,
            a.trials,
            a.initial_train_median,
            a.initial_test_median,
            a.final_train_median,
            a.final_train_quartiles[0],
            a.final_train_quartiles[1],
            a.final_test_median,
            a.final_test_quartiles[0],
            a.final_test_quartiles[1],
            100.0 * a.share_train_zero,
            share(a.motion_order_right_share),
            r(a.cell_weight_correlation_median),
            a.paper
        )?;
    }
    crate::outln!(
        "L>R>S u: share of trials whose learned motion weights put every left turn above every right turn above straight (hidden: 4, 1.5, 1); median r: median Pearson correlation of learned and hidden cell weights over the cells the trial's paths and corrections touched"
    )
}
