//! The paper's metrics (SPEC §4, `policyc metrics`) for every target, the reactivity `effort`,
//! and the structural comparison behind `policyc diff`.
//!
//! * nodes, edges: of the BT tree, the FSM metrics graphs (one edge per distinct pair) and the
//!   HFSM's flattened multigraph;
//! * cyclomatic complexity: BT 1 (a tree), FSM E − N + 2 (one sink);
//! * graphical elements: N + E; active elements: BT N (only nodes are edited), FSM N + E;
//! * effort: the unlabeled GED from the sequential FSM to the fault-tolerant FSM.
//!
//! Decorators (`retry`/`timeout` on a skill, README "Retry, backoff, timeout") count where a
//! designer would draw them: in the BT each `Retry` and each `Timeout` node is one node and one
//! edge (backoff is part of Retry); in the HFSM each is a decorator container, one vertex with
//! three edges for its child's outcomes (Retry one more, back into its child). In the FSMs the
//! attempt counter and the timers are data of the step's state, not states or transitions:
//! only the FAILURE state and SELECTOR's edge to it (present when a skill has `retry`) count.
//! A policy without decorators measures exactly as before.

use serde::Serialize;

use crate::analysis::diff::fsm_ged_with_keys;
use crate::analysis::ged::GedOptions;
use crate::bt::Bt;
use crate::fsm::{Fsm, StateId};
use crate::hfsm::Hfsm;
use crate::lower::names::{NameClasses, NameKeys};
use crate::lower::{lower_fsm_with_keys, lower_hfsm, lower_seq_fsm_with_keys, nominal_plan};
use crate::model::Model;
use crate::target::Target;
use crate::HashSet;

/// The metrics of one target (the paper's tables).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Metrics {
    pub nodes: u64,
    pub edges: u64,
    pub cyclomatic_complexity: i64,
    pub graphical_elements: u64,
    pub active_elements: u64,
}

impl Metrics {
    /// A tree: CC 1, active elements are the nodes.
    fn of_tree(nodes: u64, edges: u64) -> Metrics {
        Metrics {
            nodes,
            edges,
            cyclomatic_complexity: 1,
            graphical_elements: nodes + edges,
            active_elements: nodes,
        }
    }

    /// A state graph: CC = E − N + 2, every state and transition is edited by hand.
    fn of_state_graph(nodes: u64, edges: u64) -> Metrics {
        Metrics {
            nodes,
            edges,
            cyclomatic_complexity: edges as i64 - nodes as i64 + 2,
            graphical_elements: nodes + edges,
            active_elements: nodes + edges,
        }
    }
}

pub fn bt_metrics(bt: &Bt) -> Metrics {
    Metrics::of_tree(bt.len() as u64, bt.edge_count() as u64)
}

/// Counted on [`Fsm::graph`]: one edge per distinct (source, target) pair.
pub fn fsm_metrics(fsm: &Fsm) -> Metrics {
    // The counts of `Fsm::graph` without building it (its per-edge label sets are the cost):
    // one vertex per state, one edge per distinct (source, target) pair.
    let grouped = fsm.transitions.windows(2).all(|w| w[0].source <= w[1].source);
    let in_range = |id: StateId| id.index() < fsm.states.len();
    if grouped && fsm.transitions.iter().all(|t| in_range(t.source) && in_range(t.target)) {
        // Transitions grouped by source (as lowering stores them): a pair repeats only within
        // its source's group, so a per-target "last source seen" finds repeats without hashing.
        let mut last_source = vec![u32::MAX; fsm.states.len()];
        let mut edges = 0u64;
        for transition in &fsm.transitions {
            let seen = &mut last_source[transition.target.index()];
            if *seen != transition.source.0 {
                *seen = transition.source.0;
                edges += 1;
            }
        }
        return Metrics::of_state_graph(fsm.states.len() as u64, edges);
    }
    let mut pairs: HashSet<(StateId, StateId)> =
        HashSet::with_capacity_and_hasher(fsm.transitions.len(), Default::default());
    for transition in &fsm.transitions {
        pairs.insert((transition.source, transition.target));
    }
    Metrics::of_state_graph(fsm.states.len() as u64, pairs.len() as u64)
}

/// Counted on the flattened multigraph.
pub fn hfsm_metrics(hfsm: &Hfsm) -> Metrics {
    let (vertices, edges) = hfsm.flat_counts();
    Metrics::of_state_graph(vertices as u64, edges as u64)
}

