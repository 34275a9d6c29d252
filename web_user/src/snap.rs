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
//!   weights. A checkpoint that no path can pass in order (over a building, or where the robot
//!   could only arrive too close to a wall to drive on) is left out; the others are kept.
//!
//! **Which points can be passed** is known before any search. [`Snapper::new`] splits the
//! lattice graph into its strongly connected components once. A path from the start to the
//! goal only passes vertices whose component lies between the start's and the goal's, so a
//! via-point, stroke end or checkpoint with no such vertex (reachable in order) cannot be
//! passed: a via-point or stroke end is refused with the reason in words and, for a via-point,
//! the nearest cell at which it would snap ([`SnapError::suggestion`]); a checkpoint is left
//! out. The search that follows always finds a path; it never fails by exhausting the lattice.
//!
//! **The search** is one A* over the *layered* lattice: state `(stage, vertex)`, stage `i`
//! meaning "stops `1 … i` passed". A vertex of stop `i + 1` moves to stage `i + 1` at no cost;
//! the search ends at `(n, goal)`. Its heuristic comes from searches made before it, each of
//! which closes vertices with their exact cost to (or from) a stop:
//!
//! * one backward A* per leg under the presented weights (every leg of via-points; the first
//!   and the last leg of a stroke), from the leg's end stop to the first vertex of its start
//!   stop, which gives `LB_i`, the leg's least cost over every choice of headings;
//! * for a stroke, one forward A* per leg between its first and last cell, and one backward A*
//!   over each window of up to 24 of those legs together (layered like the main search),
//!   which gives each window's least cost.
//!
//! The heuristic of `(i, v)` is the largest of: the cost of `v` to the end of its leg, or of
//! its window, (exact where that search closed `v`, else bounded) plus the least costs of the
//! legs and windows after it, chained; and the distance to each of a few later stops plus the
//! bound from there. Distances are priced by the motions' cost norm (the gauge of the convex
//! hull of each motion's offset over its least cost `min w · length + u_l · t`: at least
//! `min w + min u · t` per cell of straight distance, up to 11 % more on the diagonals of the
//! paper's set, where the robot must weave, and more where the motion weights differ), plus on
//! a stroke's legs the corridor penalty on the length a path from `v` must run outside the
//! corridor. Every term is consistent, across stage changes too, so the path found is the
//! cheapest over every choice of headings at once and no state is expanded twice; and the
//! search keeps close to that path, where a straight-line bound alone would let every stage
//! search as far as the whole path's slack.
//!
//! **Work is bounded**: the searches of one edit expand at most [`MAX_EXPANSIONS`] states
//! (backward and forward together). An edit that would need more is refused with
//! [`SnapError::TooLong`] instead of a path; [`Snapper::snap_until`] also stops, with
//! [`SnapError::Cancelled`], as soon as its cancel check says so (polled every
//! [`CANCEL_POLL`] expansions).

use std::collections::BinaryHeap;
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

/// The most via-points one edit may hold (every one is a stage of the layered search).
pub const MAX_VIA_POINTS: usize = 64;

/// The most points one stroke may hold (the page samples a drag at most once per pointer event).
pub const MAX_STROKE_POINTS: usize = 20_000;

/// The most checkpoints a stroke is followed through; a longer stroke spaces them wider than
/// [`CHECKPOINT_SPACING`].
pub const MAX_CHECKPOINTS: usize = 64;

/// The most states the searches of one edit expand (all of them together) before the edit is
/// refused with [`SnapError::TooLong`]: under a second of work (a 256² map's hardest edits
/// need a quarter of it).
pub const MAX_EXPANSIONS: usize = 2_500_000;

/// [`Snapper::snap_until`] asks its cancel check once every this many expansions.
pub const CANCEL_POLL: usize = 2048;

/// A stroke's stages are searched backward together in windows of at most this many.
const WINDOW: usize = 24;

/// The forward heuristic looks ahead to this many anchor stops past the next stop…
const ANCHORS: usize = 2;

/// …every this many stops (and the goal).
const ANCHOR_SPACING: usize = 4;

/// Vertices per page of the search state (pages are allocated when first touched).
const PAGE_BITS: u32 = 6;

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
    /// States the searches expanded: the backward searches' vertices and the forward search's
    /// `(stage, vertex)` states (at most [`MAX_EXPANSIONS`]).
    pub expanded: usize,
}

/// Why a point the robot could stand on cannot be passed on the way from the start to the
/// goal (the points before it passed in order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Blocked {
    /// The robot can get there, but at no heading from which it can drive on toward the goal:
    /// it arrives too close to an obstacle to turn.
    CannotLeave,
    /// The robot could drive on to the goal from there, but cannot get there.
    CannotArrive,
    /// The robot can neither get there nor drive from there to the goal.
    CutOff,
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
    #[error("{what} (column {col}, row {row}) lies in an obstacle{}", try_text(.nearest))]
    Obstacle {
        /// What lies there.
        what: String,
        /// Column.
        col: i64,
        /// Row.
        row: i64,
        /// The via-point's position in the edit (0 for the first), if it is one.
        via: Option<usize>,
        /// The nearest cell at which that via-point snaps, if one was found.
        nearest: Option<[i64; 2]>,
    },
    /// A free cell no motion leaves.
    #[error("{what} (column {col}, row {row}) cannot be passed: no motion of the robot leaves that cell{}", try_text(.nearest))]
    Hemmed {
        /// What lies there.
        what: String,
        /// Column.
        col: i64,
        /// Row.
        row: i64,
        /// The via-point's position in the edit (0 for the first), if it is one.
        via: Option<usize>,
        /// The nearest cell at which that via-point snaps, if one was found.
        nearest: Option<[i64; 2]>,
    },
    /// A via-point or stroke end the robot can stand on, but that no path from the start to
    /// the goal passes (after the points before it, in order).
    #[error("{}{}", blocked_text(what, *col, *row, from, *reason), try_text(.nearest))]
    Unpassable {
        /// What lies there.
        what: String,
        /// Column.
        col: i64,
        /// Row.
        row: i64,
        /// Where the robot comes from: `the start`, `via-point 1`, …
        from: String,
        /// Why it cannot be passed.
        reason: Blocked,
        /// The via-point's position in the edit (0 for the first), if it is one.
        via: Option<usize>,
        /// The nearest cell at which that via-point snaps, if one was found.
        nearest: Option<[i64; 2]>,
    },
    /// No lattice path joins the task's start and goal.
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
    /// The searches reached [`MAX_EXPANSIONS`] before finding the path.
    #[error("snapping this edit would take too long (over {expanded} states searched): use fewer via-points or a shorter stroke")]
    TooLong {
        /// States expanded when the search stopped.
        expanded: usize,
    },
    /// The cancel check of [`Snapper::snap_until`] stopped the search.
    #[error("the snap was cancelled")]
    Cancelled,
}

impl SnapError {
    /// For a refused via-point: its position in the edit (0 for the first) and the nearest
    /// cell `[col, row]` at which it snaps (checked by snapping it there, with the via-points
    /// before it), so the page can offer to move it there.
    pub fn suggestion(&self) -> Option<(usize, [i64; 2])> {
        match self {
            SnapError::Obstacle { via, nearest, .. }
            | SnapError::Hemmed { via, nearest, .. }
            | SnapError::Unpassable { via, nearest, .. } => via.zip(*nearest),
            _ => None,
        }
    }

    /// Name a refused point as via-point `index` and offer `cell`.
    fn set_suggestion(&mut self, index: usize, cell: Option<[i64; 2]>) {
        if let SnapError::Obstacle { via, nearest, .. }
        | SnapError::Hemmed { via, nearest, .. }
        | SnapError::Unpassable { via, nearest, .. } = self
        {
            *via = Some(index);
            *nearest = cell;
        }
    }
}

/// `; try column C, row R` for a suggested cell.
fn try_text(nearest: &Option<[i64; 2]>) -> String {
    match nearest {
        Some([col, row]) => format!("; try column {col}, row {row}"),
        None => String::new(),
    }
}

