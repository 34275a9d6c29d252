//! The constraint library: rectangular penalty and reward areas a simulated user's hidden cell
//! weights `w*` are made of (paper §IV, DESIGN §5).
//!
//! # Generation
//! [`ConstraintLibrary::generate`] places `count` (60 by default) axis-aligned rectangles of
//! [`MIN_SIDE`] to [`MAX_SIDE`] cells a side, reproducibly from a seed (ChaCha8):
//! - **Mix**: areas alternate penalty, reward, penalty, …: half penalties (rounded up), half
//!   rewards. Penalty weights are uniform in [[`PENALTY_MIN`], [`W_MAX`]] = [2, 10], reward
//!   weights uniform in [[`REWARD_MIN`], [`REWARD_MAX`]] = [0.1, 0.5].
//! - **Clearance**: [`clearance`] is a breadth-first distance transform: the chessboard
//!   (8-neighbour) distance from a cell to the nearest obstacle cell or to the outside of the map
//!   (the map's edge is a wall too); obstacle cells have clearance 0, free cells next to an
//!   obstacle 1.
//! - **Openness**: [`openness`] is the largest clearance within [`OPENNESS_RADIUS`] (2) cells of a
//!   free cell, about half the width of the free space it lies in. A cell in a 1- or 2-cell-wide
//!   gap has openness 1; a cell hugging a wall in an open plaza does not count as narrow, because a
//!   cell of higher clearance lies close by.
//! - **Placement rule**: a centre cell is sampled among free cells with probability proportional
//!   to `o⁻²` for a penalty and `o²` for a reward (`o` = openness), times [`CROWDING`] (0.1) for
//!   every area already placed over the cell, so that areas spread over different passages and
//!   plazas rather than piling up. Side lengths are uniform in 2..=8 (at most the map's size); the
//!   rectangle is centred on the sampled cell (its centre cell, [`Area::centre`], is the sampled
//!   one), shifted inward where it would leave the map. It is kept when its centre cell is free and
//!   at least [`MIN_FREE_SHARE`] (half) of its cells are free; otherwise new sides are drawn (up to
//!   [`SIZE_TRIES`] times), then a new centre.
//!
//! # A trial's hidden cell weights
//! [`ConstraintLibrary::draw`] draws a trial's areas (25 by default) without replacement, in a
//! random order; [`hidden_cell_weights`] paints them over a map of ones in that order, so where
//! areas overlap the one drawn later wins.

use std::collections::VecDeque;

use planner::CostMap;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::UserError;

/// Areas in a constraint library by default (paper §IV).
pub const LIBRARY_SIZE: usize = 60;
/// Areas drawn per trial by default (paper §IV).
pub const TRIAL_AREAS: usize = 25;
/// Largest cell weight `w^max` (paper §II); also the heaviest penalty.
pub const W_MAX: f64 = 10.0;
/// Lightest penalty weight.
pub const PENALTY_MIN: f64 = 2.0;
/// Lowest reward weight.
pub const REWARD_MIN: f64 = 0.1;
/// Highest reward weight.
pub const REWARD_MAX: f64 = 0.5;
/// Shortest side of an area, in cells.
pub const MIN_SIDE: usize = 2;
/// Longest side of an area, in cells.
pub const MAX_SIDE: usize = 8;
/// Least share of an area's cells that must be free.
pub const MIN_FREE_SHARE: f64 = 0.5;
/// Radius (chessboard) of the window [`openness`] looks at.
pub const OPENNESS_RADIUS: usize = 2;
/// Factor by which each area already placed over a cell lowers its chance to be a centre again.
pub const CROWDING: f64 = 0.1;
/// Side-length draws per sampled centre before another centre is sampled.
pub const SIZE_TRIES: usize = 20;
/// Centre samples per area before generation gives up.
const CENTRE_TRIES: usize = 2000;

/// Whether an area penalises or rewards robot traffic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AreaKind {
    /// Weight in [2, `w_max`]: the user wants the robot to keep away.
    Penalty,
    /// Weight in [0.1, 0.5]: the user wants the robot to go there.
    Reward,
}

/// A rectangular area of equal cell weight: columns `col..col + width`, rows `row..row + height`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Area {
    /// Leftmost column.
    pub col: usize,
    /// Top row.
    pub row: usize,
    /// Columns covered.
    pub width: usize,
    /// Rows covered.
    pub height: usize,
    /// The weight of every cell it covers.
    pub weight: f64,
    /// Penalty or reward.
    pub kind: AreaKind,
}

