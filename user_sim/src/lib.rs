//! Simulated users with hidden preferences (paper §II and §IV, SPEC §5, §6 and §8).
//!
//! A simulated user holds hidden weights `(w*, u*)` ([`HiddenPreferences`]): cell weights made of
//! penalty and reward areas drawn from a [`ConstraintLibrary`] (or read from a weight grid file,
//! [`grid`], or from ROS keepout and speed masks, [`masks`]) and motion weights by turn direction
//! ([`MotionPreferences`]). Shown a path, it accepts it or corrects it as Assumption 1 asks
//! ([`user`]: [`OptimalUser`], [`UniformUser`]); the [`Scorer`] measures the relative error of
//! paths under the hidden weights. The hidden weights never leave this crate except inside a
//! [`HiddenPreferences`] value; the `user_sim` process sends only paths and relative errors.

pub mod constraints;
pub mod error;
pub mod grid;
pub mod masks;
pub mod motion;
mod oracle;
pub mod preferences;
pub mod score;
pub mod service;
pub mod session;
pub mod user;

pub use constraints::{hidden_cell_weights, Area, AreaKind, ConstraintLibrary};
pub use error::UserError;
pub use motion::MotionPreferences;
pub use oracle::OPTIMALITY_TOLERANCE;
pub use preferences::HiddenPreferences;
pub use score::Scorer;
pub use service::{SimulatedUser, UserArgs};
pub use session::UserKind;
pub use user::{Answer, OptimalUser, UniformUser, User, MAX_DRAWS};