/// The words of [`SnapError::Unpassable`].
fn blocked_text(what: &str, col: i64, row: i64, from: &str, reason: Blocked) -> String {
    match reason {
        Blocked::CannotLeave => format!(
            "the robot can reach {what} at column {col}, row {row}, but cannot drive on from \
             there toward the goal: it would arrive too close to an obstacle to turn"
        ),
        Blocked::CannotArrive => format!(
            "the robot cannot get to {what} at column {col}, row {row} from {from}: no motion \
             arrives there at a heading from which it can drive on"
        ),
        Blocked::CutOff => format!(
            "the robot cannot get to {what} at column {col}, row {row} from {from}, nor drive \
             from there to the goal"
        ),
    }
}

/// Snaps edits to lattice paths on one lattice.
#[derive(Debug, Clone)]
pub struct Snapper {
    map: Arc<CostMap>,
    lattice: Arc<Lattice>,
    graph: Arc<Graph>,
}

/// What [`Snapper::new`] computes once per lattice: the strongly connected components of the
/// lattice graph, the graph of components, and how to walk edges backwards.
struct Graph {
    /// The component of each vertex. Components are numbered as Tarjan's algorithm closes
    /// them, so every edge between two components runs from a higher number to a lower one.
    comp: Vec<u32>,
    /// The components' out-edges (to other components, each once): those of component `c`
    /// are `out[out_at[c]..out_at[c + 1]]`.
    out_at: Vec<u32>,
    out: Vec<u32>,
    /// The components' in-edges, in the same form.
    in_at: Vec<u32>,
    into: Vec<u32>,
    /// Per end heading: the motions that end at it, with their start heading and the end
    /// cell's offset from the start cell.
    preds: Vec<Vec<Pred>>,
    /// Per motion with an end cell other than its start cell: the end cell's offset, its swept
    /// length, class and travel time (what a snap's [`Norm`] is made of).
    moves: Vec<((f64, f64), f64, usize, f64)>,
    /// Per vertex, bit `k` set if motion `k` leaves it (empty when a heading has more than 32
    /// motions: then the vertex's edges are searched).
    motions: Vec<u32>,
    /// The largest component, and per vertex one bit: whether it lies in it (the common case
    /// of a search, tested without reaching into `comp`).
    giant: u32,
    in_giant: Vec<u64>,
    /// Per heading `h`, the index of its first motion in `costs`.
    first_motion: Vec<usize>,
    /// Per motion (heading-major): its class, travel time, and its cells as offsets of the
    /// cell index with their lengths (`cells[a..b]`).
    costs: Vec<(usize, f64, usize, usize)>,
    cells: Vec<(isize, f64)>,
}

impl std::fmt::Debug for Graph {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Graph")
            .field("vertices", &self.comp.len())
            .field("components", &(self.out_at.len() - 1))
            .finish()
    }
}

/// Per motion that leaves its cell: its end cell's offset, swept length, class and time.
fn moves_of(lat: &Lattice) -> Vec<((f64, f64), f64, usize, f64)> {
    let mut out = Vec::new();
    for h in 0..lat.headings() {
        for k in 0..lat.motions_at(h) {
            let f = lat.footprint(h, k);
            let length: f64 = f.cells.iter().map(|c| c.2).sum();
            if f.end != (0, 0) {
                let end = (f.end.0 as f64, f.end.1 as f64);
                out.push((end, length, lat.class_of(h, k), lat.time_of(h, k)));
            }
        }
    }
    out
}

/// A lower bound on the cost of any lattice path between two points, by their offset: the
/// gauge of the convex hull of the motions' offsets each over its least cost
/// `min w · length + u_l · t` (each also reversed, so the bound holds both ways). No motion
/// costs less than the gauge of its offset, and a gauge is sublinear, so the bound is
/// consistent; it is at least `min w + min u · t` times the straight distance, and on the
/// paper's set up to 11 % more on diagonals, where the robot must weave, or more where the
/// motion weights differ.
#[derive(Debug, Clone)]
struct Norm {
    /// Per hull edge, `n` with `n · x = 1` along it: the bound is the largest `n · x`.
    facets: Vec<(f64, f64)>,
    /// The bound of the longest unit offset (the largest `|n|`).
    widest: f64,
    /// Without a hull around the origin (some motion free): the bound is this times the
    /// straight distance.
    flat: f64,
}

impl Norm {
    /// The norm of `moves` under weights with least cell weight `min_w` and motion weights `u`.
    fn new(moves: &[((f64, f64), f64, usize, f64)], min_w: f64, u: &[f64]) -> Self {
        let mut points: Vec<(f64, f64)> = Vec::with_capacity(2 * moves.len());
        // the least cost per unit of swept length, itself a bound per unit of distance
        let mut per_length = f64::INFINITY;
        for &((dx, dy), length, class, time) in moves {
            let cost = min_w * length + u.get(class).copied().unwrap_or(0.0) * time;
            if cost > 0.0 && cost.is_finite() {
                points.push((dx / cost, dy / cost));
                points.push((-dx / cost, -dy / cost));
            }
            if length > 0.0 {
                per_length = per_length.min(cost / length);
            }
        }
        let per_length = if per_length.is_finite() {
            per_length.max(0.0)
        } else {
            0.0
        };
        let flat = Self {
            facets: Vec::new(),
            widest: per_length,
            flat: per_length,
        };
        if points.len() < 2 * moves.len() {
            // some motion costs nothing
            return flat;
        }
        let hull = convex_hull(points);
        let mut facets = Vec::with_capacity(hull.len());
        for (i, &a) in hull.iter().enumerate() {
            let b = hull[(i + 1) % hull.len()];
            let cross = a.0 * b.1 - a.1 * b.0;
            if cross.is_nan() || cross <= 1e-12 {
                return flat;
            }
            facets.push(((b.1 - a.1) / cross, (a.0 - b.0) / cross));
        }
        if facets.len() < 3 {
            return flat;
        }
        let widest = facets.iter().map(|n| n.0.hypot(n.1)).fold(0.0f64, f64::max);
        Self {
            facets,
            widest,
            flat: 0.0,
        }
    }

    /// The bound for the offset `(x, y)`.
    #[inline]
    fn of(&self, x: f64, y: f64) -> f64 {
        if self.facets.is_empty() {
            return self.flat * distance((0.0, 0.0), (x, y));
        }
        self.facets
            .iter()
            .fold(0.0f64, |m, n| m.max(n.0 * x + n.1 * y))
    }
}

/// The convex hull of `points`, counter-clockwise, without collinear points (Andrew's
/// monotone chain).
fn convex_hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let turn = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * points.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 1e-12
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// A motion that ends at some heading: motion `motion` at heading `heading`, ending
/// `(dcol, drow)` from its start cell.
#[derive(Debug, Clone, Copy)]
struct Pred {
    heading: usize,
    motion: usize,
    dcol: i64,
    drow: i64,
}

