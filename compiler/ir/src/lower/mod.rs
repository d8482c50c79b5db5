//! Lowerings from the backchained BT to the other targets: the fault-tolerant FSM (SPEC §3.2),
//! the sequential FSM (§3.3) and the HFSM (§3.4).
//!
//! `simulate` runs the BT symbolically (the nominal plan, memoryless ticks); `reach` derives the
//! formulas that say when the BT ticks a node, which become the SELECTOR's guards.

mod fsm;
mod hfsm;
pub(crate) mod names;
pub mod reach;
pub mod simulate;

pub use fsm::{lower_fsm, lower_fsm_with_plan, lower_seq_fsm};
pub(crate) use fsm::{lower_fsm_with_keys, lower_seq_fsm_with_keys};
pub use hfsm::lower_hfsm;
pub use simulate::{nominal_plan, AtomTable, TickResult};
