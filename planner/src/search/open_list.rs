//! The open list of A*: an indexed 4-ary min-heap that holds each vertex at most once and
//! lowers its key in place when a cheaper path to it is found (no stale entries to pop).

use crate::lattice::VertexId;

/// Marks a vertex that is not in the heap.
const ABSENT: u32 = u32::MAX;

/// A heap key: `f` and `g` as the bit patterns of non-negative `f64`s, which order like the
/// numbers. The best entry has the lowest `f`, then the highest `g`, then the lowest vertex id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Key {
    f: u64,
    g: u64,
    v: VertexId,
}

impl Key {
    pub(crate) fn new(f: f64, g: f64, v: VertexId) -> Self {
        // `+ 0.0` turns a −0.0 into +0.0, whose bits order correctly.
        Self {
            f: (f + 0.0).to_bits(),
            g: (g + 0.0).to_bits(),
            v,
        }
    }

    pub(crate) fn vertex(&self) -> VertexId {
        self.v
    }

    /// Whether `self` is to be expanded before `other`: `(f, −g, v)` in lexicographic order,
    /// computed without branches (which of two `f` is lower is a coin toss a branch predictor
    /// loses half the time).
    #[inline]
    fn before(&self, other: &Self) -> bool {
        let f_lt = self.f < other.f;
        let f_eq = self.f == other.f;
        let g_gt = self.g > other.g;
        let g_eq = self.g == other.g;
        let v_lt = self.v < other.v;
        f_lt | (f_eq & (g_gt | (g_eq & v_lt)))
    }
}

/// The open list over the vertices `0..n`.
#[derive(Debug, Clone)]
pub(crate) struct OpenList {
    heap: Vec<Key>,
    /// Position of each vertex in `heap`, or [`ABSENT`]; valid only for vertices pushed since
    /// the last [`OpenList::clear`] (the planner's generation stamps say which those are).
    pos: Vec<u32>,
}

impl OpenList {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            heap: Vec::new(),
            pos: vec![ABSENT; n],
        }
    }

    /// Empty the heap for a new search.
    pub(crate) fn clear(&mut self) {
        self.heap.clear();
    }

    /// Insert a vertex touched for the first time in this search, or lower the key of one still
    /// in the heap, or re-insert one already expanded (possible only through rounding).
    /// `fresh` says the vertex was not touched before in this search.
    #[inline]
    pub(crate) fn push_or_decrease(&mut self, key: Key, fresh: bool) {
        let v = key.v as usize;
        let at = self.pos[v];
        if fresh || at == ABSENT {
            self.heap.push(key);
            let i = self.heap.len() - 1;
            self.pos[v] = i as u32;
            self.sift_up(i);
        } else {
            let i = at as usize;
            self.heap[i] = key;
            self.sift_up(i);
        }
    }

    /// Remove and return the best entry.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<Key> {
        let top = *self.heap.first()?;
        let last = self.heap.pop()?;
        self.pos[top.v as usize] = ABSENT;
        if !self.heap.is_empty() {
            self.heap[0] = last;
            self.pos[last.v as usize] = 0;
            self.sift_down(0);
        }
        Some(top)
    }

    fn sift_up(&mut self, mut i: usize) {
        let key = self.heap[i];
        while i > 0 {
            let parent = (i - 1) / 4;
            let p = self.heap[parent];
            if !key.before(&p) {
                break;
            }
            self.heap[i] = p;
            self.pos[p.v as usize] = i as u32;
            i = parent;
        }
        self.heap[i] = key;
        self.pos[key.v as usize] = i as u32;
    }

    fn sift_down(&mut self, mut i: usize) {
        let key = self.heap[i];
        let n = self.heap.len();
        loop {
            let first = 4 * i + 1;
            if first >= n {
                break;
            }
            let mut best = first;
            for c in first + 1..(first + 4).min(n) {
                // a select, not a branch
                best = if self.heap[c].before(&self.heap[best]) {
                    c
                } else {
                    best
                };
            }
            if !self.heap[best].before(&key) {
                break;
            }
            self.heap[i] = self.heap[best];
            self.pos[self.heap[i].v as usize] = i as u32;
            i = best;
        }
        self.heap[i] = key;
        self.pos[key.v as usize] = i as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn pops_in_key_order_with_decreases() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let n = 500;
        let mut open = OpenList::new(n);
        let mut best = vec![f64::INFINITY; n];
        let mut touched = vec![false; n];
        for _ in 0..3000 {
            let v = rng.random_range(0..n);
            let f = rng.random_range(0.0..100.0);
            if f < best[v] {
                open.push_or_decrease(Key::new(f, 0.0, v as u32), !touched[v]);
                touched[v] = true;
                best[v] = f;
            }
        }
        let mut last = -1.0;
        let mut popped = 0;
        while let Some(k) = open.pop() {
            let f = f64::from_bits(k.f);
            assert!(f >= last, "out of order: {f} after {last}");
            assert_eq!(
                f,
                best[k.vertex() as usize],
                "a vertex popped with a stale key"
            );
            last = f;
            popped += 1;
        }
        assert_eq!(popped, touched.iter().filter(|&&t| t).count());
    }
}
