//! The state lattice: vertices `(col, row, heading)` joined by motion primitives (SPEC §2–3).
//!
//! Vertex ids are `(row * W + col) * 4 + heading` with headings 0 east, 1 north (toward row 0),
//! 2 west, 3 south. A robot at a vertex sits at the centre of its cell. An edge applies one
//! primitive at one heading; it exists when every cell its swept path passes through is on the
//! map and free.
//!
//! Layout: edges are kept in CSR form (per vertex a range of out-edges, per edge its target and
//! its primitive). The lattice is invariant under integer translations, so the per-cell lengths
//! `φ_j(e)` are kept once per (heading, primitive) as a [`Footprint`] of cell offsets relative to
//! the start cell; `φ(e)` is that footprint placed at the edge's start cell.

use crate::features::PathFeatures;
use crate::map::CostMap;
use crate::primitive::PrimitiveSet;

/// Headings of the lattice: 0 east, 1 north, 2 west, 3 south.
pub const HEADINGS: usize = 4;

/// Unit step `(dcol, drow)` of each heading; north points toward row 0.
pub const HEADING_STEP: [(i64, i64); HEADINGS] = [(1, 0), (0, -1), (-1, 0), (0, 1)];

/// A lattice vertex id: `(row * W + col) * 4 + heading`.
pub type VertexId = u32;

