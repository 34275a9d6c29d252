//! Shared pieces of the lfc processes.
pub mod naming;
pub mod protocol;
