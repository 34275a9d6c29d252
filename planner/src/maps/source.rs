//! Where a map comes from: the embedded `campus`, a Moving AI `.map` file or a ROS map_server
//! `.yaml` file, by the name or path a user gives.

use std::path::Path;

use super::grid::{read_text, CostMap, MapError, OccupancyGrid};
use super::{movingai, ros};

/// The embedded default map in Moving AI text format (64 × 43 cells, the paper's 2,752).
pub const CAMPUS_MAP: &str = include_str!("../../maps/campus.map");

/// The name that selects the embedded default map wherever a map is given.
pub const CAMPUS_NAME: &str = "campus";

impl CostMap {
    /// The embedded default map `campus`.
    pub fn campus() -> Self {
        // The embedded map is checked by the test `campus_is_well_formed`; a failure here is a
        // build defect, not bad input.
        match movingai::parse(CAMPUS_MAP, Path::new("<embedded campus>")) {
            Ok(grid) => match grid.downsample(1) {
                Ok(map) => map,
                Err(e) => panic!("embedded campus map is malformed: {e}"),
            },
            Err(e) => panic!("embedded campus map is malformed: {e}"),
        }
    }

    /// Load a map by name or file: `campus` for the embedded map, a Moving AI `.map` file, or a
    /// ROS map_server `.yaml` file (with its image beside it); then downsample by `factor`.
    pub fn load(source: &str, factor: usize) -> Result<Self, MapError> {
        load_grid(source)?.downsample(factor)
    }
}

/// Read the fine occupancy grid of a map source (see [`CostMap::load`]).
pub fn load_grid(source: &str) -> Result<OccupancyGrid, MapError> {
    if source == CAMPUS_NAME {
        return movingai::parse(CAMPUS_MAP, Path::new("<embedded campus>"));
    }
    let path = Path::new(source);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("map") => {
            let text = read_text(path)?;
            movingai::parse(&text, path)
        }
        Some("yaml") | Some("yml") => ros::load(path).map(|m| m.grid),
        _ => Err(MapError::Parameter(format!(
            "map `{source}`: expected `campus`, a Moving AI `.map` file or a ROS `.yaml` file"
        ))),
    }
}
