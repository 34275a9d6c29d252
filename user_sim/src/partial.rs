//! The partial user: a person who fixes only "the part they dislike".
//!
//! Shown a path `P` that is not optimal under `(w*, u*)`, it looks at every window
//! `P[i..=j]` of at most a third of `P`'s vertices (at least two vertices: one edge), replaces
//! it by the optimal sub-path from `P[i]` to `P[j]` under `(w*, u*)`, and answers with the window
//! whose replacement gains the most, `C(P[i..=j]) − C(P*_{ij})`, keeping the rest of `P`
//! (the best window is always one of the longest, so only those are searched). The
//! answer satisfies Assumption 1 (it is checked with the same margin as the uniform user's).
//! When no window gains (P is locally optimal everywhere but not globally), it gives the
//! optimal correction instead, a counted fallback. It is deterministic.

use planner::{Lattice, Task, VertexId};

use crate::error::UserError;
use crate::oracle::{Oracle, OPTIMALITY_TOLERANCE};
use crate::preferences::HiddenPreferences;
use crate::user::{Answer, User};

/// The share of a path's vertices the partial user corrects at most.
pub const WINDOW_SHARE: f64 = 1.0 / 3.0;

/// A path that replaces one window of the presented path, and its cost under `(w*, u*)`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct WindowCorrection {
    /// The whole corrected path.
    pub path: Vec<VertexId>,
    /// `C(P[i..=j]) − C(P*_{ij})` under the hidden weights.
    pub gain: f64,
}

/// The windows of `presented` whose optimal replacement gains something, best first (at most
/// `keep`, different paths). `presented` must be a lattice path (checked by the caller).
pub(crate) fn window_corrections(
    oracle: &mut Oracle,
    presented: &[VertexId],
    keep: usize,
) -> Result<Vec<WindowCorrection>, UserError> {
    let n = presented.len();
    if n < 2 {
        return Ok(Vec::new());
    }
    let (w, u) = (oracle.hidden.w().to_vec(), oracle.hidden.u().to_vec());
    // prefix[i] = C(P[0..=i]) under the hidden weights
    let mut prefix = Vec::with_capacity(n);
    prefix.push(0.0);
    for pair in presented.windows(2) {
        let lat = oracle.lattice();
        let l = lat.edge_between(pair[0], pair[1]).ok_or_else(|| {
            UserError::Parameter(format!(
                "the presented path has no lattice edge from {} to {}",
                pair[0], pair[1]
            ))
        })?;
        let c = lat.edge_cost(pair[0], l, &w, &u);
        prefix.push(prefix.last().copied().unwrap_or(0.0) + c);
    }
    // A window inside a longer one gains at most as much as the longer one (the longer one's
    // optimal replacement costs at most the shorter one's plus the rest of the longer window), so
    // the best windows are among the longest: only those are searched.
    let longest = ((n as f64 * WINDOW_SHARE).floor() as usize).clamp(2, n);
    let spans: Vec<(usize, usize)> = (0..=n - longest).map(|i| (i, i + longest - 1)).collect();
    let tasks: Vec<Task> = spans
        .iter()
        .map(|&(i, j)| Task {
            start: presented[i],
            goal: presented[j],
        })
        .collect();
    let plans = oracle.planner.plan_many(&w, &u, &tasks)?;
    let mut gains: Vec<(f64, usize)> = Vec::new();
    for (s, plan) in plans.iter().enumerate() {
        let Ok(plan) = plan else { continue };
        let (i, j) = spans[s];
        let gain = (prefix[j] - prefix[i]) - plan.cost;
        if gain > OPTIMALITY_TOLERANCE * prefix[n - 1].max(1.0) && plan.vertices != presented[i..=j]
        {
            gains.push((gain, s));
        }
    }
    // best gain first; equal gains: the earlier, shorter window
    gains.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut out: Vec<WindowCorrection> = Vec::new();
    for (gain, s) in gains {
        if out.len() >= keep {
            break;
        }
        let (i, j) = spans[s];
        let Ok(plan) = &plans[s] else { continue };
        let mut path = presented[..i].to_vec();
        path.extend_from_slice(&plan.vertices);
        path.extend_from_slice(&presented[j + 1..]);
        if out.iter().all(|c| c.path != path) {
            out.push(WindowCorrection { path, gain });
        }
    }
    Ok(out)
}

/// The user that corrects the one stretch of the path it dislikes most (module documentation).
#[derive(Debug, Clone)]
pub struct PartialUser {
    oracle: Oracle,
    fallbacks: u64,
}

impl PartialUser {
    /// A partial user on `lattice` with `hidden` preferences (which must fit the lattice).
    pub fn new(lattice: Lattice, hidden: HiddenPreferences) -> Result<Self, UserError> {
        Ok(Self {
            oracle: Oracle::new(lattice, hidden)?,
            fallbacks: 0,
        })
    }

    /// Corrections for which no window gained, so that the optimal correction was given.
    pub fn fallbacks(&self) -> u64 {
        self.fallbacks
    }
}

impl User for PartialUser {
    fn correct(
        &mut self,
        task: Task,
        presented: &[VertexId],
        w: &[f64],
        u: &[f64],
    ) -> Result<Answer, UserError> {
        let Some((c_p, best)) = self.oracle.assess(task, presented, w, u)? else {
            return Ok(Answer::Accept);
        };
        let bound = c_p - OPTIMALITY_TOLERANCE * best.cost;
        for q in window_corrections(&mut self.oracle, presented, 1)? {
            let (_, c_q) = self.oracle.evaluate(task, &q.path)?;
            if c_q < bound {
                return Ok(Answer::Correction(q.path));
            }
        }
        self.fallbacks += 1;
        Ok(Answer::Correction(best.path))
    }

    fn name(&self) -> &str {
        "partial"
    }
}
