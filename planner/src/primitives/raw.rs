//! Motions as primitive files give them, and how they become a lattice's primitive set.
//!
//! A primitive file (`super::nav2` for Nav2's Smac lattice JSON, `super::sbpl` for SBPL's
//! `.mprim`) lists, per start heading, motions as poses in metres and radians relative to the
//! start pose, in the world frame (x east, y north). They become lattice motions here:
//! - poses are divided by the file's resolution (one file cell is one cost cell) and placed in
//!   map coordinates (x = col, y = row, north toward row 0), from the start cell's centre;
//! - the end pose must be a lattice point: whole cells within [`END_TOLERANCE_CELLS`] and the
//!   end heading's angle within [`END_TOLERANCE_RAD`], else the primitive is named in an error;
//! - the travel time of a motion that moves is its swept length at the nominal speed of one
//!   cell per second; a turn in place has no length and takes `|Δθ| / ω` (ω the angular speed,
//!   1 rad/s unless `--angular-speed` says otherwise), so it is never free; SBPL's
//!   `additionalactioncostmult` multiplies either;
//! - motions fall into motion classes, one weight `u_l` each: the same motion at every start
//!   heading. The parser gives each motion its class key; classes are named and ordered here.

use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use super::set::{Motion, MotionClass, PrimitiveSet, Turn, NOMINAL_SPEED};

/// How far (in cells) a file's end position may lie from a whole cell.
pub const END_TOLERANCE_CELLS: f64 = 1e-3;

/// How far (in radians) a file's end yaw may lie from its end heading's angle.
pub const END_TOLERANCE_RAD: f64 = 1e-3;

/// How far (in cells) a primitive's poses may reach from its start.
pub const MAX_REACH_CELLS: f64 = 1024.0;

/// A primitive file that cannot be used: the file, the line where one applies, what is wrong
/// and what was expected.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct PrimitiveFileError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line, where one applies.
    pub line: Option<usize>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl PrimitiveFileError {
    /// An error about `path` (at `line`).
    pub fn new(path: &Path, line: Option<usize>, message: impl Into<String>) -> Self {
        Self {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }
}

/// What identifies a motion class across start headings, as a parser sees it.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum ClassKey {
    /// SBPL: the `primID`.
    Id(u32),
    /// Nav2: the heading change in heading steps (counter-clockwise positive), whether it turns
    /// in place, and its rank among the motions of one start heading with the same two.
    Change {
        /// End heading index minus start heading index, wrapped to `(−N/2, N/2]`.
        steps: i64,
        /// Whether it turns in place.
        in_place: bool,
        /// 0 for the first such motion of a start heading, 1 for the second, …
        rank: usize,
    },
}

/// One motion as a file gives it, before it is placed on the lattice.
#[derive(Debug, Clone)]
pub struct RawMotion {
    /// How errors name it: `trajectory_id 12 (primitives[12])`, `primID 3 at startangle_c 1`.
    pub label: String,
    /// Line of the file where it starts, if the format has lines.
    pub line: Option<usize>,
    /// Start heading index.
    pub start: usize,
    /// End heading index.
    pub end_heading: usize,
    /// Poses `(x, y, yaw)` in metres and radians relative to the start, world frame, from the
    /// first pose after the start (a leading start pose `(0, 0, θ₀)` is harmless) to the end.
    pub poses: Vec<(f64, f64, f64)>,
    /// Whether the file says it turns in place.
    pub in_place: bool,
    /// A factor on its travel time (SBPL's `additionalactioncostmult`; 1 for Nav2).
    pub time_factor: f64,
    /// Its class key.
    pub key: ClassKey,
}

