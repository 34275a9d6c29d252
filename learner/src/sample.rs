//! Weight vectors drawn from the set of weights consistent with the corrections, for the active
//! selection of what to show (`SAMPLE`): perturb-and-MAP.
//!
//! The QP's objective `g(d) = ½ dᵀHd` (eq. 12 in `d = x − 1`) read as an energy is the Gaussian
//! prior `N(0, H⁻¹)`; the corrections' rows (eq. 10, 11) and the bounds cut it to the consistent
//! set. One sample draws `d₀ ~ N(0, σ² H⁻¹)` (one dense backward solve with the factor the dual
//! solver keeps: `d₀_w = σ Pᵀ L⁻ᵀ ξ`, `d₀_u = σ ξ' / √2`) and solves the QP with the random
//! linear term `−(Hd₀)ᵀd` added, i.e. projects `d₀` onto the consistent set in the `H`-norm
//! (`DualActiveSet::solve_centred`, one dual active-set solve). Samples are independent, so
//! there is nothing to mix: unlike a hit-and-run walk started at the QP's answer, they spread as
//! far as the constraints let the prior spread. The diagnostic of that is [`SampleSet::spread`]
//! against [`SampleSet::prior_spread`].
//!
//! The sampler keeps the corrections as hard constraints of its own dual solver, whatever the
//! learner's method: it is built at the first request and brought up to the corrections at
//! every request after. A set of corrections no weights satisfy has no samples (`Infeasible`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::dual::DualActiveSet;
use crate::tying::MotionTying;
use crate::{Correction, LearnError, QpShape, WeightUpdate};

/// The perturbation's scale `σ` when none is given: the prior of eq. (12) itself.
pub const DEFAULT_SAMPLE_SCALE: f64 = 1.0;

/// The most samples one request may ask for.
pub const MAX_SAMPLES: usize = 1024;

/// Samples of the consistent set, and how widely they spread.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSet {
    /// Cell weights of each sample, sample-major (`drawn × cells`).
    pub w: Vec<f64>,
    /// Motion weights of each sample (`drawn × primitives`).
    pub u: Vec<f64>,
    /// Samples drawn.
    pub drawn: usize,
    /// Perturbed solves that failed (left out of the set).
    pub failed: usize,
    /// The mixing diagnostic: mean over the cells the corrections touch (all cells before the
    /// first correction) of the standard deviation of `w_j` across the samples.
    pub spread: f64,
    /// The same of the unconstrained draws `1 + d₀_w`: what the spread would be if no
    /// constraint bound (a spread near it: the samples cover the set; near 0: a local cloud).
    pub prior_spread: f64,
}

/// Draws samples of the weights consistent with the corrections (see the module documentation).
#[derive(Debug)]
pub struct Sampler {
    shape: QpShape,
    lambda: f64,
    rows: Vec<Correction>,
    /// Built at the first request; holds the first `synced` rows.
    dual: Option<DualActiveSet>,
    synced: usize,
    /// Motion weights tied by this (`shape` is then the tied problem's): rows are kept tied,
    /// samples spread back over the classes.
    tying: Option<MotionTying>,
}

/// A standard normal draw (Box–Muller); it takes two 64-bit words of the stream.
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let a: f64 = 1.0 - rng.random::<f64>();
    let b: f64 = rng.random::<f64>();
    (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
}

/// One sample's unconstrained draw for `n` cells and `m` motions: `ξ` (`n` normals of scale
/// `σ`, for `d₀_w = Pᵀ L⁻ᵀ ξ`) and `d₀_u` (`m` of scale `σ / √2`).
fn draw(rng: &mut ChaCha8Rng, n: usize, m: usize, scale: f64) -> (Vec<f64>, Vec<f64>) {
    let xi = (0..n).map(|_| scale * normal(rng)).collect();
    let d0u = (0..m)
        .map(|_| scale * normal(rng) / std::f64::consts::SQRT_2)
        .collect();
    (xi, d0u)
}

/// The 32-bit words of the stream one [`draw`] takes: two 64-bit words per normal.
fn words_per_sample(n: usize, m: usize) -> u128 {
    4 * (n + m) as u128
}

/// Mean over `cells` of the standard deviation of `x_j` across the `count` vectors of `x`
/// (`count × n`, vector-major).
fn mean_std(x: &[f64], n: usize, count: usize, cells: &[usize]) -> f64 {
    if count < 2 || cells.is_empty() {
        return 0.0;
    }
    let total: f64 = cells
        .iter()
        .map(|&j| {
            let mean = (0..count).map(|s| x[s * n + j]).sum::<f64>() / count as f64;
            let var = (0..count)
                .map(|s| (x[s * n + j] - mean).powi(2))
                .sum::<f64>()
                / (count - 1) as f64;
            var.sqrt()
        })
        .sum();
    total / cells.len() as f64
}

