//! The state lattice: vertices `(col, row, heading)` joined by motion primitives (DESIGN §2–3).
//!
//! Vertex ids are `(row * W + col) * N + heading` with `N` the primitive set's heading count; the
//! paper's set has `N = 4`: 0 east, 1 north (toward row 0), 2 west, 3 south, and a set read from
//! a file has the headings (and angles) the file says. A robot at a vertex sits at the centre of
//! its cell. An edge applies one motion at one heading; it exists when every cell its swept path
//! passes through is on the map and free.
//!
//! Layout: edges are kept in CSR form (per vertex a range of out-edges, per edge its target and
//! its primitive). The lattice is invariant under integer translations, so the per-cell lengths
//! `φ_j(e)` are kept once per (heading, motion) as a [`Footprint`] of cell offsets relative to
//! the start cell; `φ(e)` is that footprint placed at the edge's start cell. The motions of a
//! heading are numbered `k = 0, 1, …` in the set's order; motion `k` at heading `h` belongs to a
//! motion class `l` (the index of its weight in `u`). In the paper's set `k = l` at every heading.

use super::features::PathFeatures;
use crate::maps::CostMap;
use crate::primitives::PrimitiveSet;

/// A lattice vertex id: `(row * W + col) * N + heading`.
pub type VertexId = u32;

/// A lattice point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Pose {
    /// Column (x to the right).
    pub col: usize,
    /// Row (0 at the top).
    pub row: usize,
    /// Heading `0..N` (the paper's set: 0 east, 1 north, 2 west, 3 south).
    pub heading: usize,
}

/// Where the swept path of one primitive at one heading runs, relative to its start cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Footprint {
    /// `(dcol, drow, length)`: the length of the swept path inside the cell at that offset from
    /// the start cell, positive, sorted by `(drow, dcol)`.
    pub cells: Vec<(i64, i64, f64)>,
    /// End cell offset `(dcol, drow)`.
    pub end: (i64, i64),
    /// Heading at the end.
    pub end_heading: usize,
    /// The swept path in map coordinates relative to the start cell's corner (x = col, y = row),
    /// for drawing.
    pub polyline: Vec<(f64, f64)>,
}

/// The state lattice of a cost map under a primitive set.
#[derive(Debug, Clone)]
pub struct Lattice {
    width: usize,
    height: usize,
    primitives: PrimitiveSet,
    /// Heading count `N`.
    headings: usize,
    /// The footprints of heading `h` are `footprints[first[h]..first[h + 1]]`.
    first: Vec<usize>,
    /// Per footprint (motion): its travel time.
    times: Vec<f64>,
    /// Per footprint (motion): its motion class `l`.
    class: Vec<u8>,
    /// Per heading and motion, heading-major: `footprints[first[h] + k]`.
    footprints: Vec<Footprint>,
    /// The least travel time per cell of length over the moving motions, at most 1: the
    /// heuristic's factor on `min u` (1 for the paper's set).
    time_per_length: f64,
    /// Cell-index deltas of each footprint's cells (`drow * W + dcol`), same order as `cells`.
    deltas: Vec<Vec<(isize, f64)>>,
    /// CSR offsets: the out-edges of vertex `v` are `offsets[v]..offsets[v + 1]`.
    offsets: Vec<u32>,
    targets: Vec<VertexId>,
    edge_primitive: Vec<u8>,
}

impl Lattice {
    /// Build the lattice of `map` under `primitives`.
    pub fn build(map: &CostMap, primitives: &PrimitiveSet) -> Self {
        let footprints = (0..primitives.headings())
            .flat_map(|h| primitives.motions(h).iter().map(footprint))
            .collect();
        Self::with_footprints(map, primitives, footprints)
    }

