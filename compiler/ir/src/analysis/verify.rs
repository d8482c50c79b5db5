//! `policyc verify` (SPEC §4): the BT, the fault-tolerant FSM's SELECTOR and the HFSM make the
//! same decision in every valuation of the BT's ground conditions.
//!
//! A decision is what one tick does when every action returns Running: the action ticked, or
//! the root's Success/Failure. For the FSM it is the SELECTOR's choice (preemptions into
//! connected states first): a step or connected state's action, SUCCESS, or nothing (the BT
//! would fail). Valuations are enumerated exhaustively up to 2^20, sampled with a seed above.
//!
//! With `retry`, a valuation also says which skills gave up (their action node fails at once,
//! see [`crate::lower::reach`]), and "the root fails for good" ([`Decision::GaveUp`]: the FSM's
//! FAILURE state) is a decision of its own.
//!
//! This module is the data of the check and its enumeration ([`check_valuations`]); the
//! decisions themselves are made by the code that runs the policies, the runtime's executors
//! (`policyc_runtime::verify`), so there is one tick semantics per target, not a second copy
//! here.

use crate::bt::{Bt, NodeId, NodeKind};
use crate::lower::AtomTable;
use crate::model::{GroundAction, GroundAtom, Model};

/// What one tick decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// This BT Action node (or the FSM state / HFSM container made from it) is ticked.
    Action(NodeId),
    Success,
    Failure,
    /// The root fails because a skill with `retry` gave up: the run ends with `failure`.
    GaveUp,
}

impl Decision {
    /// `MoveTo(cube)`, `Success`, `Failure`.
    pub fn describe(&self, bt: &Bt, model: &Model) -> String {
        match self {
            Decision::Action(node) => match bt.nodes.get(node.index()).map(|n| &n.kind) {
                Some(NodeKind::Action(action)) => model.action_name(action),
                _ => format!("node {}", node.0),
            },
            Decision::Success => "Success".to_string(),
            Decision::Failure => "Failure".to_string(),
            Decision::GaveUp => "Failure (a skill gave up)".to_string(),
        }
    }
}

/// Which structure disagreed with the BT.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Checked {
    Fsm,
    Hfsm,
}

impl Checked {
    pub fn name(self) -> &'static str {
        match self {
            Checked::Fsm => "fsm",
            Checked::Hfsm => "hfsm",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Counterexample {
    /// Every ground condition of the BT with its value.
    pub valuation: Vec<(GroundAtom, bool)>,
    /// The skills with `retry` that gave up in this valuation.
    pub gave_up: Vec<GroundAction>,
    pub bt: Decision,
    pub other: Decision,
    pub target: Checked,
}

impl Counterexample {
    /// `RobotAt(cube)=true, InHand(cube)=false: bt ticks Pick(cube), fsm ticks MoveTo(cube)`.
    pub fn describe(&self, bt: &Bt, model: &Model) -> String {
        let mut valuation: Vec<String> =
            self.valuation.iter().map(|(atom, value)| format!("{}={value}", model.atom_name(atom))).collect();
        valuation.extend(self.gave_up.iter().map(|action| format!("{} gave up", model.action_name(action))));
        format!(
            "{}: bt ticks {}, {} ticks {}",
            valuation.join(", "),
            self.bt.describe(bt, model),
            self.target.name(),
            self.other.describe(bt, model)
        )
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VerifyOptions {
    /// Enumerate every valuation when there are at most this many conditions.
    pub exhaustive_bits: u32,
    /// Valuations to sample above that.
    pub samples: u64,
    pub seed: u64,
}

impl Default for VerifyOptions {
    fn default() -> Self {
        VerifyOptions { exhaustive_bits: 20, samples: 1 << 16, seed: 0x0B7F_5A11 }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VerifyReport {
    /// Ground conditions of the BT.
    pub conditions: usize,
    /// Ground actions whose skill has `retry` (each "gave up" is one more bit of a valuation).
    pub give_ups: usize,
    /// Valuations checked (up to and including the counterexample, if any).
    pub valuations: u64,
    pub exhaustive: bool,
    /// The sampling seed (`None` when exhaustive).
    pub seed: Option<u64>,
    pub counterexample: Option<Counterexample>,
}

/// The ground actions of `bt` whose skill has `retry`, in node order.
fn actions_with_retry(bt: &Bt, model: &Model) -> Vec<GroundAction> {
    let mut out: Vec<GroundAction> = Vec::new();
    for node in &bt.nodes {
        if let NodeKind::Action(action) = &node.kind {
            let retry = model.skills.get(action.skill.index()).is_some_and(|s| s.decorators.has_retry());
            if retry && !out.contains(action) {
                out.push(action.clone());
            }
        }
    }
    out
}

/// The leaves of a valuation: the BT's ground conditions and the ground actions whose skill
/// has `retry` (whether each gave up), in a fixed order.
#[derive(Clone, Debug)]
pub struct Leaves {
    pub atoms: Vec<GroundAtom>,
    pub give_ups: Vec<GroundAction>,
}

impl Leaves {
    pub fn of_bt(bt: &Bt, model: &Model) -> Leaves {
        Leaves { atoms: AtomTable::of_bt(bt).atoms, give_ups: actions_with_retry(bt, model) }
    }
}

/// Enumerate (or sample) every valuation of `leaves` — `values[i]` for `leaves.atoms[i]`,
/// `gave_up[j]` for `leaves.give_ups[j]` — and stop at the first for which `compare` returns a
/// disagreement `(bt's decision, other's decision, which other)`: the enumeration behind the
/// runtime's check of its executors.
pub fn check_valuations(
    leaves: &Leaves,
    options: VerifyOptions,
    mut compare: impl FnMut(&[bool], &[bool]) -> Option<(Decision, Decision, Checked)>,
) -> VerifyReport {
    // Every condition and every "gave up" is one bit of the valuation.
    let k = leaves.atoms.len() + leaves.give_ups.len();
    let exhaustive = k as u32 <= options.exhaustive_bits;
    let total: u64 = if exhaustive { 1u64 << k } else { options.samples };
    let mut state = options.seed | 1;
    let mut bits = vec![false; k];
    let report = |valuations: u64, counterexample: Option<Counterexample>| VerifyReport {
        conditions: leaves.atoms.len(),
        give_ups: leaves.give_ups.len(),
        valuations,
        exhaustive,
        seed: (!exhaustive).then_some(options.seed),
        counterexample,
    };
    for n in 0..total {
        if exhaustive {
            for (bit, value) in bits.iter_mut().enumerate() {
                *value = (n >> bit) & 1 == 1;
            }
        } else {
            for value in bits.iter_mut() {
                // xorshift64: seeded, reproducible sampling.
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                *value = state & 1 == 1;
            }
        }
        let (values, gave_up) = bits.split_at(leaves.atoms.len());
        if let Some((expected, got, target)) = compare(values, gave_up) {
            let valuation = leaves.atoms.iter().cloned().zip(values.iter().copied()).collect();
            let given_up =
                leaves.give_ups.iter().zip(gave_up).filter(|(_, &g)| g).map(|(a, _)| a.clone()).collect();
            let counterexample =
                Counterexample { valuation, gave_up: given_up, bt: expected, other: got, target };
            return report(n + 1, Some(counterexample));
        }
    }
    report(total, None)
}
