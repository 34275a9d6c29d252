//! Motion primitives: the paper's seven at four headings, and sets from Nav2 Smac lattice JSON
//! and SBPL `.mprim` files at any heading count, each motion in a motion class with one weight.

mod file;
mod nav2;
mod raw;
mod sbpl;
mod set;

pub(crate) use file::extension;
pub use file::{load as load_primitive_file, PrimitiveChoice, DEFAULT_ANGULAR_SPEED};
pub use nav2::parse as parse_nav2;
pub use raw::{PrimitiveFileError, END_TOLERANCE_CELLS, END_TOLERANCE_RAD};
pub use sbpl::parse as parse_sbpl;
pub use set::{
    placed_polyline, Motion, MotionClass, Primitive, PrimitiveSet, Turn, HEADINGS, HEADING_STEP,
    NOMINAL_SPEED,
};
