//! Cost maps, the state lattice and shortest paths under learned weights.
//!
//! This crate is the planning core of the project (paper §II, DESIGN §2–4): it loads maps
//! ([`CostMap`], [`load_grid`]), builds the state lattice of a motion-primitive set over them ([`PrimitiveSet`],
//! [`Lattice`]), and plans the cheapest path for edge costs `c(e) = Σ_j w_j φ_j(e) + u_l t_l`
//! ([`Planner`]), returning each path with its features ([`PathFeatures`]). Primitive sets come
//! from the paper or from Nav2 and SBPL files ([`PrimitiveChoice`], [`load_world`]). The
//! `planner` binary serves it over IPC.

mod batch;
mod lattice;
mod maps;
mod primitives;
mod search;
mod service;
mod tasks;
mod world;

pub use batch::{
    relative_regret, BatchPlanner, BatchPlans, DISAGREEMENT_MARGIN, REGRET_FLOOR, REGRET_MARGIN,
};
pub use lattice::{
    merge_cells, Lattice, LatticeFile, LatticeFileError, PathError, PathFeatures, Pose, Task,
    VertexId, LATTICE_FORMAT, LATTICE_VERSION, LATTICE_VERSION_CLASSES,
};
pub use maps::{
    load_grid, load_ros_map, parse_movingai, parse_pgm, CostMap, GreyImage, MapError, MapSource,
    Occupancy, OccupancyGrid, RosMap, CAMPUS_MAP, CAMPUS_NAME,
};
pub use primitives::{
    load_primitive_file, parse_nav2, parse_sbpl, Motion, MotionClass, Primitive, PrimitiveChoice,
    PrimitiveFileError, PrimitiveSet, Turn, DEFAULT_ANGULAR_SPEED, END_TOLERANCE_CELLS,
    END_TOLERANCE_RAD, HEADINGS, HEADING_STEP, NOMINAL_SPEED,
};
pub use search::{
    check_weights, price_edges, price_edges_many, BatchPlan, Plan, PlanError, Planner,
};
pub use service::PlannerService;
pub use tasks::{draw_tasks, TaskError};
pub use world::{load_world, WorldArgs, WorldError};
