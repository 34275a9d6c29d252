//! The messages between the page and the server over the WebSocket (JSON text frames), and
//! what the server does with the page's: snap a preview, take an accept or a correction.
//!
//! From the page (`type` names the message):
//!
//! | type | fields | |
//! |---|---|---|
//! | `preview` | `seq`, `id`, `edit` | snap the edit for path `id`; answered by a `preview` with the same `seq` (a newer `preview`, `submit` or `accept` of the tab cancels one in progress) |
//! | `submit` | `id`, `edit`, `page_ms` (optional) | correct path `id` with the snapped edit |
//! | `accept` | `id`, `page_ms` (optional) | accept path `id` |
//!
//! `edit` is `{"via": [[col, row], …]}` or `{"stroke": [[x, y], …]}` (cell units). A message
//! that does not parse, an edit for a path no longer presented, an edit off the map or too
//! large is answered with the reason and changes nothing.
//!
//! To the page: `hello` (the map's size, the motions to draw paths with, the motion classes
//! named and described, the iterations and tasks of the run, the tab's role), `present` (a
//! path to answer), `waiting` (the robot is learning and planning), `done` (the run ended:
//! why, the summary, the final learned weights `w^K` as an inline PNG and `u^K` when the
//! orchestrator left them), `preview`, `answered`, `error`. In study mode `hello` carries the
//! instruction (`study`).
//!
//! Paths travel as paths: a *route* `{"start": [col, row, heading], "moves": [k, …]}` names
//! the motion `k` taken at each step (motion `k` of the heading the robot has there, as
//! `hello`'s `motions[heading][k]` lists them with their swept polylines), so a path of a
//! thousand steps is a few kilobytes, whatever the map's size.

use std::sync::Arc;
use std::time::Instant;

use planner::{CostMap, Lattice, Turn, VertexId};
use serde::Deserialize;
use serde_json::{json, Value};

use crate::picture::weight_range;
use crate::record::{Action, ActionRecord};
use crate::session::{PersonAnswer, Presented, Role, Session, View};
use crate::snap::{Edit, SnapError, Snapper};

