//! Motion primitives: the controls a robot applies between lattice points (DESIGN §3).
//!
//! A primitive is data: an end offset `(a, b)` (`a` cells to the robot's left, `b` cells forward),
//! a heading change in quarter turns counter-clockwise, and its swept path as a polyline in the
//! robot's local frame (x forward, y left), starting at the origin facing +x. The same set applies
//! at every heading, rotated.
//!
//! Geometry of the paper's set (DESIGN §3):
//! - straight `(0, 1, 0)`: the segment from (0, 0) to (1, 0);
//! - `(±1, 1, ±π/2)`: a quarter circle of radius 1;
//! - `(±2, 1, ±π/2)` and `(±1, 2, ±π/2)`: a cubic Bézier curve from the start pose to the end pose
//!   whose inner control points lie on the start and end tangents at half the chord length from
//!   the ends (tangent-continuous at both ends; not a composition of other primitives);
//! - right turns are the exact mirror images (y ↦ −y) of the left turns.
//!
//! Every curve is sampled as a polyline of [`SEGMENTS`] segments; its length is the primitive's
//! length, and its travel time at the nominal speed of 1 cell per second is `t_l`.

use std::f64::consts::FRAC_PI_2;

/// Headings of the paper's lattice: 0 east, 1 north, 2 west, 3 south.
pub const HEADINGS: usize = 4;

/// Unit step `(dcol, drow)` of each heading; north points toward row 0.
pub const HEADING_STEP: [(i64, i64); HEADINGS] = [(1, 0), (0, -1), (-1, 0), (0, 1)];

/// Segments per curved primitive polyline (DESIGN §3: 64 or more).
pub const SEGMENTS: usize = 64;

/// Nominal speed in cells per second: travel time `t_l = length / speed`.
pub const NOMINAL_SPEED: f64 = 1.0;

/// How a motion class moves: which way it turns, or whether it turns in place or backs up. User
/// preferences often depend only on this.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Turn {
    /// No heading change.
    Straight,
    /// Counter-clockwise as seen on the map.
    Left,
    /// Clockwise as seen on the map.
    Right,
    /// A rotation on the spot: the heading changes, the position does not.
    InPlace,
    /// Backwards: the end lies behind the start heading.
    Reverse,
}

impl Turn {
    /// The lower-case name used in files and figures: `straight`, `left`, `right`, `in_place`,
    /// `reverse`.
    pub fn name(self) -> &'static str {
        match self {
            Turn::Straight => "straight",
            Turn::Left => "left",
            Turn::Right => "right",
            Turn::InPlace => "in_place",
            Turn::Reverse => "reverse",
        }
    }

    /// The turn of a name written by [`Turn::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        [
            Turn::Straight,
            Turn::Left,
            Turn::Right,
            Turn::InPlace,
            Turn::Reverse,
        ]
        .into_iter()
        .find(|t| t.name() == name)
    }
}

/// One motion primitive.
#[derive(Debug, Clone, PartialEq)]
pub struct Primitive {
    /// A short stable name, e.g. `L(1,2)`.
    pub name: String,
    /// Cells to the robot's left at the end (`a`).
    pub left: i32,
    /// Cells forward at the end (`b`).
    pub forward: i32,
    /// Heading change in quarter turns, counter-clockwise positive (−3 to 3).
    pub quarter_turns: i32,
    /// The swept path in the local frame (x forward, y left), from (0, 0) to (forward, left).
    pub polyline: Vec<(f64, f64)>,
}

