//! What a trial learned, as files a researcher can load without Rust, and how it compares with
//! a simulated user's hidden truth (`docs/RESULTS.md` describes every file).
//!
//! Each trial writes, in `weights/<experiment>-<arm>-<trial>/` of its results folder:
//! - `learned_weights.csv`: the final cell weights `w^K` as a weight grid ([`user_sim::grid`],
//!   numbers in Rust's shortest round-trip form, so reading it back gives `w^K` bit for bit; it
//!   can be given back to a later run as `--preferences`);
//! - `learned_weights.json`: the final motion weights `u^K` with the primitives' names
//!   ([`MotionWeightsFile`]);
//! - `hidden_weights.csv` and `hidden_weights.json`: the simulated user's `w*` and `u*` (not for
//!   a user process given by `--user-cmd`: its truth, if it has one, is its own);
//! - `path_lengths.csv`: per cell, the total length of every presented path `P^k` and every
//!   correction `Q^k` learned from inside it (a weight grid too): the cells with a positive
//!   length are the ones the correlation in `summary.json` is taken over;
//! - with `--save-weights every`, `iterations/learned_weights_kNNN.csv` and `.json`: the weights
//!   after each iteration `k = 0..K` (K + 1 pairs of files; `k = 0` is the prior), written as the
//!   iteration ends.

use std::path::PathBuf;

use anyhow::{Context, Result};
use planner::{PrimitiveSet, Turn};
use serde::{Deserialize, Serialize};
use user_sim::HiddenPreferences;

use super::folder::{OutDir, TrialKey};
use crate::config::{SaveWeights, TrialConfig, UserSpec, FINAL_MOTIONS_FILE, FINAL_WEIGHTS_FILE};
use crate::exit::input;
use crate::trial::TrialState;
use crate::trial::World;
use lfc_shared::stats::median_iqr;

/// How much one motion weight must exceed another to count as above it in
/// [`motion_order_right`] (the solvers' results are exact to far better than this).
pub const ORDER_MARGIN: f64 = 1e-9;

/// One primitive's weight in a `*_weights.json` file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionWeight {
    /// Its index `l` in the motion features `η` and weights `u`.
    pub index: usize,
    /// The planner's name of the primitive (`S(0,1)`, `L(2,1)`, `R(-1,2)`, …).
    pub name: String,
    /// Its motion class: `straight`, `left` or `right`.
    pub turn: String,
    /// Its weight `u_l` (cost per second of travel on it).
    pub weight: f64,
}

/// A `learned_weights.json` or `hidden_weights.json` file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionWeightsFile {
    /// `learned` or `hidden`.
    pub weights: String,
    /// The iteration `k` after which the learned weights were taken (`None` for hidden ones).
    pub iteration: Option<usize>,
    /// One entry per primitive, in feature order.
    pub primitives: Vec<MotionWeight>,
}

impl MotionWeightsFile {
    /// The file of motion weights `u` over `primitives`.
    pub fn new(
        weights: &str,
        iteration: Option<usize>,
        primitives: &PrimitiveSet,
        u: &[f64],
    ) -> Self {
        Self {
            weights: weights.into(),
            iteration,
            primitives: primitives
                .iter()
                .zip(u)
                .enumerate()
                .map(|(index, (p, &weight))| MotionWeight {
                    index,
                    name: p.name.clone(),
                    turn: turn_name(p.turn()).into(),
                    weight,
                })
                .collect(),
        }
    }
}

/// The lower-case name of a motion class.
pub fn turn_name(turn: Turn) -> &'static str {
    turn.name()
}

/// How a trial's learned weights compare with the hidden ones (all `None` when the user's
/// hidden truth is unknown to the orchestrator).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Pearson correlation of learned and hidden cell weights over the cells any presented path
    /// or correction learned from passes through; `None` when fewer than two cells, or when the
    /// learned or the hidden weights do not vary over them.
    pub cell_weight_correlation: Option<f64>,
    /// How many cells the correlation is taken over.
    pub cells_compared: usize,
    /// Whether the learned motion weights order the primitives as the hidden ones do: every
    /// left turn above every right turn above straight ([`motion_order_right`]).
    pub motion_order_right: Option<bool>,
    /// Whether the learned motion weights put every left turn above every right turn (hidden:
    /// 4 against 1.5; [`left_above_right`]).
    #[serde(default)]
    pub left_above_right: Option<bool>,
}

