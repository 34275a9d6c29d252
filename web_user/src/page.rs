//! The messages between the page and the server over the WebSocket (JSON text frames), and
//! what the server does with the page's: snap a preview, take an accept or a correction.
//!
//! From the page (`type` names the message):
//!
//! | type | fields | |
//! |---|---|---|
//! | `preview` | `seq`, `edit` | snap the edit; answered by a `preview` with the same `seq` |
//! | `submit` | `id`, `edit`, `page_ms` (optional) | correct path `id` with the snapped edit |
//! | `accept` | `id`, `page_ms` (optional) | accept path `id` |
//!
//! `edit` is `{"via": [[col, row], …]}` or `{"stroke": [[x, y], …]}` (cell units). A message
//! that does not parse is answered with an `error` and changes nothing.
//!
//! To the page: `hello` (the map, the primitives, the tab's role), `present` (a path to
//! answer), `waiting` (the robot is learning and planning), `done` (the run ended: the
//! summary, with the final learned cell weights `w^K` as an inline PNG when the orchestrator
//! left them), `preview`, `answered`, `error`. In study mode `hello` carries the instruction
//! (`study`).

use std::sync::Arc;
use std::time::Instant;

use planner::{CostMap, Lattice, VertexId};
use serde::Deserialize;
use serde_json::{json, Value};

use crate::picture::{path_points, weight_range};
use crate::record::{Action, ActionRecord};
use crate::session::{PersonAnswer, Presented, Role, Session, View};
use crate::snap::{Edit, Snapper};

/// A message from the page.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum FromPage {
    /// Snap this edit for the path presented now.
    Preview {
        /// The page's counter; the answer repeats it.
        seq: u64,
        /// The edit.
        edit: Edit,
    },
    /// Correct path `id` with this edit.
    Submit {
        /// The presented path's id.
        id: u64,
        /// The edit.
        edit: Edit,
        /// Milliseconds from display to submit, as the page measured them.
        #[serde(default)]
        page_ms: Option<f64>,
    },
    /// Accept path `id`.
    Accept {
        /// The presented path's id.
        id: u64,
        /// Milliseconds from display to accept, as the page measured them.
        #[serde(default)]
        page_ms: Option<f64>,
    },
}

/// What the page needs to know once: the map and the lattice it is drawn on.
#[derive(Debug)]
pub struct Board {
    /// The cost map.
    pub map: Arc<CostMap>,
    /// Its lattice.
    pub lattice: Arc<Lattice>,
    /// Snaps edits on it.
    pub snapper: Snapper,
    /// The iterations `K` of the run, when known (`--iterations`).
    pub iterations: Option<u64>,
    /// Study mode: the instruction to follow ([`crate::Study`]).
    pub instruction: Option<Value>,
}

fn pose(lattice: &Lattice, v: VertexId) -> Value {
    match lattice.pose(v) {
        Some(p) => json!({"col": p.col, "row": p.row, "heading": p.heading}),
        None => Value::Null,
    }
}

impl Board {
    /// The `hello` message for a tab of `role`.
    pub fn hello(&self, role: Role) -> Value {
        let primitives: Vec<Value> = self
            .lattice
            .primitives()
            .iter()
            .map(|p| json!({"name": p.name, "class": p.turn().name()}))
            .collect();
        json!({
            "type": "hello",
            "role": role.as_str(),
            "width": self.map.width(),
            "height": self.map.height(),
            "primitives": primitives,
            "iterations": self.iterations,
            "study": self.instruction.as_ref().map(|i| json!({
                "instruction": i,
                "url": "preferences.png",
            })),
        })
    }

    /// What a tab of `role` shows for `view`: `present`, `waiting` or `done`.
    pub fn state(&self, view: &View, role: Role) -> Value {
        let tally = json!({"accepted": view.tally.accepted, "corrected": view.tally.corrected});
        if view.done {
            // w^K inline: the process ends soon after SHUTDOWN, so the page cannot ask later.
            let learned = view.final_weights.as_ref().map(|f| {
                use base64::Engine as _;
                let b64 = base64::engine::general_purpose::STANDARD.encode(&f.png);
                json!({"png": format!("data:image/png;base64,{b64}"),
                    "low": f.range.0, "high": f.range.1})
            });
            return json!({"type": "done", "role": role.as_str(), "tally": tally,
                "final_weights": learned});
        }
        let Some(p) = &view.presented else {
            return json!({"type": "waiting", "role": role.as_str(), "tally": tally});
        };
        let (low, high) = weight_range(&self.map, &p.w);
        json!({
            "type": "present",
            "role": role.as_str(),
            "id": p.id,
            "iteration": p.iteration,
            "iterations": self.iterations,
            "start": pose(&self.lattice, p.task.0),
            "goal": pose(&self.lattice, p.task.1),
            "path": path_points(&self.lattice, &p.vertices),
            "vertices": p.vertices.len(),
            "cost": p.cost,
            "u": p.u,
            "weights": {"url": format!("weights.png?id={}", p.id), "low": low, "high": high},
            "tally": tally,
        })
    }