    /// Build the lattice of `map` from footprints given per (heading, motion), heading-major
    /// (as [`Lattice::footprint`] returns them): what a lattice file (`crate::lattice_file`)
    /// holds. [`Lattice::build`] computes them from the motions' swept paths and then calls
    /// this. The caller guarantees one footprint per motion of `primitives`.
    pub fn with_footprints(
        map: &CostMap,
        primitives: &PrimitiveSet,
        footprints: Vec<Footprint>,
    ) -> Self {
        let (width, height) = (map.width(), map.height());
        let n = primitives.headings();
        let mut first = Vec::with_capacity(n + 1);
        let (mut times, mut class) = (Vec::new(), Vec::new());
        first.push(0);
        let mut time_per_length: f64 = 1.0;
        for h in 0..n {
            for m in primitives.motions(h) {
                times.push(m.time);
                class.push(m.class as u8);
                let length = m.length();
                if length > 0.0 {
                    time_per_length = time_per_length.min(m.time / length);
                }
            }
            first.push(times.len());
        }
        debug_assert_eq!(footprints.len(), times.len());
        let deltas: Vec<Vec<(isize, f64)>> = footprints
            .iter()
            .map(|f| {
                f.cells
                    .iter()
                    .map(|&(dc, dr, len)| ((dr * width as i64 + dc) as isize, len))
                    .collect()
            })
            .collect();
        let max_motions = (0..n).map(|h| first[h + 1] - first[h]).max().unwrap_or(0);
        let n_vertices = width * height * n;
        let mut offsets = Vec::with_capacity(n_vertices + 1);
        let mut targets = Vec::with_capacity(n_vertices * max_motions / 2);
        let mut edge_primitive = Vec::with_capacity(n_vertices * max_motions / 2);
        offsets.push(0u32);
        for row in 0..height as i64 {
            for col in 0..width as i64 {
                let start_free = map.is_free(col, row);
                for heading in 0..n {
                    if start_free {
                        for (k, f) in footprints[first[heading]..first[heading + 1]]
                            .iter()
                            .enumerate()
                        {
                            // The end cell is among the footprint's cells, or is the start
                            // cell (a turn in place).
                            let ok = f
                                .cells
                                .iter()
                                .all(|&(dc, dr, _)| map.is_free(col + dc, row + dr));
                            if ok {
                                let (ec, er) = (col + f.end.0, row + f.end.1);
                                let cell = er as usize * width + ec as usize;
                                targets.push((cell * n + f.end_heading) as VertexId);
                                edge_primitive.push(k as u8);
                            }
                        }
                    }
                    offsets.push(targets.len() as u32);
                }
            }
        }
        targets.shrink_to_fit();
        edge_primitive.shrink_to_fit();
        Self {
            width,
            height,
            primitives: primitives.clone(),
            headings: n,
            first,
            times,
            class,
            footprints,
            time_per_length,
            deltas,
            offsets,
            targets,
            edge_primitive,
        }
    }

    /// Map columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Map rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of cost-map cells `|M|` (the length of `w`).
    pub fn cells(&self) -> usize {
        self.width * self.height
    }

    /// Number of vertices `W × H × N` (obstacle cells included; they have no edges).
    pub fn num_vertices(&self) -> usize {
        self.width * self.height * self.headings
    }

    /// Number of headings `N`.
    pub fn headings(&self) -> usize {
        self.headings
    }

    /// Number of motions that start at heading `h`.
    pub fn motions_at(&self, h: usize) -> usize {
        self.first[h + 1] - self.first[h]
    }

    /// The motion class `l` of motion `k` at heading `h`.
    pub fn class_of(&self, h: usize, k: usize) -> usize {
        self.class[self.first[h] + k] as usize
    }

    /// The travel time of motion `k` at heading `h`.
    pub fn time_of(&self, h: usize, k: usize) -> f64 {
        self.times[self.first[h] + k]
    }

    /// The least travel time per cell of swept length over the motions that move, capped at 1:
    /// every edge costs at least `(min w + min u · this)` per cell of length (the A* heuristic).
    pub fn time_per_length(&self) -> f64 {
        self.time_per_length
    }

    /// Number of edges.
    pub fn num_edges(&self) -> usize {
        self.targets.len()
    }

    /// The primitive set (its length is the length of `u`).
    pub fn primitives(&self) -> &PrimitiveSet {
        &self.primitives
    }

    /// Travel times per motion, heading-major (the order of the footprints); in the paper's
    /// set the first `|B|` are the classes' times `t_l`, the same at every heading.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The footprint of motion `k` applied at `heading` (the paper's set: primitive `k`).
    pub fn footprint(&self, heading: usize, k: usize) -> &Footprint {
        &self.footprints[self.first[heading] + k]
    }

    /// Vertex id of a pose, if it lies on the map.
    pub fn vertex(&self, pose: Pose) -> Option<VertexId> {
        let n = self.headings;
        (pose.col < self.width && pose.row < self.height && pose.heading < n)
            .then(|| ((pose.row * self.width + pose.col) * n + pose.heading) as VertexId)
    }

    /// The pose of a vertex id, if it is one of this lattice.
    pub fn pose(&self, v: VertexId) -> Option<Pose> {
        let v = v as usize;
        (v < self.num_vertices()).then(|| {
            let cell = v / self.headings;
            Pose {
                col: cell % self.width,
                row: cell / self.width,
                heading: v % self.headings,
            }
        })
    }

    /// The cost-map cell of a vertex.
    pub fn cell_of(&self, v: VertexId) -> usize {
        v as usize / self.headings
    }

