//! Where a map comes from: the embedded `campus`, a Moving AI `.map` file or a ROS map_server
//! `.yaml` file, by the name or path a user gives.

use std::fmt;
use std::path::{Path, PathBuf};

use super::grid::{read_text, CostMap, MapError, OccupancyGrid};
use super::{movingai, ros};

/// The embedded default map in Moving AI text format (64 × 43 cells, the paper's 2,752).
pub const CAMPUS_MAP: &str = include_str!("../../maps/campus.map");

/// The name that selects the embedded default map wherever a map is given.
pub const CAMPUS_NAME: &str = "campus";

/// Where a map comes from, as `--map` names it: the embedded `campus` (the default), or a file
/// (a Moving AI `.map` or a ROS map_server `.yaml`, told apart by its extension when it is
/// read). Written and read as that text, in flags, experiment files and `config.json`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub enum MapSource {
    /// The embedded map [`CAMPUS_MAP`], named [`CAMPUS_NAME`].
    #[default]
    Campus,
    /// A map file, by its path.
    File(PathBuf),
}

impl MapSource {
    /// The map file, if the source is one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            MapSource::Campus => None,
            MapSource::File(p) => Some(p),
        }
    }
}

impl From<&str> for MapSource {
    fn from(s: &str) -> Self {
        if s == CAMPUS_NAME {
            MapSource::Campus
        } else {
            MapSource::File(PathBuf::from(s))
        }
    }
}

impl From<String> for MapSource {
    fn from(s: String) -> Self {
        MapSource::from(s.as_str())
    }
}

impl From<&String> for MapSource {
    fn from(s: &String) -> Self {
        MapSource::from(s.as_str())
    }
}

impl From<&Path> for MapSource {
    fn from(p: &Path) -> Self {
        match p.to_str() {
            Some(s) => MapSource::from(s),
            None => MapSource::File(p.to_path_buf()),
        }
    }
}

impl From<&PathBuf> for MapSource {
    fn from(p: &PathBuf) -> Self {
        MapSource::from(p.as_path())
    }
}

impl From<&MapSource> for MapSource {
    fn from(m: &MapSource) -> Self {
        m.clone()
    }
}

impl std::str::FromStr for MapSource {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(MapSource::from(s))
    }
}

impl fmt::Display for MapSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapSource::Campus => f.pad(CAMPUS_NAME),
            MapSource::File(p) => f.pad(&p.display().to_string()),
        }
    }
}

impl serde::Serialize for MapSource {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for MapSource {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        String::deserialize(d).map(MapSource::from)
    }
}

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
    pub fn load(source: impl Into<MapSource>, factor: usize) -> Result<Self, MapError> {
        load_grid(&source.into())?.downsample(factor)
    }
}

/// Read the fine occupancy grid of a map source (see [`CostMap::load`]).
pub fn load_grid(source: &MapSource) -> Result<OccupancyGrid, MapError> {
    let path = match source {
        MapSource::Campus => return movingai::parse(CAMPUS_MAP, Path::new("<embedded campus>")),
        MapSource::File(path) => path.as_path(),
    };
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
