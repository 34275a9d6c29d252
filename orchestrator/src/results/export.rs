//! Learned weights in the form Nav2 loads: `orchestrator export RESULTS_DIR --nav2 OUT_DIR`.
//!
//! For every trial of a results folder (`weights/<trial>/learned_weights.{csv,json}`) it writes
//! `OUT_DIR/<trial>/`:
//! - `costmap.yaml` + `costmap.pgm`: the learned cell weights `w^K` as a ROS map_server map in
//!   `raw` mode (the pixel value is the cost in Nav2's 0–100 occupancy scale), for a costmap
//!   filter mask or a static layer. The mapping: a weight at or below the prior 1 is the free
//!   value 0 (Nav2 has no cost below free); above it the cost is `round((w − 1) · s)`, capped
//!   at 99, with `s = 99 / (max w − 1)` (`s = 1` when no weight exceeds 1); obstacles are 100,
//!   lethal. So `w ≈ 1 + cost / s`, within half a quantisation step `1 / s`.
//! - `smac_planner.yaml`: Smac planner parameters from the learned motion weights `u^K`, with
//!   the per-class weights in full beside them. Smac multiplies a motion's travel cost by
//!   penalties relative to going straight; the closest of them: `non_straight_penalty` = mean
//!   weight of the turning classes (left and right; Smac cannot tell them apart) over the mean
//!   straight weight; `reverse_penalty` = mean reverse weight over straight (Nav2's default 2.1
//!   when the set has no reverse motions); `rotation_penalty` = mean weight of the turns in
//!   place over straight (Nav2's default 5.0 when there are none); `change_penalty` = 0 (the
//!   weights say nothing about changing direction).
//! - `mapping.yaml`: the scale `s`, the quantisation step and the inverse formula.
//! - the run's primitive file (a Nav2 or SBPL file), copied, which `smac_planner.yaml`'s
//!   `lattice_filepath` names: by `--lattice-path` (where it will be on the robot), else by its
//!   name in the folder.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use planner::Turn;
use serde::Serialize;

use super::weights::{MotionWeight, MotionWeightsFile};
use crate::config::TrialConfig;
use crate::exit::InputError;
use crate::trial::World;

/// The Nav2 occupancy value of an obstacle (lethal).
pub const LETHAL: u8 = 100;

/// The largest Nav2 cost a learned weight is given (below lethal).
pub const MAX_COST: u8 = 99;

/// Nav2's default `reverse_penalty`, written when the set has no reverse motions.
pub const NAV2_DEFAULT_REVERSE_PENALTY: f64 = 2.1;

/// Nav2's default `rotation_penalty`, written when the set has no turns in place.
pub const NAV2_DEFAULT_ROTATION_PENALTY: f64 = 5.0;

/// The weight-to-cost mapping of one exported map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CostScale {
    /// Cost units per unit of weight above the prior, `s`.
    pub scale: f64,
}

impl CostScale {
    /// The scale for weights `w` (obstacle cells excluded by the caller).
    pub fn of(w: impl Iterator<Item = f64>) -> Self {
        let max = w.fold(1.0f64, f64::max);
        let scale = if max > 1.0 {
            MAX_COST as f64 / (max - 1.0)
        } else {
            1.0
        };
        Self { scale }
    }

    /// Nav2's cost 0–99 of weight `w`.
    pub fn cost(&self, w: f64) -> u8 {
        ((w - 1.0).max(0.0) * self.scale)
            .round()
            .min(MAX_COST as f64) as u8
    }

    /// The weight a cost stands for: `1 + cost / s`.
    pub fn weight(&self, cost: f64) -> f64 {
        1.0 + cost / self.scale
    }
}

/// The Smac planner parameters written for the learned motion weights.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SmacPenalties {
    /// Multiplier of non-straight motions.
    pub non_straight_penalty: f64,
    /// Cost of changing direction between motions (nothing learned: 0).
    pub change_penalty: f64,
    /// Multiplier of reverse motions.
    pub reverse_penalty: f64,
    /// Multiplier of turns in place.
    pub rotation_penalty: f64,
}