impl Sampler {
    /// A sampler for a map of `shape` and smoothing weight `λ` (eq. 12); nothing is factored
    /// until the first [`Sampler::sample`].
    pub fn new(shape: QpShape, lambda: f64) -> Self {
        Self {
            shape,
            lambda,
            rows: Vec::new(),
            dual: None,
            synced: 0,
            tying: None,
        }
    }

    /// A sampler of the weights consistent with the corrections on motion weights tied by
    /// `tying` (the learner's [`crate::new_update_tied`]); `None` changes nothing.
    pub fn with_tying(mut self, tying: Option<MotionTying>) -> Self {
        if let Some(t) = &tying {
            self.shape = t.tied_shape(self.shape);
        }
        self.tying = tying;
        self
    }

    /// The row a correction is kept as: itself, or tied. The learner took the correction, so
    /// its motion features fit the tying; one that does not is left out, as the learner left
    /// it out.
    fn row(&self, c: &Correction) -> Option<Correction> {
        match &self.tying {
            None => Some(c.clone()),
            Some(t) => {
                let row = t.tie(c);
                debug_assert!(row.is_ok(), "a correction the learner took fits its tying");
                row.ok()
            }
        }
    }

    /// Add a correction the learner learned from.
    pub fn push(&mut self, c: &Correction) {
        if let Some(row) = self.row(c) {
            self.rows.push(row);
        }
    }

    /// Forget every correction and keep these (the learner was reset to them).
    pub fn reset(&mut self, rows: &[Correction]) {
        self.rows = rows.iter().filter_map(|c| self.row(c)).collect();
        self.dual = None;
        self.synced = 0;
    }

    /// The dual solver, holding every correction.
    fn synced_dual(&mut self) -> Result<&mut DualActiveSet, LearnError> {
        let built = match self.dual.take() {
            Some(d) => d,
            None => {
                self.synced = 0;
                DualActiveSet::new(self.shape, self.lambda)?
            }
        };
        let dual = self.dual.insert(built);
        if self.synced < self.rows.len() {
            if self.synced == 0 {
                dual.reset(&self.rows)?;
            } else {
                for c in &self.rows[self.synced..] {
                    dual.push(c)?;
                }
            }
            self.synced = self.rows.len();
        }
        Ok(dual)
    }

