//! Motion primitives: the controls a robot applies between lattice points (SPEC §3).
//!
//! A primitive is data: an end offset `(a, b)` (`a` cells to the robot's left, `b` cells forward),
//! a heading change in quarter turns counter-clockwise, and its swept path as a polyline in the
//! robot's local frame (x forward, y left), starting at the origin facing +x. The same set applies
//! at every heading, rotated.
//!
//! Geometry of the paper's set (SPEC §3):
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

/// Segments per curved primitive polyline (SPEC §3 asks for 64 or more).
pub const SEGMENTS: usize = 64;

/// Nominal speed in cells per second: travel time `t_l = length / speed`.
pub const NOMINAL_SPEED: f64 = 1.0;

/// Which way a primitive turns; user preferences often depend only on this.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Turn {
    /// No heading change.
    Straight,
    /// Counter-clockwise as seen on the map.
    Left,
    /// Clockwise as seen on the map.
    Right,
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
        self.polyline
            .windows(2)
            .map(|s| (s[1].0 - s[0].0).hypot(s[1].1 - s[0].1))
            .sum()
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

/// An ordered set of primitives; the index of a primitive is its motion feature index `l`.
#[derive(Debug, Clone, PartialEq)]
pub struct PrimitiveSet {
    primitives: Vec<Primitive>,
}

impl PrimitiveSet {
    /// A set from a list of primitives (at least one; no two with the same end pose).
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
        Ok(Self { primitives })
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
        Self { primitives: all }
    }

    /// Number of primitives `|B|`.
    pub fn len(&self) -> usize {
        self.primitives.len()
    }

    /// Whether the set is empty (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.primitives.is_empty()
    }

    /// Primitive `l`.
    pub fn get(&self, l: usize) -> &Primitive {
        &self.primitives[l]
    }

    /// All primitives in feature order.
    pub fn iter(&self) -> impl Iterator<Item = &Primitive> {
        self.primitives.iter()
    }

    /// Travel times `t_l`, in feature order.
    pub fn times(&self) -> Vec<f64> {
        self.primitives.iter().map(Primitive::time).collect()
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