/// A message from the page.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum FromPage {
    /// Snap this edit for the path presented now.
    Preview {
        /// The page's counter; the answer repeats it.
        seq: u64,
        /// The presented path the edit is for (a stale one is refused).
        #[serde(default)]
        id: Option<u64>,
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

impl FromPage {
    /// Read one text frame of the page; the `error` message to send back when it cannot be.
    pub fn parse(text: &str) -> Result<Self, Value> {
        serde_json::from_str(text).map_err(|e| error(format!("malformed message, ignored: {e}")))
    }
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
    /// The tasks in play at the start, when known (`--tasks`).
    pub tasks: Option<u64>,
    /// Seconds the person may take per path, when limited (`--answer-timeout`).
    pub answer_timeout_s: Option<f64>,
    /// Study mode: the instruction to follow ([`crate::Study`]).
    pub instruction: Option<Value>,
}

/// A pose as the page reads it: `{"col", "row", "heading"}`.
fn pose(lattice: &Lattice, v: VertexId) -> Value {
    match lattice.pose(v) {
        Some(p) => json!({"col": p.col, "row": p.row, "heading": p.heading}),
        None => Value::Null,
    }
}

/// A lattice path as a route: its start pose and the motion taken at each step.
pub fn route(lattice: &Lattice, path: &[VertexId]) -> Value {
    let Some(start) = path.first().and_then(|&v| lattice.pose(v)) else {
        return Value::Null;
    };
    let moves: Vec<usize> = path
        .windows(2)
        .filter_map(|p| lattice.edge_between(p[0], p[1]))
        .collect();
    json!({"start": [start.col, start.row, start.heading], "moves": moves})
}

fn cells_text(x: f64) -> String {
    let r = (x * 10.0).round() / 10.0;
    if (r - 1.0).abs() < 1e-9 {
        "1 cell".into()
    } else {
        format!("{r} cells")
    }
}

/// Each motion class named for a person: what it does, from its motion at heading 0 (e.g.
/// "left turn: 2 cells ahead, 1 cell to the left, turning 90°"), and that motion's swept
/// polyline for an icon.
fn classes(lattice: &Lattice) -> Vec<Value> {
    let set = lattice.primitives();
    let angles = set.angles();
    (0..set.len())
        .map(|l| {
            let class = set.get(l);
            let motion = (0..lattice.motions_at(0)).find(|&k| lattice.class_of(0, k) == l);
            let (text, icon) = match motion {
                Some(k) => {
                    let f = lattice.footprint(0, k);
                    let a0 = angles.first().copied().unwrap_or(0.0);
                    // the end offset in the robot's frame (map rows grow southward)
                    let (x, y) = (f.end.0 as f64, -(f.end.1 as f64));
                    let ahead = x * a0.cos() + y * a0.sin();
                    let left = -x * a0.sin() + y * a0.cos();
                    let turn = angles.get(f.end_heading).copied().unwrap_or(a0) - a0;
                    let deg = turn.sin().atan2(turn.cos()).to_degrees().abs().round();
                    let length = set.motions(0).get(k).map_or(0.0, |m| m.length());
                    let side = |v: f64, name: &str| format!("{} to the {name}", cells_text(v));
                    let text = match class.turn() {
                        Turn::Straight => format!("straight ahead, {}", cells_text(length)),
                        Turn::Left => format!(
                            "left turn: {} ahead, {}, turning {deg}°",
                            cells_text(ahead),
                            side(left, "left")
                        ),
                        Turn::Right => format!(
                            "right turn: {} ahead, {}, turning {deg}°",
                            cells_text(ahead),
                            side(-left, "right")
                        ),
                        Turn::InPlace => format!("turn on the spot by {deg}°"),
                        Turn::Reverse => format!("reverse, {}", cells_text(length)),
                    };
                    (text, json!(rounded(&f.polyline)))
                }
                None => (class.turn().name().to_string(), json!([])),
            };
            json!({"name": class.name, "class": class.turn().name(), "text": text, "icon": icon})
        })
        .collect()
}

/// A polyline to a thousandth of a cell (what a screen can show; it keeps `hello` small).
fn rounded(line: &[(f64, f64)]) -> Vec<[f64; 2]> {
    let r = |x: f64| (x * 1000.0).round() / 1000.0;
    line.iter().map(|&(x, y)| [r(x), r(y)]).collect()
}

/// The motions of each heading, as routes name them: the class, the swept polyline relative
/// to the start cell's corner, the end cell's offset and the end heading.
fn motions(lattice: &Lattice) -> Vec<Vec<Value>> {
    (0..lattice.headings())
        .map(|h| {
            (0..lattice.motions_at(h))
                .map(|k| {
                    let f = lattice.footprint(h, k);
                    json!({"class": lattice.class_of(h, k), "line": rounded(&f.polyline),
                        "end": [f.end.0, f.end.1], "end_heading": f.end_heading})
                })
                .collect()
        })
        .collect()
}

impl Board {
    /// The `hello` message for a tab of `role`.
    pub fn hello(&self, role: Role) -> Value {
        json!({
            "type": "hello",
            "role": role.as_str(),
            "width": self.map.width(),
            "height": self.map.height(),
            "headings": self.lattice.headings(),
            "motions": motions(&self.lattice),
            "classes": classes(&self.lattice),
            "iterations": self.iterations,
            "tasks": self.tasks,
            "answer_timeout_s": self.answer_timeout_s,
            "study": self.instruction.as_ref().map(|i| json!({
                "instruction": i,
                "url": "preferences.png",
            })),
        })
    }

    /// Why the run ended, in the page's words.
    fn ending(&self, view: &View) -> String {
        let in_play = self.tasks.map(|t| t.saturating_sub(view.tally.accepted));
        if in_play == Some(0) {
            return "You accepted the path of every task, so nothing was left to correct.".into();
        }
        match (self.iterations, view.last_iteration) {
            (Some(k), Some(last)) if last >= k => format!("All {k} iterations are done."),
            (Some(0), None) => "The run had no iterations.".into(),
            _ => "The run was stopped before its last iteration (the orchestrator's output says why)."
                .into(),
        }
    }

    /// What a tab of `role` shows for `view`: `present`, `waiting` or `done`.
    pub fn state(&self, view: &View, role: Role) -> Value {
        let tally = json!({"accepted": view.tally.accepted, "corrected": view.tally.corrected,
            "timed_out": view.tally.timed_out});
        let in_play = self.tasks.map(|t| t.saturating_sub(view.tally.accepted));
        if view.done {
            // w^K inline: the process ends soon after SHUTDOWN, so the page cannot ask later.
            let learned = view.final_weights.as_ref().map(|f| {
                use base64::Engine as _;
                let b64 = base64::engine::general_purpose::STANDARD.encode(&f.png);
                json!({"png": format!("data:image/png;base64,{b64}"),
                    "low": f.range.0, "high": f.range.1})
            });
            let (u, u_final) = match (&view.final_motions, &view.last_u) {
                (Some(u), _) => (Some(u.as_ref().clone()), true),
                (None, Some(u)) => (Some(u.as_ref().clone()), false),
                (None, None) => (None, false),
            };
            return json!({"type": "done", "role": role.as_str(), "tally": tally,
                "why": self.ending(view), "final_weights": learned,
                "u": u, "u_final": u_final, "in_play": in_play});
        }
        let Some(p) = &view.presented else {
            return json!({"type": "waiting", "role": role.as_str(), "tally": tally,
                "in_play": in_play, "timed_out": view.timed_out});
        };
        let (low, high) = weight_range(&self.map, &p.w);
        json!({
            "type": "present",
            "role": role.as_str(),
            "id": p.id,
            "iteration": p.iteration,
            "iterations": self.iterations,
            "in_play": in_play,
            "start": pose(&self.lattice, p.task.0),
            "goal": pose(&self.lattice, p.task.1),
            "route": route(&self.lattice, &p.vertices),
            "vertices": p.vertices.len(),
            "cost": p.cost,
            "u": p.u,
            "weights": {"url": format!("weights.png?id={}", p.id), "low": low, "high": high},
            "tally": tally,
            "timed_out": view.timed_out,
            "shown_unix_ms": p.shown_unix_ms as u64,
        })
    }

    /// Snap a preview of `edit` for path `id` (or the one presented now), giving up when
    /// `cancelled` says a newer message of the tab made it moot; the `preview` answer, or
    /// `None` when cancelled.
    pub fn preview(
        &self,
        session: &Session,
        connection: u64,
        seq: u64,
        id: Option<u64>,
        edit: &Edit,
        cancelled: &dyn Fn() -> bool,
    ) -> Option<Value> {
        if let Err(e) = session.count_preview(connection) {
            return Some(error(e.to_string()));
        }
        let refused = |reason: String| json!({"type": "preview", "seq": seq, "id": id, "ok": false, "reason": reason});
        let Some(p) = session.presented() else {
            return Some(refused("no path is presented now".into()));
        };
        if id.is_some_and(|id| id != p.id) {
            return Some(refused(format!(
                "path {} is no longer presented (the page is behind): the edit was not snapped",
                id.unwrap_or_default()
            )));
        }
        let started = Instant::now();
        let snapped = self.snap(&p, edit, cancelled);
        let ms = started.elapsed().as_secs_f64() * 1e3;
        match snapped {
            Ok((q, cost)) => Some(
                json!({"type": "preview", "seq": seq, "id": p.id, "ok": true,
                "route": route(&self.lattice, &q), "cost": cost, "ms": ms}),
            ),
            Err(Refused::Cancelled) => None,
            Err(Refused::Snap(e)) => {
                let suggestion = e
                    .suggestion()
                    .map(|(via, [col, row])| json!({"via": via, "cell": [col, row]}));
                Some(
                    json!({"type": "preview", "seq": seq, "id": p.id, "ok": false,
                    "reason": e.to_string(), "suggestion": suggestion, "ms": ms}),
                )
            }
            Err(Refused::Same) => Some(json!({"type": "preview", "seq": seq, "id": p.id,
                "ok": false, "reason": SAME_AS_PRESENTED, "ms": ms})),
        }
    }

    /// Correct path `id` with `edit` from tab `connection` (snapped again, so what is sent is
    /// what the presented weights give); the replies for that tab.
    pub fn submit(
        &self,
        session: &Session,
        connection: u64,
        id: u64,
        edit: Edit,
        page_ms: Option<f64>,
    ) -> Vec<Value> {
        if session.role(connection) != Role::Control {
            return vec![error(crate::session::AnswerError::ReadOnly.to_string())];
        }
        let Some(p) = session.presented().filter(|p| p.id == id) else {
            return vec![error(format!(
                "path {id} is not the one presented now (it was answered already, or the page is behind)"
            ))];
        };
        let (q, cost) = match self.snap(&p, &edit, &|| false) {
            Ok(s) => s,
            Err(Refused::Snap(e)) => return vec![error(format!("not sent: {e}"))],
            Err(Refused::Same) => return vec![error(format!("not sent: {SAME_AS_PRESENTED}"))],
            Err(Refused::Cancelled) => return vec![error("not sent: cancelled".into())],
        };
        let action = match edit {
            Edit::Via(_) => Action::Via,
            Edit::Stroke(_) => Action::Stroke,
        };
        let answer = PersonAnswer::Correct(q.clone());
        self.take(session, connection, id, answer, |p, previews, opens| {
            ActionRecord::answered(
                p,
                action,
                Some(edit),
                Some((q, cost)),
                page_ms,
                (previews, opens),
            )
        })
    }

    /// Accept path `id` from tab `connection`; the replies for that tab.
    pub fn accept(
        &self,
        session: &Session,
        connection: u64,
        id: u64,
        page_ms: Option<f64>,
    ) -> Vec<Value> {
        self.take(
            session,
            connection,
            id,
            PersonAnswer::Accept,
            |p, previews, opens| {
                ActionRecord::answered(p, Action::Accept, None, None, page_ms, (previews, opens))
            },
        )
    }

    /// Answer message `msg` of tab `connection`: the replies for that tab. A preview gives up
    /// (no reply) once `cancelled` says a newer message of the tab made it moot.
    pub fn handle(
        &self,
        session: &Session,
        connection: u64,
        msg: FromPage,
        cancelled: &dyn Fn() -> bool,
    ) -> Vec<Value> {
        match msg {
            FromPage::Preview { seq, id, edit } => self
                .preview(session, connection, seq, id, &edit, cancelled)
                .into_iter()
                .collect(),
            FromPage::Submit { id, edit, page_ms } => {
                self.submit(session, connection, id, edit, page_ms)
            }
            FromPage::Accept { id, page_ms } => self.accept(session, connection, id, page_ms),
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
    fn snap(
        &self,
        p: &Presented,
        edit: &Edit,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<(Vec<VertexId>, f64), Refused> {
        let s = self
            .snapper
            .snap_until(edit, p.task, &p.w, &p.u, cancelled)
            .map_err(|e| match e {
                SnapError::Cancelled => Refused::Cancelled,
                e => Refused::Snap(e),
            })?;
        if s.vertices == p.vertices {
            return Err(Refused::Same);
        }
        Ok((s.vertices, s.cost))
    }
}

const SAME_AS_PRESENTED: &str = "the correction is the presented path itself: press Accept instead";

/// Why an edit is not a correction to send.
enum Refused {
    Snap(SnapError),
    Same,
    Cancelled,
}

/// An `error` message for the page.
pub fn error(message: String) -> Value {
    json!({"type": "error", "message": message})
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::{Planner, PrimitiveSet};

    fn board() -> Board {
        let map = Arc::new(CostMap::campus());
        let lattice = Arc::new(Lattice::build(&map, &PrimitiveSet::paper()));
        Board {
            snapper: Snapper::new(Arc::clone(&map), Arc::clone(&lattice)),
            map,
            lattice,
            iterations: Some(6),
            tasks: Some(3),
            answer_timeout_s: None,
            instruction: None,
        }
    }

    /// A route decoded as the page decodes it, with `hello`'s motions: the cells it passes.
    fn decode(hello: &Value, route: &Value) -> Vec<(i64, i64)> {
        let s = &route["start"];
        let (mut col, mut row, mut h) = (
            s[0].as_i64().unwrap_or(-1),
            s[1].as_i64().unwrap_or(-1),
            s[2].as_u64().unwrap_or(0) as usize,
        );
        let mut cells = vec![(col, row)];
        for k in route["moves"].as_array().into_iter().flatten() {
            let m = &hello["motions"][h][k.as_u64().unwrap_or(0) as usize];
            col += m["end"][0].as_i64().unwrap_or(0);
            row += m["end"][1].as_i64().unwrap_or(0);
            h = m["end_heading"].as_u64().unwrap_or(0) as usize;
            cells.push((col, row));
        }
        cells
    }

    #[test]
    fn a_route_decodes_to_the_path_it_was_made_of() {
        let b = board();
        let hello = b.hello(Role::Control);
        let mut planner = Planner::shared(Arc::clone(&b.lattice));
        let (w, u) = (
            vec![1.0; b.lattice.cells()],
            vec![1.0; b.lattice.primitives().len()],
        );
        use rand::SeedableRng as _;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let task = planner::draw_tasks(&mut planner, &mut rng, 1, &[]).expect("a task")[0];
        let path = planner
            .plan(&w, &u, task.start, task.goal)
            .expect("a path on campus")
            .vertices;
        let cells: Vec<(i64, i64)> = path
            .iter()
            .filter_map(|&v| b.lattice.pose(v))
            .map(|p| (p.col as i64, p.row as i64))
            .collect();
        let r = route(&b.lattice, &path);
        assert_eq!(decode(&hello, &r), cells);
        assert_eq!(r["moves"].as_array().map(Vec::len), Some(path.len() - 1));
        // the page draws each step along its motion's swept polyline: the same points as the
        // server's drawing of the path
        let drawn = crate::picture::path_points(&b.lattice, &path);
        assert_eq!(
            drawn.len(),
            1 + r["moves"].as_array().map_or(0, |m| {
                m.iter()
                    .enumerate()
                    .map(|(i, k)| {
                        let h = b.lattice.pose(path[i]).map_or(0, |p| p.heading);
                        hello["motions"][h][k.as_u64().unwrap_or(0) as usize]["line"]
                            .as_array()
                            .map_or(0, |l| l.len() - 1)
                    })
                    .sum::<usize>()
            })
        );
    }

    #[test]
    fn the_motions_are_named_in_words() {
        let hello = board().hello(Role::Control);
        let texts: Vec<&str> = hello["classes"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|c| c["text"].as_str())
            .collect();
        assert_eq!(
            texts,
            [
                "straight ahead, 1 cell",
                "left turn: 1 cell ahead, 1 cell to the left, turning 90°",
                "left turn: 1 cell ahead, 2 cells to the left, turning 90°",
                "left turn: 2 cells ahead, 1 cell to the left, turning 90°",
                "right turn: 1 cell ahead, 1 cell to the right, turning 90°",
                "right turn: 1 cell ahead, 2 cells to the right, turning 90°",
                "right turn: 2 cells ahead, 1 cell to the right, turning 90°",
            ]
        );
    }

    #[test]
    fn the_end_says_why_the_run_ended() {
        let b = board();
        let mut view = Session::default().view();
        view.done = true;
        view.last_iteration = Some(3);
        view.tally.accepted = 3;
        assert!(b.state(&view, Role::Control)["why"]
            .as_str()
            .is_some_and(|w| w.starts_with("You accepted the path of every task")));
        view.tally.accepted = 1;
        view.last_iteration = Some(6);
        assert_eq!(
            b.state(&view, Role::Control)["why"],
            json!("All 6 iterations are done.")
        );
        view.last_iteration = Some(2);
        assert!(b.state(&view, Role::Control)["why"]
            .as_str()
            .is_some_and(|w| w.starts_with("The run was stopped before its last iteration")));
    }
}