impl Area {
    /// Whether the area covers cell `(col, row)`.
    pub fn contains(&self, col: usize, row: usize) -> bool {
        col >= self.col
            && col < self.col + self.width
            && row >= self.row
            && row < self.row + self.height
    }

    /// The centre cell `(col + (width − 1) / 2, row + (height − 1) / 2)` (integer division).
    pub fn centre(&self) -> (usize, usize) {
        (
            self.col + (self.width - 1) / 2,
            self.row + (self.height - 1) / 2,
        )
    }

    /// Indices `row * W + col` of the cells it covers on `map`, clipped to the map.
    pub fn cells(&self, map: &CostMap) -> Vec<usize> {
        let (w, h) = (map.width(), map.height());
        let cols = self.col.min(w)..(self.col.saturating_add(self.width)).min(w);
        let rows = self.row.min(h)..(self.row.saturating_add(self.height)).min(h);
        rows.flat_map(|r| cols.clone().map(move |c| r * w + c))
            .collect()
    }

    /// Share of its cells (on the map) that are free; 0 for an area off the map.
    pub fn free_share(&self, map: &CostMap) -> f64 {
        let cells = self.cells(map);
        if cells.is_empty() {
            return 0.0;
        }
        let free = cells.iter().filter(|&&j| !map.is_obstacle(j)).count();
        free as f64 / cells.len() as f64
    }
}

/// Clearance of every cell: the chessboard distance to the nearest obstacle cell or to the
/// outside of the map, by breadth-first search (0 on obstacles, 1 next to one), `row * W + col`.
pub fn clearance(map: &CostMap) -> Vec<u32> {
    let (w, h) = (map.width(), map.height());
    let mut dist = vec![u32::MAX; w * h];
    let mut queue = VecDeque::new();
    for row in 0..h {
        for col in 0..w {
            let j = row * w + col;
            if map.is_obstacle(j) {
                dist[j] = 0;
                queue.push_back(j);
            } else if row == 0 || col == 0 || row + 1 == h || col + 1 == w {
                // The ring of cells outside the map is a wall at distance 1.
                dist[j] = 1;
            }
        }
    }
    // Seed the edge cells after the obstacles so the queue stays ordered by distance.
    queue.extend((0..w * h).filter(|&j| dist[j] == 1));
    while let Some(j) = queue.pop_front() {
        let (col, row) = ((j % w) as i64, (j / w) as i64);
        for dr in -1..=1 {
            for dc in -1..=1 {
                let (c, r) = (col + dc, row + dr);
                if (dr == 0 && dc == 0) || !map.contains(c, r) {
                    continue;
                }
                let k = r as usize * w + c as usize;
                if dist[k] == u32::MAX {
                    dist[k] = dist[j] + 1;
                    queue.push_back(k);
                }
            }
        }
    }
    dist
}

/// Openness of every cell: the largest [`clearance`] within [`OPENNESS_RADIUS`] cells
/// (chessboard) of a free cell; 0 on obstacles.
pub fn openness(map: &CostMap, clearance: &[u32]) -> Vec<u32> {
    let (w, h) = (map.width(), map.height());
    let r = OPENNESS_RADIUS;
    let mut out = vec![0; w * h];
    for row in 0..h {
        for col in 0..w {
            let j = row * w + col;
            if map.is_obstacle(j) {
                continue;
            }
            let mut best = 0;
            for rr in row.saturating_sub(r)..(row + r + 1).min(h) {
                for cc in col.saturating_sub(r)..(col + r + 1).min(w) {
                    best = best.max(clearance[rr * w + cc]);
                }
            }
            out[j] = best;
        }
    }
    out
}

/// A set of candidate areas generated from a map and a seed; trials draw from it.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintLibrary {
    areas: Vec<Area>,
    seed: u64,
}

