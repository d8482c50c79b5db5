//! The compiled policy as the trace's `graph` event carries it: the BT's nodes, the FSM's states
//! and transitions, or the HFSM's containers and wiring, with the ids the executors report in
//! `tick` paths, skill events and `statuses` (BT node ids, FSM state indices, HFSM container
//! indices). `policyc view` draws it; nothing is re-derived there.

use std::collections::BTreeMap;

use policyc_ir::bt::{Bt, NodeKind};
use policyc_ir::fsm::{Fsm, GuardSyntax, StateKind, Trigger};
use policyc_ir::hfsm::{ContainerKind, Hfsm, WireTarget};
use policyc_ir::model::Model;
use serde::Serialize;

use crate::Policy;

/// Nodes (states, containers) a graph event carries at most; a larger policy's event says
/// `truncated` and its page shows the first ones.
pub const MAX_GRAPH_NODES: usize = 20_000;
/// Edges (transitions, wires) a graph event carries at most.
pub const MAX_GRAPH_EDGES: usize = 50_000;

/// The structure an executor runs, for people: `bt` (a tree), `fsm` (a state graph; also the
/// sequential FSM) or `hfsm` (nested containers).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PolicyGraph {
    /// `bt`, `fsm` or `hfsm`: how to draw it.
    pub shape: &'static str,
    /// The `--target` name (`seq-fsm` has the `fsm` shape).
    pub target: &'static str,
    /// The root node (BT, HFSM) or the initial state (FSM).
    pub root: u32,
    pub nodes: Vec<GraphNode>,
    /// FSM transitions; HFSM wires (a child's outcome to a sibling or out of its parent);
    /// empty for a BT, whose edges are its nodes' `children`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub edges: Vec<GraphEdge>,
    /// More than [`MAX_GRAPH_NODES`] nodes or [`MAX_GRAPH_EDGES`] edges: only the first are here.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub truncated: bool,
}

/// A BT node, an FSM state or an HFSM container.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GraphNode {
    pub id: u32,
    /// BT and HFSM: `sequence`, `fallback`, `condition`, `action`; FSM: `step`, `alternative`,
    /// `connected`, `selector`, `success`, `failure`.
    pub kind: &'static str,
    /// The ground atom or action (`ObjectAt(cube, delivery)`, `MoveTo(cube)`), the FSM state's
    /// name (`MoveTo(cube)#2`, `SELECTOR`), or empty for a Sequence or Fallback.
    pub label: String,
    /// Children in tick order (BT, HFSM).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub children: Vec<u32>,
}

/// An FSM transition or an HFSM wire.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GraphEdge {
    pub from: u32,
    /// The target state or sibling container; `None` for an HFSM wire out of the parent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub to: Option<u32>,
    /// `success`, `failure`, `running` (an outcome), or `select`, `done`, `give_up`, `preempt`
    /// (a guarded FSM transition).
    pub kind: &'static str,
    /// The guard's text (`not BatteryOk`) for a guarded transition; for an HFSM wire out of its
    /// parent, the outcome the parent reports. Empty otherwise.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub label: String,
    /// HFSM: the container whose wiring this is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parent: Option<u32>,
}

impl PolicyGraph {
    /// The graph of `policy`, with the executors' ids.
    pub fn of(policy: &Policy<'_>, model: &Model) -> PolicyGraph {
        let target = policy.target_name();
        match policy {
            Policy::Bt(bt) => of_bt(bt, model, target),
            Policy::Fsm(fsm) => of_fsm(fsm, model, target),
            Policy::Hfsm(hfsm) => of_hfsm(hfsm, model, target),
        }
    }
}

fn kind_of_bt(kind: &NodeKind) -> &'static str {
    match kind {
        NodeKind::Sequence => "sequence",
        NodeKind::Fallback => "fallback",
        NodeKind::Condition(_) => "condition",
        NodeKind::Action(_) => "action",
    }
}

