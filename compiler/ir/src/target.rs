//! The one driver from a planned task to a target: [`Target`] names the four targets
//! (`--target bt|fsm|seq-fsm|hfsm`) and [`Compiled::lower`] is the only place that picks the
//! lowering for one. `policyc compile`, `run`, `batch`, `metrics`, `diff` and `verify`, the
//! runtime and the tests all go through it, so a target means the same structure everywhere
//! (after `typst::compile`: one entry, many consumers).

use serde::Serialize;

use crate::analysis::ged::Graph;
use crate::analysis::metrics::{task_metrics, TaskMetrics};
use crate::bt::Bt;
use crate::fsm::{Fsm, FsmFlavor};
use crate::hfsm::Hfsm;
use crate::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};
use crate::model::Model;

/// A compilation target, as `--target` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Target {
    /// Reactive backchained Behavior Tree.
    #[serde(rename = "bt")]
    Bt,
    /// Fault-tolerant FSM with a SELECTOR state.
    #[serde(rename = "fsm")]
    Fsm,
    /// Sequential FSM (the nominal plan only; not reactive).
    #[serde(rename = "seq-fsm")]
    SeqFsm,
    /// Hierarchical FSM that mimics the BT.
    #[serde(rename = "hfsm")]
    Hfsm,
}

impl Target {
    pub const ALL: [Target; 4] = [Target::Bt, Target::Fsm, Target::SeqFsm, Target::Hfsm];

    /// `bt`, `fsm`, `seq-fsm`, `hfsm`.
    pub fn name(self) -> &'static str {
        match self {
            Target::Bt => "bt",
            Target::Fsm => "fsm",
            Target::SeqFsm => "seq-fsm",
            Target::Hfsm => "hfsm",
        }
    }

    /// One line for `--help`.
    pub fn description(self) -> &'static str {
        match self {
            Target::Bt => "Reactive backchained Behavior Tree",
            Target::Fsm => "Fault-tolerant FSM with a SELECTOR state",
            Target::SeqFsm => "Sequential FSM (the nominal plan only; not reactive)",
            Target::Hfsm => "Hierarchical FSM that mimics the BT",
        }
    }

    pub fn maybe_from_name(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }
}

impl std::fmt::Display for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A task that planned without errors: its BT and the model it refers to. Obtained from an
/// analysis (`policyc_sema::Analysis::compiled`); every target is lowered from here.
#[derive(Clone, Copy, Debug)]
pub struct Compiled<'a> {
    pub model: &'a Model,
    pub bt: &'a Bt,
}

impl<'a> Compiled<'a> {
    pub fn new(model: &'a Model, bt: &'a Bt) -> Compiled<'a> {
        Compiled { model, bt }
    }

    /// The task's name.
    pub fn task(&self) -> &'a str {
        &self.bt.task
    }

    /// The policy as `target`: the BT itself, or its lowering.
    pub fn lower(&self, target: Target) -> Lowered<'a> {
        match target {
            Target::Bt => Lowered::Bt(self.bt),
            Target::Fsm => Lowered::Fsm(Box::new(self.fsm())),
            Target::SeqFsm => Lowered::Fsm(Box::new(self.seq_fsm())),
            Target::Hfsm => Lowered::Hfsm(self.hfsm()),
        }
    }

    /// [`Target::Fsm`]'s structure, for a caller that needs the FSM type itself.
    pub fn fsm(&self) -> Fsm {
        lower_fsm(self.bt, self.model)
    }

    /// [`Target::SeqFsm`]'s structure.
    pub fn seq_fsm(&self) -> Fsm {
        lower_seq_fsm(self.bt, self.model)
    }

    /// [`Target::Hfsm`]'s structure.
    pub fn hfsm(&self) -> Hfsm {
        lower_hfsm(self.bt, self.model)
    }

    /// The paper's metrics of every target and the reactivity effort (each target lowered once).
    pub fn metrics(&self) -> TaskMetrics {
        task_metrics(self.bt, self.model)
    }

    /// The graph that GED compares for `target` (string labels, so two files' graphs compare
    /// by name).
    pub fn graph(&self, target: Target) -> Graph {
        match self.lower(target) {
            Lowered::Bt(bt) => Graph::of_bt(bt, self.model),
            Lowered::Fsm(fsm) => Graph::of_fsm(&fsm, self.model),
            Lowered::Hfsm(hfsm) => Graph::of_hfsm(&hfsm, self.model),
        }
    }
}

/// A policy in one target's structure. The FSM variant covers `fsm` and `seq-fsm`: they differ
/// only in states and transitions ([`Fsm::flavor`]).
#[derive(Clone, Debug)]
pub enum Lowered<'a> {
    Bt(&'a Bt),
    /// Boxed: an FSM's tables are several times the size of the other variants'.
    Fsm(Box<Fsm>),
    Hfsm(Hfsm),
}

impl Lowered<'_> {
    pub fn target(&self) -> Target {
        match self {
            Lowered::Bt(_) => Target::Bt,
            Lowered::Fsm(fsm) if fsm.flavor == FsmFlavor::Sequential => Target::SeqFsm,
            Lowered::Fsm(_) => Target::Fsm,
            Lowered::Hfsm(_) => Target::Hfsm,
        }
    }
}
