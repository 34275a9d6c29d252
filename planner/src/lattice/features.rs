//! Path features: what the user's cost function (paper eq. 5) sees of a path. The type lives in
//! `lfc_shared` because it also travels between processes.

pub use lfc_shared::PathFeatures;