impl Primitive {
    /// Build a primitive from its end pose and swept path. The polyline must start at the origin
    /// and end at `(forward, left)` (within 1e-9; the end is then snapped exactly).
    pub fn new(
        name: impl Into<String>,
        left: i32,
        forward: i32,
        quarter_turns: i32,
        mut polyline: Vec<(f64, f64)>,
    ) -> Result<Self, PrimitiveError> {
        let name = name.into();
        if polyline.len() < 2 {
            return Err(PrimitiveError(format!(
                "primitive {name}: its swept path needs at least 2 points"
            )));
        }
        if !(-3..=3).contains(&quarter_turns) {
            return Err(PrimitiveError(format!(
                "primitive {name}: heading change of {quarter_turns} quarter turns, expected −3 to 3"
            )));
        }
        let first = polyline[0];
        let last = polyline[polyline.len() - 1];
        let end = (forward as f64, left as f64);
        if first.0.hypot(first.1) > 1e-9 || (last.0 - end.0).hypot(last.1 - end.1) > 1e-9 {
            return Err(PrimitiveError(format!(
                "primitive {name}: swept path must run from (0, 0) to (forward, left) = {end:?}"
            )));
        }
        if polyline
            .iter()
            .any(|p| !p.0.is_finite() || !p.1.is_finite())
        {
            return Err(PrimitiveError(format!(
                "primitive {name}: swept path has a non-finite point"
            )));
        }
        polyline[0] = (0.0, 0.0);
        let n = polyline.len();
        polyline[n - 1] = end;
        Ok(Self {
            name,
            left,
            forward,
            quarter_turns,
            polyline,
        })
    }

    /// Length of the swept polyline, in cells.
    pub fn length(&self) -> f64 {
        polyline_length(&self.polyline)
    }

    /// Travel time `t_l` at the nominal speed.
    pub fn time(&self) -> f64 {
        self.length() / NOMINAL_SPEED
    }

    /// Which way the primitive turns.
    pub fn turn(&self) -> Turn {
        match self.quarter_turns.signum() {
            0 => Turn::Straight,
            1 => Turn::Left,
            _ => Turn::Right,
        }
    }

    /// The mirror image (left and right swapped).
    pub fn mirrored(&self, name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            left: -self.left,
            forward: self.forward,
            quarter_turns: -self.quarter_turns,
            polyline: self.polyline.iter().map(|&(x, y)| (x, -y)).collect(),
        }
    }
}

/// A motion class: what one motion weight `u_l` stands for. In the paper's set each primitive is
/// its own class; in a set read from a file a class is the same motion at every start heading
/// (SBPL: the `primID`; Nav2: the heading change, turning or in place).
#[derive(Debug, Clone, PartialEq)]
pub struct MotionClass {
    /// A short stable name used in figures and results, e.g. `L(1,2)`, `left 2`, `3:reverse`.
    pub name: String,
    /// How it moves.
    pub turn: Turn,
}

impl MotionClass {
    /// How it moves.
    pub fn turn(&self) -> Turn {
        self.turn
    }
}

/// One motion at one start heading, placed in map coordinates: what the lattice makes edges of.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Its motion class `l` (the index of its weight in `u`).
    pub class: usize,
    /// Where it came from, for messages: `L(1,1) at heading 2`, `trajectory_id 12`, …
    pub label: String,
    /// The swept path in map coordinates relative to the start cell's corner (x = col, y = row),
    /// from the start cell's centre `(0.5, 0.5)` to the end cell's centre.
    pub polyline: Vec<(f64, f64)>,
    /// End cell offset `(dcol, drow)`.
    pub end: (i64, i64),
    /// Heading at the end.
    pub end_heading: usize,
    /// Travel time `t`: the length at the nominal speed, or `|Δθ| / ω` for a turn in place,
    /// times SBPL's `additionalactioncostmult`.
    pub time: f64,
}

impl Motion {
    /// Length of the swept polyline, in cells.
    pub fn length(&self) -> f64 {
        polyline_length(&self.polyline)
    }
}

fn polyline_length(polyline: &[(f64, f64)]) -> f64 {
    polyline
        .windows(2)
        .map(|s| (s[1].0 - s[0].0).hypot(s[1].1 - s[0].1))
        .sum()
}

