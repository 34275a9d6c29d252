//! Simulated users with hidden preferences (paper §II and §IV, DESIGN §5, §6 and §8).
//!
//! A simulated user holds hidden weights `(w*, u*)` ([`HiddenPreferences`]): cell weights made of
//! penalty and reward areas drawn from a [`ConstraintLibrary`] (or read from a weight grid file,
//! [`read_grid_file`], or from ROS keepout and speed masks, [`mask_weights`]) and motion weights by turn direction
//! ([`MotionPreferences`]). Shown a path, it accepts it or corrects it as Assumption 1 asks
//! ([`OptimalUser`], [`UniformUser`]), or as a person who is not perfect would:
//! [`PartialUser`] fixes only the stretch it dislikes most, [`BoltzmannUser`] picks noisily
//! among candidate paths, [`MistakenUser`] sometimes answers as a second person; the [`Scorer`]
//! measures the relative error of
//! paths under the hidden weights. The hidden weights never leave this crate except inside a
//! [`HiddenPreferences`] value; the `user_sim` process sends only paths and relative errors.

mod boltzmann;
mod constraints;
mod error;
mod grid;
mod masks;
mod mistaken;
mod motion;
mod noise;
mod oracle;
mod partial;
mod preferences;
mod score;
mod service;
mod session;
mod user;
mod world;

pub use boltzmann::{boltzmann_pick, BoltzmannUser, PARTIAL_CANDIDATES, UNIFORM_CANDIDATES};
pub use constraints::{
    clearance, hidden_cell_weights, Area, AreaKind, ConstraintLibrary, LIBRARY_SIZE, MAX_SIDE,
    MIN_SIDE, TRIAL_AREAS, W_MAX,
};
pub use error::UserError;
pub use grid::{format_grid, parse_grid, read_grid_file, write_grid_file};
pub use masks::{keepout_weights, mask_weights, speed_weights, KEEPOUT_WEIGHT};
pub use mistaken::{MistakenUser, OTHER_PERSON_SEED};
pub use motion::MotionPreferences;
pub use noise::{check_beta, check_p, NoiseParams, DEFAULT_BETA, DEFAULT_MISTAKE_P};
pub use oracle::OPTIMALITY_TOLERANCE;
pub use partial::{PartialUser, WINDOW_SHARE};
pub use preferences::HiddenPreferences;
pub use score::Scorer;
pub use service::{score_each, setup, user_error, SimulatedUser, UserArgs};
pub use session::{hidden_preferences, Session, Source, UserKind, LIBRARY_SEED};
pub use user::{Answer, OptimalUser, UniformUser, User, MAX_DRAWS};
pub use world::{HiddenArgs, SetupError, WorldArgs};
