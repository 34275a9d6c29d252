//! Shortest paths on the lattice: A* under one weight vector (binary heap or bucket queue),
//! searches capped at a cost or priced by a bound, and proofs of many vectors at once.

mod astar;
mod buckets;
mod lanes;
pub(crate) mod open_list;

pub(crate) use astar::{check_endpoints, price_edges_side_by_side};
pub use astar::{
    check_weights, price_edges, price_edges_many, BatchPlan, Plan, PlanError, Planner,
};
pub(crate) use buckets::BucketWidth;
pub(crate) use lanes::LaneProof;
pub(crate) use open_list::Key;
