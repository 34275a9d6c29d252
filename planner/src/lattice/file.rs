//! The lattice as a file: the one source of the lattice's geometry outside Rust.
//!
//! `orchestrator map --export-lattice FILE` writes, and the orchestrator gives every user
//! command (`--lattice PATH`), one JSON file that holds everything a program in any language
//! needs to rebuild the [`Lattice`] vertex for vertex and plan on it as the planner does: the
//! cost map after downsampling (free or obstacle per cell), the headings, each primitive (name,
//! class, end offset, length, travel time, swept polyline) and per (start heading, primitive)
//! the footprint, the cells the swept path crosses relative to the start cell with their exact
//! lengths `φ`. That is version 1, the file of the paper's set (four headings, each primitive
//! its own motion class). A set read from a primitive file (`--primitives FILE`) is written as
//! version 2: `N` headings with their angles, the motion classes in `primitives` (name and
//! class only), and per (start heading, motion) a footprint that names its motion class and
//! carries its travel time and swept polyline. Footprints do not depend on where an edge starts, so the file stays small on
//! any map: its size is that of the map's rows plus a constant. Every field is described in
//! `docs/USER_PROTOCOL.md`, section "The lattice file", together with the edge rule, the cost
//! formula, the vertex id, the A* heuristic and its tie-break.
//!
//! Numbers are written as the shortest decimal that reads back as the same `f64` (serde_json's
//! writer), so a reader that parses decimals correctly rounded (Python's `json`, serde_json
//! with `float_roundtrip`, C's `strtod`) gets the identical doubles.

use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::graph::{Footprint, Lattice};
use crate::maps::CostMap;
use crate::primitives::{
    placed_polyline, Motion, MotionClass, Primitive, PrimitiveSet, Turn, HEADINGS, HEADING_STEP,
};

/// The `format` field of every lattice file.
pub const LATTICE_FORMAT: &str = "lfc-lattice";

/// The `version` of the lattice files of the paper's set (four headings, one class per
/// primitive); this code writes and reads it.
pub const LATTICE_VERSION: u32 = 1;

/// The `version` of the lattice files of any other set (`N` headings, motion classes, per
/// footprint its class, travel time and polyline); this code writes and reads it.
pub const LATTICE_VERSION_CLASSES: u32 = 2;

/// A lattice file's content (see the module documentation and `docs/USER_PROTOCOL.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatticeFile {
    /// Always [`LATTICE_FORMAT`].
    pub format: String,
    /// [`LATTICE_VERSION`] or [`LATTICE_VERSION_CLASSES`].
    pub version: u32,
    /// The cost map after downsampling.
    pub map: MapSection,
    /// The headings of the lattice.
    pub headings: HeadingSection,
    /// The primitives (version 2: motion classes) in motion-feature order: entry `l` is the one
    /// whose motion weight is `u[l]`.
    pub primitives: Vec<PrimitiveEntry>,
    /// Per (start heading, motion) its footprint, heading-major; version 1: entry `h · |B| + l`
    /// for heading `h` and primitive `l`.
    pub footprints: Vec<FootprintEntry>,
    /// The least travel time per cell of swept length over the motions that move, capped at 1
    /// ([`Lattice::time_per_length`]): the A* heuristic's factor on `min u` (required in
    /// version 2; written in version 1 too, where it is 1 up to rounding of the footprints'
    /// lengths, and 1 when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_per_length: Option<f64>,
}

/// The `map` section: the cost cells.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapSection {
    /// The map as it was named (`campus`, a file path); informational.
    pub source: String,
    /// The downsampling factor the cost cells were made with; informational.
    pub downsample: usize,
    /// Columns `W`.
    pub width: usize,
    /// Rows `H`.
    pub height: usize,
    /// Metres per cost cell, when known; `null` (none of the map formats read keeps it).
    pub cell_size_m: Option<f64>,
    /// `H` strings of `W` characters, row 0 (the top) first: `.` free, `@` obstacle.
    pub rows: Vec<String>,
}

/// The `headings` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadingSection {
    /// Number of headings `N` (4 in version 1).
    pub count: usize,
    /// Angle of each heading, counter-clockwise from east as seen on the map (north points
    /// toward row 0).
    pub angles_rad: Vec<f64>,
    /// Unit step `[dcol, drow]` of each heading (version 1; absent in version 2).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub steps: Vec<(i64, i64)>,
}

