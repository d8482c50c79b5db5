//! The data of a compiled policy: plain structures with dense ids, no behaviour beyond
//! lookups and the guard evaluation the executors share.

pub mod bt;
pub mod effects;
pub mod fsm;
pub mod hfsm;
pub mod model;