/// Pearson's correlation of `x` and `y` (of equal length); `None` for fewer than two pairs or
/// when either has no variance (never NaN).
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let mean = |v: &[f64]| v[..n].iter().sum::<f64>() / n as f64;
    let (mx, my) = (mean(x), mean(y));
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (a, b) in x[..n].iter().zip(&y[..n]) {
        let (dx, dy) = (a - mx, b - my);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return None;
    }
    let r = sxy / (sxx * syy).sqrt();
    r.is_finite().then_some(r.clamp(-1.0, 1.0))
}

/// The order rule: every left turn's weight is above every right turn's, and every right turn's
/// above every straight primitive's (each by more than `ORDER_MARGIN`). The hidden weights
/// (left 4, right 1.5, straight 1) satisfy it; ties (an untouched right turn left at the prior
/// 1, the weight of straight) do not. `None` when the set lacks one of the three classes.
pub fn motion_order_right(primitives: &PrimitiveSet, u: &[f64]) -> Option<bool> {
    let (left, right, straight) = (
        turn_range(primitives, u, Turn::Left)?,
        turn_range(primitives, u, Turn::Right)?,
        turn_range(primitives, u, Turn::Straight)?,
    );
    Some(left.0 > right.1 + ORDER_MARGIN && right.0 > straight.1 + ORDER_MARGIN)
}

/// Whether every left turn's weight is above every right turn's by more than `ORDER_MARGIN`;
/// `None` when the set lacks left or right turns.
pub fn left_above_right(primitives: &PrimitiveSet, u: &[f64]) -> Option<bool> {
    let (left, right) = (
        turn_range(primitives, u, Turn::Left)?,
        turn_range(primitives, u, Turn::Right)?,
    );
    Some(left.0 > right.1 + ORDER_MARGIN)
}

/// The least and greatest weight of the motions that turn `turn`; `None` when the set has none.
fn turn_range(primitives: &PrimitiveSet, u: &[f64], turn: Turn) -> Option<(f64, f64)> {
    primitives
        .iter()
        .zip(u)
        .filter(|(p, _)| p.turn() == turn)
        .map(|(_, &w)| w)
        .fold(None, |r, w| match r {
            None => Some((w, w)),
            Some((lo, hi)) => Some((f64::min(lo, w), f64::max(hi, w))),
        })
}

/// Share of the comparisons whose learned left turns outweigh the right ones (of those where
/// it is known).
pub fn left_above_right_share(comparisons: &[Comparison]) -> Option<f64> {
    let known: Vec<bool> = comparisons
        .iter()
        .filter_map(|c| c.left_above_right)
        .collect();
    (!known.is_empty()).then(|| known.iter().filter(|&&b| b).count() as f64 / known.len() as f64)
}

/// Per cell, the total length of every presented path and every correction the trial learned
/// from inside it (cell sides).
pub fn path_lengths(state: &TrialState, cells: usize) -> Vec<f64> {
    let mut len = vec![0.0; cells];
    for pair in &state.pairs {
        for &(j, l) in pair
            .presented_features
            .env
            .iter()
            .chain(&pair.corrected_features.env)
        {
            if let Some(x) = len.get_mut(j as usize) {
                *x += l;
            }
        }
    }
    len
}