impl Graph {
    fn new(lat: &Lattice) -> Self {
        let comp = components(lat);
        let count = comp.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
        // vertices grouped by component (counting sort)
        let mut first = vec![0u32; count + 1];
        for &c in &comp {
            first[c as usize + 1] += 1;
        }
        for c in 0..count {
            first[c + 1] += first[c];
        }
        let mut fill = first.clone();
        let mut members = vec![0 as VertexId; comp.len()];
        for (v, &c) in comp.iter().enumerate() {
            members[fill[c as usize] as usize] = v as VertexId;
            fill[c as usize] += 1;
        }
        let mut out_at = Vec::with_capacity(count + 1);
        let mut out = Vec::new();
        let mut seen = vec![u32::MAX; count];
        out_at.push(0u32);
        for c in 0..count {
            for &v in &members[first[c] as usize..first[c + 1] as usize] {
                for (_, t, _) in lat.out_edges(v) {
                    let d = comp[t as usize];
                    if d as usize != c && seen[d as usize] != c as u32 {
                        seen[d as usize] = c as u32;
                        out.push(d);
                    }
                }
            }
            out_at.push(out.len() as u32);
        }
        let mut in_at = vec![0u32; count + 1];
        for &d in &out {
            in_at[d as usize + 1] += 1;
        }
        for c in 0..count {
            in_at[c + 1] += in_at[c];
        }
        let mut fill = in_at.clone();
        let mut into = vec![0u32; out.len()];
        for c in 0..count {
            for &d in &out[out_at[c] as usize..out_at[c + 1] as usize] {
                into[fill[d as usize] as usize] = c as u32;
                fill[d as usize] += 1;
            }
        }
        let n = lat.headings();
        let mut preds = vec![Vec::new(); n];
        for heading in 0..n {
            for motion in 0..lat.motions_at(heading) {
                let f = lat.footprint(heading, motion);
                preds[f.end_heading].push(Pred {
                    heading,
                    motion,
                    dcol: f.end.0,
                    drow: f.end.1,
                });
            }
        }
        let motions = if (0..n).all(|h| lat.motions_at(h) <= 32) {
            (0..lat.num_vertices() as VertexId)
                .map(|v| lat.out_edges(v).fold(0u32, |m, (_, _, k)| m | 1 << k))
                .collect()
        } else {
            Vec::new()
        };
        let mut size = vec![0usize; count];
        for &c in &comp {
            size[c as usize] += 1;
        }
        let giant = (0..count).max_by_key(|&c| size[c]).unwrap_or(0) as u32;
        let mut in_giant = vec![0u64; comp.len().div_ceil(64)];
        for (v, &c) in comp.iter().enumerate() {
            if c == giant {
                in_giant[v / 64] |= 1 << (v % 64);
            }
        }
        let width = lat.width() as i64;
        let (mut first_motion, mut costs, mut cells) = (Vec::new(), Vec::new(), Vec::new());
        for h in 0..n {
            first_motion.push(costs.len());
            for k in 0..lat.motions_at(h) {
                let a = cells.len();
                for &(dc, dr, len) in &lat.footprint(h, k).cells {
                    cells.push(((dr * width + dc) as isize, len));
                }
                costs.push((lat.class_of(h, k), lat.time_of(h, k), a, cells.len()));
            }
        }
        Self {
            comp,
            out_at,
            out,
            in_at,
            into,
            preds,
            moves: moves_of(lat),
            motions,
            giant,
            in_giant,
            first_motion,
            costs,
            cells,
        }
    }

    /// The cost of motion `k` at `from`: [`Lattice::edge_cost`], summed in the same order.
    #[inline]
    fn edge_cost(&self, from: VertexId, k: usize, w: &[f64], u: &[f64]) -> f64 {
        let n = self.first_motion.len();
        let (cell, h) = (from as usize / n, from as usize % n);
        let (class, time, a, b) = self.costs[self.first_motion[h] + k];
        let mut c = u[class] * time;
        for &(d, len) in &self.cells[a..b] {
            c += w[(cell as isize + d) as usize] * len;
        }
        c
    }

    /// Whether motion `k` leaves `v`.
    #[inline]
    fn has_motion(&self, lat: &Lattice, v: VertexId, k: usize) -> bool {
        match self.motions.get(v as usize) {
            Some(m) => m >> k & 1 == 1,
            None => lat.out_edges(v).any(|(_, _, l)| l == k),
        }
    }

    fn components(&self) -> usize {
        self.out_at.len() - 1
    }

    fn leaving(&self, c: u32) -> &[u32] {
        &self.out[self.out_at[c as usize] as usize..self.out_at[c as usize + 1] as usize]
    }

    fn entering(&self, c: u32) -> &[u32] {
        &self.into[self.in_at[c as usize] as usize..self.in_at[c as usize + 1] as usize]
    }

    /// Every component reachable from `from` (forward) or reaching it (backward), `from`
    /// included, as flags per component.
    fn closure(&self, from: &[u32], forward: bool) -> Vec<bool> {
        let mut mark = vec![false; self.components()];
        let mut queue: Vec<u32> = Vec::new();
        for &c in from {
            if !mark[c as usize] {
                mark[c as usize] = true;
                queue.push(c);
            }
        }
        while let Some(c) = queue.pop() {
            let next = if forward {
                self.leaving(c)
            } else {
                self.entering(c)
            };
            for &d in next {
                if !mark[d as usize] {
                    mark[d as usize] = true;
                    queue.push(d);
                }
            }
        }
        mark
    }
}

/// The strongly connected components of the lattice graph (Tarjan's algorithm, iterative):
/// per vertex, its component, numbered in the order they close.
fn components(lat: &Lattice) -> Vec<u32> {
    const NONE: u32 = u32::MAX;
    let n = lat.num_vertices();
    let mut index = vec![NONE; n];
    let mut low = vec![0u32; n];
    let mut comp = vec![NONE; n];
    let mut stack: Vec<VertexId> = Vec::new();
    let mut frames = Vec::new();
    let (mut next, mut count) = (0u32, 0u32);
    for root in 0..n {
        if index[root] != NONE {
            continue;
        }
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root as VertexId);
        // (vertex, index of its next out-edge): small, for a depth up to every vertex
        frames.push((root as VertexId, 0u32));
        while let Some(&mut (v, ref mut next_edge)) = frames.last_mut() {
            let v = v as usize;
            let edge = lat.out_edges(v as VertexId).nth(*next_edge as usize);
            *next_edge += 1;
            if let Some((_, t, _)) = edge {
                let t = t as usize;
                if index[t] == NONE {
                    index[t] = next;
                    low[t] = next;
                    next += 1;
                    stack.push(t as VertexId);
                    frames.push((t as VertexId, 0));
                } else if comp[t] == NONE {
                    // visited and not yet in a component: on the stack
                    low[v] = low[v].min(index[t]);
                }
                continue;
            }
            frames.pop();
            if let Some(&(p, _)) = frames.last() {
                let p = p as usize;
                low[p] = low[p].min(low[v]);
            }
            if low[v] == index[v] {
                while let Some(x) = stack.pop() {
                    comp[x as usize] = count;
                    if x as usize == v {
                        break;
                    }
                }
                count += 1;
            }
        }
    }
    comp
}

/// Which components a path from the start to the goal can pass, and where the robot can be
/// after the stops passed so far (`R`, a set of components).
struct Reach<'a> {
    graph: &'a Graph,
    start_comp: u32,
    goal_comp: u32,
    /// Per component, whether it lies between the start's and the goal's; `None` when those
    /// are one component, which then is the only one.
    between: Option<Vec<bool>>,
    /// `R`: the components stamped `generation` (with `between`), else the start's alone.
    stamp: Vec<u32>,
    generation: u32,
    current: Vec<u32>,
}

impl<'a> Reach<'a> {
    /// `None` if the goal cannot be reached from the start.
    fn new(graph: &'a Graph, start: VertexId, goal: VertexId) -> Option<Self> {
        let (cs, cg) = (graph.comp[start as usize], graph.comp[goal as usize]);
        let mut reach = Self {
            graph,
            start_comp: cs,
            goal_comp: cg,
            between: None,
            stamp: Vec::new(),
            generation: 0,
            current: vec![cs],
        };
        if cs != cg {
            // Edges run from higher component numbers to lower ones.
            if cs < cg {
                return None;
            }
            let from_start = graph.closure(&[cs], true);
            if !from_start[cg as usize] {
                return None;
            }
            let to_goal = graph.closure(&[cg], false);
            let between = from_start
                .iter()
                .zip(&to_goal)
                .map(|(a, b)| *a && *b)
                .collect();
            reach.between = Some(between);
            reach.stamp = vec![0; graph.components()];
            reach.advance(vec![cs]);
        }
        Some(reach)
    }

    /// Whether a path from the start to the goal can pass `v`.
    #[inline]
    fn alive(&self, v: VertexId) -> bool {
        match &self.between {
            None if self.start_comp == self.graph.giant => {
                self.graph.in_giant[v as usize / 64] >> (v % 64) & 1 == 1
            }
            None => self.graph.comp[v as usize] == self.start_comp,
            Some(b) => b[self.graph.comp[v as usize] as usize],
        }
    }

    fn in_current(&self, c: u32) -> bool {
        match &self.between {
            None => c == self.start_comp,
            Some(_) => self.stamp[c as usize] == self.generation,
        }
    }

    /// Whether a path that passed the stops so far can pass one of `vertices` and go on to the
    /// goal.
    fn could_pass(&self, vertices: &[VertexId]) -> bool {
        vertices
            .iter()
            .any(|&v| self.in_current(self.graph.comp[v as usize]))
    }

    /// Pass one of `vertices` if a path can (`R` becomes what is reachable from there); false,
    /// and `R` unchanged, if none can be passed.
    fn pass(&mut self, vertices: &[VertexId]) -> bool {
        if self.between.is_none() {
            return self.could_pass(vertices);
        }
        let mut passed: Vec<u32> = vertices
            .iter()
            .map(|&v| self.graph.comp[v as usize])
            .filter(|&c| self.in_current(c))
            .collect();
        if passed.is_empty() {
            return false;
        }
        passed.sort_unstable();
        passed.dedup();
        self.advance(passed);
        true
    }

