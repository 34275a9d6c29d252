//! Proofs of many weight vectors at once: for one task and a cap per vector, which vectors have
//! a path below their cap, searched in one pass with every vector a lane of each vertex's label.
//!
//! A proof of one vector expands every vertex of `g + h < cap` (the vertices its search cannot
//! rule out), and the proofs of a task's vectors cover much the same vertices: on campus, the
//! 31 proofs of a task (`max-regret`'s, at the largest regret) expand 25,000 to 30,000 vertices
//! between them, over a union of 1,360 to 1,540. Here each vertex holds one label per vector and
//! is expanded for all of them at once, side by side, over the edges' costs interleaved by
//! vector. The order is a bucket queue of the least `(g_v + h) / cap_v` over the lanes still open
//! (label correcting, as [`crate::Planner`]'s proof search: a vertex lowered after its
//! expansion is expanded again), and a lane closes as soon as it reaches the goal below its cap.

use crate::lattice::{Lattice, VertexId};

/// Buckets of the queue, from the least `h(start) / cap_v` to 1.
const LANE_BUCKETS: usize = 256;

/// The buffers of [`Lanes::prove`], kept between proofs.
#[derive(Debug, Clone, Default)]
pub(crate) struct Lanes {
    /// Each vertex's labels, vertex-major (`lanes` per vertex), valid where `stamp` is current.
    g: Vec<f64>,
    stamp: Vec<u32>,
    /// Whether a vertex's labels fell since it was last expanded.
    dirty: Vec<bool>,
    generation: u32,
    buckets: Vec<Vec<VertexId>>,
    /// The labels of the vertex being expanded.
    at: Vec<f64>,
}

/// What [`Lanes::prove`] found.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LaneProof {
    /// Per lane: whether a path reached the goal below its cap (else every path costs at least
    /// the cap; a lane given no finite cap is neither searched nor below).
    pub(crate) below: Vec<bool>,
    /// Vertices expanded (each once per expansion, for every lane at once).
    pub(crate) expanded: usize,
}

impl Lanes {
    /// For each lane `v` (`caps.len()` of them) with a finite cap: whether a path from `start`
    /// to `goal` (`start ≠ goal`) costs less than `caps[v]` under the lane's edge costs
    /// (`costs[e · lanes + v]`, every edge's costs side by side), with `h` a consistent lower
    /// bound on the cost to the goal under every lane's costs. A lane's decision is the one a
    /// search of that lane alone makes: the vertices of `g_v + h < cap_v` are searched
    /// exhaustively (label correcting), and the sums along each path are the same.
    pub(crate) fn prove(
        &mut self,
        lattice: &Lattice,
        costs: &[f64],
        h: &[f64],
        start: VertexId,
        goal: VertexId,
        caps: &[f64],
    ) -> LaneProof {
        let lanes = caps.len();
        let n = lattice.num_vertices();
        let mut caps: Vec<f64> = caps
            .iter()
            .map(|&c| if c.is_finite() { c } else { f64::NEG_INFINITY })
            .collect();
        let inverse: Vec<f64> = caps
            .iter()
            .map(|&c| if c > 0.0 { 1.0 / c } else { 0.0 })
            .collect();
        let mut below = vec![false; lanes];
        let h0 = h[start as usize];
        // the lanes with a path to rule out, and the least key
        let mut open = caps.iter().filter(|&&c| h0 < c).count();
        let k0 = caps
            .iter()
            .zip(&inverse)
            .filter(|(&c, _)| h0 < c)
            .map(|(_, &i)| h0 * i)
            .fold(f64::INFINITY, f64::min);
        if open == 0 {
            return LaneProof { below, expanded: 0 };
        }
        if self.stamp.len() != n {
            self.stamp = vec![0; n];
            self.dirty = vec![false; n];
            self.generation = 0;
        }
        self.g.resize(n * lanes, f64::INFINITY);
        self.at.resize(lanes, 0.0);
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.generation = 1;
        }
        let gen = self.generation;
        if self.buckets.len() < LANE_BUCKETS {
            self.buckets.resize_with(LANE_BUCKETS, Vec::new);
        }
        let per_key = LANE_BUCKETS as f64 / (1.0 - k0).max(f64::MIN_POSITIVE);
        let bucket = |key: f64| (((key - k0) * per_key) as usize).min(LANE_BUCKETS - 1);
        let s = start as usize;
        self.stamp[s] = gen;
        self.g[s * lanes..(s + 1) * lanes].fill(0.0);
        self.dirty[s] = true;
        self.buckets[0].push(start);
        let mut expanded = 0;
        for k in 0..LANE_BUCKETS {
            while let Some(x) = self.buckets[k].pop() {
                let xi = x as usize;
                if !self.dirty[xi] {
                    continue;
                }
                self.dirty[xi] = false;
                let hx = h[xi];
                self.at
                    .copy_from_slice(&self.g[xi * lanes..(xi + 1) * lanes]);
                // a lane closed since the vertex was queued may leave it nothing to search
                if !self.at.iter().zip(&caps).any(|(&g, &c)| g + hx < c) {
                    continue;
                }
                expanded += 1;
                let (first_edge, targets) = lattice.out_targets(x);
                for (i, &y) in targets.iter().enumerate() {
                    let e = first_edge + i;
                    let ce = &costs[e * lanes..(e + 1) * lanes];
                    let yi = y as usize;
                    if self.stamp[yi] != gen {
                        self.stamp[yi] = gen;
                        self.dirty[yi] = false;
                        self.g[yi * lanes..(yi + 1) * lanes].fill(f64::INFINITY);
                    }
                    let gy = &mut self.g[yi * lanes..(yi + 1) * lanes];
                    let hy = h[yi];
                    let mut improved = false;
                    for ((gy, &a), (&c, &cap)) in
                        gy.iter_mut().zip(&self.at).zip(ce.iter().zip(&caps))
                    {
                        let ng = a + c;
                        let better = (ng < *gy) & (ng + hy < cap);
                        *gy = if better { ng } else { *gy };
                        improved |= better;
                    }
                    if !improved {
                        continue;
                    }
                    if y == goal {
                        for ((b, cap), &g) in below.iter_mut().zip(caps.iter_mut()).zip(&*gy) {
                            if g < *cap {
                                *b = true;
                                *cap = f64::NEG_INFINITY;
                                open -= 1;
                            }
                        }
                        if open == 0 {
                            self.buckets[k..].iter_mut().for_each(Vec::clear);
                            return LaneProof { below, expanded };
                        }
                        continue;
                    }
                    let key = gy
                        .iter()
                        .zip(caps.iter().zip(&inverse))
                        .map(|(&g, (&cap, &inv))| {
                            if g + hy < cap {
                                (g + hy) * inv
                            } else {
                                f64::INFINITY
                            }
                        })
                        .fold(f64::INFINITY, f64::min);
                    self.dirty[yi] = true;
                    // never before bucket k: h is consistent (up to rounding)
                    self.buckets[bucket(key).max(k)].push(y);
                }
            }
        }
        LaneProof { below, expanded }
    }
}