/// Compare a trial's current weights with `hidden` (if known).
pub fn compare(
    state: &TrialState,
    hidden: Option<&HiddenPreferences>,
    primitives: &PrimitiveSet,
) -> Comparison {
    let Some(hidden) = hidden else {
        return Comparison::default();
    };
    let lengths = path_lengths(state, state.w.len());
    let (learned, truth): (Vec<f64>, Vec<f64>) = lengths
        .iter()
        .zip(state.w.iter().zip(hidden.w()))
        .filter(|(&l, _)| l > 0.0)
        .map(|(_, (&a, &b))| (a, b))
        .unzip();
    Comparison {
        cell_weight_correlation: pearson(&learned, &truth),
        cells_compared: learned.len(),
        motion_order_right: motion_order_right(primitives, &state.u),
        left_above_right: left_above_right(primitives, &state.u),
    }
}

/// Over the trials of an arm: the share of trials whose motion order is right (of those where it
/// is known) and the median cell-weight correlation (of those where it is defined).
pub fn arm_figures(comparisons: &[Comparison]) -> (Option<f64>, Option<f64>) {
    let known: Vec<bool> = comparisons
        .iter()
        .filter_map(|c| c.motion_order_right)
        .collect();
    let share = (!known.is_empty())
        .then(|| known.iter().filter(|&&b| b).count() as f64 / known.len() as f64);
    let r: Vec<f64> = comparisons
        .iter()
        .filter_map(|c| c.cell_weight_correlation)
        .collect();
    let median = (!r.is_empty()).then(|| median_iqr(&r).0);
    (share, median)
}

/// A simulated user's hidden preferences for `config` on `world` (the same ones its `user_sim`
/// holds); `None` for a user process given by command line.
pub fn hidden_of(world: &World, config: &TrialConfig) -> Result<Option<HiddenPreferences>> {
    // a simulated user holds them; a person in study mode was shown them
    match &config.user {
        UserSpec::Simulated(_) => {}
        UserSpec::Web(web) if web.show_preferences => {}
        _ => return Ok(None),
    }
    user_sim::hidden_preferences(
        &world.map,
        world.lattice.primitives(),
        config.preference_source(),
        config.seed,
    )
    .map(Some)
    .map_err(input)
}

/// Write cell weights `w` as a weight grid and motion weights `u` as JSON, at `stem.csv` and
/// `stem.json` inside the results folder.
fn write_pair(
    out: &OutDir,
    world: &World,
    stem: PathBuf,
    file: &MotionWeightsFile,
    w: &[f64],
) -> Result<()> {
    let grid = user_sim::format_grid(w, world.map.width())
        .context("formatting cell weights as a weight grid")?;
    out.write_text(&stem.with_extension("csv"), &grid)?;
    let json = serde_json::to_string_pretty(file)?;
    out.write_text(&stem.with_extension("json"), &json)
}

/// After each iteration, with `--save-weights every`: the weights after the iteration just
/// recorded, as `iterations/learned_weights_kNNN.{csv,json}`.
pub fn save_iteration(
    out: &OutDir,
    world: &World,
    key: &TrialKey,
    state: &TrialState,
) -> Result<()> {
    if state.config.save_weights != SaveWeights::Every {
        return Ok(());
    }
    let Some(k) = state.last().map(|r| r.iteration) else {
        return Ok(());
    };
    let stem = OutDir::weights_dir(key)
        .join("iterations")
        .join(format!("learned_weights_k{k:03}"));
    let file = MotionWeightsFile::new("learned", Some(k), world.lattice.primitives(), &state.u);
    write_pair(out, world, stem, &file, &state.w)
}

/// When a trial is finished: compare its weights with the hidden ones and, with an output
/// folder, write its final learned weights, the hidden ones and the path lengths.
pub fn finish_trial(
    world: &World,
    state: &TrialState,
    key: &TrialKey,
    out: Option<&OutDir>,
) -> Result<Comparison> {
    let hidden = hidden_of(world, &state.config)?;
    let primitives = world.lattice.primitives();
    let comparison = compare(state, hidden.as_ref(), primitives);
    let Some(out) = out else {
        return Ok(comparison);
    };
    let dir = OutDir::weights_dir(key);
    let k = state.last().map(|r| r.iteration);
    let learned = MotionWeightsFile::new("learned", k, primitives, &state.u);
    write_pair(out, world, dir.join("learned_weights"), &learned, &state.w)?;
    let lengths = path_lengths(state, state.w.len());
    let grid = user_sim::format_grid(&lengths, world.map.width())
        .context("formatting path lengths as a weight grid")?;
    out.write_text(&dir.join("path_lengths.csv"), &grid)?;
    if let Some(h) = &hidden {
        let file = MotionWeightsFile::new("hidden", None, primitives, h.u());
        write_pair(out, world, dir.join("hidden_weights"), &file, h.w())?;
    }
    Ok(comparison)
}

