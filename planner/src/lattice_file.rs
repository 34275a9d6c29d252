//! The lattice as a file: the one source of the lattice's geometry outside Rust.
//!
//! `orchestrator map --export-lattice FILE` writes, and the orchestrator gives every user
//! command (`--lattice PATH`), one JSON file that holds everything a program in any language
//! needs to rebuild the [`Lattice`] vertex for vertex and plan on it as the planner does: the
//! cost map after downsampling (free or obstacle per cell), the headings, each primitive (name,
//! class, end offset, length, travel time, swept polyline) and per (start heading, primitive)
//! the footprint, the cells the swept path crosses relative to the start cell with their exact
//! lengths `φ`. Footprints do not depend on where an edge starts, so the file stays small on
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

use crate::lattice::{placed_polyline, Footprint, Lattice, HEADINGS, HEADING_STEP};
use crate::map::CostMap;
use crate::primitive::{Primitive, PrimitiveSet, Turn};

/// The `format` field of every lattice file.
pub const LATTICE_FORMAT: &str = "lfc-lattice";

/// The `version` of the lattice files this code writes and reads.
pub const LATTICE_VERSION: u32 = 1;

/// A lattice file's content (see the module documentation and `docs/USER_PROTOCOL.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatticeFile {
    /// Always [`LATTICE_FORMAT`].
    pub format: String,
    /// Always [`LATTICE_VERSION`] for files this code reads.
    pub version: u32,
    /// The cost map after downsampling.
    pub map: MapSection,
    /// The headings of the lattice.
    pub headings: HeadingSection,
    /// The primitives in motion-feature order: entry `l` is the primitive whose motion weight
    /// is `u[l]`.
    pub primitives: Vec<PrimitiveEntry>,
    /// Per (start heading, primitive) its footprint, entry `h · |B| + l` for heading `h` and
    /// primitive `l`.
    pub footprints: Vec<FootprintEntry>,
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
    /// Number of headings `N` (4).
    pub count: usize,
    /// Angle of each heading, counter-clockwise from east as seen on the map (north points
    /// toward row 0).
    pub angles_rad: Vec<f64>,
    /// Unit step `[dcol, drow]` of each heading.
    pub steps: Vec<(i64, i64)>,
}

/// One primitive of the `primitives` list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveEntry {
    /// Its position in the list: the motion feature index `l`.
    pub index: usize,
    /// Its name, e.g. `L(1,2)`.
    pub name: String,
    /// `straight`, `left` or `right`.
    pub class: String,
    /// Cells to the robot's left at the end.
    pub left: i32,
    /// Cells forward at the end.
    pub forward: i32,
    /// Heading change in quarter turns, counter-clockwise positive.
    pub quarter_turns: i32,
    /// Length of the swept polyline, in cells.
    pub length: f64,
    /// Travel time `t_l` (length at the nominal speed of 1 cell per second).
    pub travel_time: f64,
    /// The swept path in the robot's frame (x forward, y left), from `[0, 0]` to
    /// `[forward, left]`.
    pub polyline: Vec<(f64, f64)>,
}

/// One footprint of the `footprints` list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FootprintEntry {
    /// The heading the primitive starts at.
    pub start_heading: usize,
    /// The primitive's index `l`.
    pub primitive: usize,
    /// The end cell's offset `[dcol, drow]` from the start cell.
    pub end: (i64, i64),
    /// The heading at the end.
    pub end_heading: usize,
    /// `[dcol, drow, φ]`: the length `φ` of the swept path inside the cell at that offset from
    /// the start cell (positive), sorted by `(drow, dcol)`; `φ` sums to the primitive's length.
    pub cells: Vec<(i64, i64, f64)>,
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

fn class_of(turn: Turn) -> &'static str {
    match turn {
        Turn::Straight => "straight",
        Turn::Left => "left",
        Turn::Right => "right",
    }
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
        let primitives = set
            .iter()
            .enumerate()
            .map(|(index, p)| PrimitiveEntry {
                index,
                name: p.name.clone(),
                class: class_of(p.turn()).into(),
                left: p.left,
                forward: p.forward,
                quarter_turns: p.quarter_turns,
                length: p.length(),
                travel_time: lattice.times()[index],
                polyline: p.polyline.clone(),
            })
            .collect();
        let mut footprints = Vec::with_capacity(HEADINGS * set.len());
        for start_heading in 0..HEADINGS {
            for l in 0..set.len() {
                let f = lattice.footprint(start_heading, l);
                footprints.push(FootprintEntry {
                    start_heading,
                    primitive: l,
                    end: f.end,
                    end_heading: f.end_heading,
                    cells: f.cells.clone(),
                });
            }
        }
        Self {
            format: LATTICE_FORMAT.into(),
            version: LATTICE_VERSION,
            map: MapSection {
                source: source.into(),
                downsample,
                width: map.width(),
                height: map.height(),
                cell_size_m: None,
                rows,
            },
            headings: HeadingSection {
                count: HEADINGS,
                angles_rad: (0..HEADINGS).map(|h| FRAC_PI_2 * h as f64).collect(),
                steps: HEADING_STEP.to_vec(),
            },
            primitives,
            footprints,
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
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == LATTICE_VERSION as u64 => {}
            other => {
                return Err(bad(format!(
                "version {other:?}: this program reads lattice files of version {LATTICE_VERSION}"
            )))
            }
        }
        let file: LatticeFile = serde_json::from_value(value).map_err(|e| {
            bad(format!(
                "{e}: expected the fields of lattice file version {LATTICE_VERSION}"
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
            let class = class_of(match p.quarter_turns.signum() {
                0 => Turn::Straight,
                1 => Turn::Left,
                _ => Turn::Right,
            });
            if p.class != class {
                return Err(format!(
                    "primitives[{i}] ({}) has class {:?}: its quarter_turns {} make it {class:?}",
                    p.name, p.class, p.quarter_turns
                ));
            }
            let positive = |x: f64| x.is_finite() && x > 0.0;
            if !positive(p.length) || !positive(p.travel_time) {
                return Err(format!(
                    "primitives[{i}] ({}): length {} and travel_time {}: expected finite numbers > 0",
                    p.name, p.length, p.travel_time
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
            if f.end_heading >= HEADINGS {
                return Err(format!(
                    "footprints[{k}]: end_heading {}: expected 0 to {}",
                    f.end_heading,
                    HEADINGS - 1
                ));
            }
            if f.cells.is_empty() {
                return Err(format!("footprints[{k}] has no cells"));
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
        let mut prims = Vec::with_capacity(self.primitives.len());
        for p in &self.primitives {
            let prim = Primitive::new(
                p.name.clone(),
                p.left,
                p.forward,
                p.quarter_turns,
                p.polyline.clone(),
            )
            .map_err(|e| e.to_string())?;
            if prim.time() != p.travel_time {
                return Err(format!(
                    "primitive {}: travel_time {} differs from its polyline's length {}",
                    p.name,
                    p.travel_time,
                    prim.time()
                ));
            }
            prims.push(prim);
        }
        PrimitiveSet::new(prims).map_err(|e| e.to_string())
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
                polyline: placed_polyline(set.get(f.primitive), f.start_heading),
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