    /// `R` := the components between the start and the goal reachable from `from`.
    fn advance(&mut self, from: Vec<u32>) {
        let Some(between) = &self.between else {
            return;
        };
        self.generation += 1;
        let g = self.generation;
        let mut queue = from;
        for &c in &queue {
            self.stamp[c as usize] = g;
        }
        let mut all = queue.clone();
        while let Some(c) = queue.pop() {
            for &d in self.graph.leaving(c) {
                if between[d as usize] && self.stamp[d as usize] != g {
                    self.stamp[d as usize] = g;
                    queue.push(d);
                    all.push(d);
                }
            }
        }
        self.current = all;
    }

    /// Why none of `vertices` can be passed after the stops so far.
    fn blocked(&self, vertices: &[VertexId]) -> Blocked {
        let arrive = self.graph.closure(&self.current, true);
        let leave = self.graph.closure(&[self.goal_comp], false);
        let comp = |v: &VertexId| self.graph.comp[*v as usize] as usize;
        if vertices.iter().any(|v| arrive[comp(v)]) {
            Blocked::CannotLeave
        } else if vertices.iter().any(|v| leave[comp(v)]) {
            Blocked::CannotArrive
        } else {
            Blocked::CutOff
        }
    }
}

/// Where a stage of the layered search ends: a vertex in `cell` (radius 0), or one whose cell
/// centre lies within `radius` of `point`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Stop {
    cell: usize,
    point: (f64, f64),
    radius: f64,
}

/// A stroke's corridor: the weights of its inner legs, the penalty they add outside the
/// corridor per unit of length, and per cell a lower bound on the length of any path from it
/// to the stroke that lies outside the corridor.
struct Corridor {
    weights: Vec<f64>,
    penalty: f64,
    off: Vec<f64>,
}

/// The largest ratio of the octile distance to the straight one (at 22.5°).
const OCTILE_STRETCH: f64 = 1.082_392_200_292_394;

/// Per cell, the octile distance (steps 1 and √2 between cell centres) to the nearest marked
/// cell, by the two sweeps of the chamfer transform (exact for this metric on an open grid);
/// infinite without a marked cell.
fn octile_distance(marked: &[bool], width: usize, height: usize) -> Vec<f64> {
    let diagonal = std::f64::consts::SQRT_2;
    let mut d: Vec<f64> = marked
        .iter()
        .map(|&m| if m { 0.0 } else { f64::INFINITY })
        .collect();
    let at = |col: usize, row: usize| row * width + col;
    for row in 0..height {
        for col in 0..width {
            let mut best = d[at(col, row)];
            if col > 0 {
                best = best.min(d[at(col - 1, row)] + 1.0);
            }
            if row > 0 {
                best = best.min(d[at(col, row - 1)] + 1.0);
                if col > 0 {
                    best = best.min(d[at(col - 1, row - 1)] + diagonal);
                }
                if col + 1 < width {
                    best = best.min(d[at(col + 1, row - 1)] + diagonal);
                }
            }
            d[at(col, row)] = best;
        }
    }
    for row in (0..height).rev() {
        for col in (0..width).rev() {
            let mut best = d[at(col, row)];
            if col + 1 < width {
                best = best.min(d[at(col + 1, row)] + 1.0);
            }
            if row + 1 < height {
                best = best.min(d[at(col, row + 1)] + 1.0);
                if col + 1 < width {
                    best = best.min(d[at(col + 1, row + 1)] + diagonal);
                }
                if col > 0 {
                    best = best.min(d[at(col - 1, row + 1)] + diagonal);
                }
            }
            d[at(col, row)] = best;
        }
    }
    d
}

/// Search state per vertex in pages of `2^PAGE_BITS` vertices, each allocated when first
/// written (a search touches a small part of each stage's lattice).
struct Pages<T: Copy> {
    pages: Vec<Option<Box<[T]>>>,
    empty: T,
}

impl<T: Copy> Pages<T> {
    fn new(vertices: usize, empty: T) -> Self {
        let count = vertices.div_ceil(1 << PAGE_BITS);
        Self {
            pages: (0..count).map(|_| None).collect(),
            empty,
        }
    }

    #[inline]
    fn get(&self, v: VertexId) -> T {
        let (p, i) = (
            (v >> PAGE_BITS) as usize,
            (v & ((1 << PAGE_BITS) - 1)) as usize,
        );
        match &self.pages[p] {
            Some(page) => page[i],
            None => self.empty,
        }
    }

    #[inline]
    fn slot(&mut self, v: VertexId) -> &mut T {
        let (p, i) = (
            (v >> PAGE_BITS) as usize,
            (v & ((1 << PAGE_BITS) - 1)) as usize,
        );
        let empty = self.empty;
        &mut self.pages[p].get_or_insert_with(|| vec![empty; 1 << PAGE_BITS].into_boxed_slice())[i]
    }
}

/// A leg's or window's search state of a vertex: its cost to (or from) the stop the search
/// starts at (exact once closed).
#[derive(Debug, Clone, Copy)]
struct Back {
    cost: f64,
    /// The search's heuristic, computed when the state is first reached (NaN before).
    h: f64,
    closed: bool,
}

/// A search state of a vertex never reached.
const UNSEEN_BACK: Back = Back {
    cost: f64::INFINITY,
    h: f64::NAN,
    closed: false,
};

/// A forward search's state of `(stage, vertex)`.
#[derive(Debug, Clone, Copy)]
struct Forward {
    g: f64,
    /// The heuristic, computed when the state is first reached (NaN before).
    h: f64,
    /// The previous vertex in the same stage, [`ROOT`] or [`UP`].
    parent: VertexId,
    closed: bool,
}

/// The parent of the start state.
const ROOT: VertexId = VertexId::MAX;
/// The parent of a state entered from the same vertex one stage below.
const UP: VertexId = VertexId::MAX - 1;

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

/// Buckets of `f` an open list keeps before its far list.
const BUCKETS: usize = 1 << 14;

/// An open list in the exact order of [`Entry`], cheaper than one binary heap of everything:
/// entries are kept in buckets of `f` of a fixed width, and only the lowest bucket is a binary
/// heap (every entry of a later bucket has a larger `f`). Most entries of a search with a
/// good heuristic lie in buckets it never reaches.
struct Open {
    width: f64,
    /// `f` at the start of bucket 0 (set by the first push).
    base: f64,
    /// The bucket the heap holds (and every bucket below it, emptied).
    current: usize,
    heap: BinaryHeap<Entry>,
    buckets: Vec<Vec<Entry>>,
    /// Entries beyond the last bucket.
    far: Vec<Entry>,
}

impl Open {
    fn new(width: f64) -> Self {
        Self {
            width,
            base: f64::NAN,
            current: 0,
            heap: BinaryHeap::new(),
            buckets: Vec::new(),
            far: Vec::new(),
        }
    }

    #[inline]
    fn push(&mut self, e: Entry) {
        if self.base.is_nan() {
            self.base = e.f;
        }
        // (f below the base lands in the heap: truncation is floor for positive numbers)
        let i = (e.f - self.base) / self.width;
        if i.is_nan() || i < (self.current + 1) as f64 {
            self.heap.push(e);
        } else if i < BUCKETS as f64 {
            let i = i as usize;
            if i >= self.buckets.len() {
                self.buckets.resize_with(i + 1, Vec::new);
            }
            self.buckets[i].push(e);
        } else {
            self.far.push(e);
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<Entry> {
        loop {
            if let Some(e) = self.heap.pop() {
                return Some(e);
            }
            // the next bucket that holds entries, or the far list spread over new buckets
            match (self.current + 1..self.buckets.len()).find(|&i| !self.buckets[i].is_empty()) {
                Some(i) => {
                    self.current = i;
                    let bucket = std::mem::take(&mut self.buckets[i]);
                    self.heap.extend(bucket);
                }
                None if !self.far.is_empty() => {
                    let far = std::mem::take(&mut self.far);
                    self.base = far.iter().map(|e| e.f).fold(f64::INFINITY, f64::min);
                    self.current = 0;
                    self.buckets.clear();
                    for e in far {
                        self.push(e);
                    }
                }
                None => return None,
            }
        }
    }
}

/// The work of one edit's searches so far (at most [`MAX_EXPANSIONS`]), and the cancel check.
struct Work<'c> {
    expanded: usize,
    cancelled: &'c dyn Fn() -> bool,
}

impl Work<'_> {
    #[inline]
    fn tick(&mut self) -> Result<(), SnapError> {
        self.expanded += 1;
        if self.expanded >= MAX_EXPANSIONS {
            return Err(SnapError::TooLong {
                expanded: self.expanded,
            });
        }
        if self.expanded.is_multiple_of(CANCEL_POLL) && (self.cancelled)() {
            return Err(SnapError::Cancelled);
        }
        Ok(())
    }
}