/// Leave `w^K` in [`FINAL_WEIGHTS_FILE`] and `u^K` in [`FINAL_MOTIONS_FILE`] of `out` for the
/// web user's summary.
pub fn leave_final_weights(out: &OutDir, width: usize, w: &[f64], u: &[f64]) -> Result<()> {
    let grid = user_sim::format_grid(w, width).context("formatting w^K as a weight grid")?;
    out.write_text(std::path::Path::new(FINAL_WEIGHTS_FILE), &grid)?;
    let motions = serde_json::to_string(u).context("formatting u^K as JSON")?;
    out.write_text(std::path::Path::new(FINAL_MOTIONS_FILE), &motions)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pearson_of_lines_and_of_constants() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let up: Vec<f64> = x.iter().map(|v| 2.0 * v + 1.0).collect();
        let down: Vec<f64> = x.iter().map(|v| -0.5 * v).collect();
        assert!((pearson(&x, &up).unwrap() - 1.0).abs() < 1e-12);
        assert!((pearson(&x, &down).unwrap() + 1.0).abs() < 1e-12);
        // a known value: x = 1..5, y = (2, 4, 5, 4, 5): r = 6 / sqrt(10 * 6)
        let r = pearson(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 4.0, 5.0, 4.0, 5.0]).unwrap();
        assert!((r - 6.0 / 60f64.sqrt()).abs() < 1e-12, "{r}");
        assert_eq!(
            pearson(&x, &[3.0; 4]),
            None,
            "no variance: undefined, not NaN"
        );
        assert_eq!(pearson(&[1.0], &[2.0]), None);
        assert_eq!(pearson(&[], &[]), None);
    }

    #[test]
    fn the_hidden_motion_weights_satisfy_the_order_rule_and_ties_do_not() {
        let set = PrimitiveSet::paper();
        let hidden = user_sim::MotionPreferences::default().weights(&set);
        assert_eq!(motion_order_right(&set, &hidden), Some(true));
        assert_eq!(
            motion_order_right(&set, &[1.0; 7]),
            Some(false),
            "the prior"
        );
        // S, L×3, R×3: one right turn left at the prior ties with straight
        assert_eq!(
            motion_order_right(&set, &[1.0, 3.0, 3.0, 3.0, 1.2, 1.0, 1.3]),
            Some(false)
        );
        // the means are ordered but one right turn is above one left turn: wrong
        assert_eq!(
            motion_order_right(&set, &[1.0, 4.0, 4.0, 1.4, 1.5, 1.5, 1.5]),
            Some(false)
        );
        assert_eq!(
            motion_order_right(&set, &[1.0, 2.0, 4.0, 1.6, 1.1, 1.5, 1.5]),
            Some(true)
        );
    }

    #[test]
    fn arm_figures_skip_unknowns() {
        let c = |r: Option<f64>, o: Option<bool>| Comparison {
            cell_weight_correlation: r,
            cells_compared: 0,
            motion_order_right: o,
            left_above_right: o,
        };
        let all = [
            c(Some(0.2), Some(true)),
            c(None, Some(false)),
            c(Some(0.6), None),
            c(Some(0.4), Some(true)),
        ];
        let (share, median) = arm_figures(&all);
        assert_eq!(left_above_right_share(&all), Some(2.0 / 3.0));
        assert!((share.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert!((median.unwrap() - 0.4).abs() < 1e-12);
        assert_eq!(arm_figures(&[c(None, None)]), (None, None));
    }
}
