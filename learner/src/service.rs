//! The learner as a service: answers `UPDATE`, `RESET` and `SAMPLE` requests (see
//! `lfc_shared::messages`). It keeps the trial's correction rows (and, for `dual`, the
//! factorisation) between requests.

use lfc_shared::messages::{self, features::read_features};
use lfc_shared::{ErrorCode, PayloadReader, PayloadWriter, RequestHeader, RequestKind};
use lfc_shared::{Handler, Reply, ServiceError};

use crate::{Correction, LearnError, Margin, SampleSet, Sampler, Update, WeightUpdate};

/// Serves one learner over IPC.
pub struct LearnerService {
    update: Box<dyn WeightUpdate>,
    margin: Margin,
    primitives: usize,
    cells: usize,
    last: Option<Update>,
    /// Answers `SAMPLE` (none: `UNSUPPORTED`); kept in step with the corrections learned.
    sampler: Option<Sampler>,
    samples: Option<SampleSet>,
}

/// The status an update (`UPDATE`, `RESET`) that failed with `e` is answered with: `Infeasible`
/// for corrections no weights satisfy, else `InvalidValue` (the request's rows are unusable).
pub fn update_error_code(e: &LearnError) -> ErrorCode {
    match e {
        LearnError::Infeasible { .. } => ErrorCode::Infeasible,
        _ => ErrorCode::InvalidValue,
    }
}

/// The status a `SAMPLE` that failed with `e` is answered with: `Infeasible` for no consistent
/// weights, else `Failed`.
pub fn sample_error_code(e: &LearnError) -> ErrorCode {
    match e {
        LearnError::Infeasible { .. } => ErrorCode::Infeasible,
        _ => ErrorCode::Failed,
    }
}

impl LearnerService {
    /// Serve `update` with margin rule `margin`.
    pub fn new(
        update: Box<dyn WeightUpdate>,
        margin: Margin,
        cells: usize,
        primitives: usize,
    ) -> Self {
        Self {
            update,
            margin,
            primitives,
            cells,
            last: None,
            sampler: None,
            samples: None,
        }
    }

    /// Answer `SAMPLE` with `sampler`, which the service keeps in step with the corrections.
    pub fn with_sampler(mut self, sampler: Sampler) -> Self {
        self.sampler = Some(sampler);
        self
    }

    fn sample(&mut self, header: &RequestHeader, seed: u64) -> Result<Reply, ServiceError> {
        let Some(sampler) = self.sampler.as_mut() else {
            return Err(ServiceError::new(
                ErrorCode::Unsupported,
                "this learner draws no samples",
            ));
        };
        let [count, scale, ..] = header.scalars;
        if !(count >= 1.0 && count <= crate::MAX_SAMPLES as f64 && count.fract() == 0.0) {
            return Err(ServiceError::invalid_value(format!(
                "sample count (scalars[0]) {count}: expected a whole number from 1 to {}",
                crate::MAX_SAMPLES
            )));
        }
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(ServiceError::invalid_value(format!(
                "sample scale (scalars[1]) {scale}: expected a positive number"
            )));
        }
        let started = std::time::Instant::now();
        let set = match sampler.sample(count as usize, seed, scale) {
            Ok(set) => set,
            Err(e) => return Err(ServiceError::new(sample_error_code(&e), e.to_string())),
        };
        let reply = Reply {
            layout: messages::sample::response_layout(set.drawn, self.cells, self.primitives),
            scalars: [
                started.elapsed().as_secs_f64() * 1e3,
                set.drawn as f64,
                set.spread,
                set.prior_spread,
            ],
            flags: set.failed as u32,
        };
        self.samples = Some(set);
        Ok(reply)
    }

    fn reply(&mut self, r: Result<Update, LearnError>) -> Result<Reply, ServiceError> {
        match r {
            Ok(up) => {
                let flags = up.status.code();
                let scalars = [
                    up.solve_time.as_secs_f64() * 1e3,
                    up.iterations as f64,
                    up.active_bounds as f64,
                    0.0,
                ];
                self.last = Some(up);
                Ok(Reply {
                    layout: messages::update::response_layout(self.cells, self.primitives),
                    scalars,
                    flags,
                })
            }
            Err(e) => Err(ServiceError::new(update_error_code(&e), e.to_string())),
        }
    }
}

impl Handler for LearnerService {
    fn handle(
        &mut self,
        header: &RequestHeader,
        r: &PayloadReader<'_>,
    ) -> Result<Reply, ServiceError> {
        // Nothing an earlier request computed may be written for this one.
        self.last = None;
        self.samples = None;
        let m = self.primitives;
        let bad = |e: lfc_shared::ProtocolError| ServiceError::malformed(e.to_string());
        match header.request_kind() {
            Ok(RequestKind::Update) => {
                use messages::update::*;
                let p = read_features(r, P_CELLS, P_LENGTHS, P_MOTION, m).map_err(bad)?;
                let q = read_features(r, Q_CELLS, Q_LENGTHS, Q_MOTION, m).map_err(bad)?;
                let margin = self.margin.of(&p, &q, header.scalars[0]);
                let c = Correction::new(p, q, margin);
                let result = self.update.push(&c);
                if let (Ok(_), Some(s)) = (&result, self.sampler.as_mut()) {
                    s.push(&c);
                }
                self.reply(result)
            }
            Ok(RequestKind::Reset) => {
                let pairs = messages::reset::read_request(r, m).map_err(bad)?;
                let rows: Vec<Correction> = pairs
                    .into_iter()
                    .map(|(p, q, cost)| {
                        let margin = self.margin.of(&p, &q, cost);
                        Correction::new(p, q, margin)
                    })
                    .collect();
                let result = self.update.reset(&rows);
                if let (Ok(_), Some(s)) = (&result, self.sampler.as_mut()) {
                    s.reset(&rows);
                }
                self.reply(result)
            }
            Ok(RequestKind::Sample) => {
                let seed = messages::sample::read_request(r)?;
                self.sample(header, seed)
            }
            _ => Err(ServiceError::unknown_kind(header.kind)),
        }
    }

    fn write(&mut self, out: &mut PayloadWriter<'_>) {
        if let Some(set) = self.samples.take() {
            messages::sample::write_response(out, &set.w, &set.u);
        }
        if let Some(up) = self.last.take() {
            out.f64_mut(messages::update::W).copy_from_slice(&up.w);
            out.f64_mut(messages::update::U).copy_from_slice(&up.u);
        }
    }
}
