//! Motion preferences `u*`: one weight per motion primitive, by the way it turns (paper §IV,
//! SPEC §5: left turns heavily penalised, right turns slightly).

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
}

impl Default for MotionPreferences {
    /// The paper's preferences: straight 1.0, right 1.5, left 4.0.
    fn default() -> Self {
        Self {
            straight: 1.0,
            right: 1.5,
            left: 4.0,
        }
    }
}

impl MotionPreferences {
    /// `u*`: the weight of each primitive of `primitives` by [`planner::Primitive::turn`], in
    /// feature order `l`.
    pub fn weights(&self, primitives: &PrimitiveSet) -> Vec<f64> {
        primitives
            .iter()
            .map(|p| match p.turn() {
                Turn::Straight => self.straight,
                Turn::Right => self.right,
                Turn::Left => self.left,
            })
            .collect()
    }
}
