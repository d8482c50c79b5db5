//! BT → HFSM (SPEC §3.4): one container per BT node, wired as the BT semantics say, and the
//! flattened multigraph the paper counts.

use crate::HashMap;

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
    let mut name_counts: HashMap<String, usize> =
        HashMap::with_capacity_and_hasher(bt.len(), Default::default());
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
        // Only leaves are counted: a control's name carries its unique index, and a leaf's never
        // contains `#` (names are identifiers), so the two never collide. Look up before
        // inserting so a name seen for the first time is cloned once, not twice.
        let repeated = kind.is_leaf()
            && match name_counts.get_mut(&name) {
                Some(count) => {
                    *count += 1;
                    true
                }
                None => {
                    name_counts.insert(name.clone(), 1);
                    false
                }
            };
        let name = if repeated { format!("{name}#{index}") } else { name };
        let mut wiring = Vec::with_capacity(if kind.is_leaf() { 0 } else { 3 * node.children.len() });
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
    // At most one entry edge and three outcome edges per container.
    let mut graph: DiGraph<FlatVertex, FlatEdge> =
        DiGraph::with_capacity(containers.len() + Outcome::ALL.len(), 4 * containers.len());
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
