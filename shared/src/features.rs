//! Path features: what the user's cost function (paper eq. 5) sees of a path, as every process
//! exchanges them.

use serde::{Deserialize, Serialize};

/// The features of a path (paper eq. 3 and 4): its length inside each cost-map cell `φ(P)`,
/// kept sparse, and the travel time it spends on each motion primitive `η(P)`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PathFeatures {
    /// `φ(P)`: `(cell index j, length of the path inside cell j)`, sorted by cell index,
    /// each cell at most once, every length positive.
    pub env: Vec<(u32, f64)>,
    /// `η(P)`: for each primitive `l`, `t_l` times the number of uses of `l` on the path.
    pub motion: Vec<f64>,
}

impl PathFeatures {
    /// Features of the empty path with `primitives` motion slots.
    pub fn empty(primitives: usize) -> Self {
        Self {
            env: Vec::new(),
            motion: vec![0.0; primitives],
        }
    }

    /// `C(P, w, u) = φ(P)·w + η(P)·u` (paper eq. 5).
    pub fn cost(&self, w: &[f64], u: &[f64]) -> f64 {
        let env: f64 = self.env.iter().map(|&(j, len)| w[j as usize] * len).sum();
        let motion: f64 = self.motion.iter().zip(u).map(|(t, u)| t * u).sum();
        env + motion
    }

    /// Total length of the path: `Σ_j φ_j(P)`.
    pub fn length(&self) -> f64 {
        self.env.iter().map(|&(_, len)| len).sum()
    }
}