/// One primitive of the `primitives` list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveEntry {
    /// Its position in the list: the motion feature index `l`.
    pub index: usize,
    /// Its name, e.g. `L(1,2)`.
    pub name: String,
    /// `straight`, `left` or `right` (version 2 also `in_place`, `reverse`).
    pub class: String,
    /// Cells to the robot's left at the end (version 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left: Option<i32>,
    /// Cells forward at the end (version 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub forward: Option<i32>,
    /// Heading change in quarter turns, counter-clockwise positive (version 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quarter_turns: Option<i32>,
    /// Length of the swept polyline, in cells (version 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// Travel time `t_l` (length at the nominal speed of 1 cell per second; version 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travel_time: Option<f64>,
    /// The swept path in the robot's frame (x forward, y left), from `[0, 0]` to
    /// `[forward, left]` (version 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polyline: Option<Vec<(f64, f64)>>,
}

/// One footprint of the `footprints` list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FootprintEntry {
    /// The heading the primitive starts at.
    pub start_heading: usize,
    /// The primitive's index `l` (version 2: the motion's class `l`).
    pub primitive: usize,
    /// The end cell's offset `[dcol, drow]` from the start cell.
    pub end: (i64, i64),
    /// The heading at the end.
    pub end_heading: usize,
    /// `[dcol, drow, φ]`: the length `φ` of the swept path inside the cell at that offset from
    /// the start cell (positive), sorted by `(drow, dcol)`; `φ` sums to the primitive's length.
    /// Empty for a turn in place.
    pub cells: Vec<(i64, i64, f64)>,
    /// The motion's travel time (version 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travel_time: Option<f64>,
    /// The swept path in map coordinates relative to the start cell's corner (x = col,
    /// y = row), from `[0.5, 0.5]` to the end cell's centre (version 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polyline: Option<Vec<(f64, f64)>>,
}

/// A lattice file that cannot be read or written; the message names the file and what was
/// expected.
#[derive(Debug, thiserror::Error)]
pub enum LatticeFileError {
    /// The file could not be read or written.
    #[error("{}: {what}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// `cannot read`, `cannot write`.
        what: &'static str,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The content is not a lattice file of this version.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
}

impl LatticeFile {
    /// The file of `lattice`, built on `map` (`source` and `downsample` say where the map came
    /// from; they are informational).
    pub fn new(map: &CostMap, lattice: &Lattice, source: &str, downsample: usize) -> Self {
        let rows = (0..map.height())
            .map(|row| {
                (0..map.width())
                    .map(|col| {
                        if map.is_obstacle(map.index(col, row)) {
                            '@'
                        } else {
                            '.'
                        }
                    })
                    .collect()
            })
            .collect();
        let set = lattice.primitives();
        let local = set.local();
        let paper = local.len() == set.len() && lattice.headings() == HEADINGS;
        let primitives = set
            .iter()
            .enumerate()
            .map(|(index, c)| {
                let p = local.get(index).filter(|_| paper);
                PrimitiveEntry {
                    index,
                    name: c.name.clone(),
                    class: c.turn().name().into(),
                    left: p.map(|p| p.left),
                    forward: p.map(|p| p.forward),
                    quarter_turns: p.map(|p| p.quarter_turns),
                    length: p.map(Primitive::length),
                    travel_time: p.map(|_| lattice.times()[index]),
                    polyline: p.map(|p| p.polyline.clone()),
                }
            })
            .collect();
        let mut footprints = Vec::with_capacity(lattice.times().len());
        for start_heading in 0..lattice.headings() {
            for k in 0..lattice.motions_at(start_heading) {
                let f = lattice.footprint(start_heading, k);
                footprints.push(FootprintEntry {
                    start_heading,
                    primitive: lattice.class_of(start_heading, k),
                    end: f.end,
                    end_heading: f.end_heading,
                    cells: f.cells.clone(),
                    travel_time: (!paper).then(|| lattice.time_of(start_heading, k)),
                    polyline: (!paper).then(|| f.polyline.clone()),
                });
            }
        }
        Self {
            format: LATTICE_FORMAT.into(),
            version: if paper {
                LATTICE_VERSION
            } else {
                LATTICE_VERSION_CLASSES
            },
            map: MapSection {
                source: source.into(),
                downsample,
                width: map.width(),
                height: map.height(),
                cell_size_m: None,
                rows,
            },
            headings: HeadingSection {
                count: lattice.headings(),
                angles_rad: if paper {
                    (0..HEADINGS).map(|h| FRAC_PI_2 * h as f64).collect()
                } else {
                    set.angles().to_vec()
                },
                steps: if paper {
                    HEADING_STEP.to_vec()
                } else {
                    Vec::new()
                },
            },
            primitives,
            footprints,
            time_per_length: Some(lattice.time_per_length()),
        }
    }

