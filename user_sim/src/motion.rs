//! Motion preferences `u*`: one weight per motion class, by the way it moves (paper §IV,
//! DESIGN §5: left turns heavily penalised, right turns slightly; for primitive files with such
//! motions, turns in place 2 and reversing 3).

use planner::{PrimitiveSet, Turn};

/// Hidden motion weights by turn direction; every primitive of a direction gets its weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionPreferences {
    /// Weight of primitives without heading change (default 1.0).
    pub straight: f64,
    /// Weight of clockwise turns (default 1.5, slightly penalised).
    pub right: f64,
    /// Weight of counter-clockwise turns (default 4.0, heavily penalised).
    pub left: f64,
    /// Weight of turns in place (default 2.0; the paper's set has none).
    pub in_place: f64,
    /// Weight of backward motions (default 3.0; the paper's set has none).
    pub reverse: f64,
}

impl Default for MotionPreferences {
    /// The paper's preferences: straight 1.0, right 1.5, left 4.0; and turns in place 2.0,
    /// reverse 3.0.
    fn default() -> Self {
        Self {
            straight: 1.0,
            right: 1.5,
            left: 4.0,
            in_place: 2.0,
            reverse: 3.0,
        }
    }
}

impl MotionPreferences {
    /// `u*`: the weight of each motion class of `primitives` by [`planner::MotionClass::turn`],
    /// in feature order `l`.
    pub fn weights(&self, primitives: &PrimitiveSet) -> Vec<f64> {
        primitives
            .iter()
            .map(|p| match p.turn() {
                Turn::Straight => self.straight,
                Turn::Right => self.right,
                Turn::Left => self.left,
                Turn::InPlace => self.in_place,
                Turn::Reverse => self.reverse,
            })
            .collect()
    }
}