impl SmacPenalties {
    /// The closest penalties to the per-class weights (see the module documentation).
    pub fn of(classes: &[MotionWeight]) -> Self {
        let mean = |pred: &dyn Fn(Turn) -> bool| {
            let v: Vec<f64> = classes
                .iter()
                .filter(|c| Turn::from_name(&c.turn).is_some_and(pred))
                .map(|c| c.weight)
                .collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let straight = mean(&|t| t == Turn::Straight).unwrap_or(1.0);
        Self {
            non_straight_penalty: mean(&|t| matches!(t, Turn::Left | Turn::Right))
                .map_or(1.0, |x| x / straight),
            change_penalty: 0.0,
            reverse_penalty: mean(&|t| t == Turn::Reverse)
                .map_or(NAV2_DEFAULT_REVERSE_PENALTY, |x| x / straight),
            rotation_penalty: mean(&|t| t == Turn::InPlace)
                .map_or(NAV2_DEFAULT_ROTATION_PENALTY, |x| x / straight),
        }
    }
}

/// The trial configuration a results folder was made with (`config.json`: `config` of a run,
/// `base` of an experiment; map and primitives are the same for every trial).
fn saved_config(dir: &Path) -> Result<TrialConfig> {
    let path = dir.join("config.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        InputError(format!(
            "{}: cannot read: {e} (expected a results folder of `orchestrator run` or `experiment`)",
            path.display()
        ))
    })?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| InputError(format!("{}: not JSON: {e}", path.display())))?;
    let c = v
        .get("config")
        .or_else(|| v.get("base"))
        .cloned()
        .ok_or_else(|| {
            InputError(format!(
                "{}: expected a `config` (run) or `base` (experiment) field",
                path.display()
            ))
        })?;
    serde_json::from_value(c).map_err(|e| {
        InputError(format!(
            "{}: not a trial configuration: {e}",
            path.display()
        ))
        .into()
    })
}