/// An ordered set of motion classes and, per start heading, the motions of the lattice; the
/// index of a class is its motion feature index `l`.
#[derive(Debug, Clone, PartialEq)]
pub struct PrimitiveSet {
    classes: Vec<MotionClass>,
    /// Angle of each heading in radians, counter-clockwise from east.
    angles: Vec<f64>,
    /// `motions[h]`: the motions that start at heading `h`, in edge order.
    motions: Vec<Vec<Motion>>,
    /// The primitives in the robot's frame when the set was made of them (the paper's).
    local: Vec<Primitive>,
    /// Metres per cell of the file the set came from, when it says.
    resolution_m: Option<f64>,
}

impl PrimitiveSet {
    /// A set from a list of primitives in the robot's frame, applied at the four headings
    /// (at least one; no two with the same end pose).
    pub fn new(primitives: Vec<Primitive>) -> Result<Self, PrimitiveError> {
        if primitives.is_empty() {
            return Err(PrimitiveError(
                "a primitive set needs at least one primitive".into(),
            ));
        }
        if primitives.len() > u8::MAX as usize {
            return Err(PrimitiveError(format!(
                "{} primitives: at most 255 are supported",
                primitives.len()
            )));
        }
        for (i, a) in primitives.iter().enumerate() {
            for b in &primitives[..i] {
                if (a.left, a.forward, a.quarter_turns) == (b.left, b.forward, b.quarter_turns) {
                    return Err(PrimitiveError(format!(
                        "primitives {} and {} have the same end pose",
                        b.name, a.name
                    )));
                }
            }
        }
        Ok(Self::of_local(primitives))
    }

    /// The set of primitives already checked: each is its own class, placed at the four
    /// headings by exact quarter-turn rotation.
    fn of_local(primitives: Vec<Primitive>) -> Self {
        let classes = primitives
            .iter()
            .map(|p| MotionClass {
                name: p.name.clone(),
                turn: p.turn(),
            })
            .collect();
        let motions = (0..HEADINGS)
            .map(|h| {
                primitives
                    .iter()
                    .enumerate()
                    .map(|(l, p)| {
                        let fwd = HEADING_STEP[h];
                        let left = HEADING_STEP[(h + 1) % HEADINGS];
                        let end = (
                            p.forward as i64 * fwd.0 + p.left as i64 * left.0,
                            p.forward as i64 * fwd.1 + p.left as i64 * left.1,
                        );
                        let end_heading =
                            (h as i64 + p.quarter_turns as i64).rem_euclid(HEADINGS as i64);
                        Motion {
                            class: l,
                            label: format!("{} at heading {h}", p.name),
                            polyline: placed_polyline(p, h),
                            end,
                            end_heading: end_heading as usize,
                            time: p.time(),
                        }
                    })
                    .collect()
            })
            .collect();
        Self {
            classes,
            angles: (0..HEADINGS).map(|h| FRAC_PI_2 * h as f64).collect(),
            motions,
            local: primitives,
            resolution_m: None,
        }
    }