    /// The file as JSON text (one line, ending with a newline).
    pub fn to_json(&self) -> String {
        // Serializing plain structs of numbers and strings cannot fail; should it ever, the
        // error text takes the place of the file, which then fails to parse with that text.
        let mut s = serde_json::to_string(self).unwrap_or_else(|e| format!("{e}"));
        s.push('\n');
        s
    }

    /// Write the file to `path` (through a temporary file beside it and a rename, so a reader
    /// never sees half a file and two writers of the same lattice do not interfere).
    pub fn write(&self, path: &Path) -> Result<(), LatticeFileError> {
        let io = |source| LatticeFileError::Io {
            path: path.to_path_buf(),
            what: "cannot write",
            source,
        };
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        let tmp = path.with_file_name(format!(
            ".{}.{}.tmp",
            name.unwrap_or_else(|| "lattice".into()),
            std::process::id()
        ));
        std::fs::write(&tmp, self.to_json()).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            io(e)
        })
    }

    /// Read and check the lattice file at `path`.
    pub fn read(path: &Path) -> Result<Self, LatticeFileError> {
        let text = std::fs::read_to_string(path).map_err(|source| LatticeFileError::Io {
            path: path.to_path_buf(),
            what: "cannot read",
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parse and check lattice-file text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, LatticeFileError> {
        let bad = |message: String| LatticeFileError::Format {
            path: path.to_path_buf(),
            message,
        };
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| bad(format!("not JSON ({e}): expected a lattice file")))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(LATTICE_FORMAT) => {}
            other => {
                return Err(bad(format!(
                    "format {other:?}: expected \"{LATTICE_FORMAT}\" (a file written by `orchestrator map --export-lattice`)"
                )))
            }
        }
        let version = match value.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == LATTICE_VERSION as u64 || v == LATTICE_VERSION_CLASSES as u64 => v,
            other => {
                return Err(bad(format!(
                "version {other:?}: this program reads lattice files of version {LATTICE_VERSION} and {LATTICE_VERSION_CLASSES}"
            )))
            }
        };
        let file: LatticeFile = serde_json::from_value(value).map_err(|e| {
            bad(format!(
                "{e}: expected the fields of lattice file version {version}"
            ))
        })?;
        file.check().map_err(bad)?;
        Ok(file)
    }

    /// The consistency rules of a lattice file, beyond its field types.
    fn check(&self) -> Result<(), String> {
        let m = &self.map;
        if m.width == 0 || m.height == 0 {
            return Err(format!(
                "map of {} × {} cells: expected at least one cell",
                m.width, m.height
            ));
        }
        if m.rows.len() != m.height {
            return Err(format!(
                "map.rows has {} rows, expected map.height = {}",
                m.rows.len(),
                m.height
            ));
        }
        for (r, row) in m.rows.iter().enumerate() {
            if row.chars().count() != m.width {
                return Err(format!(
                    "map.rows[{r}] has {} characters, expected map.width = {}",
                    row.chars().count(),
                    m.width
                ));
            }
            if let Some(c) = row.chars().find(|c| !matches!(c, '.' | '@')) {
                return Err(format!(
                    "map.rows[{r}] has the character {c:?}: expected `.` (free) or `@` (obstacle)"
                ));
            }
        }
        if self.version == LATTICE_VERSION {
            self.check_paper()?;
        } else {
            self.check_classes()?;
        }
        for (k, f) in self.footprints.iter().enumerate() {
            if f.end_heading >= self.headings.count {
                return Err(format!(
                    "footprints[{k}]: end_heading {}: expected 0 to {}",
                    f.end_heading,
                    self.headings.count - 1
                ));
            }
            if f.cells.is_empty() && f.end != (0, 0) {
                return Err(format!(
                    "footprints[{k}] has no cells: expected cells (only a turn in place, end [0, 0], has none)"
                ));
            }
            if f.end != (0, 0) && !f.cells.iter().any(|c| (c.0, c.1) == f.end) {
                return Err(format!(
                    "footprints[{k}]: end {:?} is not among its cells: expected the swept path to reach the end cell",
                    f.end
                ));
            }
            if let Some(c) = f.cells.iter().find(|c| !(c.2.is_finite() && c.2 > 0.0)) {
                return Err(format!(
                    "footprints[{k}]: cell {:?} has φ = {}: expected a finite length > 0",
                    (c.0, c.1),
                    c.2
                ));
            }
        }
        Ok(())
    }

    /// The rules of version 1: the paper's four headings, one class per primitive.
    fn check_paper(&self) -> Result<(), String> {
        let h = &self.headings;
        if h.count != HEADINGS || h.angles_rad.len() != HEADINGS || h.steps != HEADING_STEP {
            return Err(format!(
                "headings: expected {HEADINGS} headings with steps {HEADING_STEP:?}, got {} with steps {:?}",
                h.count, h.steps
            ));
        }
        if self.primitives.is_empty() || self.primitives.len() > u8::MAX as usize {
            return Err(format!(
                "{} primitives: expected 1 to 255",
                self.primitives.len()
            ));
        }
        for (i, p) in self.primitives.iter().enumerate() {
            if p.index != i {
                return Err(format!(
                    "primitives[{i}] has index {}: expected {i}",
                    p.index
                ));
            }
            let (Some(qt), Some(length), Some(time)) = (p.quarter_turns, p.length, p.travel_time)
            else {
                return Err(format!(
                    "primitives[{i}] ({}): expected left, forward, quarter_turns, length, travel_time and polyline (version 1)",
                    p.name
                ));
            };
            if p.left.is_none() || p.forward.is_none() || p.polyline.is_none() {
                return Err(format!(
                    "primitives[{i}] ({}): expected left, forward and polyline (version 1)",
                    p.name
                ));
            }
            let class = match qt.signum() {
                0 => Turn::Straight,
                1 => Turn::Left,
                _ => Turn::Right,
            }
            .name();
            if p.class != class {
                return Err(format!(
                    "primitives[{i}] ({}) has class {:?}: its quarter_turns {qt} make it {class:?}",
                    p.name, p.class
                ));
            }
            let positive = |x: f64| x.is_finite() && x > 0.0;
            if !positive(length) || !positive(time) {
                return Err(format!(
                    "primitives[{i}] ({}): length {length} and travel_time {time}: expected finite numbers > 0",
                    p.name
                ));
            }
        }
        let n = self.primitives.len();
        if self.footprints.len() != HEADINGS * n {
            return Err(format!(
                "{} footprints: expected one per heading and primitive, {HEADINGS} × {n} = {}",
                self.footprints.len(),
                HEADINGS * n
            ));
        }
        for (k, f) in self.footprints.iter().enumerate() {
            if (f.start_heading, f.primitive) != (k / n, k % n) {
                return Err(format!(
                    "footprints[{k}] is for heading {} and primitive {}: expected heading {} and primitive {} (heading-major order)",
                    f.start_heading,
                    f.primitive,
                    k / n,
                    k % n
                ));
            }
            if f.cells.is_empty() {
                return Err(format!("footprints[{k}] has no cells"));
            }
        }
        Ok(())
    }

    /// The rules of version 2: `N` headings, motion classes, footprints by start heading.
    fn check_classes(&self) -> Result<(), String> {
        let h = &self.headings;
        if h.count == 0 || h.angles_rad.len() != h.count || h.count > (u32::MAX / 4) as usize {
            return Err(format!(
                "headings: count {} with {} angles: expected at least one heading and one angle per heading",
                h.count,
                h.angles_rad.len()
            ));
        }
        if self.primitives.is_empty() || self.primitives.len() > u8::MAX as usize {
            return Err(format!(
                "{} motion classes: expected 1 to 255",
                self.primitives.len()
            ));
        }
        for (i, p) in self.primitives.iter().enumerate() {
            if p.index != i {
                return Err(format!(
                    "primitives[{i}] has index {}: expected {i}",
                    p.index
                ));
            }
            if Turn::from_name(&p.class).is_none() {
                return Err(format!(
                    "primitives[{i}] ({}) has class {:?}: expected straight, left, right, in_place or reverse",
                    p.name, p.class
                ));
            }
        }
        let mut last = 0;
        for (k, f) in self.footprints.iter().enumerate() {
            if f.start_heading >= h.count || f.start_heading < last {
                return Err(format!(
                    "footprints[{k}] starts at heading {}: expected headings in ascending order, 0 to {}",
                    f.start_heading,
                    h.count - 1
                ));
            }
            last = f.start_heading;
            if f.primitive >= self.primitives.len() {
                return Err(format!(
                    "footprints[{k}] has class {}: expected 0 to {}",
                    f.primitive,
                    self.primitives.len() - 1
                ));
            }
            if f.travel_time.is_none() || f.polyline.is_none() {
                return Err(format!(
                    "footprints[{k}]: expected travel_time and polyline (version 2)"
                ));
            }
        }
        match self.time_per_length {
            Some(r) if r.is_finite() && r > 0.0 && r <= 1.0 => Ok(()),
            other => Err(format!(
                "time_per_length {other:?}: expected a number in (0, 1] (version 2)"
            )),
        }
    }

    /// The cost map of the file.
    pub fn cost_map(&self) -> Result<CostMap, String> {
        let obstacle = self
            .map
            .rows
            .iter()
            .flat_map(|r| r.chars().map(|c| c == '@'))
            .collect();
        CostMap::new(self.map.width, self.map.height, obstacle).map_err(|e| e.to_string())
    }

    /// The primitive set of the file, in its order.
    pub fn primitive_set(&self) -> Result<PrimitiveSet, String> {
        if self.version != LATTICE_VERSION {
            return self.class_set();
        }
        let mut prims = Vec::with_capacity(self.primitives.len());
        for p in &self.primitives {
            let (Some(left), Some(forward), Some(qt), Some(poly), Some(time)) = (
                p.left,
                p.forward,
                p.quarter_turns,
                p.polyline.clone(),
                p.travel_time,
            ) else {
                return Err(format!(
                    "primitive {}: expected its geometry (version 1)",
                    p.name
                ));
            };
            let prim = Primitive::new(p.name.clone(), left, forward, qt, poly)
                .map_err(|e| e.to_string())?;
            if prim.time() != time {
                return Err(format!(
                    "primitive {}: travel_time {} differs from its polyline's length {}",
                    p.name,
                    time,
                    prim.time()
                ));
            }
            prims.push(prim);
        }
        PrimitiveSet::new(prims).map_err(|e| e.to_string())
    }

    /// The motion classes and motions of a version-2 file.
    fn class_set(&self) -> Result<PrimitiveSet, String> {
        let classes = self
            .primitives
            .iter()
            .map(|p| MotionClass {
                name: p.name.clone(),
                turn: Turn::from_name(&p.class).unwrap_or(Turn::Straight),
            })
            .collect();
        let mut motions: Vec<Vec<Motion>> = vec![Vec::new(); self.headings.count];
        for (k, f) in self.footprints.iter().enumerate() {
            motions[f.start_heading].push(Motion {
                class: f.primitive,
                label: format!("footprints[{k}]"),
                polyline: f.polyline.clone().unwrap_or_default(),
                end: f.end,
                end_heading: f.end_heading,
                time: f.travel_time.unwrap_or(f64::NAN),
            });
        }
        PrimitiveSet::from_motions(classes, self.headings.angles_rad.clone(), motions, None)
            .map_err(|e| e.to_string())
    }

    /// The cost map and the lattice the file describes, with the file's footprints.
    pub fn lattice(&self, path: &Path) -> Result<(CostMap, Lattice), LatticeFileError> {
        let bad = |message: String| LatticeFileError::Format {
            path: path.to_path_buf(),
            message,
        };
        let map = self.cost_map().map_err(bad)?;
        let set = self.primitive_set().map_err(bad)?;
        let footprints = self
            .footprints
            .iter()
            .map(|f| Footprint {
                cells: f.cells.clone(),
                end: f.end,
                end_heading: f.end_heading,
                polyline: match (&f.polyline, set.local().get(f.primitive)) {
                    (Some(p), _) => p.clone(),
                    (None, Some(p)) => placed_polyline(p, f.start_heading),
                    (None, None) => Vec::new(),
                },
            })
            .collect();
        let lattice = Lattice::with_footprints(&map, &set, footprints);
        Ok((map, lattice))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same_lattice(a: &Lattice, b: &Lattice) {
        assert_eq!((a.width(), a.height()), (b.width(), b.height()));
        assert_eq!(a.num_edges(), b.num_edges());
        assert_eq!(a.primitives(), b.primitives());
        assert_eq!(
            a.times().iter().map(|t| t.to_bits()).collect::<Vec<_>>(),
            b.times().iter().map(|t| t.to_bits()).collect::<Vec<_>>()
        );
        for v in 0..a.num_vertices() as u32 {
            let ea: Vec<_> = a.out_edges(v).collect();
            let eb: Vec<_> = b.out_edges(v).collect();
            assert_eq!(ea, eb, "out-edges of vertex {v}");
            for &(_, _, l) in &ea {
                let pa: Vec<_> = a.edge_cells(v, l).map(|(j, x)| (j, x.to_bits())).collect();
                let pb: Vec<_> = b.edge_cells(v, l).map(|(j, x)| (j, x.to_bits())).collect();
                assert_eq!(pa, pb, "φ of vertex {v}, primitive {l}");
            }
        }
        for h in 0..HEADINGS {
            for l in 0..a.primitives().len() {
                let (fa, fb) = (a.footprint(h, l), b.footprint(h, l));
                assert_eq!(fa.end, fb.end);
                assert_eq!(fa.end_heading, fb.end_heading);
                let bits = |f: &Footprint| {
                    f.cells
                        .iter()
                        .map(|&(c, r, x)| (c, r, x.to_bits()))
                        .collect::<Vec<_>>()
                };
                assert_eq!(bits(fa), bits(fb));
                assert_eq!(fa.polyline, fb.polyline);
            }
        }
    }

    #[test]
    fn export_read_rebuild_gives_the_same_lattice_bit_for_bit() {
        let map = CostMap::campus();
        let lattice = Lattice::build(&map, &PrimitiveSet::paper());
        let file = LatticeFile::new(&map, &lattice, "campus", 1);
        let text = file.to_json();
        let back = LatticeFile::parse(&text, Path::new("campus.json")).expect("parses");
        assert_eq!(back, file, "every number reads back as the same f64");
        let (map2, lattice2) = back.lattice(Path::new("campus.json")).expect("rebuilds");
        assert_eq!(map2, map);
        same_lattice(&lattice, &lattice2);
    }

    #[test]
    fn bad_files_are_named_with_what_was_expected() {
        let map = CostMap::open(3, 2).expect("a map");
        let lattice = Lattice::build(&map, &PrimitiveSet::paper());
        let good = LatticeFile::new(&map, &lattice, "open", 1).to_json();
        let p = Path::new("x.json");
        let cases: Vec<(String, &str)> = vec![
            (good[..good.len() / 2].to_string(), "not JSON"),
            (good.replace("\"version\":1", "\"version\":2"), "version"),
            (good.replace("lfc-lattice", "other"), "format"),
            (good.replace("\"...\"", "\"..x\""), "character"),
            (good.replace("\"...\",", ""), "rows"),
            (
                good.replace("\"class\":\"straight\"", "\"class\":\"left\""),
                "class",
            ),
            (
                good.replace("\"start_heading\":0", "\"start_heading\":1"),
                "heading-major",
            ),
            (
                "{\"format\":\"lfc-lattice\",\"version\":1}".into(),
                "missing field",
            ),
        ];
        for (text, needle) in cases {
            let e = LatticeFile::parse(&text, p).expect_err(needle).to_string();
            assert!(e.starts_with("x.json: "), "{e}");
            assert!(e.contains(needle), "{needle}: {e}");
        }
        let e = LatticeFile::read(Path::new("/nonexistent/l.json")).expect_err("missing");
        assert!(
            e.to_string().contains("/nonexistent/l.json: cannot read"),
            "{e}"
        );
    }
}
