//! What the page draws, made on the server: the map and the cell weights as PNG images (one
//! pixel per cell, so a 1024 × 1024 map is one small image, not a cell list) and paths as
//! polylines in cell units.

use std::io::Cursor;

use image::{ImageFormat, Rgb, RgbImage, Rgba, RgbaImage};
use planner::{CostMap, Lattice, VertexId};

/// Colour of a free cell in the map image.
pub const FREE_RGB: [u8; 3] = [244, 241, 234];
/// Colour of an obstacle cell in the map image.
pub const OBSTACLE_RGB: [u8; 3] = [43, 43, 43];

/// Why an image could not be made.
#[derive(Debug, thiserror::Error)]
#[error("encoding the {what} image: {source}")]
pub struct PictureError {
    what: &'static str,
    #[source]
    source: image::ImageError,
}

fn png(
    what: &'static str,
    write: impl FnOnce(&mut Cursor<Vec<u8>>) -> image::ImageResult<()>,
) -> Result<Vec<u8>, PictureError> {
    let mut out = Cursor::new(Vec::new());
    write(&mut out).map_err(|source| PictureError { what, source })?;
    Ok(out.into_inner())
}

/// The map as a PNG, one pixel per cell: [`FREE_RGB`] or [`OBSTACLE_RGB`].
pub fn map_png(map: &CostMap) -> Result<Vec<u8>, PictureError> {
    let img = RgbImage::from_fn(map.width() as u32, map.height() as u32, |x, y| {
        let j = map.index(x as usize, y as usize);
        Rgb(if map.is_obstacle(j) {
            OBSTACLE_RGB
        } else {
            FREE_RGB
        })
    });
    png("map", |out| img.write_to(out, ImageFormat::Png))
}

/// The range of the cell weights over the free cells: `(low, high)`.
pub fn weight_range(map: &CostMap, w: &[f64]) -> (f64, f64) {
    let free = w
        .iter()
        .enumerate()
        .filter(|&(j, _)| !map.is_obstacle(j))
        .map(|(_, &x)| x);
    free.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
        (lo.min(x), hi.max(x))
    })
}

/// The cell weights as a PNG layer, one pixel per cell: green (the lowest weight of a free
/// cell: preferred) through yellow to red (the highest: avoided), half transparent;
/// obstacles transparent.
pub fn weights_png(map: &CostMap, w: &[f64]) -> Result<Vec<u8>, PictureError> {
    let (lo, hi) = weight_range(map, w);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let img = RgbaImage::from_fn(map.width() as u32, map.height() as u32, |x, y| {
        let j = map.index(x as usize, y as usize);
        if map.is_obstacle(j) || j >= w.len() {
            return Rgba([0, 0, 0, 0]);
        }
        let t = ((w[j] - lo) / span).clamp(0.0, 1.0);
        let (r, g) = if t < 0.5 {
            (2.0 * t, 1.0)
        } else {
            (1.0, 2.0 * (1.0 - t))
        };
        Rgba([(r * 230.0) as u8, (g * 200.0) as u8, 40, 150])
    });
    png("weights", |out| img.write_to(out, ImageFormat::Png))
}

/// Hidden cell weights (study mode) as a PNG layer, one pixel per cell: penalty cells
/// (`w* > 1`) red, more opaque the heavier (up to `user_sim::W_MAX`), reward cells (`w* < 1`)
/// green, more opaque the lighter; cells at 1 and obstacles transparent.
pub fn preferences_png(map: &CostMap, w: &[f64]) -> Result<Vec<u8>, PictureError> {
    let img = RgbaImage::from_fn(map.width() as u32, map.height() as u32, |x, y| {
        let j = map.index(x as usize, y as usize);
        match w.get(j) {
            Some(&v) if !map.is_obstacle(j) && v > 1.0 => {
                let t = ((v - 1.0) / (user_sim::W_MAX - 1.0)).clamp(0.0, 1.0);
                Rgba([214, 40, 40, (90.0 + 130.0 * t) as u8])
            }
            Some(&v) if !map.is_obstacle(j) && v < 1.0 => {
                let t = (1.0 - v).clamp(0.0, 1.0);
                Rgba([30, 150, 60, (90.0 + 130.0 * t) as u8])
            }
            _ => Rgba([0, 0, 0, 0]),
        }
    });
    png("preferences", |out| img.write_to(out, ImageFormat::Png))
}

/// A lattice path as a polyline in cell units (`x = col + 0.5` is the centre of column
/// `col`), each edge drawn along its primitive's swept path.
pub fn path_points(lattice: &Lattice, path: &[VertexId]) -> Vec<[f64; 2]> {
    let mut points: Vec<[f64; 2]> = Vec::new();
    if let Some(p) = path.first().and_then(|&v| lattice.pose(v)) {
        points.push([p.col as f64 + 0.5, p.row as f64 + 0.5]);
    }
    for pair in path.windows(2) {
        let (Some(pose), Some(l)) = (
            lattice.pose(pair[0]),
            lattice.edge_between(pair[0], pair[1]),
        ) else {
            continue;
        };
        let f = lattice.footprint(pose.heading, l);
        for &(x, y) in f.polyline.iter().skip(1) {
            points.push([pose.col as f64 + x, pose.row as f64 + y]);
        }
    }
    points
}