/// `a` wrapped to `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// The set of `raw` motions over headings at `angles`, with cells of `resolution` metres.
pub fn build_set(
    path: &Path,
    resolution: f64,
    angles: &[f64],
    raw: Vec<RawMotion>,
    omega: f64,
) -> Result<PrimitiveSet, PrimitiveFileError> {
    let n = angles.len();
    let mut placed: Vec<(ClassKey, Turn, usize, Motion)> = Vec::with_capacity(raw.len());
    for r in raw {
        let bad = |m: String| PrimitiveFileError::new(path, r.line, format!("{}: {m}", r.label));
        if r.start >= n || r.end_heading >= n {
            return Err(bad(format!(
                "start heading {} and end heading {}: expected 0 to {}",
                r.start,
                r.end_heading,
                n - 1
            )));
        }
        let Some(&(ex, ey, eyaw)) = r.poses.last() else {
            return Err(bad("has no poses: expected at least the end pose".into()));
        };
        if r.poses
            .iter()
            .any(|p| !(p.0.is_finite() && p.1.is_finite() && p.2.is_finite()))
        {
            return Err(bad("has a pose that is not a finite number".into()));
        }
        if let Some(p) = r.poses.iter().find(|p| {
            (p.0 / resolution).abs() > MAX_REACH_CELLS || (p.1 / resolution).abs() > MAX_REACH_CELLS
        }) {
            return Err(bad(format!(
                "has a pose at ({}, {}) m, more than {MAX_REACH_CELLS} cells from the start: expected a motion primitive",
                p.0, p.1
            )));
        }
        let (cx, cy) = (ex / resolution, ey / resolution);
        let (ix, iy) = (cx.round(), cy.round());
        if (cx - ix).abs() > END_TOLERANCE_CELLS || (cy - iy).abs() > END_TOLERANCE_CELLS {
            return Err(bad(format!(
                "ends at ({cx:.4}, {cy:.4}) cells: expected a lattice point (whole cells within {END_TOLERANCE_CELLS})"
            )));
        }
        let yaw_off = wrap_angle(eyaw - angles[r.end_heading]).abs();
        if yaw_off > END_TOLERANCE_RAD {
            return Err(bad(format!(
                "ends at yaw {eyaw:.5} rad: expected the angle of end heading {}, {:.5} rad (within {END_TOLERANCE_RAD})",
                r.end_heading, angles[r.end_heading]
            )));
        }
        let end = (ix as i64, -(iy as i64));
        if r.in_place && end != (0, 0) {
            return Err(bad(format!(
                "turns in place but ends {end:?} cells away: expected (0, 0)"
            )));
        }
        // World (x east, y north) in cells to map (col, row): row grows southward.
        let mut polyline = Vec::with_capacity(r.poses.len() + 1);
        polyline.push((0.5, 0.5));
        for &(x, y, _) in &r.poses {
            polyline.push((0.5 + x / resolution, 0.5 - y / resolution));
        }
        let last = polyline.len() - 1;
        polyline[last] = (end.0 as f64 + 0.5, end.1 as f64 + 0.5);
        let length: f64 = polyline
            .windows(2)
            .map(|s| (s[1].0 - s[0].0).hypot(s[1].1 - s[0].1))
            .sum();
        let in_place = end == (0, 0) && length < 1e-9;
        if in_place {
            polyline = vec![(0.5, 0.5), (0.5, 0.5)];
        }
        let turn_angle = wrap_angle(angles[r.end_heading] - angles[r.start]);
        let time = if in_place {
            turn_angle.abs() / omega
        } else {
            length / NOMINAL_SPEED
        } * r.time_factor;
        if !(time.is_finite() && time > 0.0) {
            return Err(bad(format!(
                "travel time {time}: expected a positive time (a motion that neither moves nor turns, or a cost factor ≤ 0)"
            )));
        }
        let (hx, hy) = (angles[r.start].cos(), angles[r.start].sin());
        let turn = if in_place {
            Turn::InPlace
        } else if ex * hx + ey * hy < 0.0 {
            Turn::Reverse
        } else if turn_angle.abs() < 1e-9 {
            Turn::Straight
        } else if turn_angle > 0.0 {
            Turn::Left
        } else {
            Turn::Right
        };
        placed.push((
            r.key,
            turn,
            r.start,
            Motion {
                class: 0,
                label: r.label,
                polyline,
                end,
                end_heading: r.end_heading,
                time,
            },
        ));
    }
    // Classes: one per key, ordered by the key; its turn is that of its first motion.
    let mut keys: Vec<(ClassKey, Turn)> = Vec::new();
    for (k, t, _, _) in &placed {
        if !keys.iter().any(|(x, _)| x == k) {
            keys.push((k.clone(), *t));
        }
    }
    let order = |t: Turn| match t {
        Turn::Straight => 0,
        Turn::Left => 1,
        Turn::Right => 2,
        Turn::InPlace => 3,
        Turn::Reverse => 4,
    };
    keys.sort_by(|a, b| match (&a.0, &b.0) {
        (ClassKey::Id(x), ClassKey::Id(y)) => x.cmp(y),
        (
            ClassKey::Change {
                steps: s1,
                rank: r1,
                ..
            },
            ClassKey::Change {
                steps: s2,
                rank: r2,
                ..
            },
        ) => (order(a.1), s1.abs(), *s1 < 0, *r1).cmp(&(order(b.1), s2.abs(), *s2 < 0, *r2)),
        _ => a.0.cmp(&b.0),
    });
    let classes: Vec<MotionClass> = keys
        .iter()
        .map(|(k, t)| MotionClass {
            name: class_name(k, *t),
            turn: *t,
        })
        .collect();
    let mut motions: Vec<Vec<Motion>> = vec![Vec::new(); n];
    for (k, _, start, mut m) in placed {
        m.class = keys.iter().position(|(x, _)| *x == k).unwrap_or(0);
        motions[start].push(m);
    }
    if let Some(h) = motions.iter().position(Vec::is_empty) {
        return Err(PrimitiveFileError::new(
            path,
            None,
            format!("start heading {h} has no primitives: expected at least one per heading"),
        ));
    }
    PrimitiveSet::from_motions(classes, angles.to_vec(), motions, Some(resolution))
        .map_err(|e| PrimitiveFileError::new(path, None, e.0))
}

/// The name of a class in figures and results: `straight`, `left 2`, `in place right 1`,
/// `reverse`, `#2` suffixes for a second class of the same kind; SBPL: `3:left`.
fn class_name(key: &ClassKey, turn: Turn) -> String {
    match key {
        ClassKey::Id(id) => format!("{id}:{}", turn.name()),
        ClassKey::Change { steps, rank, .. } => {
            let mut s = match turn {
                Turn::Straight => "straight".to_string(),
                Turn::Left => format!("left {steps}"),
                Turn::Right => format!("right {}", -steps),
                Turn::InPlace if *steps >= 0 => format!("in place left {steps}"),
                Turn::InPlace => format!("in place right {}", -steps),
                Turn::Reverse => format!("reverse {steps:+}"),
            };
            if *rank > 0 {
                s.push_str(&format!(" #{}", rank + 1));
            }
            s
        }
    }
}
