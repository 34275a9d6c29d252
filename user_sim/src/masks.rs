//! Hidden cell weights from ROS costmap-filter masks (Nav2 keepout and speed masks).
//!
//! A mask is a map_server YAML + image of the same pixel size as the map. Every mask pixel has
//! an occupancy probability `p ∈ [0, 1]` (as [`planner::load_ros_map`] reads it: `p = 1 − v/255`
//! for `negate: 0`, so black is 1 and white 0). For each cost cell the pixels of its
//! `factor × factor` block are averaged — the same blocks as
//! [`planner::OccupancyGrid::downsample`]; blocks cut short at the right and bottom edges
//! count only the pixels they have; pixels of unknown occupancy (raw mode) are left out.
//!
//! # Mapping
//! - **Keepout** (black = keep out): a cell whose mean `p̄` is more than 0.5 — mostly keep-out,
//!   the same "more than half" rule that makes a cost cell an obstacle — gets the strong penalty
//!   [`KEEPOUT_WEIGHT`] = `w_max` = 10; other cells get 1.
//! - **Speed** (grey = speed zone, mode `scale`): the mild penalty
//!   `1 + (SPEED_MAX_WEIGHT − 1) · s̄` = `1 + 3 s̄`, where `s̄` is the block mean of the zone strength
//!   `s = p`, with two exceptions: near-white pixels (`p <` [`SPEED_WHITE`] = 0.05) count as no
//!   zone (`s = 0`), and black pixels (`p >` [`SPEED_BLACK`] = 0.95) are left out of the mean —
//!   in Nav2 masks they are the map's own walls copied over, not a speed zone (a block of only
//!   black pixels gets weight 1). On the depot, the zones' greys 191 and 127 give 1.75 and 2.5.
//! - With both masks a cell gets the larger of the two weights.
//!
//! All weights are finite and at least 1.

use std::path::Path;

use planner::{load_ros_map, CostMap};

use crate::constraints::W_MAX;
use crate::error::UserError;

/// Weight of a cell that is mostly keep-out.
pub const KEEPOUT_WEIGHT: f64 = W_MAX;
/// Block mean of the keepout occupancy above which a cell is keep-out.
pub const KEEPOUT_SHARE: f64 = 0.5;
/// Weight of a cell entirely in a black-as-possible (zone strength 1) speed zone.
pub const SPEED_MAX_WEIGHT: f64 = 4.0;
/// Speed-mask occupancy below which a pixel counts as no zone.
pub const SPEED_WHITE: f64 = 0.05;
/// Speed-mask occupancy above which a pixel is a wall and left out.
pub const SPEED_BLACK: f64 = 0.95;

/// Mean of `value(p)` over each cost cell's block of mask pixels (0 where no pixel counts).
fn block_means(
    path: &Path,
    map: &CostMap,
    factor: usize,
    value: impl Fn(f64) -> Option<f64>,
) -> Result<Vec<f64>, UserError> {
    let mask = load_ros_map(path)?;
    let (pw, ph) = (mask.grid.width, mask.grid.height);
    if pw.div_ceil(factor) != map.width() || ph.div_ceil(factor) != map.height() {
        return Err(UserError::File {
            path: path.to_path_buf(),
            message: format!(
                "the mask is {pw} × {ph} pixels, {} × {} cells at factor {factor}: expected the map's {} × {} cells (a mask of the map's own size)",
                pw.div_ceil(factor),
                ph.div_ceil(factor),
                map.width(),
                map.height()
            ),
        });
    }
    let cells = map.cells();
    let mut sum = vec![0.0; cells];
    let mut count = vec![0usize; cells];
    for row in 0..ph {
        for col in 0..pw {
            let p = mask.occupancy[row * pw + col];
            if p.is_nan() {
                continue;
            }
            if let Some(v) = value(p.clamp(0.0, 1.0)) {
                let j = (row / factor) * map.width() + col / factor;
                sum[j] += v;
                count[j] += 1;
            }
        }
    }
    Ok(sum
        .iter()
        .zip(&count)
        .map(|(&s, &n)| if n == 0 { 0.0 } else { s / n as f64 })
        .collect())
}

/// Cell weights of a keepout mask on `map` (downsampled by `factor`), as the top of `user_sim/src/masks.rs` describes.
pub fn keepout_weights(path: &Path, map: &CostMap, factor: usize) -> Result<Vec<f64>, UserError> {
    check_factor(factor)?;
    let mean = block_means(path, map, factor, Some)?;
    Ok(mean
        .iter()
        .map(|&p| {
            if p > KEEPOUT_SHARE {
                KEEPOUT_WEIGHT
            } else {
                1.0
            }
        })
        .collect())
}

/// Cell weights of a speed mask on `map` (downsampled by `factor`), as the top of `user_sim/src/masks.rs` describes.
pub fn speed_weights(path: &Path, map: &CostMap, factor: usize) -> Result<Vec<f64>, UserError> {
    check_factor(factor)?;
    let mean = block_means(path, map, factor, |p| {
        if p > SPEED_BLACK {
            None
        } else if p < SPEED_WHITE {
            Some(0.0)
        } else {
            Some(p)
        }
    })?;
    Ok(mean
        .iter()
        .map(|&s| 1.0 + (SPEED_MAX_WEIGHT - 1.0) * s)
        .collect())
}

/// Cell weights from a keepout and/or a speed mask: the larger of the two per cell.
pub fn mask_weights(
    map: &CostMap,
    factor: usize,
    keepout: Option<&Path>,
    speed: Option<&Path>,
) -> Result<Vec<f64>, UserError> {
    if keepout.is_none() && speed.is_none() {
        return Err(UserError::Parameter(
            "no ROS mask given: expected a keepout mask, a speed mask or both".into(),
        ));
    }
    let mut w: Vec<f64> = vec![1.0; map.cells()];
    let mut merge = |m: Vec<f64>| {
        for (x, y) in w.iter_mut().zip(m) {
            *x = (*x).max(y);
        }
    };
    if let Some(p) = keepout {
        merge(keepout_weights(p, map, factor)?);
    }
    if let Some(p) = speed {
        merge(speed_weights(p, map, factor)?);
    }
    Ok(w)
}

fn check_factor(factor: usize) -> Result<(), UserError> {
    if factor == 0 {
        return Err(UserError::Parameter(
            "downsampling factor 0: expected a whole number of at least 1".into(),
        ));
    }
    Ok(())
}
