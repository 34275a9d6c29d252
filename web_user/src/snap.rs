//! What a person draws, snapped to lattice paths: via-points and strokes.
//!
//! * **Via-points** `v_1 … v_n` (cells): the correction is the lattice path from the task's
//!   start through the cells of `v_1 … v_n` in order to its goal; each leg is a shortest path
//!   under the presented weights `(w^k, u^k)` (paper eq. 1, 5), and the heading at each
//!   via-point is the one that minimises the whole path, not each leg.
//! * **A stroke** (a polyline in cell coordinates): the correction runs from the start to the
//!   stroke's first cell, along the stroke to its last cell, and on to the goal. Along the
//!   stroke it passes, in order, checkpoints every [`CHECKPOINT_SPACING`] cells of the
//!   stroke's length (each passed by a vertex within [`CHECKPOINT_RADIUS`] of it), so a
//!   stroke that doubles back or loops is followed as drawn; and each cell farther than
//!   [`CORRIDOR_RADIUS`] from the stroke costs [`CORRIDOR_PENALTY`] × `max w` more per unit
//!   of length, so between checkpoints the path keeps to a corridor around the stroke where
//!   the lattice can. The legs to the start and the goal are shortest under the presented
//!   weights.
//!
//! Both are one A* over the *layered* lattice: state `(stage, vertex)`, stage `i` meaning
//! "via-points `1 … i` passed". A vertex in the cell of via-point `i + 1` moves to stage
//! `i + 1` at no cost; the search ends at `(n, goal)`. The heuristic is the straight-line
//! distance through the remaining via-points scaled by `min w + min u`, consistent across
//! stage changes, so the path found is optimal over every choice of headings at once. For a
//! stroke's checkpoints the bound subtracts their radii (and chains the best lower bound over
//! later checkpoints); it stays admissible but may be inconsistent, so a closed state is
//! reopened when a cheaper way to it appears, and the path is still the cheapest.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::Arc;

use planner::{CostMap, Lattice, VertexId};

/// How far (in cells, from the cell centre) a cell may lie from a stroke and still be inside
/// its corridor.
pub const CORRIDOR_RADIUS: f64 = 1.5;

/// The extra cost per unit of length of a cell outside a stroke's corridor, in units of the
/// largest presented cell weight (at least 1).
pub const CORRIDOR_PENALTY: f64 = 10.0;

/// Stroke points closer than this (cells) to the previous kept point are dropped.
const STROKE_MIN_STEP: f64 = 0.25;

/// A stroke is cut into ordered checkpoints this far apart (cells, along the stroke): the
/// correction passes them in order, so a stroke that runs out and back, or loops, is followed
/// as drawn rather than as the set of cells it covers.
pub const CHECKPOINT_SPACING: f64 = 3.0;

/// A checkpoint is passed by any vertex whose cell centre lies this close (cells) to it.
pub const CHECKPOINT_RADIUS: f64 = 1.5;

/// Dense search state up to this many `(stage, vertex)` states; a hash map beyond.
const DENSE_STATES: usize = 1 << 22;

/// The most via-points one edit may hold (every one is a stage of the layered search).
pub const MAX_VIA_POINTS: usize = 64;

/// The most points one stroke may hold (the page samples a drag at most once per pointer event).
pub const MAX_STROKE_POINTS: usize = 20_000;

/// The most checkpoints a stroke is followed through; a longer stroke spaces them wider than
/// [`CHECKPOINT_SPACING`].
pub const MAX_CHECKPOINTS: usize = 64;

/// A correction as the person edits it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Edit {
    /// Via-points, `[col, row]` cells in order.
    Via(Vec<[i64; 2]>),
    /// A stroke: `[x, y]` points in cell units (`x = col + 0.5` is the centre of column `col`).
    Stroke(Vec<[f64; 2]>),
}

/// A snapped correction.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapped {
    /// Its vertex ids, from the task's start to its goal.
    pub vertices: Vec<VertexId>,
    /// `C(Q, w^k, u^k)` under the presented weights.
    pub cost: f64,
    /// `(stage, vertex)` states the search expanded.
    pub expanded: usize,
}

