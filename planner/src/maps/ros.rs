//! ROS map_server maps: a YAML file naming an image (PGM, PNG or BMP) and how to read it.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::grid::{read_text, MapError, Occupancy, OccupancyGrid};
use super::pgm;

/// How map_server turns pixel values into occupancy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Occupied above `occupied_thresh`, free below `free_thresh`, unknown between (the default).
    Trinary,
    /// Like trinary at the ends; values between the thresholds are partial occupancy, which this
    /// project treats as unknown (they count as blocked when cost cells are formed).
    Scale,
    /// The pixel value is the occupancy in percent (0–100); larger values mean unknown.
    Raw,
}

/// The keys of a map_server YAML file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapYaml {
    /// The image file, relative to the YAML file's folder.
    pub image: String,
    /// Metres per pixel.
    pub resolution: f64,
    /// `[x, y, yaw]` of the lower-left pixel.
    pub origin: Vec<f64>,
    /// Whether white means occupied (0 or 1).
    pub negate: Negate,
    /// Occupancy probability above which a pixel is occupied.
    pub occupied_thresh: f64,
    /// Occupancy probability below which a pixel is free.
    pub free_thresh: f64,
    /// `trinary` (default), `scale` or `raw`.
    #[serde(default)]
    pub mode: Option<String>,
}

/// `negate` as map_server files write it: `0`/`1` or `false`/`true`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged)]
pub enum Negate {
    /// `0` or `1`.
    Int(i64),
    /// `false` or `true`.
    Bool(bool),
}

impl Negate {
    fn on(self) -> bool {
        match self {
            Negate::Int(i) => i != 0,
            Negate::Bool(b) => b,
        }
    }
}

/// A loaded ROS map: its metadata, the occupancy probability of every pixel, and the classified
/// grid.
#[derive(Debug, Clone)]
pub struct RosMap {
    /// The YAML file's keys.
    pub yaml: MapYaml,
    /// The image file that was read.
    pub image_path: PathBuf,
    /// How pixels were classified.
    pub mode: Mode,
    /// Occupancy probability per pixel in [0, 1] (`NaN` for unknown in raw mode), row 0 on top.
    pub occupancy: Vec<f64>,
    /// Pixels classified as free, occupied or unknown.
    pub grid: OccupancyGrid,
}

/// Load a map_server YAML file and its image.
pub fn load(path: &Path) -> Result<RosMap, MapError> {
    let text = read_text(path)?;
    if text.trim().is_empty() {
        return Err(MapError::format(
            path,
            None,
            "is empty: expected map_server keys image, resolution, origin, negate, occupied_thresh, free_thresh",
        ));
    }
    let yaml: MapYaml = serde_yaml_ng::from_str(&text).map_err(|e| {
        let line = e.location().map(|l| l.line());
        MapError::format(path, line, format!("not a map_server YAML file: {e}"))
    })?;
    let mode = match yaml.mode.as_deref() {
        None | Some("trinary") => Mode::Trinary,
        Some("scale") => Mode::Scale,
        Some("raw") => Mode::Raw,
        Some(other) => {
            return Err(MapError::format(
                path,
                None,
                format!("mode `{other}`: expected trinary, scale or raw"),
            ))
        }
    };
    if !(yaml.resolution > 0.0 && yaml.resolution.is_finite()) {
        return Err(MapError::format(
            path,
            None,
            format!("resolution {}: expected a positive number", yaml.resolution),
        ));
    }
    if yaml.origin.len() != 3 {
        return Err(MapError::format(
            path,
            None,
            format!(
                "origin has {} numbers, expected [x, y, yaw]",
                yaml.origin.len()
            ),
        ));
    }
    for (name, v) in [
        ("occupied_thresh", yaml.occupied_thresh),
        ("free_thresh", yaml.free_thresh),
    ] {
        if !(0.0..=1.0).contains(&v) {
            return Err(MapError::format(
                path,
                None,
                format!("{name} {v}: expected a probability in [0, 1]"),
            ));
        }
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let image_path = dir.join(&yaml.image);
    let (width, height, values, max) = read_image(&image_path)?;
    let negate = yaml.negate.on();
    let mut occupancy = Vec::with_capacity(values.len());
    let mut cells = Vec::with_capacity(values.len());
    for &v in &values {
        let (p, occ) = match mode {
            Mode::Raw => {
                if v > 100 {
                    (f64::NAN, Occupancy::Unknown)
                } else {
                    let p = v as f64 / 100.0;
                    (p, classify(p, &yaml))
                }
            }
            Mode::Trinary | Mode::Scale => {
                let shade = v as f64 / max as f64;
                let p = if negate { shade } else { 1.0 - shade };
                (p, classify(p, &yaml))
            }
        };
        occupancy.push(p);
        cells.push(occ);
    }
    Ok(RosMap {
        yaml,
        image_path,
        mode,
        occupancy,
        grid: OccupancyGrid {
            width,
            height,
            cells,
        },
    })
}

fn classify(p: f64, yaml: &MapYaml) -> Occupancy {
    if p > yaml.occupied_thresh {
        Occupancy::Occupied
    } else if p < yaml.free_thresh {
        Occupancy::Free
    } else {
        Occupancy::Unknown
    }
}

/// Read a grey image: PGM by our own parser (P2 and P5, comments, 8 or 16 bit), PNG and BMP
/// through the `image` crate (converted to 8-bit luma). Returns width, height, values, max value.
fn read_image(path: &Path) -> Result<(usize, usize, Vec<u32>, u32), MapError> {
    let bytes = std::fs::read(path).map_err(|e| MapError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("pgm") | Some("pnm")) || bytes.starts_with(b"P") {
        let img = pgm::parse(&bytes, path)?;
        return Ok((img.width, img.height, img.values, img.max_value));
    }
    let img = image::load_from_memory(&bytes).map_err(|e| {
        MapError::format(
            path,
            None,
            format!("not a readable PGM, PNG or BMP image: {e}"),
        )
    })?;
    let luma = img.to_luma8();
    let (w, h) = (luma.width() as usize, luma.height() as usize);
    Ok((
        w,
        h,
        luma.into_raw().into_iter().map(u32::from).collect(),
        255,
    ))
}
