//! A world: the cost map and the primitive set that go together, with cells of the set's
//! resolution.

use std::path::Path;

use crate::maps::{load_ros_map, CostMap, MapError};
use crate::primitives::{extension, PrimitiveChoice, PrimitiveFileError, PrimitiveSet};

/// Why a map and a primitive set do not go together.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The map cannot be read.
    #[error("{0}")]
    Map(#[from] MapError),
    /// The primitive file cannot be used.
    #[error("{0}")]
    Primitives(#[from] PrimitiveFileError),
    /// The map's resolution does not fit the primitive file's.
    #[error("{0}")]
    Resolution(String),
}

/// The cost map of `source` and the primitive set of `primitives`, with cells of the set's
/// resolution: one file cell is one cost cell. A ROS map whose resolution is a whole multiple
/// finer than the primitive file's is downsampled by that multiple (`downsample` must then be 1
/// or that multiple); any other ROS resolution is an error naming both. Maps without a
/// resolution (`campus`, Moving AI) are taken to have the file's cells, downsampled by
/// `downsample`. The paper's set takes the map as `downsample` makes it.
pub fn load_world(
    source: &str,
    downsample: usize,
    primitives: &PrimitiveChoice,
    omega: f64,
) -> Result<(CostMap, PrimitiveSet), WorldError> {
    let set = primitives.load(omega)?;
    let ros_map = matches!(
        extension(Path::new(source)).as_deref(),
        Some("yaml") | Some("yml")
    );
    let (Some(rp), true) = (set.resolution_m(), ros_map) else {
        return Ok((CostMap::load(source, downsample)?, set));
    };
    let ros = load_ros_map(Path::new(source))?;
    let rm = ros.yaml.resolution;
    let ratio = rp / rm;
    let k = ratio.round();
    if k < 1.0 || (ratio - k).abs() > 1e-6 * ratio {
        return Err(WorldError::Resolution(format!(
            "map {source} has {rm} m per pixel and --primitives {primitives} has {rp} m per cell: expected the primitive file's resolution to be a whole multiple of the map's"
        )));
    }
    let k = k as usize;
    if downsample != 1 && downsample != k {
        return Err(WorldError::Resolution(format!(
            "--downsample {downsample} makes cells of {} m from map {source} ({rm} m per pixel), but --primitives {primitives} needs cells of {rp} m: expected --downsample {k} or 1",
            downsample as f64 * rm
        )));
    }
    Ok((ros.grid.downsample(k)?, set))
}
