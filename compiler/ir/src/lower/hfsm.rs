//! BT → HFSM (SPEC §3.4): one container per BT node, wired as the BT semantics say, and the
//! flattened multigraph the paper counts.

use std::collections::HashMap;

use petgraph::graph::{DiGraph, NodeIndex};

use crate::bt::{Bt, NodeId, NodeKind};
use crate::hfsm::{
    Container, ContainerId, ContainerKind, FlatEdge, FlatEdgeKind, FlatHfsm, FlatVertex, Hfsm, Outcome, Wire,
    WireTarget,
};
use crate::model::Model;

/// Where the outcome of child `position` of a container of `kind` with `len` children leads:
/// a Sequence continues on Success, a Fallback on Failure; anything else (and the last child's
/// continuing outcome) is the container's own outcome.
fn wire_target(kind: &ContainerKind, position: usize, len: usize, outcome: Outcome) -> WireTarget {
    let continue_on = match kind {
        ContainerKind::Sequence => Outcome::Success,
        _ => Outcome::Failure,
    };
    if outcome == continue_on && position + 1 < len {
        WireTarget::Child(position + 1)
    } else {
        WireTarget::Exit(outcome)
    }
}

/// Lower a BT to the HFSM.
pub fn lower_hfsm(bt: &Bt, model: &Model) -> Hfsm {
    let mut containers: Vec<Container> = Vec::with_capacity(bt.len());
    let mut name_counts: HashMap<String, usize> = HashMap::new();
    for (index, node) in bt.nodes.iter().enumerate() {
        let kind = match &node.kind {
            NodeKind::Sequence => ContainerKind::Sequence,
            NodeKind::Fallback => ContainerKind::Fallback,
            NodeKind::Condition(atom) => ContainerKind::Condition(atom.clone()),
            NodeKind::Action(action) => ContainerKind::Action(action.clone()),
        };
        let name = match &kind {
            ContainerKind::Sequence | ContainerKind::Fallback => format!("{}#{index}", kind.kind_name()),
            ContainerKind::Condition(atom) => model.atom_name(atom),
            ContainerKind::Action(action) => model.action_name(action),
        };
        let count = name_counts.entry(name.clone()).or_insert(0);
        *count += 1;
        let name = if kind.is_leaf() && *count > 1 { format!("{name}#{index}") } else { name };
        let mut wiring = Vec::new();
        if !kind.is_leaf() {
            for (position, child) in node.children.iter().enumerate() {
                let child_kind = &bt.node(*child).kind;
                let outcomes: &[Outcome] = match child_kind {
                    NodeKind::Condition(_) => &[Outcome::Success, Outcome::Failure],
                    _ => &Outcome::ALL,
                };
                for &outcome in outcomes {
                    let target = wire_target(&kind, position, node.children.len(), outcome);
                    wiring.push(Wire { child: position, outcome, target });
                }
            }
        }
        containers.push(Container {
            name,
            kind,
            children: node.children.iter().map(|c| ContainerId(c.0)).collect(),
            parent: node.parent.map(|p| ContainerId(p.0)),
            wiring,
            bt_node: NodeId(index as u32),
            span: node.span,
        });
    }
    let flat = flatten(&containers);
    Hfsm { task: bt.task.clone(), containers, flat }
}

/// The paper's graph view (SPEC §3.4 graph convention).
fn flatten(containers: &[Container]) -> FlatHfsm {
    let mut graph: DiGraph<FlatVertex, FlatEdge> = DiGraph::new();
    let vertices: Vec<NodeIndex> =
        (0..containers.len()).map(|i| graph.add_node(FlatVertex::Container(ContainerId(i as u32)))).collect();
    let root_outcomes: Vec<NodeIndex> =
        Outcome::ALL.iter().map(|&o| graph.add_node(FlatVertex::RootOutcome(o))).collect();
    // Position of each container among its siblings (a root can have thousands of children).
    let mut position_in_parent = vec![0usize; containers.len()];
    for container in containers {
        for (position, child) in container.children.iter().enumerate() {
            position_in_parent[child.index()] = position;
        }
    }
    for (index, container) in containers.iter().enumerate() {
        let edge = |kind| FlatEdge { kind, bt_node: container.bt_node, span: container.span };
        if let Some(first) = container.children.first() {
            graph.add_edge(vertices[index], vertices[first.index()], edge(FlatEdgeKind::Entry));
        }
        for &outcome in container.kind.outcomes() {
            let target = match container.parent {
                None => root_outcomes[Outcome::ALL.iter().position(|&o| o == outcome).unwrap_or(0)],
                Some(parent) => {
                    let parent_container = &containers[parent.index()];
                    let position = position_in_parent[index];
                    match parent_container.maybe_wire(position, outcome) {
                        Some(WireTarget::Child(next)) => vertices[parent_container.children[next].index()],
                        _ => vertices[parent.index()],
                    }
                }
            };
            graph.add_edge(vertices[index], target, edge(FlatEdgeKind::Outcome(outcome)));
        }
    }
    FlatHfsm { graph }
}