/// Why an edit snaps to no lattice path; the text is what the page shows.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SnapError {
    /// Nothing to snap.
    #[error("nothing to snap: add a via-point or draw a stroke")]
    Empty,
    /// A via-point or stroke end off the map.
    #[error("{what} (column {col}, row {row}) is off the map ({width} × {height} cells)")]
    OffMap {
        /// `via-point 2`, `the stroke's start`, …
        what: String,
        /// Column.
        col: i64,
        /// Row.
        row: i64,
        /// Map columns.
        width: usize,
        /// Map rows.
        height: usize,
    },
    /// A via-point or stroke end in an obstacle.
    #[error("{what} (column {col}, row {row}) lies in an obstacle")]
    Obstacle {
        /// What lies there.
        what: String,
        /// Column.
        col: i64,
        /// Row.
        row: i64,
    },
    /// A free cell no motion leaves.
    #[error("{what} (column {col}, row {row}) cannot be passed: no motion of the robot leaves that cell")]
    Hemmed {
        /// What lies there.
        what: String,
        /// Column.
        col: i64,
        /// Row.
        row: i64,
    },
    /// No lattice path through the points.
    #[error("no lattice path reaches {what}")]
    Unreachable {
        /// What cannot be reached, and from where.
        what: String,
    },
    /// A stroke point that is not a finite number.
    #[error("stroke point {index} is not a pair of finite numbers")]
    BadPoint {
        /// Its position in the stroke.
        index: usize,
    },
    /// More via-points or stroke points than one edit may hold.
    #[error("{what}: {count} given, at most {max} allowed")]
    TooMany {
        /// `via-points` or `stroke points`.
        what: &'static str,
        /// How many the edit holds.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// Weights that do not fit the lattice.
    #[error("{0}")]
    Weights(String),
}

/// Snaps edits to lattice paths on one lattice.
#[derive(Debug, Clone)]
pub struct Snapper {
    map: Arc<CostMap>,
    lattice: Arc<Lattice>,
}

/// A multiplicative hasher for the sparse search state (keys are `stage · V + vertex`).
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(8) ^ b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (x ^ (x >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

#[derive(Debug, Clone, Copy)]
struct Node {
    g: f64,
    parent: u64,
    closed: bool,
}

const UNSEEN: Node = Node {
    g: f64::INFINITY,
    parent: u64::MAX,
    closed: false,
};

enum Nodes {
    Dense(Vec<Node>),
    Sparse(HashMap<u64, Node, BuildHasherDefault<KeyHasher>>),
}

impl Nodes {
    fn new(states: usize) -> Self {
        if states <= DENSE_STATES {
            Nodes::Dense(vec![UNSEEN; states])
        } else {
            Nodes::Sparse(HashMap::default())
        }
    }
    fn get(&self, key: u64) -> Node {
        match self {
            Nodes::Dense(v) => v[key as usize],
            Nodes::Sparse(m) => m.get(&key).copied().unwrap_or(UNSEEN),
        }
    }
    fn set(&mut self, key: u64, node: Node) {
        match self {
            Nodes::Dense(v) => v[key as usize] = node,
            Nodes::Sparse(m) => {
                m.insert(key, node);
            }
        }
    }
}

/// An open-list entry: lowest `f`, then highest `g`, then lowest key first (the planner's
/// tie-break).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    f: f64,
    g: f64,
    key: u64,
}

impl Eq for Entry {}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(other.key.cmp(&self.key))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// One leg's cell weights: the presented ones, or those plus a corridor penalty.
enum LegWeights<'a> {
    Presented,
    Own(&'a [f64]),
}

/// Where a stage of the layered search ends: a vertex in `cell` (radius 0), or one whose cell
/// centre lies within `radius` of `point`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Stop {
    cell: usize,
    point: (f64, f64),
    radius: f64,
}

impl Snapper {
    /// A snapper for the lattice of `map`.
    pub fn new(map: Arc<CostMap>, lattice: Arc<Lattice>) -> Self {
        Self { map, lattice }
    }

    /// The lattice it snaps to.
    pub fn lattice(&self) -> &Lattice {
        &self.lattice
    }