impl Snapper {
    /// A snapper for the lattice of `map`: finds the lattice graph's strongly connected
    /// components (one pass over its vertices and edges).
    pub fn new(map: Arc<CostMap>, lattice: Arc<Lattice>) -> Self {
        let graph = Arc::new(Graph::new(&lattice));
        Self {
            map,
            lattice,
            graph,
        }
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
        self.snap_until(edit, task, w, u, &|| false)
    }

    /// [`Snapper::snap`], stopped with [`SnapError::Cancelled`] as soon as `cancelled` returns
    /// true (it is asked every [`CANCEL_POLL`] expansions, so within a few milliseconds).
    pub fn snap_until(
        &self,
        edit: &Edit,
        task: (VertexId, VertexId),
        w: &[f64],
        u: &[f64],
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Snapped, SnapError> {
        let mut work = Work {
            expanded: 0,
            cancelled,
        };
        match edit {
            Edit::Via(cells) => self.via_with(task, cells, w, u, &mut work),
            Edit::Stroke(points) => self.stroke_with(task, points, w, u, &mut work),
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
        self.snap(&Edit::Via(cells.to_vec()), task, w, u)
    }

    /// The lattice path that follows a stroke, joined to the task's start and goal.
    pub fn stroke(
        &self,
        task: (VertexId, VertexId),
        points: &[[f64; 2]],
        w: &[f64],
        u: &[f64],
    ) -> Result<Snapped, SnapError> {
        self.snap(&Edit::Stroke(points.to_vec()), task, w, u)
    }

    fn via_with(
        &self,
        task: (VertexId, VertexId),
        cells: &[[i64; 2]],
        w: &[f64],
        u: &[f64],
        work: &mut Work<'_>,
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
            stops.push(self.cell_stop(self.on_map(&format!("via-point {}", i + 1), col, row)?));
        }
        self.check(w, u)?;
        let mut reach = self.reach(task)?;
        let legs = vec![w; stops.len() + 1];
        for (i, stop) in stops.iter().enumerate() {
            let vertices = self.region(stop);
            if reach.pass(&vertices) {
                continue;
            }
            let what = format!("via-point {}", i + 1);
            let from = if i == 0 {
                "the start".to_string()
            } else {
                format!("via-point {i}")
            };
            let [col, row] = cells[i];
            let mut refusal = self.refusal(&what, &from, col, row, &vertices, &reach);
            // The nearest cell at which this via-point passes, checked by snapping the
            // via-points up to it with it moved there.
            let moved = self.nearest_cell(col, row, |cell| {
                reach.could_pass(&self.region(&self.cell_stop(cell)))
            });
            let nearest = match moved {
                Some(cell) => {
                    let mut prefix = stops[..i].to_vec();
                    prefix.push(self.cell_stop(cell));
                    match self.search(task, &prefix, &legs[..=i + 1], w, u, &reach, work, None) {
                        Ok(_) => Some(self.col_row(cell)),
                        Err(SnapError::Cancelled) => return Err(SnapError::Cancelled),
                        Err(_) => None,
                    }
                }
                None => None,
            };
            refusal.set_suggestion(i, nearest);
            return Err(refusal);
        }
        self.search(task, &stops, &legs, w, u, &reach, work, None)
    }

    fn stroke_with(
        &self,
        task: (VertexId, VertexId),
        points: &[[f64; 2]],
        w: &[f64],
        u: &[f64],
        work: &mut Work<'_>,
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
        let (start_name, end_name) = ("the stroke's start", "the stroke's end");
        let a = self.on_map(start_name, cell(first)[0], cell(first)[1])?;
        let b = self.on_map(end_name, cell(last)[0], cell(last)[1])?;
        self.check(w, u)?;
        let mut reach = self.reach(task)?;
        // The stroke's start, the checkpoints a path can pass in order, the stroke's end.
        let start = self.cell_stop(a);
        let vertices = self.region(&start);
        if !reach.pass(&vertices) {
            let [col, row] = cell(first);
            return Err(self.refusal(start_name, "the start", col, row, &vertices, &reach));
        }
        let mut stops = vec![start];
        let mut from = start_name.to_string();
        for (x, y) in checkpoints(&kept, CHECKPOINT_SPACING, MAX_CHECKPOINTS) {
            let stop = Stop {
                cell: usize::MAX,
                point: (x - 0.5, y - 0.5),
                radius: CHECKPOINT_RADIUS,
            };
            if reach.pass(&self.region(&stop)) {
                stops.push(stop);
                from = format!("the stroke near column {x:.0}, row {y:.0}");
            }
        }
        let end = self.cell_stop(b);
        let vertices = self.region(&end);
        if !reach.pass(&vertices) {
            let [col, row] = cell(last);
            return Err(self.refusal(end_name, &from, col, row, &vertices, &reach));
        }
        stops.push(end);
        let corridor = self.corridor(&kept, w);
        let mut legs = vec![w];
        legs.extend((1..stops.len()).map(|_| corridor.weights.as_slice()));
        legs.push(w);
        self.search(task, &stops, &legs, w, u, &reach, work, Some(&corridor))
    }

    /// The refusal of a point none of whose `vertices` can be passed: in an obstacle, in a
    /// cell no motion leaves, or why not, in words.
    fn refusal(
        &self,
        what: &str,
        from: &str,
        col: i64,
        row: i64,
        vertices: &[VertexId],
        reach: &Reach<'_>,
    ) -> SnapError {
        let cell = row as usize * self.lattice.width() + col as usize;
        let what = what.to_string();
        if !self.motion_leaves(cell) {
            // An obstacle has no edges; neither has a free cell hemmed in by obstacles.
            return if self.map.is_obstacle(cell) {
                SnapError::Obstacle {
                    what,
                    col,
                    row,
                    via: None,
                    nearest: None,
                }
            } else {
                SnapError::Hemmed {
                    what,
                    col,
                    row,
                    via: None,
                    nearest: None,
                }
            };
        }
        SnapError::Unpassable {
            what,
            col,
            row,
            from: from.to_string(),
            reason: reach.blocked(vertices),
            via: None,
            nearest: None,
        }
    }

    /// The cell nearest `(col, row)` (by distance, then lowest row, then lowest column) other
    /// than itself for which `ok` holds.
    fn nearest_cell(&self, col: i64, row: i64, ok: impl Fn(usize) -> bool) -> Option<usize> {
        let (width, height) = (self.lattice.width() as i64, self.lattice.height() as i64);
        let mut best: Option<(i64, i64, i64)> = None;
        for r in 1..=width.max(height) {
            if best.is_some_and(|(d2, _, _)| r * r > d2) {
                break;
            }
            for dr in -r..=r {
                let step = if dr.abs() == r { 1 } else { 2 * r };
                let mut dc = -r;
                while dc <= r {
                    let (c, q) = (col + dc, row + dr);
                    let key = (dc * dc + dr * dr, q, c);
                    let inside = c >= 0 && q >= 0 && c < width && q < height;
                    if inside && best.is_none_or(|b| key < b) && ok((q * width + c) as usize) {
                        best = Some(key);
                    }
                    dc += step;
                }
            }
        }
        best.map(|(_, q, c)| (q * width + c) as usize)
    }

    /// Where a path from the task's start to its goal can go.
    fn reach(&self, (start, goal): (VertexId, VertexId)) -> Result<Reach<'_>, SnapError> {
        let n_vertices = self.lattice.num_vertices();
        if start as usize >= n_vertices || goal as usize >= n_vertices {
            return Err(SnapError::Unreachable {
                what: format!(
                    "the task's goal {goal} from its start {start}: not lattice vertices"
                ),
            });
        }
        Reach::new(&self.graph, start, goal).ok_or_else(|| SnapError::Unreachable {
            what: "the task's goal from its start".into(),
        })
    }