/// Export every trial's learned weights of `results` into `out`; the trial folders written.
/// The run's primitive file is copied into each trial's folder, and `smac_planner.yaml`'s
/// `lattice_filepath` is `lattice_path` (the path the file will have on the robot) or, without
/// it, the copy's name, relative to the folder.
pub fn export_nav2(
    results: &Path,
    out: &Path,
    lattice_path: Option<&Path>,
) -> Result<Vec<PathBuf>> {
    let config = saved_config(results)?;
    let world = World::load(&config)?;
    let map = &world.map;
    let resolution = world
        .lattice
        .primitives()
        .resolution_m()
        .or_else(|| ros_resolution(&config))
        .unwrap_or(1.0);
    let weights = results.join("weights");
    let mut trials: Vec<PathBuf> = std::fs::read_dir(&weights)
        .map_err(|e| {
            InputError(format!(
                "{}: cannot read: {e} (expected the learned weights of a finished trial)",
                weights.display()
            ))
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("learned_weights.csv").is_file())
        .collect();
    trials.sort();
    if trials.is_empty() {
        return Err(InputError(format!(
            "{}: no trial folder with learned_weights.csv: expected a finished run or experiment",
            weights.display()
        ))
        .into());
    }
    let mut written = Vec::new();
    for trial in trials {
        let csv = trial.join("learned_weights.csv");
        let w = user_sim::read_grid_file(&csv, map.width(), map.height())
            .map_err(|e| InputError(format!("{}: {e}", csv.display())))?;
        let json_path = trial.join("learned_weights.json");
        let motion: MotionWeightsFile = serde_json::from_str(
            &std::fs::read_to_string(&json_path)
                .with_context(|| format!("reading {}", json_path.display()))?,
        )
        .map_err(|e| InputError(format!("{}: {e}", json_path.display())))?;
        let name = trial
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let dir = out.join(&name);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let free = (0..map.cells()).filter(|&j| !map.is_obstacle(j));
        let scale = CostScale::of(free.map(|j| w[j]));
        let mut pgm = format!("P5\n{} {}\n255\n", map.width(), map.height()).into_bytes();
        pgm.extend((0..map.cells()).map(|j| {
            if map.is_obstacle(j) {
                LETHAL
            } else {
                scale.cost(w[j])
            }
        }));
        std::fs::write(dir.join("costmap.pgm"), pgm)
            .with_context(|| format!("writing {}", dir.join("costmap.pgm").display()))?;
        let yaml = format!(
            "image: costmap.pgm\nmode: raw\nresolution: {resolution}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
        );
        std::fs::write(dir.join("costmap.yaml"), yaml)?;
        let mapping = format!(
            "# How costmap.pgm's values (Nav2's 0-100 scale, map_server raw mode) stand for the learned cell weights w.\n\
             # w <= 1 (the prior) -> 0 (free); w > 1 -> round((w - 1) * scale), at most {MAX_COST}; obstacles -> {LETHAL} (lethal).\n\
             # Inverse: w = 1 + cost / scale, within half a quantisation step.\n\
             scale: {}\nquantisation_step: {}\nfree_value: 0\nlethal_value: {LETHAL}\nmax_learned_cost: {MAX_COST}\nsource: {}\n",
            scale.scale,
            1.0 / scale.scale,
            csv.display()
        );
        std::fs::write(dir.join("mapping.yaml"), mapping)?;
        let lattice_filepath = match &config.primitives {
            planner::PrimitiveChoice::File(f) => {
                let name = f
                    .file_name()
                    .map(PathBuf::from)
                    .unwrap_or_else(|| f.clone());
                std::fs::copy(f, dir.join(&name)).map_err(|e| {
                    InputError(format!(
                        "{}: cannot copy the run's primitive file into the export: {e}",
                        f.display()
                    ))
                })?;
                lattice_path
                    .map_or(name, Path::to_path_buf)
                    .display()
                    .to_string()
            }
            planner::PrimitiveChoice::Paper => String::new(),
        };
        let p = SmacPenalties::of(&motion.primitives);
        let mut smac = String::from(
            "# Smac lattice planner parameters from the learned motion weights u (orchestrator export --nav2).\n\
             # non_straight_penalty = mean(left, right weights) / mean(straight); reverse_penalty = mean(reverse) / straight\n\
             # (Nav2's default 2.1 without reverse motions); rotation_penalty = mean(turns in place) / straight (default 5.0\n\
             # without them); change_penalty = 0 (not learned). The per-class weights in full: lfc_motion_weights.\n\
             # lattice_filepath: the run's primitive file, copied beside this file; a relative path is taken from\n\
             # planner_server's working directory, so give the path it has on the robot (export --lattice-path).\n",
        );
        smac.push_str(&format!(
            "planner_server:\n  ros__parameters:\n    GridBased:\n      plugin: \"nav2_smac_planner::SmacPlannerLattice\"\n      lattice_filepath: \"{}\"\n      non_straight_penalty: {}\n      change_penalty: {}\n      reverse_penalty: {}\n      rotation_penalty: {}\n",
            lattice_filepath,
            p.non_straight_penalty,
            p.change_penalty,
            p.reverse_penalty,
            p.rotation_penalty
        ));
        smac.push_str("lfc_motion_weights:\n");
        for c in &motion.primitives {
            smac.push_str(&format!(
                "  - {{index: {}, name: {:?}, turn: {}, weight: {}}}\n",
                c.index, c.name, c.turn, c.weight
            ));
        }
        std::fs::write(dir.join("smac_planner.yaml"), smac)?;
        written.push(dir);
    }
    Ok(written)
}

/// Metres per cost cell of a ROS map: its resolution times the downsampling factor.
fn ros_resolution(config: &TrialConfig) -> Option<f64> {
    let p = config.map.path()?;
    let ext = p.extension()?.to_str()?.to_ascii_lowercase();
    (ext == "yaml" || ext == "yml")
        .then(|| planner::load_ros_map(p).ok())
        .flatten()
        .map(|m| m.yaml.resolution * config.downsample as f64)
}