fn of_bt(bt: &Bt, model: &Model, target: &'static str) -> PolicyGraph {
    let truncated = bt.nodes.len() > MAX_GRAPH_NODES;
    let nodes = bt
        .nodes
        .iter()
        .take(MAX_GRAPH_NODES)
        .enumerate()
        .map(|(id, node)| GraphNode {
            id: id as u32,
            kind: kind_of_bt(&node.kind),
            label: match &node.kind {
                NodeKind::Condition(atom) => model.atom_name(atom),
                NodeKind::Action(action) => model.action_name(action),
                NodeKind::Sequence | NodeKind::Fallback => String::new(),
            },
            children: node.children.iter().map(|c| c.0).filter(|&c| (c as usize) < MAX_GRAPH_NODES).collect(),
        })
        .collect();
    PolicyGraph { shape: "bt", target, root: Bt::ROOT.0, nodes, edges: Vec::new(), truncated }
}

fn of_fsm(fsm: &Fsm, model: &Model, target: &'static str) -> PolicyGraph {
    let mut truncated = fsm.states.len() > MAX_GRAPH_NODES || fsm.transitions.len() > MAX_GRAPH_EDGES;
    let nodes = fsm
        .states
        .iter()
        .take(MAX_GRAPH_NODES)
        .enumerate()
        .map(|(id, state)| GraphNode {
            id: id as u32,
            kind: match state.kind {
                StateKind::Step { .. } => "step",
                StateKind::Alternative { .. } => "alternative",
                StateKind::Connected { .. } => "connected",
                StateKind::Selector => "selector",
                StateKind::Success => "success",
                StateKind::Failure => "failure",
            },
            label: state.name.clone(),
            children: Vec::new(),
        })
        .collect();
    // A guard's text once per guard: an FSM shares few guards among many transitions.
    let mut guard_texts = BTreeMap::new();
    let mut edges = Vec::new();
    for transition in &fsm.transitions {
        let (from, to) = (transition.source.index(), transition.target.index());
        if from >= MAX_GRAPH_NODES || to >= MAX_GRAPH_NODES {
            truncated = true;
            continue;
        }
        if edges.len() >= MAX_GRAPH_EDGES {
            break;
        }
        let label = match transition.trigger {
            Trigger::Outcome(_) => String::new(),
            Trigger::Guard { guard, .. } => guard_texts
                .entry(guard)
                .or_insert_with(|| fsm.guards.display(guard, model, GuardSyntax::Words))
                .clone(),
        };
        edges.push(GraphEdge {
            from: from as u32,
            to: Some(to as u32),
            kind: transition.trigger.label_kind(),
            label,
            parent: None,
        });
    }
    PolicyGraph { shape: "fsm", target, root: fsm.initial.0, nodes, edges, truncated }
}

fn kind_of_container(kind: &ContainerKind) -> &'static str {
    match kind {
        ContainerKind::Sequence => "sequence",
        ContainerKind::Fallback => "fallback",
        ContainerKind::Condition(_) => "condition",
        ContainerKind::Action(_) => "action",
    }
}

fn of_hfsm(hfsm: &Hfsm, model: &Model, target: &'static str) -> PolicyGraph {
    let mut truncated = hfsm.containers.len() > MAX_GRAPH_NODES;
    let mut nodes = Vec::new();
    let mut edges = Vec::new();
    for (id, container) in hfsm.containers.iter().enumerate().take(MAX_GRAPH_NODES) {
        let children: Vec<u32> =
            container.children.iter().map(|c| c.0).filter(|&c| (c as usize) < MAX_GRAPH_NODES).collect();
        for wire in container.wiring.iter() {
            let Some(&from) = container.children.get(wire.child as usize) else { continue };
            let (to, label) = match wire.target {
                WireTarget::Child(position) => match container.children.get(position as usize) {
                    Some(to) => (Some(to.0), String::new()),
                    None => continue,
                },
                WireTarget::Exit(outcome) => (None, outcome.name().to_string()),
            };
            if edges.len() >= MAX_GRAPH_EDGES {
                truncated = true;
                break;
            }
            edges.push(GraphEdge {
                from: from.0,
                to,
                kind: wire.outcome.name(),
                label,
                parent: Some(id as u32),
            });
        }
        nodes.push(GraphNode {
            id: id as u32,
            kind: kind_of_container(&container.kind),
            label: match &container.kind {
                ContainerKind::Condition(atom) => model.atom_name(atom),
                ContainerKind::Action(action) => model.action_name(action),
                ContainerKind::Sequence | ContainerKind::Fallback => String::new(),
            },
            children,
        });
    }
    PolicyGraph { shape: "hfsm", target, root: 0, nodes, edges, truncated }
}
