//! Nav2 Smac lattice planner primitive files (JSON), as its loader reads them.
//!
//! `lattice_metadata` gives the motion model (`diff`, `ackermann`, `omni`), the grid resolution
//! in metres, `num_of_headings` and the (non-uniform) `heading_angles`; each entry of
//! `primitives` has its `trajectory_id`, `start_angle_index`, `end_angle_index`,
//! `trajectory_length` (below 1e-4: a turn in place) and `poses`, `[x, y, yaw]` in metres and
//! radians relative to the start pose, without the start pose; the last is the end. The
//! primitives must be sorted by start heading (Nav2's loader groups them as they come).
//!
//! A motion's class is its heading change in heading steps and whether it turns in place (a
//! second motion of one start heading with the same two gets a class of its own): the same
//! turn at every start heading, whatever its radius there. See `super::raw` for
//! how poses become lattice motions.

use std::path::Path;

use serde::Deserialize;

use super::raw::{build_set, ClassKey, PrimitiveFileError, RawMotion};
use super::set::PrimitiveSet;

/// A trajectory shorter than this (metres) turns in place, as in Nav2.
pub const IN_PLACE_LENGTH_M: f64 = 1e-4;

#[derive(Debug, Deserialize)]
struct File {
    lattice_metadata: Metadata,
    primitives: Vec<Nav2Primitive>,
}

#[derive(Debug, Deserialize)]
struct Metadata {
    motion_model: String,
    grid_resolution: f64,
    num_of_headings: usize,
    heading_angles: Vec<f64>,
    #[serde(default)]
    number_of_trajectories: Option<usize>,
}

#[derive(Debug, Deserialize)]
struct Nav2Primitive {
    trajectory_id: i64,
    start_angle_index: usize,
    end_angle_index: usize,
    trajectory_length: f64,
    poses: Vec<[f64; 3]>,
}

/// The motion models Nav2's lattice files name.
pub const MOTION_MODELS: [&str; 3] = ["diff", "ackermann", "omni"];

/// Parse Nav2 lattice JSON text; `path` names the file in errors; `omega` is the angular speed
/// of turns in place (rad/s).
pub fn parse(text: &str, path: &Path, omega: f64) -> Result<PrimitiveSet, PrimitiveFileError> {
    let file: File = serde_json::from_str(text).map_err(|e| {
        PrimitiveFileError::new(
            path,
            (e.line() > 0).then_some(e.line()),
            format!(
                "{e}: expected a Nav2 lattice file (lattice_metadata with motion_model, grid_resolution, num_of_headings, heading_angles; primitives with trajectory_id, start_angle_index, end_angle_index, trajectory_length, poses)"
            ),
        )
    })?;
    let bad = |m: String| PrimitiveFileError::new(path, None, m);
    let meta = &file.lattice_metadata;
    if !MOTION_MODELS.contains(&meta.motion_model.as_str()) {
        return Err(bad(format!(
            "lattice_metadata.motion_model {:?}: expected one of {MOTION_MODELS:?}",
            meta.motion_model
        )));
    }
    let res = meta.grid_resolution;
    if !(res.is_finite() && res > 0.0) {
        return Err(bad(format!(
            "lattice_metadata.grid_resolution {res}: expected a positive number of metres"
        )));
    }
    let n = meta.num_of_headings;
    if n == 0 || n != meta.heading_angles.len() {
        return Err(bad(format!(
            "lattice_metadata.num_of_headings {n} with {} heading_angles: expected one angle per heading, at least one",
            meta.heading_angles.len()
        )));
    }
    if let Some(a) = meta
        .heading_angles
        .iter()
        .find(|a| !(a.is_finite() && (0.0..std::f64::consts::TAU).contains(*a)))
    {
        return Err(bad(format!(
            "lattice_metadata.heading_angles has {a}: expected angles in [0, 2π) radians"
        )));
    }
    if let Some(t) = meta.number_of_trajectories {
        if t != file.primitives.len() {
            return Err(bad(format!(
                "lattice_metadata.number_of_trajectories {t}, but the file has {} primitives",
                file.primitives.len()
            )));
        }
    }
    let mut raw = Vec::with_capacity(file.primitives.len());
    let mut last_start = 0;
    let mut ranks: Vec<(usize, i64, bool)> = Vec::new();
    for (i, p) in file.primitives.iter().enumerate() {
        let label = format!(
            "primitive trajectory_id {} (primitives[{i}])",
            p.trajectory_id
        );
        if p.start_angle_index < last_start {
            return Err(bad(format!(
                "{label} has start_angle_index {} after {last_start}: expected the primitives sorted by start heading (Nav2's loader groups them so)",
                p.start_angle_index
            )));
        }
        last_start = p.start_angle_index;
        if p.start_angle_index >= n || p.end_angle_index >= n {
            return Err(bad(format!(
                "{label}: start_angle_index {} and end_angle_index {}: expected 0 to {}",
                p.start_angle_index,
                p.end_angle_index,
                n - 1
            )));
        }
        if !p.trajectory_length.is_finite() || p.trajectory_length < 0.0 {
            return Err(bad(format!(
                "{label}: trajectory_length {}: expected metres ≥ 0",
                p.trajectory_length
            )));
        }
        let in_place = p.trajectory_length < IN_PLACE_LENGTH_M;
        let mut steps =
            (p.end_angle_index as i64 - p.start_angle_index as i64).rem_euclid(n as i64);
        if 2 * steps > n as i64 {
            steps -= n as i64;
        }
        let rank = ranks
            .iter()
            .filter(|&&r| r == (p.start_angle_index, steps, in_place))
            .count();
        ranks.push((p.start_angle_index, steps, in_place));
        raw.push(RawMotion {
            label,
            line: None,
            start: p.start_angle_index,
            end_heading: p.end_angle_index,
            poses: p.poses.iter().map(|q| (q[0], q[1], q[2])).collect(),
            in_place,
            time_factor: 1.0,
            key: ClassKey::Change {
                steps,
                in_place,
                rank,
            },
        });
    }
    build_set(path, res, &meta.heading_angles, raw, omega)
}
