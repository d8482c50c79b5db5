//! `policyc verify` (SPEC §4): the BT, the fault-tolerant FSM's SELECTOR and the HFSM make the
//! same decision in every valuation of the BT's ground conditions.
//!
//! A decision is what one tick does when every action returns Running: the action ticked, or
//! the root's Success/Failure. For the FSM it is the SELECTOR's choice (preemptions into
//! connected states first): a step or connected state's action, SUCCESS, or nothing (the BT
//! would fail). Valuations are enumerated exhaustively up to 2^20, sampled with a seed above.

use crate::HashMap;

use crate::bt::{Bt, NodeId, NodeKind};
use crate::fsm::{Fsm, SelectorChoice, StateKind, Transition};
use crate::hfsm::{ContainerKind, Hfsm, Outcome};
use crate::lower::{lower_fsm, lower_hfsm, tick_memoryless, AtomTable};
use crate::model::{GroundAtom, Model};

/// What one tick decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// This BT Action node (or the FSM state / HFSM container made from it) is ticked.
    Action(NodeId),
    Success,
    Failure,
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
    pub bt: Decision,
    pub other: Decision,
    pub target: Checked,
}

impl Counterexample {
    /// `RobotAt(cube)=true, InHand(cube)=false: bt ticks Pick(cube), fsm ticks MoveTo(cube)`.
    pub fn describe(&self, bt: &Bt, model: &Model) -> String {
        let valuation: Vec<String> =
            self.valuation.iter().map(|(atom, value)| format!("{}={value}", model.atom_name(atom))).collect();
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
    /// Valuations checked (up to and including the counterexample, if any).
    pub valuations: u64,
    pub exhaustive: bool,
    /// The sampling seed (`None` when exhaustive).
    pub seed: Option<u64>,
    pub counterexample: Option<Counterexample>,
}

/// The BT's decision under `values` (indexed like `atoms`).
fn bt_decision(bt: &Bt, index: &HashMap<&GroundAtom, usize>, values: &[bool]) -> Decision {
    let tick = tick_memoryless(bt, &mut |atom| index.get(atom).is_some_and(|&i| values[i]));
    match (tick.outcome, tick.action) {
        (Outcome::Running, Some(node)) => Decision::Action(node),
        (Outcome::Success, _) => Decision::Success,
        _ => Decision::Failure,
    }
}

/// The FSM's SELECTOR decision; `selector`: its transitions in check order, looked up once
/// (a scan of every transition per valuation made `verify` cubic in the `always` goals).
fn fsm_decision(
    fsm: &Fsm,
    selector: &[&Transition],
    index: &HashMap<&GroundAtom, usize>,
    values: &[bool],
) -> Decision {
    let guard_values = fsm.guards.evaluate_all(&mut |atom| index.get(atom).is_some_and(|&i| values[i]));
    match Fsm::choice_among(selector.iter().copied(), &guard_values) {
        SelectorChoice::Enter(state) => match fsm.state(state).kind {
            StateKind::Success => Decision::Success,
            StateKind::Selector => Decision::Failure,
            _ => Decision::Action(fsm.state(state).bt_node),
        },
        SelectorChoice::Nothing => Decision::Failure,
    }
}

fn hfsm_decision(hfsm: &Hfsm, index: &HashMap<&GroundAtom, usize>, values: &[bool]) -> Decision {
    let mut ticked: Option<NodeId> = None;
    let outcome = hfsm.tick(&mut |_, container| match &container.kind {
        ContainerKind::Condition(atom) => {
            if index.get(atom).is_some_and(|&i| values[i]) {
                Outcome::Success
            } else {
                Outcome::Failure
            }
        }
        ContainerKind::Action(_) => {
            ticked.get_or_insert(container.bt_node);
            Outcome::Running
        }
        _ => Outcome::Failure,
    });
    match (outcome, ticked) {
        (Outcome::Running, Some(node)) => Decision::Action(node),
        (Outcome::Success, _) => Decision::Success,
        _ => Decision::Failure,
    }
}

/// Check `fsm` and `hfsm` (lowered from `bt`, possibly modified by a test) against `bt`.
pub fn verify_targets(bt: &Bt, fsm: &Fsm, hfsm: &Hfsm, options: VerifyOptions) -> VerifyReport {
    let atoms = AtomTable::of_bt(bt);
    let index: HashMap<&GroundAtom, usize> = atoms.atoms.iter().enumerate().map(|(i, a)| (a, i)).collect();
    let k = atoms.len();
    let exhaustive = k as u32 <= options.exhaustive_bits;
    let total: u64 = if exhaustive { 1u64 << k } else { options.samples };
    let mut state = options.seed | 1;
    let mut values = vec![false; k];
    let table = fsm.outgoing_table();
    let selector: Vec<&Transition> =
        fsm.maybe_selector().map(|id| table.of(fsm, id).collect()).unwrap_or_default();
    for n in 0..total {
        if exhaustive {
            for (bit, value) in values.iter_mut().enumerate() {
                *value = (n >> bit) & 1 == 1;
            }
        } else {
            for value in values.iter_mut() {
                // xorshift64: seeded, reproducible sampling.
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                *value = state & 1 == 1;
            }
        }
        let expected = bt_decision(bt, &index, &values);
        for (target, got) in [
            (Checked::Fsm, fsm_decision(fsm, &selector, &index, &values)),
            (Checked::Hfsm, hfsm_decision(hfsm, &index, &values)),
        ] {
            if got != expected {
                let valuation = atoms.atoms.iter().cloned().zip(values.iter().copied()).collect();
                return VerifyReport {
                    conditions: k,
                    valuations: n + 1,
                    exhaustive,
                    seed: (!exhaustive).then_some(options.seed),
                    counterexample: Some(Counterexample { valuation, bt: expected, other: got, target }),
                };
            }
        }
    }
    VerifyReport {
        conditions: k,
        valuations: total,
        exhaustive,
        seed: (!exhaustive).then_some(options.seed),
        counterexample: None,
    }
}

/// Lower `bt` and check BT ≡ FSM ≡ HFSM.
pub fn verify(bt: &Bt, model: &Model, options: VerifyOptions) -> VerifyReport {
    let fsm = lower_fsm(bt, model);
    let hfsm = lower_hfsm(bt, model);
    verify_targets(bt, &fsm, &hfsm, options)
}