    /// A set of motion classes and per-heading motions, as a primitive file describes them.
    /// Checks: 1 to 255 classes, each used; `angles.len()` headings (at least one, finite
    /// angles), each with 1 to 255 motions of known classes ending at a known heading, finite
    /// polylines from the start cell's centre to the end cell's centre, travel times `> 0`, and
    /// no two motions of one start heading with the same end.
    pub fn from_motions(
        classes: Vec<MotionClass>,
        angles: Vec<f64>,
        motions: Vec<Vec<Motion>>,
        resolution_m: Option<f64>,
    ) -> Result<Self, PrimitiveError> {
        let bad = |m: String| Err(PrimitiveError(m));
        if classes.is_empty() || classes.len() > u8::MAX as usize {
            return bad(format!(
                "{} motion classes: expected 1 to 255",
                classes.len()
            ));
        }
        if angles.is_empty() || angles.len() != motions.len() {
            return bad(format!(
                "{} heading angles for {} start headings: expected one angle per heading, at least one",
                angles.len(),
                motions.len()
            ));
        }
        if let Some(a) = angles.iter().find(|a| !a.is_finite()) {
            return bad(format!("heading angle {a}: expected a finite number"));
        }
        let n = angles.len();
        let mut used = vec![false; classes.len()];
        for (h, list) in motions.iter().enumerate() {
            if list.is_empty() || list.len() > u8::MAX as usize {
                return bad(format!(
                    "start heading {h} has {} motions: expected 1 to 255",
                    list.len()
                ));
            }
            for (i, m) in list.iter().enumerate() {
                if m.class >= classes.len() {
                    return bad(format!(
                        "{}: motion class {} of {}",
                        m.label,
                        m.class,
                        classes.len()
                    ));
                }
                used[m.class] = true;
                if m.end_heading >= n {
                    return bad(format!(
                        "{}: end heading {}: expected 0 to {}",
                        m.label,
                        m.end_heading,
                        n - 1
                    ));
                }
                if !(m.time.is_finite() && m.time > 0.0) {
                    return bad(format!(
                        "{}: travel time {}: expected a finite number > 0",
                        m.label, m.time
                    ));
                }
                let (first, last) = match (m.polyline.first(), m.polyline.last()) {
                    (Some(f), Some(l)) if m.polyline.len() >= 2 => (*f, *l),
                    _ => {
                        return bad(format!(
                            "{}: its swept path needs at least 2 points",
                            m.label
                        ))
                    }
                };
                if m.polyline
                    .iter()
                    .any(|p| !p.0.is_finite() || !p.1.is_finite())
                {
                    return bad(format!("{}: swept path has a non-finite point", m.label));
                }
                let end = (m.end.0 as f64 + 0.5, m.end.1 as f64 + 0.5);
                if first != (0.5, 0.5) || last != end {
                    return bad(format!(
                        "{}: swept path must run from the start cell's centre (0.5, 0.5) to the end cell's centre {end:?}",
                        m.label
                    ));
                }
                if let Some(o) = list[..i]
                    .iter()
                    .find(|o| (o.end, o.end_heading) == (m.end, m.end_heading))
                {
                    return bad(format!(
                        "{} and {} start at heading {h} and both end at offset {:?} heading {}: expected one motion per end",
                        o.label, m.label, m.end, m.end_heading
                    ));
                }
            }
        }
        if let Some(l) = used.iter().position(|u| !u) {
            return bad(format!(
                "motion class {} ({}) has no motion",
                l, classes[l].name
            ));
        }
        Ok(Self {
            classes,
            angles,
            motions,
            local: Vec::new(),
            resolution_m,
        })
    }

    /// The paper's control set, in this order (the motion feature index `l`):
    /// straight (0, 1, 0); left (1, 1, π/2), (2, 1, π/2), (1, 2, π/2); right (−1, 1, −π/2),
    /// (−2, 1, −π/2), (−1, 2, −π/2).
    pub fn paper() -> Self {
        let straight = Primitive {
            name: "S(0,1)".into(),
            left: 0,
            forward: 1,
            quarter_turns: 0,
            polyline: vec![(0.0, 0.0), (1.0, 0.0)],
        };
        let lefts = [
            quarter_circle(),
            bezier_turn("L(2,1)", 2, 1),
            bezier_turn("L(1,2)", 1, 2),
        ];
        let rights: Vec<Primitive> = lefts
            .iter()
            .map(|p| p.mirrored(p.name.replacen('L', "R", 1).replace("R(", "R(-")))
            .collect();
        let mut all = vec![straight];
        all.extend(lefts);
        all.extend(rights);
        Self::of_local(all)
    }

    /// Number of motion classes `|B|` (the length of `u`).
    pub fn len(&self) -> usize {
        self.classes.len()
    }

