//! `orchestrator compare DIR ARM_A ARM_B` (or `--against ARM`): paired differences of two arms
//! of an experiment folder on the same seeds, with a bootstrap interval and the Wilcoxon
//! signed-rank test.

use std::path::PathBuf;

use anyhow::Result;

use crate::exit::InputError;
use crate::experiment::compare::{against_all, compare, LEVEL, RESAMPLES};

/// Options of `orchestrator compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    /// An experiment folder (or a merged one).
    pub dir: PathBuf,
    /// The arm compared, and the arm it is compared with (their errors' differences
    /// `ARM_A − ARM_B`: below 0, ARM_A's error is lower).
    #[arg(num_args = 0..=2, value_names = ["ARM_A", "ARM_B"])]
    pub arms: Vec<String>,
    /// Every other arm of its experiment against this one (and, with `--with`, this arm too
    /// against its namesake in the other folder).
    #[arg(long, value_name = "ARM", conflicts_with = "arms")]
    pub against: Option<String>,
    /// The iterations to compare at (repeatable) [default: each trial's last].
    #[arg(long = "at", value_name = "K")]
    pub at: Vec<usize>,
    /// Take the arm compared with (ARM_B, or `--against`'s) from this folder: another run of
    /// the same experiment file (ARM_B may then be ARM_A's own name).
    #[arg(long, value_name = "DIR")]
    pub with: Option<PathBuf>,
}

/// Compare and print the table.
pub fn run(args: &CompareArgs) -> Result<()> {
    let pairs = match (&args.against, args.arms.as_slice()) {
        // with another folder, ARM of this one is compared with ARM of that one too
        (Some(r), []) => {
            let mut pairs = against_all(&args.dir, r)?;
            if args.with.is_some() {
                pairs.insert(0, (r.clone(), r.clone()));
            }
            pairs
        }
        (None, [a, b]) => vec![(a.clone(), b.clone())],
        _ => {
            return Err(
                InputError("compare: give two arms (ARM_A ARM_B) or --against ARM".into()).into(),
            )
        }
    };
    let at: Vec<Option<usize>> = if args.at.is_empty() {
        vec![None]
    } else {
        args.at.iter().map(|&k| Some(k)).collect()
    };
    let rows = compare(&args.dir, args.with.as_deref(), &pairs, &at)?;
    crate::outln!(
        "{:<24} {:<24} {:>4} {:<5} {:>5} {:>5} {:>6} {:>10} {:>23} {:>7} {:>7} {:>8} {:>7}",
        "arm",
        "against",
        "k",
        "tasks",
        "pairs",
        "lower",
        "higher",
        "median d",
        format!("{:.0} % interval", LEVEL * 100.0),
        "W+",
        "W-",
        "p",
        "effect"
    )?;
    for r in &rows {
        crate::outln!(
            "{:<24} {:<24} {:>4} {:<5} {:>5} {:>5} {:>6} {:>10.4} [{:>9.4}, {:>9.4}] {:>7.1} {:>7.1} {:>8.4} {:>7.3}",
            r.arm,
            r.against,
            r.k,
            r.tasks,
            r.pairs,
            r.better,
            r.worse,
            r.median,
            r.interval.0,
            r.interval.1,
            r.test.w_plus,
            r.test.w_minus,
            r.test.p_two_sided,
            r.test.effect
        )?;
    }
    crate::outln!(
        "d = error(arm) − error(against) on the same seed (below 0: the arm's error is lower; lower, higher: the pairs where it is); interval: percentile bootstrap of the median d, {RESAMPLES} resamples; W+, W−: Wilcoxon signed-rank sums (zeros left out, ties at mean ranks); p: its exact two-sided p-value; effect: the matched-pairs rank-biserial correlation (W+ − W−) / (W+ + W−)"
    )?;
    Ok(())
}
