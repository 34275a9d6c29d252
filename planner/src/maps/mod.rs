//! Maps: the grid of cost cells the user's environment preferences live on, and the formats it
//! is read from (Moving AI, ROS map_server YAML with a PGM, PNG or BMP image, the embedded
//! `campus`).

mod grid;
mod movingai;
mod pgm;
mod ros;
mod source;

pub use grid::{CostMap, MapError, Occupancy, OccupancyGrid};
pub use movingai::parse as parse_movingai;
pub use pgm::{parse as parse_pgm, GreyImage};
pub use ros::{load as load_ros_map, RosMap};
pub use source::{load_grid, MapSource, CAMPUS_MAP, CAMPUS_NAME};