    /// The vertices of a stop.
    fn region(&self, stop: &Stop) -> Vec<VertexId> {
        let lat = &self.lattice;
        let headings = lat.headings();
        let cells: Vec<usize> = if stop.radius == 0.0 {
            vec![stop.cell]
        } else {
            let (width, height) = (lat.width() as i64, lat.height() as i64);
            let r = stop.radius.ceil() as i64;
            let (pc, pr) = (stop.point.0.round() as i64, stop.point.1.round() as i64);
            let mut out = Vec::new();
            for row in (pr - r).max(0)..=(pr + r).min(height - 1) {
                for col in (pc - r).max(0)..=(pc + r).min(width - 1) {
                    if (col as f64 - stop.point.0).hypot(row as f64 - stop.point.1) <= stop.radius {
                        out.push((row * width + col) as usize);
                    }
                }
            }
            out
        };
        cells
            .iter()
            .flat_map(|&c| (0..headings).map(move |h| (c * headings + h) as VertexId))
            .collect()
    }

    /// Whether `v` is a vertex of `stop`.
    #[inline]
    fn in_stop(&self, stop: &Stop, v: VertexId) -> bool {
        let c = self.lattice.cell_of(v);
        if stop.radius == 0.0 {
            c == stop.cell
        } else {
            let width = self.lattice.width();
            let (x, y) = ((c % width) as f64, (c / width) as f64);
            distance((x, y), stop.point) <= stop.radius
        }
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

    fn col_row(&self, cell: usize) -> [i64; 2] {
        let width = self.lattice.width();
        [(cell % width) as i64, (cell / width) as i64]
    }

    fn check(&self, w: &[f64], u: &[f64]) -> Result<(), SnapError> {
        planner::check_weights(&self.lattice, w, u).map_err(|e| SnapError::Weights(e.to_string()))
    }

    /// The cell of `(col, row)` if it lies on the map.
    fn on_map(&self, what: &str, col: i64, row: i64) -> Result<usize, SnapError> {
        let (width, height) = (self.lattice.width(), self.lattice.height());
        if col < 0 || row < 0 || col as usize >= width || row as usize >= height {
            return Err(SnapError::OffMap {
                what: what.into(),
                col,
                row,
                width,
                height,
            });
        }
        Ok(row as usize * width + col as usize)
    }

    /// The corridor of a stroke: `w` plus the corridor penalty on every cell farther than
    /// [`CORRIDOR_RADIUS`] from the stroke, and how far each cell lies outside it.
    fn corridor(&self, stroke: &[(f64, f64)], w: &[f64]) -> Corridor {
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
        // Cells holding a point of the stroke sampled every SAMPLE cells.
        const SAMPLE: f64 = 0.25;
        let mut on = vec![false; out.len()];
        for &(a, b) in &segments {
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
            let steps = (distance(a, b) / SAMPLE).ceil().max(1.0) as usize;
            for i in 0..=steps {
                let t = i as f64 / steps as f64;
                let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                let (col, row) = (x.floor() as i64, y.floor() as i64);
                if col >= 0 && row >= 0 && col < width && row < height {
                    on[(row * width + col) as usize] = true;
                }
            }
        }
        // A stroke point lies within √2/2 + SAMPLE/2 of the centre of a marked cell, so a
        // point farther than r + √2/2 from every one lies in a cell outside the corridor; and
        // along any motion the length beyond that distance is at least its decrease. The
        // octile distance between cell centres over 1.0824 is at most the straight one and
        // changes by at most the straight distance.
        let octile = octile_distance(&on, width as usize, height as usize);
        // (less a margin for rounding)
        let beyond = r + std::f64::consts::SQRT_2 + SAMPLE / 2.0 + 1e-9;
        let off = octile
            .iter()
            .map(|&d| (d / OCTILE_STRETCH - beyond).max(0.0))
            .collect();
        Corridor {
            weights: out,
            penalty,
            off,
        }
    }

    /// Every edge `(q → v)` entering `v`: calls `f(q, motion)`.
    #[inline]
    fn predecessors(&self, v: VertexId, mut f: impl FnMut(VertexId, usize)) {
        let lat = &self.lattice;
        let n = lat.headings();
        let (width, height) = (lat.width() as i64, lat.height() as i64);
        let cell = v as usize / n;
        let (col, row) = ((cell as i64) % width, (cell as i64) / width);
        for p in &self.graph.preds[v as usize % n] {
            let (c, r) = (col - p.dcol, row - p.drow);
            if c < 0 || r < 0 || c >= width || r >= height {
                continue;
            }
            let q = ((r * width + c) as usize * n + p.heading) as VertexId;
            if self.graph.has_motion(lat, q, p.motion) {
                f(q, p.motion);
            }
        }
    }

    /// The cheapest path from `(0, start)` to `(stops.len(), goal)` over the layered lattice;
    /// leg `i` (toward stop `i`, or the goal after the last) uses `legs[i]`. The caller has
    /// checked with `reach` that every stop can be passed in order. `whole` asks for one more
    /// backward search over the stages `1 … n − 1` together (a stroke's stages between its
    /// first and last cell), which makes the heuristic of the other stages nearly exact.
    #[allow(clippy::too_many_arguments)]
    fn search(
        &self,
        (start, goal): (VertexId, VertexId),
        stops: &[Stop],
        legs: &[&[f64]],
        w: &[f64],
        u: &[f64],
        reach: &Reach<'_>,
        work: &mut Work<'_>,
        corridor: Option<&Corridor>,
    ) -> Result<Snapped, SnapError> {
        let lat = &*self.lattice;
        let n = stops.len();
        let width = lat.width();
        let centre = |v: VertexId| {
            let c = lat.cell_of(v);
            ((c % width) as f64, (c / width) as f64)
        };
        let mut points = vec![centre(start)];
        points.extend(stops.iter().map(|s| s.point));
        points.push(centre(goal));
        let mut radii = vec![0.0];
        radii.extend(stops.iter().map(|s| s.radius));
        radii.push(0.0);
        let min_w = w.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
        let min_u = u.iter().copied().fold(f64::INFINITY, f64::min).max(0.0);
        let scale = min_w + min_u * lat.time_per_length();
        let layers = Layers {
            snapper: self,
            start,
            goal,
            stops,
            legs,
            u,
            reach,
            points,
            radii,
            // Every edge costs at least this much per cell of length (legs only add to w).
            norm: Norm::new(&self.graph.moves, min_w, u),
            width: open_width(scale, w, u),
            penalty: corridor.map_or(0.0, |c| c.penalty),
            off: corridor.map_or(&[], |c| c.off.as_slice()),
        };
        let whole = corridor.is_some();
        // Each leg on its own: backward (its exact cost to the leg's end stop) for the legs the
        // forward search leans on; forward (the exact cost from its start stop) for a stroke's
        // inner legs, whose stages one backward search then covers together.
        let whole = whole && n >= 3;
        let inner = |k: usize| whole && (1..n).contains(&k);
        let mut legs_from = Vec::with_capacity(n + 1);
        let mut legs_to = Vec::with_capacity(n + 1);
        for k in 0..=n {
            if inner(k) {
                legs_from.push(layers.leg(k, true, work)?);
                legs_to.push(layers.unsearched(k, false));
            } else {
                legs_to.push(layers.leg(k, false, work)?);
                legs_from.push(layers.unsearched(k, true));
            }
        }
        // The stroke's stages 1 … n − 1 in windows of at most WINDOW stages; window[k]: the
        // one holding stage k.
        let mut segments = Vec::new();
        let mut window = vec![usize::MAX; n + 1];
        if whole {
            let count = (n - 1).div_ceil(WINDOW);
            let size = (n - 1).div_ceil(count);
            let mut first = 1;
            while first < n {
                let last = (first + size - 1).min(n - 1);
                window[first..=last].fill(segments.len());
                segments.push(layers.segment(first, last, &legs_from, work)?);
                first = last + 1;
            }
        }
        // after[j]: a lower bound on the cost from a vertex of stop j on to the goal through
        // the later stops. The forward heuristic of stage k has a term for each term of
        // after[k + 1], which keeps it consistent across stage changes.
        let mut after = vec![0.0; n + 2];
        for j in (1..=n).rev() {
            let mut best = legs_to[j].least + after[j + 1];
            if let Some(s) = segments.get(window[j]).filter(|s| s.first == j) {
                best = best.max(s.least + after[s.last + 1]);
            }
            for i in layers.anchors_after(j) {
                best = best.max(layers.gap(j, i) + after[i]);
            }
            after[j] = best;
        }
        let h = |k: usize, v: VertexId| {
            let mut best = legs_to[k].bound(&layers, k, v) + after[k + 1];
            if let Some(s) = segments.get(window[k]) {
                best = best.max(s.bound(&layers, &legs_from, k, v) + after[s.last + 1]);
            }
            for i in layers.anchors_after(k) {
                best = best.max(layers.to_stop(i, v) + after[i]);
            }
            best
        };

        // Forward over the layered lattice.
        let n_vertices = lat.num_vertices();
        let unseen = Forward {
            g: f64::INFINITY,
            h: f64::NAN,
            parent: ROOT,
            closed: false,
        };
        let mut nodes: Vec<Pages<Forward>> =
            (0..=n).map(|_| Pages::new(n_vertices, unseen)).collect();
        let key = |stage: usize, v: VertexId| ((stage as u64) << 32) | v as u64;
        let mut open = Open::new(layers.width);
        let h0 = h(0, start);
        *nodes[0].slot(start) = Forward {
            g: 0.0,
            h: h0,
            parent: ROOT,
            closed: false,
        };
        open.push(Entry {
            f: h0,
            g: 0.0,
            key: key(0, start),
        });
        let mut found = false;
        while let Some(e) = open.pop() {
            let (stage, v) = ((e.key >> 32) as usize, e.key as VertexId);
            let node = nodes[stage].slot(v);
            if node.closed || e.g > node.g {
                continue;
            }
            node.closed = true;
            if stage == n && v == goal {
                found = true;
                break;
            }
            work.tick()?;
            let mut relax = |nodes: &mut [Pages<Forward>], s: usize, t: VertexId, g, parent| {
                let slot = nodes[s].slot(t);
                if g < slot.g {
                    if slot.h.is_nan() {
                        slot.h = h(s, t);
                    }
                    *slot = Forward {
                        g,
                        h: slot.h,
                        parent,
                        closed: false,
                    };
                    open.push(Entry {
                        f: g + slot.h,
                        g,
                        key: key(s, t),
                    });
                }
            };
            if stage < n && layers.is_stop(stage + 1, v) {
                relax(&mut nodes, stage + 1, v, e.g, UP);
            }
            let leg_w = legs[stage];
            for (_, t, m) in lat.out_edges(v) {
                // (the heuristic is consistent: a closed state is never reached cheaper)
                if reach.alive(t) && !nodes[stage].get(t).closed {
                    let g = e.g + self.graph.edge_cost(v, m, leg_w, u);
                    relax(&mut nodes, stage, t, g, v);
                }
            }
        }
        if !found {
            return Err(SnapError::Unreachable {
                what: "the goal through the points in order".into(),
            });
        }
        let (mut stage, mut v) = (n, goal);
        let mut vertices = vec![goal];
        loop {
            match nodes[stage].get(v).parent {
                ROOT => break,
                UP => stage -= 1,
                p => {
                    v = p;
                    vertices.push(v);
                }
            }
        }
        vertices.reverse();
        let cost = path_cost(lat, &vertices, w, u);
        Ok(Snapped {
            vertices,
            cost,
            expanded: work.expanded,
        })
    }
}

/// One layered search's stops and legs. Stop `j` of the whole path: 0 the start, `1 … n` the
/// stops, `n + 1` the goal; stage `k` (leg `k`) runs from stop `k` to stop `k + 1`.
struct Layers<'s> {
    snapper: &'s Snapper,
    start: VertexId,
    goal: VertexId,
    stops: &'s [Stop],
    legs: &'s [&'s [f64]],
    u: &'s [f64],
    reach: &'s Reach<'s>,
    points: Vec<(f64, f64)>,
    radii: Vec<f64>,
    /// Lower bounds on costs by offset.
    norm: Norm,
    /// The open lists' bucket width.
    width: f64,
    /// On a stroke's legs `1 … n − 1`: the corridor penalty per unit of length, and per cell
    /// a lower bound on how far a path from it must run outside the corridor to reach the
    /// stroke (empty for via-points).
    penalty: f64,
    off: &'s [f64],
}

