//! Intermediate representations of a policy and the transformations between them:
//! the typed task model, the backchained BT, its lowerings to the fault-tolerant FSM,
//! the sequential FSM and the HFSM, the paper's metrics, graph edit distance, and emitters.

pub mod bt;
pub mod diff;
pub mod effects;
pub mod emit;
pub mod fsm;
pub mod ged;
pub mod hfsm;
pub mod lower;
pub mod metrics;
pub mod model;
pub mod verify;

/// The crate's hash map: fixed-seed foldhash instead of SipHash. Lowering hashes millions of
/// small keys (formulas, atoms, id pairs) and needs no DoS resistance; a fixed seed also keeps
/// any iteration order the same from run to run.
pub(crate) type HashMap<K, V> = std::collections::HashMap<K, V, foldhash::fast::FixedState>;
/// The set counterpart of [`HashMap`].
pub(crate) type HashSet<T> = std::collections::HashSet<T, foldhash::fast::FixedState>;
