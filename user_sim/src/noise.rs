//! The parameters of the noisy users (`--beta` of [`crate::BoltzmannUser`], `--p` of
//! [`crate::MistakenUser`]) and their checks.

use crate::error::UserError;

/// `β` of the Boltzmann user when `--beta` is not given.
pub const DEFAULT_BETA: f64 = 5.0;
/// Probability of a mistaken answer when `--p` is not given.
pub const DEFAULT_MISTAKE_P: f64 = 0.2;

/// The noise parameters of a simulated user; each kind reads only its own.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NoiseParams {
    /// Rationality `β > 0` of the Boltzmann user (small is noisy).
    pub beta: f64,
    /// Probability `p ∈ [0, 1]` that the mistaken user answers as the other person.
    pub p: f64,
}

impl Default for NoiseParams {
    fn default() -> Self {
        Self {
            beta: DEFAULT_BETA,
            p: DEFAULT_MISTAKE_P,
        }
    }
}

impl NoiseParams {
    /// Check both values; the error names the flag (`--beta`, `--p`) and what was expected.
    pub fn validate(&self) -> Result<(), UserError> {
        check_beta(self.beta)?;
        check_p(self.p)
    }
}

/// `β` must be a finite number `> 0`.
pub fn check_beta(beta: f64) -> Result<(), UserError> {
    if beta.is_finite() && beta > 0.0 {
        Ok(())
    } else {
        Err(UserError::Parameter(format!(
            "--beta {beta}: expected a finite number > 0 (small is noisy)"
        )))
    }
}

/// `p` must lie in `[0, 1]`.
pub fn check_p(p: f64) -> Result<(), UserError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(UserError::Parameter(format!(
            "--p {p}: expected a probability in [0, 1]"
        )))
    }
}
