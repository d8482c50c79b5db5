//! Intermediate representations of a policy and the transformations between them:
//! the typed task model, the backchained BT, its lowerings to the fault-tolerant FSM,
//! the sequential FSM and the HFSM, the paper's metrics, graph edit distance, and emitters.

pub mod bt;
pub mod emit;
pub mod fsm;
pub mod ged;
pub mod hfsm;
pub mod lower;
pub mod metrics;
pub mod model;
pub mod verify;