    /// Snap `edit` for the task `(start, goal)` under the presented weights.
    pub fn snap(
        &self,
        edit: &Edit,
        task: (VertexId, VertexId),
        w: &[f64],
        u: &[f64],
    ) -> Result<Snapped, SnapError> {
        match edit {
            Edit::Via(cells) => self.via(task, cells, w, u),
            Edit::Stroke(points) => self.stroke(task, points, w, u),
        }
    }

    /// The shortest lattice path from the task's start through the via-point cells in order to
    /// its goal, the headings at the via-points chosen to minimise the whole.
    pub fn via(
        &self,
        task: (VertexId, VertexId),
        cells: &[[i64; 2]],
        w: &[f64],
        u: &[f64],
    ) -> Result<Snapped, SnapError> {
        if cells.is_empty() {
            return Err(SnapError::Empty);
        }
        if cells.len() > MAX_VIA_POINTS {
            return Err(SnapError::TooMany {
                what: "via-points",
                count: cells.len(),
                max: MAX_VIA_POINTS,
            });
        }
        let mut stops = Vec::with_capacity(cells.len());
        for (i, &[col, row]) in cells.iter().enumerate() {
            stops.push(self.cell_stop(self.passable(&format!("via-point {}", i + 1), col, row)?));
        }
        let legs: Vec<LegWeights<'_>> = (0..=stops.len()).map(|_| LegWeights::Presented).collect();
        let names: Vec<String> = (1..=stops.len())
            .map(|i| format!("via-point {i}"))
            .collect();
        self.through(task, &stops, &names, &legs, w, u)
    }

