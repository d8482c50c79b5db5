//! The Behavior Tree IR the backchaining planner produces and every other target is lowered from.
//!
//! Nodes are stored in pre-order (the root is node 0, a parent comes before its children);
//! each keeps the span of the declaration that produced it, so diagnostics, traces and the
//! editor point back at the source.

use crate::model::{GoalKind, GroundAction, GroundAtom, Model};
use policyc_syntax::Span;
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct NodeId(pub u32);

impl NodeId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum NodeKind {
    /// Reactive (memoryless) Sequence: first non-Success child's status.
    Sequence,
    /// Reactive (memoryless) Fallback: first non-Failure child's status.
    Fallback,
    Condition(GroundAtom),
    Action(GroundAction),
}

impl NodeKind {
    pub fn kind_name(&self) -> &'static str {
        match self {
            NodeKind::Sequence => "Sequence",
            NodeKind::Fallback => "Fallback",
            NodeKind::Condition(_) => "Condition",
            NodeKind::Action(_) => "Action",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BtNode {
    pub kind: NodeKind,
    pub children: Vec<NodeId>,
    pub parent: Option<NodeId>,
    /// For a Condition: the atom that asked for it (goal or pre-condition).
    /// For an Action: the skill's name. For a Fallback: the atom it achieves.
    /// For a Sequence: the skill whose pre-conditions it runs (or the task).
    pub span: Span,
}

/// One goal of the task and the subtree that achieves it (a child of the root when there are several).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BtGoal {
    pub kind: GoalKind,
    pub atom: GroundAtom,
    pub subtree: NodeId,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Bt {
    pub task: String,
    pub nodes: Vec<BtNode>,
    pub goals: Vec<BtGoal>,
}

impl Bt {
    pub const ROOT: NodeId = NodeId(0);

    pub fn node(&self, id: NodeId) -> &BtNode {
        &self.nodes[id.index()]
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn edge_count(&self) -> usize {
        self.nodes.len().saturating_sub(1)
    }

    /// `Fallback ObjectAt(cube, delivery)`-style label used by emitters and labeled GED:
    /// a node is its kind and (for leaves) its ground atom or action.
    pub fn node_label(&self, model: &Model, id: NodeId) -> String {
        match &self.node(id).kind {
            NodeKind::Sequence => "Sequence".to_string(),
            NodeKind::Fallback => "Fallback".to_string(),
            NodeKind::Condition(atom) => format!("Condition {}", model.atom_name(atom)),
            NodeKind::Action(action) => format!("Action {}", model.action_name(action)),
        }
    }

    /// Pre-order walk from `id`.
    pub fn descendants(&self, id: NodeId) -> Vec<NodeId> {
        let mut out = Vec::new();
        let mut stack = vec![id];
        while let Some(n) = stack.pop() {
            out.push(n);
            stack.extend(self.node(n).children.iter().rev());
        }
        out
    }
}