/// The bucket width of the open lists: half the least cost of a cell of travel, or a
/// twentieth of the mean where that is zero (some weight 0).
fn open_width(scale: f64, w: &[f64], u: &[f64]) -> f64 {
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len().max(1) as f64;
    let width = 0.5 * scale.max(0.05 * (mean(w) + mean(u)));
    if width > 0.0 && width.is_finite() {
        width
    } else {
        1.0
    }
}

/// One leg searched on its own, from one of its stops to the other. `least` is the leg's
/// least cost over every choice of vertices at both ends; a state the search closed has its
/// exact cost to the leg's end stop (searched backward) or from its start stop (forward).
struct Leg {
    least: f64,
    /// `None` for a leg bounded without a search in this direction.
    pages: Option<Pages<Back>>,
    forward: bool,
}

impl Leg {
    /// For leg `k`: a lower bound on the cost from `v` to stop `k + 1` (searched backward), or
    /// from stop `k` to `v` (forward). Exact if the search closed `v`; else the larger of the
    /// straight line and `least` less the straight line to the other stop (every vertex the
    /// search left open has cost plus heuristic at least `least`); the straight line alone
    /// without a search. Consistent.
    #[inline]
    fn bound(&self, layers: &Layers<'_>, k: usize, v: VertexId) -> f64 {
        let (near, far) = if self.forward { (k + 1, k) } else { (k, k + 1) };
        let line = layers.line(k, far, v);
        match &self.pages {
            None => line,
            Some(pages) => {
                let node = pages.get(v);
                if node.closed {
                    node.cost
                } else {
                    line.max(self.least - layers.line(k, near, v))
                }
            }
        }
    }
}

/// A backward search over stages `first … last` together: from the vertices of stop
/// `last + 1` back to the first vertex of stop `first` it closes. `least` is the least cost
/// of those stages; a closed state's cost is its exact cost to stop `last + 1`.
struct Segment {
    first: usize,
    last: usize,
    least: f64,
    /// Per stage `first … last`.
    pages: Vec<Pages<Back>>,
    /// Per stop `first … last`: a lower bound on the cost from stop `first` to it.
    before: Vec<f64>,
}

