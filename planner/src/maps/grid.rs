//! Cost maps: the grid of cells the user's environment preferences live on.
//!
//! A [`CostMap`] is `W × H` square cells, each free or an obstacle, with cell index
//! `j = row * W + col` and row 0 at the top (DESIGN §2). Maps come from the embedded default map
//! `campus`, from Moving AI `.map` files, or from ROS map_server YAML + image files
//! (`super::source`); a downsampling factor turns a fine occupancy grid into coarser cost cells.

use std::path::{Path, PathBuf};

/// What a pixel of a source map says about the space it covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Occupancy {
    /// Known to be free.
    Free,
    /// Known to be occupied.
    Occupied,
    /// Not known (counts as an obstacle when cost cells are formed).
    Unknown,
}

/// A fine occupancy grid as read from a map file, before it becomes cost cells.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `cells[row * width + col]`, row 0 at the top.
    pub cells: Vec<Occupancy>,
}

impl OccupancyGrid {
    /// Cost cells of `factor × factor` pixels each: a cost cell is an obstacle when more than
    /// half of its pixels are occupied or unknown (DESIGN §2). Blocks at the right and bottom edges
    /// that are cut short count only the pixels they have.
    pub fn downsample(&self, factor: usize) -> Result<CostMap, MapError> {
        if factor == 0 {
            return Err(MapError::Parameter(
                "--downsample must be a whole number of at least 1".into(),
            ));
        }
        let width = self.width.div_ceil(factor);
        let height = self.height.div_ceil(factor);
        let mut blocked = vec![0usize; width * height];
        let mut total = vec![0usize; width * height];
        for row in 0..self.height {
            let cell_row = row / factor;
            for col in 0..self.width {
                let j = cell_row * width + col / factor;
                total[j] += 1;
                if self.cells[row * self.width + col] != Occupancy::Free {
                    blocked[j] += 1;
                }
            }
        }
        let obstacle = blocked
            .iter()
            .zip(&total)
            .map(|(&b, &t)| 2 * b > t)
            .collect();
        CostMap::new(width, height, obstacle)
    }
}

/// A grid of square cost cells, each free or an obstacle.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CostMap {
    width: usize,
    height: usize,
    obstacle: Vec<bool>,
}

impl CostMap {
    /// A map of `width × height` cells; `obstacle[row * width + col]` marks obstacles.
    pub fn new(width: usize, height: usize, obstacle: Vec<bool>) -> Result<Self, MapError> {
        if width == 0 || height == 0 {
            return Err(MapError::Parameter(format!(
                "a map needs at least one cell, got {width} × {height}"
            )));
        }
        if width.saturating_mul(height) > u32::MAX as usize / 4 {
            return Err(MapError::Parameter(format!(
                "a map of {width} × {height} cells is too large for 32-bit vertex ids"
            )));
        }
        if obstacle.len() != width * height {
            return Err(MapError::Parameter(format!(
                "obstacle mask has {} entries, expected {width} × {height} = {}",
                obstacle.len(),
                width * height
            )));
        }
        Ok(Self {
            width,
            height,
            obstacle,
        })
    }

    /// A map with no obstacles.
    pub fn open(width: usize, height: usize) -> Result<Self, MapError> {
        Self::new(width, height, vec![false; width * height])
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of cells, `W × H`.
    pub fn cells(&self) -> usize {
        self.width * self.height
    }

    /// Cell index `row * W + col`.
    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.width + col
    }

    /// Whether `(col, row)` lies on the map.
    pub fn contains(&self, col: i64, row: i64) -> bool {
        col >= 0 && row >= 0 && (col as usize) < self.width && (row as usize) < self.height
    }

    /// Whether cell `j` is an obstacle.
    pub fn is_obstacle(&self, j: usize) -> bool {
        self.obstacle[j]
    }

    /// Whether `(col, row)` is on the map and free.
    pub fn is_free(&self, col: i64, row: i64) -> bool {
        self.contains(col, row) && !self.obstacle[self.index(col as usize, row as usize)]
    }

    /// Number of free cells.
    pub fn free_cells(&self) -> usize {
        self.obstacle.iter().filter(|&&o| !o).count()
    }

    /// The obstacle mask, `row * W + col`.
    pub fn obstacles(&self) -> &[bool] {
        &self.obstacle
    }

    /// The map as Moving AI text (`.` free, `@` obstacle).
    pub fn to_movingai(&self) -> String {
        let mut s = format!(
            "type octile\nheight {}\nwidth {}\nmap\n",
            self.height, self.width
        );
        for row in 0..self.height {
            for col in 0..self.width {
                s.push(if self.obstacle[self.index(col, row)] {
                    '@'
                } else {
                    '.'
                });
            }
            s.push('\n');
        }
        s
    }

    /// Scale the map up: every cell becomes `factor × factor` cells (for scaling benchmarks).
    pub fn upsample(&self, factor: usize) -> Result<Self, MapError> {
        if factor == 0 {
            return Err(MapError::Parameter("upsampling factor must be ≥ 1".into()));
        }
        let (w, h) = (self.width * factor, self.height * factor);
        let mut obstacle = vec![false; w * h];
        for row in 0..h {
            for col in 0..w {
                obstacle[row * w + col] = self.obstacle[self.index(col / factor, row / factor)];
            }
        }
        Self::new(w, h, obstacle)
    }
}

pub(crate) fn read_text(path: &Path) -> Result<String, MapError> {
    let bytes = std::fs::read(path).map_err(|e| MapError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    String::from_utf8(bytes).map_err(|_| MapError::Format {
        path: path.to_path_buf(),
        line: None,
        message: "is not UTF-8 text".into(),
    })
}

/// Why a map could not be loaded. Every variant names the file (and line) and what was expected.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The file's content is not what its format requires.
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Format {
        /// The file.
        path: PathBuf,
        /// 1-based line, where one applies.
        line: Option<usize>,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A parameter (not a file) is out of range.
    #[error("{0}")]
    Parameter(String),
}

impl MapError {
    pub(crate) fn format(path: &Path, line: Option<usize>, message: impl Into<String>) -> Self {
        MapError::Format {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }
}
