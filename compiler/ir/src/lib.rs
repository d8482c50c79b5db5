//! Intermediate representations of a policy and the transformations between them, one folder
//! per role:
//!
//! * [`data`] — the structures every later stage shares: the typed task model, the backchained
//!   BT, the FSM / seq-FSM and the HFSM (re-exported at the crate root: `policyc_ir::bt::Bt`);
//! * [`lower`] — BT → fault-tolerant FSM, sequential FSM, HFSM;
//! * [`analysis`] — what is computed *about* the structures: the paper's metrics, graph edit
//!   distance (a generic `ged` module and the BT/FSM/HFSM adapters in `diff`), and the
//!   valuation enumeration behind `policyc verify`;
//! * [`emit`] — text for people and tools (text, dot, json, BehaviorTree.CPP XML and C++ node
//!   skeletons, a py_trees module, SCXML);
//! * [`target`] — the one driver: a [`target::Target`] and [`target::Compiled::lower`], which
//!   every command, the runtime and the tests use to go from a planned task to a target.

pub mod analysis;
pub mod data;
pub mod emit;
pub mod lower;
pub mod target;

pub use data::{bt, effects, fsm, hfsm, model};
pub use target::{Compiled, Lowered, Target};

/// The crate's hash map: fixed-seed foldhash instead of SipHash. Lowering hashes millions of
/// small keys (formulas, atoms, id pairs) and needs no DoS resistance; a fixed seed also keeps
/// any iteration order the same from run to run.
pub(crate) type HashMap<K, V> = std::collections::HashMap<K, V, foldhash::fast::FixedState>;
/// The set counterpart of [`HashMap`].
pub(crate) type HashSet<T> = std::collections::HashSet<T, foldhash::fast::FixedState>;