    /// Draw `count` samples from `seed` with perturbation scale `σ = scale`.
    pub fn sample(&mut self, count: usize, seed: u64, scale: f64) -> Result<SampleSet, LearnError> {
        let mut cells: Vec<usize> = self
            .rows
            .iter()
            .flat_map(|c| c.presented.env.iter().chain(&c.corrected.env))
            .map(|&(j, _)| j as usize)
            .collect();
        cells.sort_unstable();
        cells.dedup();
        let dual = self.synced_dual()?;
        let shape = dual.shape();
        let (n, m) = (shape.cells(), shape.primitives);
        if cells.is_empty() {
            cells = (0..n).collect();
        }
        // The draws of the one rng in order, sample after sample, each solved by itself: sample
        // `i` starts at its own place in the stream (every normal takes two 64-bit words, four
        // of the stream's 32-bit words), so samples are drawn and solved in parallel and are
        // the same as one after the other.
        let dual: &DualActiveSet = dual;
        let solved: Vec<Result<_, LearnError>> = (0..count)
            .into_par_iter()
            .map(|i| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_word_pos(i as u128 * words_per_sample(n, m));
                let (xi, d0u) = draw(&mut rng, n, m, scale);
                let d0w = dual.gaussian_w(xi)?;
                let prior: Vec<f64> = d0w.iter().map(|d| 1.0 + d).collect();
                Ok((prior, dual.solve_centred(d0w, d0u)))
            })
            .collect();
        let (mut w, mut u, mut prior) = (Vec::new(), Vec::new(), Vec::new());
        let (mut drawn, mut failed) = (0, 0);
        for one in solved {
            let (p, result) = one?;
            prior.extend(p);
            match result {
                Ok((ws, us)) => {
                    w.extend(ws);
                    match &self.tying {
                        None => u.extend(us),
                        Some(t) => u.extend(t.untie(&us)),
                    }
                    drawn += 1;
                }
                Err(e) => {
                    tracing::debug!("a perturbed solve failed: {e}");
                    failed += 1;
                }
            }
        }
        Ok(SampleSet {
            spread: mean_std(&w, n, drawn, &cells),
            prior_spread: mean_std(&prior, n, count, &cells),
            w,
            u,
            drawn,
            failed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::PathFeatures;

    fn shape() -> QpShape {
        QpShape {
            width: 6,
            height: 4,
            primitives: 2,
        }
    }

    fn correction() -> Correction {
        // Q goes through cells 0..6, P through 18..24: Q must become cheaper by ε = 3.
        Correction::new(
            PathFeatures {
                env: (18..24).map(|j| (j, 1.0)).collect(),
                motion: vec![6.0, 0.0],
            },
            PathFeatures {
                env: (0..6).map(|j| (j, 1.0)).collect(),
                motion: vec![6.0, 0.0],
            },
            3.0,
        )
    }

    #[test]
    fn samples_satisfy_every_correction_and_bound_and_spread() {
        let mut s = Sampler::new(shape(), 0.5);
        let c = correction();
        s.push(&c);
        let set = s.sample(40, 7, DEFAULT_SAMPLE_SCALE).unwrap();
        assert_eq!((set.drawn, set.failed), (40, 0));
        let (n, m) = (24, 2);
        let row = crate::problem::ConstraintRow::new(&shape(), &c, 0).unwrap();
        for k in 0..set.drawn {
            let w = &set.w[k * n..(k + 1) * n];
            let u = &set.u[k * m..(k + 1) * m];
            assert!(w.iter().all(|&x| x >= 0.0) && u.iter().all(|&x| x >= 1.0));
            assert!(
                row.violation(w, u) <= 1e-8,
                "sample {k} violates the correction"
            );
        }
        // Independent draws: they differ from each other and spread, though less than the prior.
        assert!(set.w[..n] != set.w[n..2 * n]);
        assert!(
            set.spread > 0.05 && set.spread <= set.prior_spread + 1e-12,
            "{set:?}"
        );
        // Seeded: the same seed gives the same samples, another seed others.
        assert_eq!(s.sample(40, 7, 1.0).unwrap(), set);
        // solved in parallel, drawn in order: the first 5 of 40 are the 5 of a request of 5
        let five = s.sample(5, 7, 1.0).unwrap();
        assert_eq!(
            (&five.w[..], &five.u[..]),
            (&set.w[..5 * n], &set.u[..5 * m])
        );
        assert_ne!(s.sample(40, 8, 1.0).unwrap().w, set.w);
    }

    #[test]
    fn each_sample_draws_where_the_one_before_it_stopped() {
        let (n, m) = (37, 3);
        let mut one = ChaCha8Rng::seed_from_u64(9);
        for i in 0..4u128 {
            let in_order = draw(&mut one, n, m, 0.7);
            let mut own = ChaCha8Rng::seed_from_u64(9);
            own.set_word_pos(i * words_per_sample(n, m));
            assert_eq!(draw(&mut own, n, m, 0.7), in_order, "sample {i}");
            assert_eq!(one.get_word_pos(), (i + 1) * words_per_sample(n, m));
        }
    }

    #[test]
    fn a_centre_of_zero_is_the_qp_itself() {
        let mut dual = DualActiveSet::new(shape(), 0.5).unwrap();
        let up = dual.push(&correction()).unwrap();
        let (w, u) = dual.solve_centred(vec![0.0; 24], vec![0.0; 2]).unwrap();
        let gap = w
            .iter()
            .zip(&up.w)
            .chain(u.iter().zip(&up.u))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(gap < 1e-12, "{gap}");
        // and the learner's own answer is left as it was
        assert_eq!(dual.weights().0, &up.w[..]);
    }

    #[test]
    fn the_sampler_follows_the_corrections_and_a_reset() {
        let mut s = Sampler::new(shape(), 0.5);
        let before = s.sample(5, 1, 1.0).unwrap();
        assert_eq!(before.drawn, 5);
        s.push(&correction());
        let after = s.sample(5, 1, 1.0).unwrap();
        let row = crate::problem::ConstraintRow::new(&shape(), &correction(), 0).unwrap();
        assert!(row.violation(&after.w[..24], &after.u[..2]) <= 1e-8);
        assert!(row.violation(&before.w[..24], &before.u[..2]) > 0.0);
        s.reset(&[]);
        assert_eq!(s.sample(5, 1, 1.0).unwrap(), before);
    }
}
