//! BT → HFSM (SPEC §3.4): one container per BT node, wired as the BT semantics say (the
//! flattened multigraph the paper counts is built on demand, [`Hfsm::flat`]).

use crate::bt::{Bt, NodeId, NodeKind};
use crate::hfsm::{Container, ContainerId, ContainerKind, Hfsm, Outcome, Wire, WireTarget};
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
        WireTarget::Child(position as u32 + 1)
    } else {
        WireTarget::Exit(outcome)
    }
}

/// Lower a BT to the HFSM: one container per BT node, in the BT's order. (Names, which need
/// the model, are built by [`Hfsm::container_names`] when an emitter asks.)
pub fn lower_hfsm(bt: &Bt, _model: &Model) -> Hfsm {
    let n = bt.len();
    let mut containers: Vec<Container> = Vec::with_capacity(n);
    for (index, node) in bt.nodes.iter().enumerate() {
        let kind = match &node.kind {
            NodeKind::Sequence => ContainerKind::Sequence,
            NodeKind::Fallback => ContainerKind::Fallback,
            NodeKind::Condition(atom) => ContainerKind::Condition(atom.clone()),
            NodeKind::Action(action) => ContainerKind::Action(action.clone()),
        };
        // The outcomes each child can report (a Condition never reports Running); the wiring
        // is sized exactly, so boxing it does not reallocate.
        let outcomes_of = |child: &NodeId| -> &[Outcome] {
            match bt.node(*child).kind {
                NodeKind::Condition(_) => &[Outcome::Success, Outcome::Failure],
                _ => &Outcome::ALL,
            }
        };
        let wires = if kind.is_leaf() { 0 } else { node.children.iter().map(|c| outcomes_of(c).len()).sum() };
        let mut wiring = Vec::with_capacity(wires);
        if !kind.is_leaf() {
            for (position, child) in node.children.iter().enumerate() {
                let outcomes = outcomes_of(child);
                for &outcome in outcomes {
                    let target = wire_target(&kind, position, node.children.len(), outcome);
                    wiring.push(Wire { child: position as u32, outcome, target });
                }
            }
        }
        containers.push(Container {
            kind,
            children: node.children.iter().map(|c| ContainerId(c.0)).collect(),
            wiring: wiring.into_boxed_slice(),
            parent: node.parent.map(|p| ContainerId(p.0)),
            bt_node: NodeId(index as u32),
            span: node.span,
        });
    }
    Hfsm { task: bt.task.clone(), containers }
}
