//! The planner as a service: answers `PLAN`, `FEATURES` and `PLAN_BATCH` requests (see
//! `lfc_shared::messages`).

use std::time::Instant;

use lfc_shared::messages::{self, WirePath};
use lfc_shared::{Handler, Reply, ServiceError};
use lfc_shared::{PayloadReader, PayloadWriter, RequestHeader, RequestKind};

use crate::batch::BatchPlanner;
use crate::lattice::Task;
use crate::search::{check_weights, Planner};

/// Serves one planner over IPC.
pub struct PlannerService {
    planner: Planner,
    batch: BatchPlanner,
    paths: Vec<WirePath>,
    batch_paths: Vec<messages::plan_batch::BatchPath>,
    /// The kind of the answer `handle` prepared for `write`.
    prepared: Option<RequestKind>,
}

impl PlannerService {
    /// Serve `planner`.
    pub fn new(planner: Planner) -> Self {
        Self {
            batch: BatchPlanner::new(std::sync::Arc::clone(planner.lattice_arc())),
            planner,
            paths: Vec::new(),
            batch_paths: Vec::new(),
            prepared: None,
        }
    }

    /// The weight sections, checked for length only (their values are checked where they are
    /// used: by `plan_many`, or by `check_weights` for `FEATURES`).
    fn weights<'a>(
        &self,
        r: &PayloadReader<'a>,
        w_slot: usize,
        u_slot: usize,
    ) -> Result<(&'a [f64], &'a [f64]), ServiceError> {
        let lat = self.planner.lattice();
        let w = r
            .f64_exact(w_slot, lat.cells())
            .map_err(|e| ServiceError::malformed(format!("cell weights w: {e}")))?;
        let u = r
            .f64_exact(u_slot, lat.primitives().len())
            .map_err(|e| ServiceError::malformed(format!("motion weights u: {e}")))?;
        Ok((w, u))
    }
}

impl Handler for PlannerService {
    fn handle(
        &mut self,
        header: &RequestHeader,
        r: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError> {
        let started = Instant::now();
        let prims = self.planner.lattice().primitives().len();
        self.paths.clear();
        self.batch_paths.clear();
        self.prepared = None;
        let reply = match header.request_kind() {
            Ok(RequestKind::Plan) => {
                let (w, u) = self.weights(r, messages::plan::W, messages::plan::U)?;
                let raw = r
                    .u32(messages::plan::TASKS)
                    .map_err(|e| ServiceError::malformed(format!("tasks: {e}")))?;
                if raw.len() % 2 != 0 {
                    return Err(ServiceError::malformed("tasks: expected start, goal pairs"));
                }
                let tasks: Vec<Task> = raw
                    .chunks_exact(2)
                    .map(|c| Task {
                        start: c[0],
                        goal: c[1],
                    })
                    .collect();
                let plans = self
                    .planner
                    .plan_many(w, u, &tasks)
                    .map_err(|e| ServiceError::invalid_value(e.to_string()))?;
                for (i, p) in plans.into_iter().enumerate() {
                    let p = p.map_err(|e| ServiceError::out_of_range(format!("task {i}: {e}")))?;
                    self.paths.push(WirePath {
                        vertices: p.vertices,
                        features: p.features,
                        cost: p.cost,
                    });
                }
                let layout = messages::plan::response_layout(&self.paths, prims);
                Ok(Reply {
                    layout,
                    scalars: [started.elapsed().as_secs_f64() * 1e3, 0.0, 0.0, 0.0],
                    flags: 0,
                })
            }
            Ok(RequestKind::Features) => {
                let (w, u) = self.weights(r, messages::features::W, messages::features::U)?;
                check_weights(self.planner.lattice(), w, u)
                    .map_err(|e| ServiceError::invalid_value(e.to_string()))?;
                let path = r
                    .u32(messages::features::PATH)
                    .map_err(|e| ServiceError::malformed(format!("path: {e}")))?;
                let f = self
                    .planner
                    .lattice()
                    .path_features(path)
                    .map_err(|e| ServiceError::out_of_range(e.to_string()))?;
                let cost = f.cost(w, u);
                let layout = messages::features::response_layout(&f);
                self.paths.push(WirePath {
                    vertices: Vec::new(),
                    features: f,
                    cost,
                });
                Ok(Reply {
                    layout,
                    scalars: [started.elapsed().as_secs_f64() * 1e3, cost, 0.0, 0.0],
                    flags: 0,
                })
            }
            Ok(RequestKind::PlanBatch) => {
                use messages::plan_batch::{self, BatchRule};
                let lat = self.planner.lattice();
                let rule = BatchRule::from_scalar(header.scalars[0])
                    .map_err(ServiceError::invalid_value)?;
                let (weights, raw) =
                    plan_batch::read_request(r, lat.cells(), lat.primitives().len())?;
                let tasks: Vec<Task> = raw
                    .into_iter()
                    .map(|(start, goal)| Task { start, goal })
                    .collect();
                let plans = match rule {
                    BatchRule::EveryPair => self.batch.plan(&weights, &tasks),
                    BatchRule::MaxRegret => {
                        let references = plan_batch::read_references(r, tasks.len())?;
                        self.batch.plan_max_regret(&weights, &tasks, &references)
                    }
                    BatchRule::Disagreement => {
                        let references = plan_batch::read_references(r, tasks.len())?;
                        self.batch.plan_disagreement(&weights, &tasks, &references)
                    }
                }
                .map_err(|e| ServiceError::invalid_value(e.to_string()))?;
                let mut pruned = 0;
                for (v, vector) in plans.into_iter().enumerate() {
                    for (i, p) in vector.into_iter().enumerate() {
                        let p = p.map_err(|e| {
                            ServiceError::out_of_range(format!("vector {v}, task {i}: {e}"))
                        })?;
                        pruned += usize::from(p.path.is_none());
                        self.batch_paths.push(p.into());
                    }
                }
                Ok(Reply {
                    layout: plan_batch::response_layout(&self.batch_paths),
                    scalars: [
                        started.elapsed().as_secs_f64() * 1e3,
                        pruned as f64,
                        0.0,
                        0.0,
                    ],
                    flags: 0,
                })
            }
            _ => Err(ServiceError::unknown_kind(header.kind)),
        }?;
        // Only a request that succeeded leaves an answer for `write`.
        self.prepared = header.request_kind().ok();
        Ok(reply)
    }

    fn write(&mut self, out: &mut PayloadWriter<'_>) {
        match self.prepared.take() {
            Some(RequestKind::Plan) => messages::plan::write_response(out, &self.paths),
            Some(RequestKind::PlanBatch) => {
                messages::plan_batch::write_response(out, &self.batch_paths)
            }
            Some(RequestKind::Features) => {
                if let Some(p) = self.paths.first() {
                    use messages::features::*;
                    write_features(out, &p.features, ENV_CELLS, ENV_LENGTHS, MOTION);
                }
            }
            _ => {}
        }
    }
}