    /// The out-edges of `v`: `(edge index, target, motion k)` (in the paper's set `k` is the
    /// primitive; [`Lattice::class_of`] gives its class).
    pub fn out_edges(&self, v: VertexId) -> impl Iterator<Item = (usize, VertexId, usize)> + '_ {
        let v = v as usize;
        let (a, b) = (self.offsets[v] as usize, self.offsets[v + 1] as usize);
        (a..b).map(move |e| (e, self.targets[e], self.edge_primitive[e] as usize))
    }

    /// The index of the first out-edge of `v` (`v` up to the vertex count: the edges of
    /// vertices `a..b` are `first_edge(a)..first_edge(b)`).
    #[inline]
    pub(crate) fn first_edge(&self, v: usize) -> usize {
        self.offsets[v] as usize
    }

    /// The out-edges of `v` for a search's inner loop: the index of the first, and the targets
    /// of all (edge `first + i` enters `targets[i]`).
    #[inline]
    pub(crate) fn out_targets(&self, v: VertexId) -> (usize, &[VertexId]) {
        let v = v as usize;
        let (a, b) = (self.offsets[v] as usize, self.offsets[v + 1] as usize);
        (a, &self.targets[a..b])
    }

    /// The motion (index into the source vertex's heading's motions) of edge `e`.
    #[inline]
    pub fn edge_motion(&self, e: usize) -> usize {
        self.edge_primitive[e] as usize
    }

    /// Number of out-edges of `v`.
    pub fn out_degree(&self, v: VertexId) -> usize {
        let v = v as usize;
        (self.offsets[v + 1] - self.offsets[v]) as usize
    }

    /// `φ(e)` of the edge applying motion `k` at vertex `from`: `(cell, length)` pairs.
    pub fn edge_cells(&self, from: VertexId, k: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let heading = from as usize % self.headings;
        let cell = from as usize / self.headings;
        self.deltas[self.first[heading] + k]
            .iter()
            .map(move |&(d, len)| ((cell as isize + d) as usize, len))
    }

    /// Edge cost `c(e) = Σ_j w_j φ_j(e) + u_l t_l` (paper eq. 1) of motion `k` at `from`, `l`
    /// its class and `t_l` its travel time.
    #[inline]
    pub fn edge_cost(&self, from: VertexId, k: usize, w: &[f64], u: &[f64]) -> f64 {
        let heading = from as usize % self.headings;
        let cell = from as isize / self.headings as isize;
        let i = self.first[heading] + k;
        let mut c = u[self.class[i] as usize] * self.times[i];
        for &(d, len) in &self.deltas[i] {
            c += w[(cell + d) as usize] * len;
        }
        c
    }

    /// [`Lattice::edge_cost`] of motion `k` at `from` under each of `c.len()` weight vectors at
    /// once, into `c`: `w_t` and `u_t` hold the vectors' weights interleaved, weight-major
    /// (`w_t[j · V + v]` is `w_j` of vector `v`). Each vector's cost is summed in the order
    /// `edge_cost` sums it, so it is the very same number; the vectors go side by side.
    #[inline]
    pub(crate) fn edge_cost_many(
        &self,
        from: VertexId,
        k: usize,
        w_t: &[f64],
        u_t: &[f64],
        c: &mut [f64],
    ) {
        let vectors = c.len();
        let heading = from as usize % self.headings;
        let cell = from as isize / self.headings as isize;
        let i = self.first[heading] + k;
        let (class, time) = (self.class[i] as usize, self.times[i]);
        for (c, &u) in c
            .iter_mut()
            .zip(&u_t[class * vectors..(class + 1) * vectors])
        {
            *c = u * time;
        }
        for &(d, len) in &self.deltas[i] {
            let j = (cell + d) as usize;
            for (c, &w) in c.iter_mut().zip(&w_t[j * vectors..(j + 1) * vectors]) {
                *c += w * len;
            }
        }
    }

    /// The motion `k` of the edge from `a` to `b`, if one joins them (the first in set order
    /// when several would).
    pub fn edge_between(&self, a: VertexId, b: VertexId) -> Option<usize> {
        self.out_edges(a)
            .find(|&(_, t, _)| t == b)
            .map(|(_, _, l)| l)
    }

    /// Validate a vertex sequence as a lattice path and give the index of each of its edges
    /// (the first in set order where several join two vertices). A single vertex is the empty
    /// path.
    pub fn path_edges(&self, path: &[VertexId]) -> Result<Vec<usize>, PathError> {
        let n = self.num_vertices();
        if path.is_empty() {
            return Err(PathError::Empty);
        }
        if let Some((index, &v)) = path.iter().enumerate().find(|(_, &v)| v as usize >= n) {
            return Err(PathError::OutOfRange {
                index,
                vertex: v,
                vertices: n,
            });
        }
        path.windows(2)
            .enumerate()
            .map(|(index, pair)| {
                self.out_edges(pair[0])
                    .find(|&(_, t, _)| t == pair[1])
                    .map(|(e, _, _)| e)
                    .ok_or(PathError::NoEdge {
                        index,
                        from: pair[0],
                        to: pair[1],
                    })
            })
            .collect()
    }

    /// Validate a vertex sequence as a lattice path and compute its features `φ(P)` and `η(P)`
    /// (paper eq. 3–4). A single vertex is the empty path.
    pub fn path_features(&self, path: &[VertexId]) -> Result<PathFeatures, PathError> {
        let edges = self.path_edges(path)?;
        let m = self.primitives.len();
        let mut motion = vec![0.0; m];
        let mut env: Vec<(u32, f64)> = Vec::with_capacity(path.len() * 3);
        for (&from, &e) in path.iter().zip(&edges) {
            let l = self.edge_motion(e);
            let i = self.first[from as usize % self.headings] + l;
            motion[self.class[i] as usize] += self.times[i]; // eq. (4)
            env.extend(self.edge_cells(from, l).map(|(j, len)| (j as u32, len)));
        }
        Ok(PathFeatures {
            env: merge_cells(env), // eq. (3)
            motion,
        })
    }
}

