//! Study mode (`--show-preferences`): the person is shown the hidden preferences `(w*, u*)` of
//! the simulated trial of the run's seed as the instruction to follow, the penalty and reward
//! areas drawn on the map and the motion costs as text, and SCORE is answered with them, so
//! the run records train and test errors that compare with a simulated user's on that seed.

use planner::{CostMap, Lattice, Turn, VertexId};
use serde_json::{json, Value};
use user_sim::{HiddenPreferences, Scorer, UserError};

use crate::picture::{preferences_png, PictureError};

/// What study mode shows and scores with.
#[derive(Debug)]
pub struct Study {
    /// The instruction the page shows (`text`, `cells`, `motions`).
    pub instruction: Value,
    /// The hidden cell weights as a PNG layer (`/preferences.png`).
    pub png: Vec<u8>,
    /// Relative errors under the hidden weights.
    pub scorer: Scorer,
}

/// Why study mode could not start.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The layer image.
    #[error(transparent)]
    Picture(#[from] PictureError),
    /// The hidden weights do not fit the lattice.
    #[error(transparent)]
    User(#[from] UserError),
}

impl Study {
    /// Study mode with `hidden` on `lattice` (built from `map`).
    pub fn new(
        map: &CostMap,
        lattice: &Lattice,
        hidden: HiddenPreferences,
    ) -> Result<Self, StudyError> {
        let motions = motion_text(lattice, hidden.u());
        let cells = cell_text(map, hidden.w());
        let png = preferences_png(map, hidden.w())?;
        let instruction = json!({
            "text": format!("Correct the robot as a person with these preferences would. {cells} {motions}"),
            "cells": cells,
            "motions": motions,
        });
        Ok(Self {
            instruction,
            png,
            scorer: Scorer::new(lattice.clone(), hidden)?,
        })
    }
}

/// The relative errors `C(P_j, w*, u*) / C(P*_j, w*, u*) − 1` of SCORE (DESIGN §8), task by task;
/// an error names the task.
pub fn score(
    scorer: &mut Scorer,
    tasks: &[(VertexId, VertexId)],
    paths: &[Vec<VertexId>],
) -> Result<Vec<f64>, lfc_shared::ServiceError> {
    user_sim::score_each(tasks, paths, |task, path| scorer.relative_error(task, path))
}

fn number(x: f64) -> String {
    let r = (x * 100.0).round() / 100.0;
    format!("{r}")
}

fn range(lo: f64, hi: f64) -> String {
    if (hi - lo).abs() < 5e-3 {
        number(lo)
    } else {
        format!("{} to {}", number(lo), number(hi))
    }
}

/// The motion costs as a sentence, e.g. "Left turns cost 4, right turns 1.5, straight
/// motions 1 (per second of travel)."
pub fn motion_text(lattice: &Lattice, u: &[f64]) -> String {
    let classes = [
        (Turn::Left, "left turns"),
        (Turn::Right, "right turns"),
        (Turn::InPlace, "turns in place"),
        (Turn::Reverse, "reversing"),
        (Turn::Straight, "straight motions"),
    ];
    let mut parts = Vec::new();
    for (turn, name) in classes {
        let of: Vec<f64> = lattice
            .primitives()
            .iter()
            .zip(u)
            .filter(|(p, _)| p.turn() == turn)
            .map(|(_, &x)| x)
            .collect();
        if of.is_empty() {
            continue;
        }
        let lo = of.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = of.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        // "left turns cost 4, right turns 1.5, …": the first names the cost
        let verb = if parts.is_empty() { " cost" } else { "" };
        parts.push(format!("{name}{verb} {}", range(lo, hi)));
    }
    format!("Motions: {} (per second of travel).", parts.join(", "))
}

/// The cell preferences as a sentence: the red penalty areas and the green reward areas, with
/// their weights.
pub fn cell_text(map: &CostMap, w: &[f64]) -> String {
    let (mut pen, mut rew) = (Vec::new(), Vec::new());
    for (j, &x) in w.iter().enumerate() {
        if map.is_obstacle(j) {
            continue;
        }
        if x > 1.0 {
            pen.push(x);
        } else if x < 1.0 {
            rew.push(x);
        }
    }
    let span = |v: &[f64]| {
        range(
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    };
    let mut out = String::from("Every other free cell costs 1 to cross");
    if !pen.is_empty() {
        out += &format!(
            "; keep the robot out of the red areas ({} cells, costing {}: the darker, the more)",
            pen.len(),
            span(&pen)
        );
    }
    if !rew.is_empty() {
        out += &format!(
            "; lead it through the green areas ({} cells, costing only {})",
            rew.len(),
            span(&rew)
        );
    }
    out + "."
}
