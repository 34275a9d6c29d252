//! Realistic random corrections for the solver tests: paths are random walks over the grid that
//! leave about one unit of length per step in the cells they cross (sometimes split over two
//! cells), with random motion-primitive times, oriented so that a random hidden weight vector
//! satisfies every row (so every sequence is feasible).
#![allow(dead_code)]

use std::collections::BTreeMap;

use learner::{Correction, PathFeatures, QpShape};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Times `t_l` of the 7 default primitives (straight, turns, ...).
pub const TIMES: [f64; 7] = [1.0, 1.1, 1.1, 1.4, 1.4, 2.0, 2.0];

/// A hidden user `x* = (w*, u*)` and a random source.
pub struct Scenario {
    pub shape: QpShape,
    pub w_star: Vec<f64>,
    pub u_star: Vec<f64>,
    pub rng: ChaCha8Rng,
    /// When set, every corrected path is a long detour from the presented one (many cells change
    /// at once, so large margins drive many of them to `w = 0`).
    pub detours_only: bool,
    /// When above 1, [`Scenario::informative`] returns the most violated of this many
    /// candidates (like a planner's optimum against a user's optimum: large violations).
    pub candidates: usize,
}

impl Scenario {
    /// `w*` uniform in `[0, 10]` (in blocks of random size, like the paper's neighbourhoods, or
    /// cell by cell), `u*` uniform in `[1, 5]`.
    pub fn new(shape: QpShape, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = shape.width * shape.height;
        let w_star = if rng.random_bool(0.5) {
            (0..n).map(|_| rng.random_range(0.0..10.0)).collect()
        } else {
            let b = rng.random_range(3..10usize);
            let bw = shape.width.div_ceil(b);
            let blocks: Vec<f64> = (0..bw * shape.height.div_ceil(b))
                .map(|_| rng.random_range(0.0..10.0))
                .collect();
            (0..n)
                .map(|j| blocks[(j / shape.width / b) * bw + (j % shape.width) / b])
                .collect()
        };
        let u_star = (0..shape.primitives)
            .map(|_| rng.random_range(1.0..5.0))
            .collect();
        Self {
            shape,
            w_star,
            u_star,
            rng,
            detours_only: false,
            candidates: 1,
        }
    }

