//! `orchestrator explain`: one update of a trial taken apart (what it did to the weights, and
//! why the tasks that got worse did).

use anyhow::Result;

use crate::config::TrialOptions;
use crate::explain::{explain, Explained};

/// Options of `orchestrator explain`.
#[derive(Debug, clap::Args)]
pub struct ExplainArgs {
    /// The trial, as `run` takes it (a simulated user: its hidden weights are the measure).
    #[command(flatten)]
    pub options: TrialOptions,
    /// The iteration whose update to take apart (its correction's, against the weights before).
    #[arg(long, value_name = "K", default_value_t = 1)]
    pub iteration: usize,
    /// Worse tasks to list (most extra hidden cost first).
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub tasks: usize,
    /// Print JSON (every worse task) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Take the update apart and print it.
pub fn run(args: &ExplainArgs) -> Result<()> {
    args.options.check_user_flags()?;
    let config = args.options.config()?;
    let e = explain(&config, args.iteration)?;
    if args.json {
        crate::outln!("{}", serde_json::to_string_pretty(&e)?)?;
        return Ok(());
    }
    print(&e, args.tasks)?;
    Ok(())
}

fn print(e: &Explained, tasks: usize) -> std::io::Result<()> {
    crate::outln!(
        "iteration {} ({}): training error {:.4} -> {:.4}, test {:.4} -> {:.4} (means over the tasks)",
        e.iteration,
        e.event,
        e.train_error.0,
        e.train_error.1,
        e.test_error.0,
        e.test_error.1
    )?;
    crate::outln!(
        "cells: {} lowered (by {:.3} in all, at most {:.3}), {} raised (by {:.3} in all, at most {:.3})",
        e.lowered.count,
        e.lowered.total,
        e.lowered.largest,
        e.raised.count,
        e.raised.total,
        e.raised.largest
    )?;
    crate::outln!("motion weights, before -> after (the user's):")?;
    for m in &e.motion {
        crate::outln!(
            "  {:<10} {:<9} {:>7.3} -> {:>7.3}  ({:.3})",
            m.name,
            m.turn,
            m.before,
            m.after,
            m.hidden
        )?;
    }
    let (better, same, worse) = e.better_same_worse;
    crate::outln!(
        "tasks: {better} better, {same} the same, {worse} worse; the worse add {:.2} of hidden cost, {:.2} from cells and {:.2} from motions",
        e.extra_cost.0,
        e.extra_cost.1,
        e.extra_cost.2
    )?;
    if e.worse.is_empty() {
        return Ok(());
    }
    crate::outln!(
        "{:<5} {:>4}  {:>15}  {:>7} {:>7} {:>7} {:>5}  motions whose travel time changed (before -> after)",
        "set",
        "task",
        "error",
        "extra",
        "cells",
        "motion",
        "new"
    )?;
    for t in e.worse.iter().take(tasks) {
        let motions: Vec<String> = t
            .motions
            .iter()
            .map(|(name, a, b)| format!("{name} {a:.2} -> {b:.2}"))
            .collect();
        crate::outln!(
            "{:<5} {:>4}  {:>6.3} -> {:>6.3}  {:>7.2} {:>7.2} {:>7.2} {:>5}  {}",
            t.set,
            t.index,
            t.error_before,
            t.error_after,
            t.extra_cost,
            t.extra_cells,
            t.extra_motion,
            t.new_cells,
            motions.join(", ")
        )?;
    }
    if e.worse.len() > tasks {
        crate::outln!(
            "(and {} more; --tasks N or --json lists them)",
            e.worse.len() - tasks
        )?;
    }
    Ok(())
}
