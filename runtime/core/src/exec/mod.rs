//! The executors, one per kind of container: the BT, the FSM (fault-tolerant and sequential)
//! and the HFSM. Each only decides which ground action runs; the engine runs it.

pub(crate) mod bt;
pub(crate) mod fsm;
pub(crate) mod guards;
pub(crate) mod hfsm;