    /// Handle one text message of tab `connection`; the replies for that tab.
    pub fn handle(&self, session: &Session, connection: u64, text: &str) -> Vec<Value> {
        let msg: FromPage = match serde_json::from_str(text) {
            Ok(m) => m,
            Err(e) => return vec![error(format!("malformed message, ignored: {e}"))],
        };
        match msg {
            FromPage::Preview { seq, edit } => {
                if let Err(e) = session.count_preview(connection) {
                    return vec![error(e.to_string())];
                }
                let Some(p) = session.presented() else {
                    return vec![json!({"type": "preview", "seq": seq, "ok": false,
                        "reason": "no path is presented now"})];
                };
                let started = Instant::now();
                let snapped = self.snap(&p, &edit);
                let ms = started.elapsed().as_secs_f64() * 1e3;
                vec![match snapped {
                    Ok((q, cost)) => json!({"type": "preview", "seq": seq, "ok": true,
                        "path": path_points(&self.lattice, &q), "cost": cost, "ms": ms}),
                    Err(reason) => {
                        json!({"type": "preview", "seq": seq, "ok": false, "reason": reason, "ms": ms})
                    }
                }]
            }
            FromPage::Submit { id, edit, page_ms } => {
                let Some(p) = session.presented().filter(|p| p.id == id) else {
                    return vec![error(format!(
                        "path {id} is not the one presented now (it was answered already, or the page is behind)"
                    ))];
                };
                let (q, cost) = match self.snap(&p, &edit) {
                    Ok(s) => s,
                    Err(reason) => return vec![error(format!("not sent: {reason}"))],
                };
                let action = match edit {
                    Edit::Via(_) => Action::Via,
                    Edit::Stroke(_) => Action::Stroke,
                };
                let answer = PersonAnswer::Correct(q.clone());
                self.take(session, connection, id, answer, |p, previews, opens| {
                    record(
                        p,
                        action,
                        Some(edit),
                        Some((q, cost)),
                        page_ms,
                        previews,
                        opens,
                    )
                })
            }
            FromPage::Accept { id, page_ms } => self.take(
                session,
                connection,
                id,
                PersonAnswer::Accept,
                |p, previews, opens| {
                    record(p, Action::Accept, None, None, page_ms, previews, opens)
                },
            ),
        }
    }

    fn take(
        &self,
        session: &Session,
        connection: u64,
        id: u64,
        answer: PersonAnswer,
        make: impl FnOnce(&Presented, u64, u64) -> ActionRecord,
    ) -> Vec<Value> {
        match session.answer(connection, id, answer, make) {
            Ok(None) => vec![json!({"type": "answered", "id": id})],
            Ok(Some(warning)) => vec![
                json!({"type": "answered", "id": id}),
                error(format!("the answer was sent but not recorded: {warning}")),
            ],
            Err(e) => vec![error(e.to_string())],
        }
    }

    /// Snap `edit` for `p`; a correction equal to the presented path is refused (Accept says
    /// that).
    fn snap(&self, p: &Presented, edit: &Edit) -> Result<(Vec<VertexId>, f64), String> {
        let s = self
            .snapper
            .snap(edit, p.task, &p.w, &p.u)
            .map_err(|e| e.to_string())?;
        if s.vertices == p.vertices {
            return Err("the correction is the presented path itself: press Accept instead".into());
        }
        Ok((s.vertices, s.cost))
    }
}

/// An `error` message for the page.
pub fn error(message: String) -> Value {
    json!({"type": "error", "message": message})
}

fn record(
    p: &Presented,
    action: Action,
    edit: Option<Edit>,
    correction: Option<(Vec<VertexId>, f64)>,
    page_ms: Option<f64>,
    previews: u64,
    opens: u64,
) -> ActionRecord {
    let (correction, correction_cost) = match correction {
        Some((q, c)) => (Some(q), Some(c)),
        None => (None, None),
    };
    ActionRecord {
        iteration: p.iteration,
        task: p.task,
        presented: p.vertices.clone(),
        action,
        edit,
        correction,
        correction_cost,
        presented_cost: p.cost,
        previews,
        shown_unix_ms: p.shown_unix_ms,
        answered_unix_ms: Session::now_unix_ms(),
        display_to_submit_ms: p.shown.elapsed().as_secs_f64() * 1e3,
        page_display_to_submit_ms: page_ms.filter(|x| x.is_finite()),
        page_opens: opens,
    }
}
