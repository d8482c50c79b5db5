//! What is computed about compiled structures: the paper's metrics, graph edit distance and
//! the valuation enumeration of `policyc verify`.

pub mod diff;
pub mod ged;
pub mod metrics;
pub mod verify;