    /// The lattice path that follows a stroke, joined to the task's start and goal.
    pub fn stroke(
        &self,
        task: (VertexId, VertexId),
        points: &[[f64; 2]],
        w: &[f64],
        u: &[f64],
    ) -> Result<Snapped, SnapError> {
        if points.len() > MAX_STROKE_POINTS {
            return Err(SnapError::TooMany {
                what: "stroke points",
                count: points.len(),
                max: MAX_STROKE_POINTS,
            });
        }
        let (width, height) = (self.lattice.width(), self.lattice.height());
        let mut kept: Vec<(f64, f64)> = Vec::with_capacity(points.len());
        for (index, &[x, y]) in points.iter().enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                return Err(SnapError::BadPoint { index });
            }
            if !(0.0..=width as f64).contains(&x) || !(0.0..=height as f64).contains(&y) {
                return Err(SnapError::OffMap {
                    what: format!("stroke point {index}"),
                    col: x.floor() as i64,
                    row: y.floor() as i64,
                    width,
                    height,
                });
            }
            match kept.last() {
                Some(&(px, py)) if (x - px).hypot(y - py) < STROKE_MIN_STEP => {}
                _ => kept.push((x, y)),
            }
        }
        let (Some(&first), Some(&last)) = (kept.first(), kept.last()) else {
            return Err(SnapError::Empty);
        };
        let cell = |(x, y): (f64, f64)| [x.floor() as i64, y.floor() as i64];
        let a = self.passable("the stroke's start", cell(first)[0], cell(first)[1])?;
        let b = self.passable("the stroke's end", cell(last)[0], cell(last)[1])?;
        self.check(w, u)?;
        let corridor = self.corridor_weights(&kept, w);
        // start cell, the checkpoints in order, end cell; every leg between them in the
        // corridor
        // (a checkpoint with no cell a path can pass near it, over an obstacle, is left out)
        let mut stops = vec![self.cell_stop(a)];
        let mut names = vec!["the stroke's start".to_string()];
        for (x, y) in checkpoints(&kept, CHECKPOINT_SPACING, MAX_CHECKPOINTS) {
            let point = (x - 0.5, y - 0.5);
            if !self.passable_near(point, CHECKPOINT_RADIUS) {
                continue;
            }
            stops.push(Stop {
                cell: usize::MAX,
                point,
                radius: CHECKPOINT_RADIUS,
            });
            names.push(format!("the stroke near column {x:.0}, row {y:.0}"));
        }
        stops.push(self.cell_stop(b));
        names.push("the stroke's end".into());
        let legs_for = |stops: usize| {
            let mut legs = vec![LegWeights::Presented];
            legs.extend((1..stops).map(|_| LegWeights::Own(&corridor)));
            legs.push(LegWeights::Presented);
            legs
        };
        match self.through(task, &stops, &names, &legs_for(stops.len()), w, u) {
            // No path passes every checkpoint in order (a stroke the robot cannot follow
            // there): the corridor alone, from the stroke's start to its end.
            Err(SnapError::Unreachable { .. }) if stops.len() > 2 => {
                let ends = [stops[0], stops[stops.len() - 1]];
                let names = [names[0].clone(), names[names.len() - 1].clone()];
                self.through(task, &ends, &names, &legs_for(2), w, u)
            }
            other => other,
        }
    }

    /// Whether some cell whose centre lies within `radius` of `point` can be passed (has a
    /// motion leaving it).
    fn passable_near(&self, point: (f64, f64), radius: f64) -> bool {
        let lat = &self.lattice;
        let (width, height) = (lat.width() as i64, lat.height() as i64);
        let r = radius.ceil() as i64;
        let (pc, pr) = (point.0.round() as i64, point.1.round() as i64);
        (pr - r..=pr + r).any(|row| {
            (pc - r..=pc + r).any(|col| {
                let inside = col >= 0 && row >= 0 && col < width && row < height;
                inside
                    && (col as f64 - point.0).hypot(row as f64 - point.1) <= radius
                    && self.motion_leaves((row * width + col) as usize)
            })
        })
    }

    /// Whether some motion leaves `cell` at some heading (a path can pass it).
    fn motion_leaves(&self, cell: usize) -> bool {
        let headings = self.lattice.headings();
        let first = (cell * headings) as VertexId;
        (0..headings as VertexId).any(|h| self.lattice.out_degree(first + h) > 0)
    }

    /// The stop of a via-point or stroke end: its cell.
    fn cell_stop(&self, cell: usize) -> Stop {
        let width = self.lattice.width();
        Stop {
            cell,
            point: ((cell % width) as f64, (cell / width) as f64),
            radius: 0.0,
        }
    }

    fn check(&self, w: &[f64], u: &[f64]) -> Result<(), SnapError> {
        planner::check_weights(&self.lattice, w, u).map_err(|e| SnapError::Weights(e.to_string()))
    }

    /// The cell of `(col, row)` if a path can pass it.
    fn passable(&self, what: &str, col: i64, row: i64) -> Result<usize, SnapError> {
        let lat = &self.lattice;
        let (width, height) = (lat.width(), lat.height());
        if col < 0 || row < 0 || col as usize >= width || row as usize >= height {
            return Err(SnapError::OffMap {
                what: what.into(),
                col,
                row,
                width,
                height,
            });
        }
        let cell = row as usize * width + col as usize;
        if !self.motion_leaves(cell) {
            // An obstacle has no edges; neither has a free cell hemmed in by obstacles.
            return Err(if self.map.is_obstacle(cell) {
                SnapError::Obstacle {
                    what: what.into(),
                    col,
                    row,
                }
            } else {
                SnapError::Hemmed {
                    what: what.into(),
                    col,
                    row,
                }
            });
        }
        Ok(cell)
    }

    /// `w` plus the corridor penalty on every cell farther than [`CORRIDOR_RADIUS`] from the
    /// stroke.
    fn corridor_weights(&self, stroke: &[(f64, f64)], w: &[f64]) -> Vec<f64> {
        let lat = &self.lattice;
        let (width, height) = (lat.width() as i64, lat.height() as i64);
        let max_w = w.iter().copied().fold(1.0f64, f64::max);
        let penalty = CORRIDOR_PENALTY * max_w;
        let mut out: Vec<f64> = w.iter().map(|x| x + penalty).collect();
        let segments: Vec<((f64, f64), (f64, f64))> = if stroke.len() == 1 {
            vec![(stroke[0], stroke[0])]
        } else {
            stroke.windows(2).map(|s| (s[0], s[1])).collect()
        };
        let r = CORRIDOR_RADIUS;
        for (a, b) in segments {
            let c0 = ((a.0.min(b.0) - r - 0.5).floor() as i64).max(0);
            let c1 = ((a.0.max(b.0) + r).ceil() as i64).min(width - 1);
            let r0 = ((a.1.min(b.1) - r - 0.5).floor() as i64).max(0);
            let r1 = ((a.1.max(b.1) + r).ceil() as i64).min(height - 1);
            for row in r0..=r1 {
                for col in c0..=c1 {
                    let centre = (col as f64 + 0.5, row as f64 + 0.5);
                    if segment_distance(centre, a, b) <= r {
                        let j = (row * width + col) as usize;
                        out[j] = w[j];
                    }
                }
            }
        }
        out
    }

    /// One A* over the layered lattice from `(0, start)` to `(stops.len(), goal)`; leg `i`
    /// (toward stop `i`, or the goal after the last) uses `legs[i]`.
    fn through(
        &self,
        (start, goal): (VertexId, VertexId),
        stops: &[Stop],
        names: &[String],
        legs: &[LegWeights<'_>],
        w: &[f64],
        u: &[f64],
    ) -> Result<Snapped, SnapError> {
        self.check(w, u)?;
        let lat = &self.lattice;
        let n_vertices = lat.num_vertices();
        if start as usize >= n_vertices || goal as usize >= n_vertices {
            return Err(SnapError::Unreachable {
                what: format!(
                    "the task's goal {goal} from its start {start}: not lattice vertices"
                ),
            });
        }
        let n = stops.len();
        let width = lat.width();
        let centre = |cell: usize| ((cell % width) as f64, (cell / width) as f64);
        let dist = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
        // targets[i], radii[i]: where stage i heads for (within that distance); rest[i]: a
        // lower bound on the distance from there to the goal through the later stops.
        let goal_cell = lat.cell_of(goal);
        let mut targets: Vec<(f64, f64)> = stops.iter().map(|s| s.point).collect();
        targets.push(centre(goal_cell));
        let mut radii: Vec<f64> = stops.iter().map(|s| s.radius).collect();
        radii.push(0.0);
        // Passing within radii[i] of targets[i], then within radii[j] of targets[j] (j > i),
        // takes at least d(t_i, t_j) − r_i − r_j; the best chain over every later j is the
        // tightest such bound (for a straight stroke nearly its length, where summing
        // consecutive gaps would give nothing once the radii reach half the spacing).
        let mut rest = vec![0.0; n + 1];
        for i in (0..n).rev() {
            rest[i] = (i + 1..=n)
                .map(|j| (dist(targets[i], targets[j]) - radii[i] - radii[j]).max(0.0) + rest[j])
                .fold(0.0, f64::max);
        }
        let reached = |stage: usize, v: VertexId| {
            let s = &stops[stage];
            let c = lat.cell_of(v);
            if s.radius == 0.0 {
                c == s.cell
            } else {
                dist(centre(c), s.point) <= s.radius
            }
        };
        let min_w = w.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
        let min_u = u.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
        let scale = min_w + min_u;
        // Admissible; consistent for via-points (radius 0). Checkpoints with a radius can make
        // it inconsistent across a stage change, so a closed state is reopened when a cheaper
        // way to it is found, and the path found is still the cheapest.
        let h = |stage: usize, v: VertexId| {
            scale
                * ((dist(centre(lat.cell_of(v)), targets[stage]) - radii[stage]).max(0.0)
                    + rest[stage])
        };
        let v_count = n_vertices as u64;
        let key = |stage: usize, v: VertexId| stage as u64 * v_count + v as u64;
        let unkey = |k: u64| ((k / v_count) as usize, (k % v_count) as VertexId);

        let mut nodes = Nodes::new((n + 1) * n_vertices);
        let mut open = std::collections::BinaryHeap::new();
        let k0 = key(0, start);
        nodes.set(
            k0,
            Node {
                g: 0.0,
                parent: k0,
                closed: false,
            },
        );
        open.push(Entry {
            f: h(0, start),
            g: 0.0,
            key: k0,
        });
        let goal_key = key(n, goal);
        let mut expanded = 0;
        let mut deepest = 0;
        let mut found = false;
        while let Some(entry) = open.pop() {
            let mut node = nodes.get(entry.key);
            if node.closed || entry.g > node.g {
                continue;
            }
            node.closed = true;
            nodes.set(entry.key, node);
            if entry.key == goal_key {
                found = true;
                break;
            }
            expanded += 1;
            let (stage, v) = unkey(entry.key);
            deepest = deepest.max(stage);
            let mut relax = |nodes: &mut Nodes, t_key: u64, t_stage: usize, t: VertexId, g| {
                let old = nodes.get(t_key);
                if g < old.g {
                    nodes.set(
                        t_key,
                        Node {
                            g,
                            parent: entry.key,
                            closed: false,
                        },
                    );
                    open.push(Entry {
                        f: g + h(t_stage, t),
                        g,
                        key: t_key,
                    });
                }
            };
            if stage < n && reached(stage, v) {
                relax(&mut nodes, key(stage + 1, v), stage + 1, v, node.g);
            }
            let leg_w = match legs[stage] {
                LegWeights::Presented => w,
                LegWeights::Own(x) => x,
            };
            for (_, t, l) in lat.out_edges(v) {
                let g = node.g + lat.edge_cost(v, l, leg_w, u);
                relax(&mut nodes, key(stage, t), stage, t, g);
            }
        }
        if !found {
            let from = |i: usize| {
                if i == 0 {
                    "the start".to_string()
                } else {
                    names[i - 1].clone()
                }
            };
            let what = if deepest < n {
                format!("{} from {}", names[deepest], from(deepest))
            } else {
                format!("the goal from {}", from(n))
            };
            return Err(SnapError::Unreachable { what });
        }
        let mut vertices = Vec::new();
        let mut k = goal_key;
        loop {
            let (_, v) = unkey(k);
            if vertices.last() != Some(&v) {
                vertices.push(v);
            }
            if k == k0 {
                break;
            }
            k = nodes.get(k).parent;
        }
        vertices.reverse();
        let cost = path_cost(lat, &vertices, w, u);
        Ok(Snapped {
            vertices,
            cost,
            expanded,
        })
    }
}