    /// A random walk of `steps` moves from `start` (8-neighbour moves with momentum).
    pub fn walk(&mut self, start: (usize, usize), steps: usize) -> Vec<(usize, usize)> {
        let (w, h) = (self.shape.width as i64, self.shape.height as i64);
        let mut cells = vec![start];
        let (mut x, mut y) = (start.0 as i64, start.1 as i64);
        let mut dir = (1i64, 0i64);
        for _ in 0..steps {
            if self.rng.random_bool(0.35) {
                dir = (self.rng.random_range(-1..=1), self.rng.random_range(-1..=1));
                if dir == (0, 0) {
                    dir = (0, 1);
                }
            }
            let (nx, ny) = (x + dir.0, y + dir.1);
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                dir = (-dir.0, -dir.1);
                continue;
            }
            x = nx;
            y = ny;
            cells.push((x as usize, y as usize));
        }
        cells
    }

    /// Features of a walk: ~1.0 length (1.41 on diagonals) per step in the cell entered, split
    /// with the cell left for some moves; the primitive of each step follows from its turn
    /// angle (straight, ±45°, ±90°, sharper), time `t_l` times the step length. Features depend
    /// only on the cells, so parts shared by two walks cancel in `φ(Q) − φ(P)`.
    pub fn features(&mut self, cells: &[(usize, usize)]) -> PathFeatures {
        let width = self.shape.width;
        let mut env: BTreeMap<u32, f64> = BTreeMap::new();
        let mut motion = vec![0.0; self.shape.primitives];
        let mut prev_dir: Option<(i64, i64)> = None;
        for pair in cells.windows(2) {
            let a = (pair[0].1 * width + pair[0].0) as u32;
            let b = (pair[1].1 * width + pair[1].0) as u32;
            let dir = (
                pair[1].0 as i64 - pair[0].0 as i64,
                pair[1].1 as i64 - pair[0].1 as i64,
            );
            let diagonal = dir.0 != 0 && dir.1 != 0;
            let len = if diagonal {
                std::f64::consts::SQRT_2
            } else {
                1.0
            };
            let h = (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
            let h = h ^ (h >> 29);
            if h % 10 < 3 {
                let f = 0.2 + 0.6 * ((h >> 8) % 1000) as f64 / 1000.0;
                *env.entry(a).or_default() += f * len;
                *env.entry(b).or_default() += (1.0 - f) * len;
            } else {
                *env.entry(b).or_default() += len;
            }
            if !motion.is_empty() {
                let l = match prev_dir {
                    None => 0,
                    Some(p) => {
                        let cross = p.0 * dir.1 - p.1 * dir.0;
                        let dot = p.0 * dir.0 + p.1 * dir.1;
                        match (dot.signum(), cross.signum()) {
                            (1, 0) => 0,
                            (1, 1) => 1,
                            (1, -1) => 2,
                            (0, 1) => 3,
                            (0, -1) => 4,
                            (_, c) if c >= 0 => 5,
                            _ => 6,
                        }
                    }
                } % motion.len();
                motion[l] += TIMES[l % TIMES.len()] * len;
            }
            prev_dir = Some(dir);
        }
        PathFeatures {
            env: env.into_iter().collect(),
            motion,
        }
    }

    fn cost(&self, f: &PathFeatures) -> f64 {
        f.cost(&self.w_star, &self.u_star)
    }

    /// A correction with margin `eps` that the hidden user satisfies: `g·x* ≤ −eps`.
    pub fn correction(&mut self, eps: f64) -> Correction {
        loop {
            let start = (
                self.rng.random_range(0..self.shape.width),
                self.rng.random_range(0..self.shape.height),
            );
            let steps = self.rng.random_range(40..=120);
            let p_cells = self.walk(start, steps);
            let q_cells = if self.detours_only || self.rng.random_bool(0.5) {
                // detour: keep a prefix and a suffix of P, replace the middle
                let a = self.rng.random_range(0..p_cells.len() / 2);
                let b = self.rng.random_range(p_cells.len() / 2..p_cells.len());
                let detour_len = if self.detours_only {
                    self.rng.random_range(40..120)
                } else {
                    self.rng.random_range(5..60)
                };
                let mut q = p_cells[..=a].to_vec();
                q.extend(self.walk(p_cells[a], detour_len).into_iter().skip(1));
                q.extend_from_slice(&p_cells[b..]);
                q
            } else {
                let steps = self.rng.random_range(40..=120);
                self.walk(start, steps)
            };
            let p = self.features(&p_cells);
            let q = self.features(&q_cells);
            let diff = self.cost(&q) - self.cost(&p);
            if diff.abs() < eps * 1.01 {
                continue;
            }
            return if diff < 0.0 {
                Correction::new(p, q, eps)
            } else {
                Correction::new(q, p, eps)
            };
        }
    }

    /// A correction the hidden user satisfies but the current weights `(w, u)` violate (as when
    /// `P` is the planner's choice under `(w, u)` and `Q` the user's), if one is found in a few
    /// hundred tries; otherwise any satisfied one.
    pub fn informative(&mut self, eps: f64, w: &[f64], u: &[f64]) -> Correction {
        if self.candidates > 1 {
            let violation =
                |c: &Correction| c.corrected.cost(w, u) - c.presented.cost(w, u) + c.margin;
            let mut best = self.correction(eps);
            for _ in 1..self.candidates {
                let c = self.correction(eps);
                if violation(&c) > violation(&best) {
                    best = c;
                }
            }
            return best;
        }
        for _ in 0..500 {
            let c = self.correction(eps);
            if c.corrected.cost(w, u) - c.presented.cost(w, u) + c.margin > 0.0 {
                return c;
            }
        }
        self.correction(eps)
    }

    /// `len` corrections with margin `eps`, each violated at the prior weights `x = 1`.
    pub fn sequence(&mut self, len: usize, eps: f64) -> Vec<Correction> {
        let ones_w = vec![1.0; self.shape.width * self.shape.height];
        let ones_u = vec![1.0; self.shape.primitives];
        (0..len)
            .map(|_| self.informative(eps, &ones_w, &ones_u))
            .collect()
    }
}

/// Largest absolute difference between two weight vectors.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// Largest `g_k·x + ε_k` over the rows (≤ 0 when all hold).
pub fn worst_row(rows: &[Correction], w: &[f64], u: &[f64]) -> f64 {
    rows.iter()
        .map(|c| c.corrected.cost(w, u) - c.presented.cost(w, u) + c.margin)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The default 64 × 43 map with 7 primitives.
pub const DEFAULT: QpShape = QpShape {
    width: 64,
    height: 43,
    primitives: 7,
};
