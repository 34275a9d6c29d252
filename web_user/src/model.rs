//! The person as a [`UserModel`]: each CORRECT request is presented on the page and answered
//! when the person accepts or submits a correction, however long that takes. A person has no
//! hidden truth, so SCORE is answered `UNSUPPORTED`, except in study mode
//! (`--show-preferences`), where the person follows the hidden preferences shown and SCORE is
//! answered with them.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use lfc_shared::{Answer, CorrectRequest, Limits, ParentWatch, ServiceError, UserModel};
use planner::{CostMap, Lattice};
use user_sim::Scorer;

use crate::picture::{weight_range, weights_png};
use crate::session::{FinalWeights, PersonAnswer, Session, Waited};
use crate::snap::path_cost;

/// The web user's model: presents each path in the [`Session`] and waits for the answer.
pub struct WebUser {
    session: Arc<Session>,
    map: Arc<CostMap>,
    lattice: Arc<Lattice>,
    watch: ParentWatch,
    scorer: Option<Scorer>,
    final_weights: Option<PathBuf>,
    final_motions: Option<PathBuf>,
    answer_timeout: Option<Duration>,
}

impl std::fmt::Debug for WebUser {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WebUser")
            .field("limits", &self.limits())
            .finish_non_exhaustive()
    }
}

impl WebUser {
    /// A model presenting in `session`; `watch` tells it when its parent is gone (it then
    /// stops waiting for the person).
    pub fn new(
        session: Arc<Session>,
        map: Arc<CostMap>,
        lattice: Arc<Lattice>,
        watch: ParentWatch,
    ) -> Self {
        Self {
            session,
            map,
            lattice,
            watch,
            scorer: None,
            final_weights: None,
            final_motions: None,
            answer_timeout: None,
        }
    }

    /// The person may take at most `limit` per path; a path not answered by then is skipped
    /// (CORRECT answered `NO_ANSWER`, the timeout recorded).
    pub fn with_answer_timeout(mut self, limit: Duration) -> Self {
        self.answer_timeout = Some(limit);
        self
    }

    /// At SHUTDOWN, read the final learned motion weights `u^K` (a JSON array) from this file
    /// for the end-of-run summary.
    pub fn with_final_motions(mut self, path: PathBuf) -> Self {
        self.final_motions = Some(path);
        self
    }

    /// `u^K` from the final-motions file; `None` (and a warning) when there is none or it
    /// cannot be read.
    fn final_motions(&self) -> Option<Vec<f64>> {
        let path = self.final_motions.as_ref()?;
        let read = std::fs::read_to_string(path)
            .map_err(|e| e.to_string())
            .and_then(|text| serde_json::from_str::<Vec<f64>>(&text).map_err(|e| e.to_string()))
            .and_then(|u| {
                if u.len() == self.lattice.primitives().len() {
                    Ok(u)
                } else {
                    Err(format!(
                        "{} motion weights, expected {}",
                        u.len(),
                        self.lattice.primitives().len()
                    ))
                }
            });
        match read {
            Ok(u) => Some(u),
            Err(e) => {
                tracing::warn!(
                    "the summary shows the last motion weights presented: {}: {e}",
                    path.display()
                );
                None
            }
        }
    }

    /// Study mode: SCORE answered with the hidden preferences `scorer` holds.
    pub fn with_scorer(mut self, scorer: Scorer) -> Self {
        self.scorer = Some(scorer);
        self
    }

    /// At SHUTDOWN, read the final learned cell weights `w^K` from this weight grid file (the
    /// orchestrator writes it first) for the end-of-run summary.
    pub fn with_final_weights(mut self, path: PathBuf) -> Self {
        self.final_weights = Some(path);
        self
    }

    /// `w^K` from the final-weights file as a layer image with its range; `None` (and a
    /// warning) when there is none or it cannot be read.
    fn final_layer(&self) -> Option<FinalWeights> {
        let path = self.final_weights.as_ref()?;
        let read = user_sim::read_grid_file(path, self.map.width(), self.map.height())
            .map_err(|e| e.to_string())
            .and_then(|w| {
                let png = weights_png(&self.map, &w).map_err(|e| e.to_string())?;
                Ok(FinalWeights {
                    png,
                    range: weight_range(&self.map, &w),
                })
            });
        match read {
            Ok(f) => Some(f),
            Err(e) => {
                tracing::warn!(
                    "the summary shows the last weights presented: the final weights {}: {e}",
                    path.display()
                );
                None
            }
        }
    }
}

impl UserModel for WebUser {
    fn hello(&self) -> String {
        format!("web_user {}", env!("CARGO_PKG_VERSION"))
    }

    fn limits(&self) -> Limits {
        Limits {
            cells: Some(self.lattice.cells()),
            primitives: Some(self.lattice.primitives().len()),
            vertices: Some(self.lattice.num_vertices()),
        }
    }

    fn correct(&mut self, req: &CorrectRequest<'_>) -> Result<Answer, ServiceError> {
        self.lattice.path_features(req.presented).map_err(|e| {
            ServiceError::invalid_value(format!("the presented path (slot 1): {e}"))
        })?;
        let (first, last) = (req.presented.first(), req.presented.last());
        if first != Some(&req.task.0) || last != Some(&req.task.1) {
            return Err(ServiceError::invalid_value(
                "the presented path (slot 1) does not run from the task's start to its goal",
            ));
        }
        planner::check_weights(&self.lattice, req.w, req.u)
            .map_err(|e| ServiceError::invalid_value(e.to_string()))?;
        let png = weights_png(&self.map, req.w).map_err(|e| ServiceError::failed(e.to_string()))?;
        let cost = path_cost(&self.lattice, req.presented, req.w, req.u);
        let id = self.session.present(
            req.iteration,
            req.task,
            req.presented.to_vec(),
            req.w.to_vec(),
            req.u.to_vec(),
            cost,
            png,
        );
        let watch = &self.watch;
        let mut stop = || lfc_shared::stop_requested() || watch.gone();
        let deadline = self.answer_timeout.map(|t| Instant::now() + t);
        match self.session.wait_answer(id, deadline, &mut stop) {
            Waited::Answer(PersonAnswer::Accept) => Ok(Answer::Accept),
            Waited::Answer(PersonAnswer::Correct(q)) => Ok(Answer::Correct(q)),
            Waited::TimedOut => Err(ServiceError::no_answer(format!(
                "the person gave no answer within {} s (--answer-timeout): the path is skipped",
                self.answer_timeout.map_or(0.0, |t| t.as_secs_f64())
            ))),
            Waited::Stopped => Err(ServiceError::failed(
                "the web user is stopping (a signal, or its parent is gone) before the person answered",
            )),
        }
    }

    fn score(
        &mut self,
        tasks: &[(u32, u32)],
        paths: &[Vec<u32>],
    ) -> Result<Vec<f64>, ServiceError> {
        match &mut self.scorer {
            Some(scorer) => crate::study::score(scorer, tasks, paths),
            None => Err(ServiceError::unsupported(
                "a person has no hidden score (start web_user with --show-preferences for one)",
            )),
        }
    }

    fn on_shutdown(&mut self) {
        let last = self.final_layer();
        let motions = self.final_motions();
        self.session.finish(last, motions);
    }
}