/// Sum the lengths of equal cells and sort by cell.
pub fn merge_cells(mut env: Vec<(u32, f64)>) -> Vec<(u32, f64)> {
    env.sort_by_key(|&(j, _)| j);
    let mut out: Vec<(u32, f64)> = Vec::with_capacity(env.len());
    for (j, len) in env {
        match out.last_mut() {
            Some(last) if last.0 == j => last.1 += len,
            _ => out.push((j, len)),
        }
    }
    out
}

/// Why a vertex sequence is not a lattice path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    /// No vertices at all.
    #[error("the path is empty: expected at least the start vertex")]
    Empty,
    /// A vertex id that is not on the lattice.
    #[error(
        "vertex {vertex} at position {index} is out of range: the lattice has {vertices} vertices"
    )]
    OutOfRange {
        /// Position in the sequence.
        index: usize,
        /// The offending id.
        vertex: VertexId,
        /// Number of lattice vertices.
        vertices: usize,
    },
    /// Two consecutive vertices that no edge joins.
    #[error("no lattice edge joins vertex {from} to vertex {to} (positions {index} and {})", index + 1)]
    NoEdge {
        /// Position of `from` in the sequence.
        index: usize,
        /// Start of the missing edge.
        from: VertexId,
        /// End of the missing edge.
        to: VertexId,
    },
}

/// The footprint of a placed motion: its swept path clipped per cell.
fn footprint(m: &crate::primitives::Motion) -> Footprint {
    let polyline = m.polyline.clone();
    let mut cells: Vec<(i64, i64, f64)> = Vec::new();
    for seg in polyline.windows(2) {
        for (c, r, len) in clip_segment(seg[0], seg[1]) {
            match cells.iter_mut().find(|e| e.0 == c && e.1 == r) {
                Some(e) => e.2 += len,
                None => cells.push((c, r, len)),
            }
        }
    }
    cells.retain(|&(_, _, len)| len > 1e-12);
    cells.sort_by_key(|&(c, r, _)| (r, c));
    Footprint {
        cells,
        end: m.end,
        end_heading: m.end_heading,
        polyline,
    }
}

/// The exact length of the segment `a → b` inside each unit cell it crosses: split it where it
/// crosses the grid lines `x = k` or `y = k` and assign each piece to the cell of its midpoint.
pub fn clip_segment(a: (f64, f64), b: (f64, f64)) -> Vec<(i64, i64, f64)> {
    let d = (b.0 - a.0, b.1 - a.1);
    let len = d.0.hypot(d.1);
    let mut ts = vec![0.0, 1.0];
    for (p, dp) in [(a.0, d.0), (a.1, d.1)] {
        if dp != 0.0 {
            let (lo, hi) = if dp > 0.0 { (p, p + dp) } else { (p + dp, p) };
            let mut k = lo.floor() + 1.0;
            while k < hi {
                let t = (k - p) / dp;
                if t > 0.0 && t < 1.0 {
                    ts.push(t);
                }
                k += 1.0;
            }
        }
    }
    ts.sort_by(f64::total_cmp);
    let mut out = Vec::with_capacity(ts.len());
    for t in ts.windows(2) {
        if t[1] - t[0] <= 0.0 {
            continue;
        }
        let mid = 0.5 * (t[0] + t[1]);
        let m = (a.0 + mid * d.0, a.1 + mid * d.1);
        out.push((m.0.floor() as i64, m.1.floor() as i64, (t[1] - t[0]) * len));
    }
    out
}