/// `C(P, w, u)` of a lattice path (eq. 5), summed from the start.
pub fn path_cost(lat: &Lattice, path: &[VertexId], w: &[f64], u: &[f64]) -> f64 {
    path.windows(2)
        .filter_map(|p| {
            lat.edge_between(p[0], p[1])
                .map(|l| lat.edge_cost(p[0], l, w, u))
        })
        .sum()
}

/// Points every `spacing` cells along a polyline, from `spacing` after its start to before its
/// end (the ends are stops of their own); at most `max` of them, spaced wider on a long line.
fn checkpoints(line: &[(f64, f64)], spacing: f64, max: usize) -> Vec<(f64, f64)> {
    let total: f64 = line
        .windows(2)
        .map(|s| (s[1].0 - s[0].0).hypot(s[1].1 - s[0].1))
        .sum();
    let spacing = spacing.max(total / (max + 1) as f64);
    let mut out = Vec::new();
    let mut next = spacing;
    let mut walked = 0.0;
    for s in line.windows(2) {
        let len = (s[1].0 - s[0].0).hypot(s[1].1 - s[0].1);
        while next <= walked + len && next < total - spacing / 2.0 {
            let t = if len > 0.0 {
                (next - walked) / len
            } else {
                0.0
            };
            out.push((
                s[0].0 + t * (s[1].0 - s[0].0),
                s[0].1 + t * (s[1].1 - s[0].1),
            ));
            next += spacing;
        }
        walked += len;
    }
    out
}

/// Distance from `p` to the segment `a → b`.
fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let d = (b.0 - a.0, b.1 - a.1);
    let len2 = d.0 * d.0 + d.1 * d.1;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * d.0 + (p.1 - a.1) * d.1) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = (a.0 + t * d.0, a.1 + t * d.1);
    (p.0 - q.0).hypot(p.1 - q.1)
}
