//! Dial's bucket queue for the batch's backward Dijkstra, where every edge costs at least a
//! known amount: a circular array of buckets, each holding the vertices whose tentative cost
//! falls in its interval. With buckets half as wide as the cheapest edge, no vertex of a bucket
//! can lower another of the same bucket, so a bucket's vertices may be settled in any order:
//! the very costs of a Dijkstra over a binary heap (each the least over the same sums), at
//! `O(1)` per push and pop.

use crate::lattice::VertexId;

/// The most buckets a queue uses (before rounding up to a power of two); edge costs spread
/// wider than this (the dearest edge over half the cheapest) are left to the binary heap.
const BUCKETS_MAX: usize = 1 << 16;

/// The buckets' width and count for edge costs in `[least, dearest]`, if they suit a bucket
/// queue (the cheapest edge costs more than 0 and the spread is at most [`BUCKETS_MAX`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BucketWidth {
    /// Buckets per unit of cost (the inverse of their width).
    per_cost: f64,
    /// The buckets in the circle, a power of two (`mask + 1`).
    mask: usize,
}

impl BucketWidth {
    /// Buckets for edge costs from `least` to `dearest`.
    pub(crate) fn of(least: f64, dearest: f64) -> Option<Self> {
        let width = least / 2.0;
        if !(width > f64::MIN_POSITIVE && dearest.is_finite()) {
            return None;
        }
        let span = (dearest / width).floor();
        // the live costs span at most `dearest / width + 1` bucket indices (one more for the
        // rounding of `per_cost`)
        (span + 3.0 <= BUCKETS_MAX as f64).then(|| Self {
            per_cost: 1.0 / width,
            mask: (span as usize + 3).next_power_of_two() - 1,
        })
    }

    /// The bucket index of a cost (not wrapped): nondecreasing in the cost, and at least 1 more
    /// across an edge (which costs two widths or more).
    #[inline]
    fn index(&self, cost: f64) -> usize {
        (cost * self.per_cost) as usize
    }

    /// The bucket count.
    fn count(&self) -> usize {
        self.mask + 1
    }
}

/// The buckets, kept between searches (each keeps its capacity).
#[derive(Debug, Clone, Default)]
pub(crate) struct Buckets {
    buckets: Vec<Vec<VertexId>>,
    /// The proof search's buckets.
    queued: Vec<Vec<(VertexId, f64)>>,
}

impl Buckets {
    /// `count` empty buckets of vertices with the cost each was queued at (for
    /// [`crate::Planner`]'s bucket search, which leaves them empty).
    pub(crate) fn proof_buckets(&mut self, count: usize) -> &mut [Vec<(VertexId, f64)>] {
        if self.queued.len() < count {
            self.queued.resize_with(count, Vec::new);
        }
        &mut self.queued[..count]
    }