    /// Whether the set is empty (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.classes.is_empty()
    }

    /// Motion class `l`.
    pub fn get(&self, l: usize) -> &MotionClass {
        &self.classes[l]
    }

    /// All motion classes in feature order.
    pub fn iter(&self) -> impl Iterator<Item = &MotionClass> {
        self.classes.iter()
    }

    /// Number of headings `N`.
    pub fn headings(&self) -> usize {
        self.angles.len()
    }

    /// The angle of each heading, radians counter-clockwise from east (north toward row 0).
    pub fn angles(&self) -> &[f64] {
        &self.angles
    }

    /// The motions that start at heading `h`, in edge order.
    pub fn motions(&self, h: usize) -> &[Motion] {
        &self.motions[h]
    }

    /// The primitives in the robot's frame, when the set was made of them (the paper's set and
    /// sets given to [`PrimitiveSet::new`]); empty for a set read from a primitive file.
    pub fn local(&self) -> &[Primitive] {
        &self.local
    }

    /// Metres per cell of the primitive file, when the set came from one.
    pub fn resolution_m(&self) -> Option<f64> {
        self.resolution_m
    }

    /// Travel times `t_l` per class, when every motion of a class takes the same time (the
    /// paper's set); `None` otherwise.
    pub fn times(&self) -> Option<Vec<f64>> {
        let mut t: Vec<Option<f64>> = vec![None; self.classes.len()];
        for m in self.motions.iter().flatten() {
            match t[m.class] {
                None => t[m.class] = Some(m.time),
                Some(x) if x == m.time => {}
                Some(_) => return None,
            }
        }
        t.into_iter().collect()
    }
}

/// A primitive or primitive set that does not make sense.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct PrimitiveError(pub String);

/// The left quarter circle of radius 1 from (0, 0) facing +x to (1, 1) facing +y.
fn quarter_circle() -> Primitive {
    let polyline = (0..=SEGMENTS)
        .map(|k| {
            let a = FRAC_PI_2 * k as f64 / SEGMENTS as f64;
            (a.sin(), 1.0 - a.cos())
        })
        .collect();
    Primitive::new("L(1,1)", 1, 1, 1, polyline).unwrap_or_else(|e| panic!("{e}"))
}

/// A left quarter turn ending `left` cells to the left and `forward` cells ahead, facing +y:
/// a cubic Bézier with control points on the end tangents at half the chord length.
fn bezier_turn(name: &str, left: i32, forward: i32) -> Primitive {
    let p0 = (0.0, 0.0);
    let p3 = (forward as f64, left as f64);
    let h = 0.5 * p3.0.hypot(p3.1);
    let p1 = (h, 0.0); // start tangent +x
    let p2 = (p3.0, p3.1 - h); // end tangent +y
    let polyline = (0..=SEGMENTS)
        .map(|k| {
            let t = k as f64 / SEGMENTS as f64;
            let s = 1.0 - t;
            let (b0, b1, b2, b3) = (s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t);
            (
                b0 * p0.0 + b1 * p1.0 + b2 * p2.0 + b3 * p3.0,
                b0 * p0.1 + b1 * p1.1 + b2 * p2.1 + b3 * p3.1,
            )
        })
        .collect();
    Primitive::new(name, left, forward, 1, polyline).unwrap_or_else(|e| panic!("{e}"))
}

/// The swept path of `p` applied at `heading` in map coordinates relative to the start cell's
/// corner (x = col, y = row), starting at the centre of cell (0, 0).
pub fn placed_polyline(p: &Primitive, heading: usize) -> Vec<(f64, f64)> {
    let fwd = HEADING_STEP[heading % HEADINGS];
    let left = HEADING_STEP[(heading + 1) % HEADINGS];
    // Local (x forward, y left) to map (col, row): exact, since the steps are unit axis vectors.
    let place = |(x, y): (f64, f64)| {
        (
            0.5 + x * fwd.0 as f64 + y * left.0 as f64,
            0.5 + x * fwd.1 as f64 + y * left.1 as f64,
        )
    };
    p.polyline.iter().copied().map(place).collect()
}
