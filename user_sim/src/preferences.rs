//! A simulated user's hidden preferences `(w*, u*)` (paper §II, DESIGN §5).
//!
//! The weights stay inside this value: its fields are private, its `Debug` output shows only
//! the sizes, and the users and the scorer of this crate read them without handing them out.
//! What leaves the user process are paths and relative errors.

use std::fmt;
use std::path::Path;

use planner::{CostMap, PathFeatures};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::constraints::{hidden_cell_weights, Area, ConstraintLibrary};
use crate::error::UserError;
use crate::{grid, masks};

/// Hidden cell weights `w*` (one per cost-map cell, `≥ 0`) and motion weights `u*` (one per
/// primitive, `≥ 1`), all finite.
#[derive(Clone, PartialEq)]
pub struct HiddenPreferences {
    w: Vec<f64>,
    u: Vec<f64>,
}

impl fmt::Debug for HiddenPreferences {
    /// Sizes only, so that logs never show the hidden weights.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("HiddenPreferences")
            .field("cells", &self.w.len())
            .field("primitives", &self.u.len())
            .finish_non_exhaustive()
    }
}

impl HiddenPreferences {
    /// Preferences from given weights: every `w_j` finite and `≥ 0`, every `u_l` finite and `≥ 1`
    /// (paper §II), neither vector empty.
    pub fn new(w: Vec<f64>, u: Vec<f64>) -> Result<Self, UserError> {
        if w.is_empty() || u.is_empty() {
            return Err(UserError::Weights(format!(
                "hidden weights with {} cell and {} motion entries: expected at least one of each",
                w.len(),
                u.len()
            )));
        }
        if let Some(j) = w.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(UserError::Weights(format!(
                "hidden cell weight w*[{j}] = {}: expected a finite number ≥ 0",
                w[j]
            )));
        }
        if let Some(l) = u.iter().position(|x| !(x.is_finite() && *x >= 1.0)) {
            return Err(UserError::Weights(format!(
                "hidden motion weight u*[{l}] = {}: expected a finite number ≥ 1",
                u[l]
            )));
        }
        Ok(Self { w, u })
    }

    /// `w*` from areas painted over a map of ones in the order given
    /// ([`hidden_cell_weights`]), with motion weights `u`.
    pub fn from_areas(map: &CostMap, areas: &[Area], u: Vec<f64>) -> Result<Self, UserError> {
        Self::new(hidden_cell_weights(map, areas), u)
    }

    /// A trial's preferences: `count` areas drawn from `library` by a ChaCha8 generator seeded
    /// with `seed` ([`ConstraintLibrary::draw`]), with motion weights `u`.
    pub fn from_library(
        map: &CostMap,
        library: &ConstraintLibrary,
        count: usize,
        seed: u64,
        u: Vec<f64>,
    ) -> Result<Self, UserError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let areas = library.draw(count, &mut rng)?;
        Self::from_areas(map, &areas, u)
    }

    /// `w*` from a weight grid file for `map` (format in `crate::grid`), with motion weights `u`.
    pub fn from_grid_file(path: &Path, map: &CostMap, u: Vec<f64>) -> Result<Self, UserError> {
        let w = grid::read_grid_file(path, map.width(), map.height())?;
        Self::new(w, u)
    }

    /// `w*` from ROS masks of the map that `map` was downsampled from by `factor` (mapping in
    /// `crate::masks`: keepout → weight 10 where a cell is mostly keep-out, speed zones → mild
    /// penalties `1 + 3 s̄`), with motion weights `u`.
    pub fn from_ros_masks(
        map: &CostMap,
        factor: usize,
        keepout: Option<&Path>,
        speed: Option<&Path>,
        u: Vec<f64>,
    ) -> Result<Self, UserError> {
        let w = masks::mask_weights(map, factor, keepout, speed)?;
        Self::new(w, u)
    }

    /// `w*`, one weight per cell.
    pub fn w(&self) -> &[f64] {
        &self.w
    }

    /// `u*`, one weight per primitive.
    pub fn u(&self) -> &[f64] {
        &self.u
    }

    /// `C(P, w*, u*) = φ(P)·w* + η(P)·u*` (paper eq. 5).
    pub fn cost(&self, features: &PathFeatures) -> f64 {
        features.cost(&self.w, &self.u)
    }

    /// Check that the weights fit a lattice of `cells` cells and `primitives` primitives.
    pub fn check_sizes(&self, cells: usize, primitives: usize) -> Result<(), UserError> {
        if self.w.len() != cells {
            return Err(UserError::Length {
                what: "the hidden cell weight vector w*".into(),
                got: self.w.len(),
                expected: cells,
            });
        }
        if self.u.len() != primitives {
            return Err(UserError::Length {
                what: "the hidden motion weight vector u*".into(),
                got: self.u.len(),
                expected: primitives,
            });
        }
        Ok(())
    }
}
