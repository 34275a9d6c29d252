//! Cost maps, the state lattice and shortest paths under learned weights.
//!
//! This crate is the planning core of the project (paper §II, SPEC §2–4): it loads maps
//! ([`CostMap`], [`load_grid`]), builds the state lattice of a motion-primitive set over them ([`PrimitiveSet`],
//! [`Lattice`]), and plans the cheapest path for edge costs `c(e) = Σ_j w_j φ_j(e) + u_l t_l`
//! ([`Planner`]), returning each path with its features ([`PathFeatures`]). Primitive sets come
//! from the paper or from Nav2 and SBPL files ([`PrimitiveChoice`], [`load_world`]). The
//! `planner` binary serves it over IPC.

mod batch;
mod buckets;
mod features;
mod lanes;
mod lattice;
mod lattice_file;
mod map;
mod movingai;
mod nav2;
mod open_list;
mod pgm;
mod primitive;
mod primitive_file;
mod ros;
mod sbpl;
mod search;
mod service;
mod tasks;

pub use batch::{
    relative_regret, BatchPlan, BatchPlanner, BatchPlans, DISAGREEMENT_MARGIN, REGRET_FLOOR,
    REGRET_MARGIN,
};
pub use features::PathFeatures;
pub use lattice::{merge_cells, Lattice, PathError, Pose, VertexId, HEADINGS, HEADING_STEP};
pub use lattice_file::{
    LatticeFile, LatticeFileError, LATTICE_FORMAT, LATTICE_VERSION, LATTICE_VERSION_CLASSES,
};
pub use map::{load_grid, CostMap, MapError, Occupancy, OccupancyGrid, CAMPUS_MAP, CAMPUS_NAME};
pub use movingai::parse as parse_movingai;
pub use nav2::parse as parse_nav2;
pub use pgm::{parse as parse_pgm, GreyImage};
pub use primitive::{Motion, MotionClass, Primitive, PrimitiveSet, Turn, NOMINAL_SPEED};
pub use primitive_file::{
    load as load_primitive_file, load_world, PrimitiveChoice, PrimitiveFileError, WorldError,
    DEFAULT_ANGULAR_SPEED, END_TOLERANCE_CELLS, END_TOLERANCE_RAD,
};
pub use ros::{load as load_ros_map, RosMap};
pub use sbpl::parse as parse_sbpl;
pub use search::{check_weights, price_edges, price_edges_many, Plan, PlanError, Planner};
pub use service::PlannerService;
pub use tasks::{draw_tasks, Task, TaskError};
