//! Soft correction rows (`--slack C`): each correction's inequality gets a slack `ξ_k ≥ 0` and
//! the objective pays `C · Σ_k ξ_k` (a hinge loss; the soft margin of max-margin planning):
//!
//! ```text
//! minimise   g(w, u) + C Σ_k ξ_k                                            (eq. 12 + hinge)
//! subject to (φ(Q^k) − φ(P^k))·w + (η(Q^k) − η(P^k))·u ≤ −ε_k + ξ_k,  ξ_k ≥ 0   (eq. 11, soft)
//!            w ≥ 0, u ≥ 1
//! ```
//!
//! In the dual this only caps every correction row's multiplier, `0 ≤ μ_k ≤ C`; a row whose
//! multiplier is at `C` is violated by `ξ_k = g_k·x + ε_k ≥ 0`. The problem is always feasible
//! (`ξ` absorbs any contradiction). Without slack ([`Slack::Hard`]) it is the paper's QP.

use crate::LearnError;

/// Whether the correction rows are the paper's hard constraints or soft ones.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum Slack {
    /// The paper's hard rows (eq. 11): one inconsistent correction makes the QP infeasible.
    #[default]
    Hard,
    /// Soft rows with penalty `C > 0` per unit of slack (`--slack C`).
    Penalty(f64),
    /// Soft rows whose penalty `C_k ≤ C` per correction is learned from how consistent the
    /// correction is with the others (`--slack C --confidence adaptive`,
    /// [`crate::Confidence::Adaptive`]).
    Adaptive(f64),
}

impl Slack {
    /// `C`, when the rows are soft.
    pub fn penalty(&self) -> Option<f64> {
        match *self {
            Slack::Hard => None,
            Slack::Penalty(c) | Slack::Adaptive(c) => Some(c),
        }
    }

    /// The rows of `--slack` and `--confidence`: no `--slack` is the hard QP, and an adaptive
    /// confidence needs the `C` of a fully trusted correction (the error names both flags).
    pub fn from_flags(
        slack: Option<f64>,
        confidence: crate::Confidence,
    ) -> Result<Self, LearnError> {
        match (slack, confidence) {
            (None, crate::Confidence::Fixed) => Ok(Slack::Hard),
            (None, crate::Confidence::Adaptive) => Err(LearnError::AdaptiveNeedsSlack),
            (Some(c), crate::Confidence::Fixed) => Ok(Slack::Penalty(c)),
            (Some(c), crate::Confidence::Adaptive) => Ok(Slack::Adaptive(c)),
        }
    }

    /// How far each correction is trusted: adaptive or one fixed `C` (hard rows: fixed).
    pub fn confidence(&self) -> crate::Confidence {
        match self {
            Slack::Adaptive(_) => crate::Confidence::Adaptive,
            _ => crate::Confidence::Fixed,
        }
    }

    /// `C` must be finite and `> 0`; the error names `--slack`.
    pub fn validate(&self) -> Result<(), LearnError> {
        match *self {
            Slack::Penalty(c) | Slack::Adaptive(c) if !(c.is_finite() && c > 0.0) => {
                Err(LearnError::InvalidSlack(c))
            }
            _ => Ok(()),
        }
    }
}

impl std::fmt::Display for Slack {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Slack::Hard => f.write_str("hard"),
            Slack::Penalty(c) => write!(f, "slack C = {c}"),
            Slack::Adaptive(c) => write!(f, "slack C = {c}, adaptive confidence"),
        }
    }
}
