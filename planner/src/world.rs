//! A world: the cost map and the primitive set that go together, with cells of the set's
//! resolution, and the flags that name them, shared by every binary.

use serde::{Deserialize, Serialize};

use crate::maps::{load_ros_map, CostMap, MapError, MapSource};
use crate::primitives::{
    extension, PrimitiveChoice, PrimitiveFileError, PrimitiveSet, DEFAULT_ANGULAR_SPEED,
};

/// The world flags every process takes (`--map`, `--downsample`, `--primitives`,
/// `--angular-speed`), with their defaults: flattened into the command line of the planner,
/// the learner, the user processes and the orchestrator's commands, and read by their flag
/// names from experiment files (no field is flattened in turn, so serde takes exactly these
/// four keys).
#[derive(Debug, Clone, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default, rename_all = "kebab-case")]
pub struct WorldArgs {
    /// `campus` (the embedded map), a Moving AI `.map` file or a ROS map_server `.yaml` file.
    #[arg(long, value_name = "MAP", default_value_t = MapSource::Campus)]
    pub map: MapSource,
    /// Cost cells of N × N map pixels.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub downsample: usize,
    /// The lattice's motions: `paper` (the paper's seven at four headings), a Nav2 Smac lattice
    /// `.json` file or an SBPL `.mprim` file (any heading count; one file cell is one cost
    /// cell).
    #[arg(
        long,
        value_name = "paper|FILE.json|FILE.mprim",
        default_value_t = PrimitiveChoice::Paper
    )]
    pub primitives: PrimitiveChoice,
    /// Angular speed ω of turns in place, rad/s: their travel time is `|Δθ| / ω`.
    #[arg(long, value_name = "RAD/S", default_value_t = DEFAULT_ANGULAR_SPEED)]
    pub angular_speed: f64,
}

impl Default for WorldArgs {
    /// The flags' defaults: `campus`, no downsampling, the paper's set at ω = 1 rad/s.
    fn default() -> Self {
        Self {
            map: MapSource::Campus,
            downsample: 1,
            primitives: PrimitiveChoice::Paper,
            angular_speed: DEFAULT_ANGULAR_SPEED,
        }
    }
}

impl WorldArgs {
    /// The cost map and the primitive set the flags name ([`load_world`]).
    pub fn load(&self) -> Result<(CostMap, PrimitiveSet), WorldError> {
        load_world(
            &self.map,
            self.downsample,
            &self.primitives,
            self.angular_speed,
        )
    }
}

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
    source: &MapSource,
    downsample: usize,
    primitives: &PrimitiveChoice,
    omega: f64,
) -> Result<(CostMap, PrimitiveSet), WorldError> {
    let set = primitives.load(omega)?;
    let ros_path = source
        .path()
        .filter(|p| matches!(extension(p).as_deref(), Some("yaml") | Some("yml")));
    let (Some(rp), Some(ros_path)) = (set.resolution_m(), ros_path) else {
        return Ok((CostMap::load(source, downsample)?, set));
    };
    let ros = load_ros_map(ros_path)?;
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