impl Layers<'_> {
    fn n(&self) -> usize {
        self.stops.len()
    }

    /// Whether `v` is a vertex of stop `j` a path can pass.
    #[inline]
    fn is_stop(&self, j: usize, v: VertexId) -> bool {
        if j == 0 {
            v == self.start
        } else if j == self.n() + 1 {
            v == self.goal
        } else {
            self.snapper.in_stop(&self.stops[j - 1], v) && self.reach.alive(v)
        }
    }

    /// The vertices of stop `j` a path can pass.
    fn members(&self, j: usize) -> Vec<VertexId> {
        if j == 0 {
            vec![self.start]
        } else if j == self.n() + 1 {
            vec![self.goal]
        } else {
            let mut out = self.snapper.region(&self.stops[j - 1]);
            out.retain(|&v| self.reach.alive(v));
            out
        }
    }

    /// A lower bound on the cost between `v` and stop `j`, either way (consistent: see
    /// [`Norm`]).
    #[inline]
    fn to_stop(&self, j: usize, v: VertexId) -> f64 {
        let lat = &self.snapper.lattice;
        let c = lat.cell_of(v);
        let width = lat.width();
        let (x, y) = ((c % width) as f64, (c / width) as f64);
        let norm = &self.norm;
        let d = norm.of(self.points[j].0 - x, self.points[j].1 - y) - self.radii[j] * norm.widest;
        d.max(0.0)
    }

    /// A lower bound on the cost of leg `k` between `v` and stop `j` (one of the leg's stops):
    /// the straight line, plus on a stroke's leg the penalty on the length that must lie
    /// outside the corridor (consistent: both terms are Lipschitz in the cost of a motion).
    #[inline]
    fn line(&self, k: usize, j: usize, v: VertexId) -> f64 {
        let line = self.to_stop(j, v);
        if self.off.is_empty() || k == 0 || k == self.n() {
            line
        } else {
            line + self.penalty * self.off[self.snapper.lattice.cell_of(v)]
        }
    }

    /// A lower bound on the cost from any vertex of stop `i` to any of stop `j`.
    fn gap(&self, i: usize, j: usize) -> f64 {
        let norm = &self.norm;
        let (a, b) = (self.points[i], self.points[j]);
        let d = norm.of(b.0 - a.0, b.1 - a.1) - (self.radii[i] + self.radii[j]) * norm.widest;
        d.max(0.0)
    }

    /// The anchors the forward bound of stage `k` looks ahead to: the first [`ANCHORS`] stops
    /// after `k + 1` that are multiples of [`ANCHOR_SPACING`] or the goal.
    fn anchors_after(&self, k: usize) -> impl Iterator<Item = usize> {
        let goal = self.n() + 1;
        (k + 2..=goal)
            .filter(move |&i| i % ANCHOR_SPACING == 0 || i == goal)
            .take(ANCHORS)
    }

    /// The anchors a backward search from stage `k` toward stop `first` looks back to: the
    /// first [`ANCHORS`] stops before `k`, down to `first`, that are multiples of
    /// [`ANCHOR_SPACING`] or `first`.
    fn anchors_before(&self, k: usize, first: usize) -> impl Iterator<Item = usize> {
        (first..k)
            .rev()
            .filter(move |&i| i % ANCHOR_SPACING == 0 || i == first)
            .take(ANCHORS)
    }

    /// Leg `k` bounded without a search: by the straight line.
    fn unsearched(&self, k: usize, forward: bool) -> Leg {
        Leg {
            least: self.gap(k, k + 1),
            pages: None,
            forward,
        }
    }

    /// Leg `k` searched on its own: backward from stop `k + 1` to the first vertex of stop
    /// `k` it closes, or forward from stop `k` to stop `k + 1`.
    fn leg(&self, k: usize, forward: bool, work: &mut Work<'_>) -> Result<Leg, SnapError> {
        let lat = &*self.snapper.lattice;
        let (from, to) = if forward { (k, k + 1) } else { (k + 1, k) };
        let mut pages = Pages::new(lat.num_vertices(), UNSEEN_BACK);
        let mut open = Open::new(self.width);
        for t in self.members(from) {
            let h = self.line(k, to, t);
            *pages.slot(t) = Back {
                cost: 0.0,
                h,
                closed: false,
            };
            open.push(Entry {
                f: h,
                g: 0.0,
                key: t as u64,
            });
        }
        let leg_w = self.legs[k];
        while let Some(e) = open.pop() {
            let v = e.key as VertexId;
            let node = pages.slot(v);
            if node.closed || e.g > node.cost {
                continue;
            }
            node.closed = true;
            if self.is_stop(to, v) {
                return Ok(Leg {
                    least: e.g,
                    pages: Some(pages),
                    forward,
                });
            }
            work.tick()?;
            let mut relax = |q: VertexId, from: VertexId, m: usize| {
                let slot = pages.slot(q);
                // (the heuristic is consistent: a closed state is never reached cheaper)
                if slot.closed {
                    return;
                }
                let g = e.g + self.snapper.graph.edge_cost(from, m, leg_w, self.u);
                if g < slot.cost {
                    if slot.h.is_nan() {
                        slot.h = self.line(k, to, q);
                    }
                    slot.cost = g;
                    slot.closed = false;
                    open.push(Entry {
                        f: g + slot.h,
                        g,
                        key: q as u64,
                    });
                }
            };
            if forward {
                for (_, t, m) in lat.out_edges(v) {
                    if self.reach.alive(t) {
                        relax(t, v, m);
                    }
                }
            } else {
                self.snapper.predecessors(v, |q, m| {
                    if self.reach.alive(q) {
                        relax(q, q, m);
                    }
                });
            }
        }
        Err(SnapError::Unreachable {
            what: "the goal through the points in order".into(),
        })
    }

    /// The backward search over stages `first … last` together; `from[k]` is leg `k`
    /// searched forward (or bounded).
    fn segment(
        &self,
        first: usize,
        last: usize,
        from: &[Leg],
        work: &mut Work<'_>,
    ) -> Result<Segment, SnapError> {
        let lat = &*self.snapper.lattice;
        let n_vertices = lat.num_vertices();
        let mut before = vec![0.0; last - first + 1];
        for j in first + 1..=last {
            let mut best = before[j - 1 - first] + from[j - 1].least;
            for i in self.anchors_before(j - 1, first) {
                best = best.max(self.gap(i, j) + before[i - first]);
            }
            before[j - first] = best;
        }
        let mut search = Segment {
            first,
            last,
            least: f64::INFINITY,
            pages: (first..=last)
                .map(|_| Pages::new(n_vertices, UNSEEN_BACK))
                .collect(),
            before,
        };
        let key = |stage: usize, v: VertexId| (((stage - first) as u64) << 32) | v as u64;
        let mut open = Open::new(self.width);
        for t in self.members(last + 1) {
            let h = search.h(self, from, last, t);
            *search.pages[last - first].slot(t) = Back {
                cost: 0.0,
                h,
                closed: false,
            };
            open.push(Entry {
                f: h,
                g: 0.0,
                key: key(last, t),
            });
        }
        while let Some(e) = open.pop() {
            let (stage, v) = ((e.key >> 32) as usize + first, e.key as VertexId);
            let node = search.pages[stage - first].slot(v);
            if node.closed || e.g > node.cost {
                continue;
            }
            node.closed = true;
            if stage == first && self.is_stop(first, v) {
                search.least = e.g;
                return Ok(search);
            }
            work.tick()?;
            let mut relax = |search: &mut Segment, s: usize, q: VertexId, g: f64| {
                let node = search.pages[s - first].get(q);
                if g < node.cost {
                    let h = if node.h.is_nan() {
                        search.h(self, from, s, q)
                    } else {
                        node.h
                    };
                    *search.pages[s - first].slot(q) = Back {
                        cost: g,
                        h,
                        closed: false,
                    };
                    open.push(Entry {
                        f: g + h,
                        g,
                        key: key(s, q),
                    });
                }
            };
            if stage > first && self.is_stop(stage, v) {
                relax(&mut search, stage - 1, v, e.g);
            }
            let leg_w = self.legs[stage];
            self.snapper.predecessors(v, |q, m| {
                // (the heuristic is consistent: a closed state is never reached cheaper)
                if self.reach.alive(q) && !search.pages[stage - first].get(q).closed {
                    let g = e.g + self.snapper.graph.edge_cost(q, m, leg_w, self.u);
                    relax(&mut search, stage, q, g);
                }
            });
        }
        Err(SnapError::Unreachable {
            what: "the goal through the points in order".into(),
        })
    }
}

impl Segment {
    /// The backward heuristic of `(k, v)`: a lower bound on the cost from stop `first` to `v`
    /// in stage `k`, through the stops between (consistent, across stage changes too).
    #[inline]
    fn h(&self, layers: &Layers<'_>, from: &[Leg], k: usize, v: VertexId) -> f64 {
        let mut best = from[k].bound(layers, k, v) + self.before[k - self.first];
        for i in layers.anchors_before(k, self.first) {
            best = best.max(layers.to_stop(i, v) + self.before[i - self.first]);
        }
        best
    }

    /// A lower bound on the cost from `(k, v)` to stop `last + 1`: exact if the search closed
    /// the state, else `least` less the backward heuristic (every state it left open has
    /// cost plus heuristic at least `least`).
    #[inline]
    fn bound(&self, layers: &Layers<'_>, from: &[Leg], k: usize, v: VertexId) -> f64 {
        let node = self.pages[k - self.first].get(v);
        if node.closed {
            node.cost
        } else {
            (self.least - self.h(layers, from, k, v)).max(0.0)
        }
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

/// The distance between two points (without `hypot`'s care for overflow, which cell
/// coordinates never need).
#[inline]
fn distance(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0) * (a.0 - b.0) + (a.1 - b.1) * (a.1 - b.1)).sqrt()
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