    /// `h[v]`: the cheapest cost from `v` to `goal`, over the edges entering each vertex `x`
    /// (`entering(x)` gives each one's source and cost, every cost in `width`'s range);
    /// `∞` where the goal cannot be reached. With a finite `stop`, the search ends once every
    /// vertex cheaper than `stop` is settled, and each vertex left gets `stop` (its cost is at
    /// least that): a heuristic as consistent as the exact one, and the same below `stop`.
    pub(crate) fn cost_to_goal<'a>(
        &mut self,
        width: BucketWidth,
        goal: VertexId,
        h: &mut [f64],
        stop: f64,
        entering: impl Fn(usize) -> (&'a [VertexId], &'a [f64]),
    ) {
        h.fill(f64::INFINITY);
        self.buckets.resize_with(width.count(), Vec::new);
        self.buckets.iter_mut().for_each(Vec::clear);
        h[goal as usize] = 0.0;
        self.buckets[0].push(goal);
        let mut pending = 1usize;
        let mut k = 0usize;
        // the first bucket whose costs are all `stop` or more
        let last = stop * width.per_cost;
        while pending > 0 && (k as f64) < last {
            let slot = k & width.mask;
            let mut bucket = std::mem::take(&mut self.buckets[slot]);
            pending -= bucket.len();
            for &v in &bucket {
                let d = h[v as usize];
                // an entry left behind when its vertex was lowered into an earlier bucket
                if width.index(d) != k {
                    continue;
                }
                let (sources, costs) = entering(v as usize);
                for (&s, &c) in sources.iter().zip(costs) {
                    let nd = d + c;
                    if nd < h[s as usize] {
                        h[s as usize] = nd;
                        self.buckets[width.index(nd) & width.mask].push(s);
                        pending += 1;
                    }
                }
            }
            bucket.clear();
            self.buckets[slot] = bucket;
            k += 1;
        }
        if pending > 0 {
            for x in h.iter_mut().filter(|x| width.index(**x) >= k) {
                *x = stop;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::open_list::{Key, OpenList};
    use rand::{Rng, SeedableRng};

    /// A random graph given by entering edges, and the heap Dijkstra's costs of it.
    fn heap_costs(
        offsets: &[usize],
        sources: &[VertexId],
        costs: &[f64],
        goal: VertexId,
    ) -> Vec<f64> {
        let n = offsets.len() - 1;
        let mut h = vec![f64::INFINITY; n];
        let mut open = OpenList::new(n);
        h[goal as usize] = 0.0;
        open.push_or_decrease(Key::new(0.0, 0.0, goal), true);
        while let Some(key) = open.pop() {
            let v = key.vertex() as usize;
            for i in offsets[v]..offsets[v + 1] {
                let (s, nd) = (sources[i] as usize, h[v] + costs[i]);
                if nd < h[s] {
                    let fresh = h[s] == f64::INFINITY;
                    h[s] = nd;
                    open.push_or_decrease(Key::new(nd, 0.0, s as VertexId), fresh);
                }
            }
        }
        h
    }

    #[test]
    fn buckets_give_the_heap_dijkstras_costs_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut buckets = Buckets::default();
        for round in 0..40 {
            let n = rng.random_range(2..400);
            let spread = if round % 2 == 0 { 1.5 } else { 30.0 };
            let mut offsets = vec![0usize];
            let (mut sources, mut costs) = (Vec::new(), Vec::new());
            for _ in 0..n {
                for _ in 0..rng.random_range(0..6) {
                    sources.push(rng.random_range(0..n) as VertexId);
                    costs.push(rng.random_range(0.3..0.3 * spread));
                }
                offsets.push(sources.len());
            }
            let least = costs.iter().copied().fold(f64::INFINITY, f64::min);
            let dearest = costs.iter().copied().fold(0.0, f64::max);
            let Some(width) = BucketWidth::of(least, dearest) else {
                continue;
            };
            let goal = rng.random_range(0..n) as VertexId;
            let entering = |v: usize| {
                (
                    &sources[offsets[v]..offsets[v + 1]],
                    &costs[offsets[v]..offsets[v + 1]],
                )
            };
            let mut h = vec![0.0; n];
            buckets.cost_to_goal(width, goal, &mut h, f64::INFINITY, entering);
            let expected = heap_costs(&offsets, &sources, &costs, goal);
            assert!(
                h.iter()
                    .zip(&expected)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "round {round}: bucket costs differ from the heap's"
            );
            // stopped halfway: the same costs below the stop, and at most the cost above it
            let mut finite: Vec<f64> = expected.iter().copied().filter(|c| c.is_finite()).collect();
            finite.sort_by(f64::total_cmp);
            let stop = finite[finite.len() / 2];
            buckets.cost_to_goal(width, goal, &mut h, stop, entering);
            for (v, (&a, &b)) in h.iter().zip(&expected).enumerate() {
                if b < stop {
                    assert_eq!(a.to_bits(), b.to_bits(), "round {round}, vertex {v}");
                } else {
                    assert!(
                        a == b || a == stop,
                        "round {round}, vertex {v}: {a} for {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn costs_that_suit_no_bucket_queue_are_refused() {
        assert_eq!(BucketWidth::of(0.0, 1.0), None);
        assert_eq!(BucketWidth::of(1.0, f64::INFINITY), None);
        assert_eq!(BucketWidth::of(1e-9, 1.0), None);
        assert!(BucketWidth::of(1.0, 10.0).is_some());
    }
}