/// Every target of one task, lowered once.
#[derive(Clone, Debug)]
pub struct CompiledTargets {
    pub fsm: Fsm,
    pub seq_fsm: Fsm,
    pub hfsm: Hfsm,
    /// The model's name classes, computed once for every lowering and the effort's GED.
    classes: NameClasses,
    /// Decorator nodes of the BT's actions: (Retry nodes, Timeout nodes).
    decorators: (u64, u64),
}

/// How many Retry and Timeout decorator nodes the BT's action nodes have.
pub fn decorator_nodes(bt: &Bt, model: &Model) -> (u64, u64) {
    let mut counts = (0, 0);
    for node in &bt.nodes {
        if let crate::bt::NodeKind::Action(action) = &node.kind {
            let Some(skill) = model.skills.get(action.skill.index()) else { continue };
            counts.0 += u64::from(skill.decorators.retry.is_some());
            counts.1 += u64::from(skill.decorators.timeout_ms.is_some());
        }
    }
    counts
}

/// [`bt_metrics`] with the decorator nodes of `model`'s skills counted.
pub fn bt_metrics_with(bt: &Bt, model: &Model) -> Metrics {
    with_bt_decorators(bt_metrics(bt), decorator_nodes(bt, model))
}

fn with_bt_decorators(metrics: Metrics, (retry, timeout): (u64, u64)) -> Metrics {
    Metrics::of_tree(metrics.nodes + retry + timeout, metrics.edges + retry + timeout)
}

/// [`hfsm_metrics`] with the decorator containers of `model`'s skills counted.
pub fn hfsm_metrics_with(hfsm: &Hfsm, bt: &Bt, model: &Model) -> Metrics {
    with_hfsm_decorators(hfsm_metrics(hfsm), decorator_nodes(bt, model))
}

fn with_hfsm_decorators(metrics: Metrics, (retry, timeout): (u64, u64)) -> Metrics {
    Metrics::of_state_graph(metrics.nodes + retry + timeout, metrics.edges + 4 * retry + 3 * timeout)
}

impl CompiledTargets {
    pub fn new(bt: &Bt, model: &Model) -> CompiledTargets {
        // Both FSMs start from the same nominal plan: simulate once.
        let plan = nominal_plan(bt, model);
        let classes = NameClasses::of(model);
        let keys = || NameKeys::with_classes(&classes);
        CompiledTargets {
            fsm: lower_fsm_with_keys(bt, model, plan.clone(), keys()),
            seq_fsm: lower_seq_fsm_with_keys(bt, model, plan, keys()),
            hfsm: lower_hfsm(bt, model),
            classes,
            decorators: decorator_nodes(bt, model),
        }
    }
}

/// `policyc metrics` JSON: `{"bt":{…},"fsm":{…},"seq-fsm":{…},"hfsm":{…},"effort":15}`;
/// `effort_exact` appears (as false) only when the effort GED was not proved within budget.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct TaskMetrics {
    pub bt: Metrics,
    pub fsm: Metrics,
    #[serde(rename = "seq-fsm")]
    pub seq_fsm: Metrics,
    pub hfsm: Metrics,
    /// Unlabeled GED(seq-fsm, fsm): the paper's price for reactivity (its upper bound when not
    /// proved).
    pub effort: u64,
    #[serde(skip_serializing_if = "is_true")]
    pub effort_exact: bool,
}

fn is_true(value: &bool) -> bool {
    *value
}

impl TaskMetrics {
    pub fn of(&self, target: Target) -> Metrics {
        match target {
            Target::Bt => self.bt,
            Target::Fsm => self.fsm,
            Target::SeqFsm => self.seq_fsm,
            Target::Hfsm => self.hfsm,
        }
    }
}

/// Metrics of every target and the effort, from targets already lowered from `bt` and `model`
/// (the targets keep the model's name classes, which the effort's GED compares labels by).
pub fn task_metrics_of(bt: &Bt, targets: &CompiledTargets) -> TaskMetrics {
    let keys = NameKeys::with_classes(&targets.classes);
    let effort = fsm_ged_with_keys(&targets.seq_fsm, &targets.fsm, keys, GedOptions::unlabeled());
    TaskMetrics {
        bt: with_bt_decorators(bt_metrics(bt), targets.decorators),
        fsm: fsm_metrics(&targets.fsm),
        seq_fsm: fsm_metrics(&targets.seq_fsm),
        hfsm: with_hfsm_decorators(hfsm_metrics(&targets.hfsm), targets.decorators),
        effort: effort.bounds.ged,
        effort_exact: effort.bounds.exact,
    }
}

/// Lower `bt` to every target and measure them.
pub fn task_metrics(bt: &Bt, model: &Model) -> TaskMetrics {
    task_metrics_of(bt, &CompiledTargets::new(bt, model))
}