impl ConstraintLibrary {
    /// Generate `count` areas on `map` from `seed` by the rules written at the top of `user_sim/src/constraints.rs` (DESIGN §5).
    pub fn generate(map: &CostMap, seed: u64, count: usize) -> Result<Self, UserError> {
        let (w, h) = (map.width(), map.height());
        if w < MIN_SIDE || h < MIN_SIDE {
            return Err(UserError::Library(format!(
                "the map is {w} × {h} cells: expected at least {MIN_SIDE} × {MIN_SIDE} to fit an area"
            )));
        }
        if map.free_cells() == 0 {
            return Err(UserError::Library(
                "the map has no free cells: expected some free space to place areas over".into(),
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let clear = clearance(map);
        let open = openness(map, &clear);
        let mut crowd = vec![1.0f64; w * h];
        let mut areas = Vec::with_capacity(count);
        for i in 0..count {
            let kind = if i % 2 == 0 {
                AreaKind::Penalty
            } else {
                AreaKind::Reward
            };
            let preference: Vec<f64> = open
                .iter()
                .zip(&crowd)
                .map(|(&o, &c)| {
                    if o == 0 {
                        0.0
                    } else {
                        let o = o as f64;
                        c * match kind {
                            AreaKind::Penalty => 1.0 / (o * o),
                            AreaKind::Reward => o * o,
                        }
                    }
                })
                .collect();
            let mut rect = place(map, &preference, &mut rng).ok_or_else(|| {
                UserError::Library(format!(
                    "could not place area {} of {count}: no rectangle of {MIN_SIDE} to {MAX_SIDE} cells a side with a free centre and at least {:.0} % free cells after {CENTRE_TRIES} tries",
                    i + 1,
                    100.0 * MIN_FREE_SHARE
                ))
            })?;
            rect.kind = kind;
            rect.weight = match kind {
                AreaKind::Penalty => rng.random_range(PENALTY_MIN..=W_MAX),
                AreaKind::Reward => rng.random_range(REWARD_MIN..=REWARD_MAX),
            };
            for j in rect.cells(map) {
                crowd[j] *= CROWDING;
            }
            areas.push(rect);
        }
        Ok(Self { areas, seed })
    }

    /// A library from given areas (for hand-made preferences and tests).
    pub fn from_areas(areas: Vec<Area>) -> Self {
        Self { areas, seed: 0 }
    }

    /// All areas, in generation order.
    pub fn areas(&self) -> &[Area] {
        &self.areas
    }

    /// Number of areas.
    pub fn len(&self) -> usize {
        self.areas.len()
    }

    /// Whether the library has no areas.
    pub fn is_empty(&self) -> bool {
        self.areas.is_empty()
    }

    /// The seed it was generated from (0 for [`ConstraintLibrary::from_areas`]).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Draw `count` distinct areas in a random order (a partial Fisher–Yates shuffle); pass them
    /// to [`hidden_cell_weights`] in this order.
    pub fn draw<R: Rng + ?Sized>(&self, count: usize, rng: &mut R) -> Result<Vec<Area>, UserError> {
        let n = self.areas.len();
        if count > n {
            return Err(UserError::Draw {
                requested: count,
                available: n,
            });
        }
        let mut index: Vec<usize> = (0..n).collect();
        for i in 0..count {
            let k = rng.random_range(i..n);
            index.swap(i, k);
        }
        Ok(index[..count].iter().map(|&i| self.areas[i]).collect())
    }
}

/// Sample one rectangle (kind and weight left for the caller) with centre probability ∝
/// `preference`, or `None` when no acceptable rectangle was found.
fn place(map: &CostMap, preference: &[f64], rng: &mut ChaCha8Rng) -> Option<Area> {
    let (w, h) = (map.width(), map.height());
    let total: f64 = preference.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        return None;
    }
    let (max_w, max_h) = (MAX_SIDE.min(w), MAX_SIDE.min(h));
    for _ in 0..CENTRE_TRIES {
        let mut x = rng.random::<f64>() * total;
        let mut centre = None;
        for (j, &p) in preference.iter().enumerate() {
            if p > 0.0 {
                centre = Some(j);
                if x < p {
                    break;
                }
                x -= p;
            }
        }
        let j = centre?;
        let (cc, cr) = (j % w, j / w);
        for _ in 0..SIZE_TRIES {
            let width = rng.random_range(MIN_SIDE..=max_w);
            let height = rng.random_range(MIN_SIDE..=max_h);
            let col = cc.saturating_sub((width - 1) / 2).min(w - width);
            let row = cr.saturating_sub((height - 1) / 2).min(h - height);
            let area = Area {
                col,
                row,
                width,
                height,
                weight: 1.0,
                kind: AreaKind::Penalty,
            };
            let (ac, ar) = area.centre();
            if map.is_obstacle(map.index(ac, ar)) {
                continue;
            }
            if area.free_share(map) >= MIN_FREE_SHARE {
                return Some(area);
            }
        }
    }
    None
}

/// A trial's hidden cell weights `w*`: 1 outside every area; each area's weight over the cells it
/// covers, painted in the order given, so where areas overlap the later one wins. Parts of areas
/// off the map are ignored.
pub fn hidden_cell_weights(map: &CostMap, areas: &[Area]) -> Vec<f64> {
    let mut w = vec![1.0; map.cells()];
    for a in areas {
        for j in a.cells(map) {
            w[j] = a.weight;
        }
    }
    w
}