/// A lattice point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Pose {
    /// Column (x to the right).
    pub col: usize,
    /// Row (0 at the top).
    pub row: usize,
    /// Heading, 0 east, 1 north, 2 west, 3 south.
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
    times: Vec<f64>,
    /// `footprints[heading * |B| + l]`.
    footprints: Vec<Footprint>,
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
        let mut footprints = Vec::with_capacity(HEADINGS * primitives.len());
        for heading in 0..HEADINGS {
            for p in primitives.iter() {
                footprints.push(footprint(p, heading));
            }
        }
        Self::with_footprints(map, primitives, footprints)
    }

    /// Build the lattice of `map` from footprints given per (heading, primitive), in the order
    /// `footprints[heading * |B| + l]` (as [`Lattice::footprint`] returns them): what a lattice
    /// file (`crate::lattice_file`) holds. [`Lattice::build`] computes them from the
    /// primitives' swept paths and then calls this. The caller guarantees
    /// `footprints.len() == 4 × |B|`.
    pub fn with_footprints(
        map: &CostMap,
        primitives: &PrimitiveSet,
        footprints: Vec<Footprint>,
    ) -> Self {
        let (width, height) = (map.width(), map.height());
        let m = primitives.len();
        debug_assert_eq!(footprints.len(), HEADINGS * m);
        let deltas: Vec<Vec<(isize, f64)>> = footprints
            .iter()
            .map(|f| {
                f.cells
                    .iter()
                    .map(|&(dc, dr, len)| ((dr * width as i64 + dc) as isize, len))
                    .collect()
            })
            .collect();
        let n_vertices = width * height * HEADINGS;
        let mut offsets = Vec::with_capacity(n_vertices + 1);
        let mut targets = Vec::with_capacity(n_vertices * m / 2);
        let mut edge_primitive = Vec::with_capacity(n_vertices * m / 2);
        offsets.push(0u32);
        for row in 0..height as i64 {
            for col in 0..width as i64 {
                let start_free = map.is_free(col, row);
                for heading in 0..HEADINGS {
                    if start_free {
                        for l in 0..m {
                            let f = &footprints[heading * m + l];
                            let ok = f
                                .cells
                                .iter()
                                .all(|&(dc, dr, _)| map.is_free(col + dc, row + dr));
                            if ok {
                                let (ec, er) = (col + f.end.0, row + f.end.1);
                                let cell = er as usize * width + ec as usize;
                                targets.push((cell * HEADINGS + f.end_heading) as VertexId);
                                edge_primitive.push(l as u8);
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
            times: primitives.times(),
            primitives: primitives.clone(),
            footprints,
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

    /// Number of vertices `W × H × 4` (obstacle cells included; they have no edges).
    pub fn num_vertices(&self) -> usize {
        self.width * self.height * HEADINGS
    }

    /// Number of edges.
    pub fn num_edges(&self) -> usize {
        self.targets.len()
    }

    /// The primitive set (its length is the length of `u`).
    pub fn primitives(&self) -> &PrimitiveSet {
        &self.primitives
    }

    /// Travel times `t_l` per primitive.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The footprint of primitive `l` applied at `heading`.
    pub fn footprint(&self, heading: usize, l: usize) -> &Footprint {
        &self.footprints[heading * self.primitives.len() + l]
    }

    /// Vertex id of a pose, if it lies on the map.
    pub fn vertex(&self, pose: Pose) -> Option<VertexId> {
        (pose.col < self.width && pose.row < self.height && pose.heading < HEADINGS)
            .then(|| ((pose.row * self.width + pose.col) * HEADINGS + pose.heading) as VertexId)
    }

    /// The pose of a vertex id, if it is one of this lattice.
    pub fn pose(&self, v: VertexId) -> Option<Pose> {
        let v = v as usize;
        (v < self.num_vertices()).then(|| {
            let cell = v / HEADINGS;
            Pose {
                col: cell % self.width,
                row: cell / self.width,
                heading: v % HEADINGS,
            }
        })
    }

    /// The cost-map cell of a vertex.
    pub fn cell_of(&self, v: VertexId) -> usize {
        v as usize / HEADINGS
    }

    /// The out-edges of `v`: `(edge index, target, primitive)`.
    pub fn out_edges(&self, v: VertexId) -> impl Iterator<Item = (usize, VertexId, usize)> + '_ {
        let v = v as usize;
        let (a, b) = (self.offsets[v] as usize, self.offsets[v + 1] as usize);
        (a..b).map(move |e| (e, self.targets[e], self.edge_primitive[e] as usize))
    }

    /// Number of out-edges of `v`.
    pub fn out_degree(&self, v: VertexId) -> usize {
        let v = v as usize;
        (self.offsets[v + 1] - self.offsets[v]) as usize
    }

    /// `φ(e)` of the edge applying primitive `l` at vertex `from`: `(cell, length)` pairs.
    pub fn edge_cells(&self, from: VertexId, l: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let heading = from as usize % HEADINGS;
        let cell = from as usize / HEADINGS;
        self.deltas[heading * self.primitives.len() + l]
            .iter()
            .map(move |&(d, len)| ((cell as isize + d) as usize, len))
    }

    /// Edge cost `c(e) = Σ_j w_j φ_j(e) + u_l t_l` (paper eq. 1).
    #[inline]
    pub fn edge_cost(&self, from: VertexId, l: usize, w: &[f64], u: &[f64]) -> f64 {
        let heading = from as usize % HEADINGS;
        let cell = from as isize / HEADINGS as isize;
        let mut c = u[l] * self.times[l];
        for &(d, len) in &self.deltas[heading * self.primitives.len() + l] {
            c += w[(cell + d) as usize] * len;
        }
        c
    }

    /// The primitive of the edge from `a` to `b`, if one joins them (the first in set order when
    /// several would).
    pub fn edge_between(&self, a: VertexId, b: VertexId) -> Option<usize> {
        self.out_edges(a)
            .find(|&(_, t, _)| t == b)
            .map(|(_, _, l)| l)
    }

    /// Validate a vertex sequence as a lattice path and compute its features `φ(P)` and `η(P)`
    /// (paper eq. 3–4). A single vertex is the empty path.
    pub fn path_features(&self, path: &[VertexId]) -> Result<PathFeatures, PathError> {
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
        let m = self.primitives.len();
        let mut motion = vec![0.0; m];
        let mut env: Vec<(u32, f64)> = Vec::with_capacity(path.len() * 3);
        for (index, pair) in path.windows(2).enumerate() {
            let l = self
                .edge_between(pair[0], pair[1])
                .ok_or(PathError::NoEdge {
                    index,
                    from: pair[0],
                    to: pair[1],
                })?;
            motion[l] += self.times[l]; // eq. (4)
            env.extend(self.edge_cells(pair[0], l).map(|(j, len)| (j as u32, len)));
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

/// The swept path of `p` applied at `heading` in map coordinates relative to the start cell's
/// corner (x = col, y = row), starting at the centre of cell (0, 0).
pub fn placed_polyline(p: &crate::primitive::Primitive, heading: usize) -> Vec<(f64, f64)> {
    let fwd = HEADING_STEP[heading % HEADINGS];
    let left = HEADING_STEP[(heading + 1) % HEADINGS];
    // Local (x forward, y left) to map (col, row): exact, since the steps are unit axis vectors.
    let place = |(x, y): (f64, f64)| {
        (
            0.5 + x * fwd.0 as f64 + y * left.0 as f64,
            0.5 + x * fwd.1 as f64 + y * left.1 as f64,
        )
    };
    p.polyline.iter().copied().map(place).collect()
}

/// The footprint of `p` applied at `heading`, starting at the centre of cell (0, 0).
fn footprint(p: &crate::primitive::Primitive, heading: usize) -> Footprint {
    let fwd = HEADING_STEP[heading];
    let left = HEADING_STEP[(heading + 1) % HEADINGS];
    let polyline = placed_polyline(p, heading);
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
    let end = (
        p.forward as i64 * fwd.0 + p.left as i64 * left.0,
        p.forward as i64 * fwd.1 + p.left as i64 * left.1,
    );
    let end_heading = (heading as i64 + p.quarter_turns as i64).rem_euclid(HEADINGS as i64);
    Footprint {
        cells,
        end,
        end_heading: end_heading as usize,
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
