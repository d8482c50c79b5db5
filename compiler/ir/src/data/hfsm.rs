//! The HFSM target (SPEC §3.4): Colledanchise & Ögren's hierarchical state machine that mimics
//! the BT. Every BT node is a container with the outcomes Running, Success and Failure; a
//! Sequence or Fallback container wires its children's outcomes to the next child or to its
//! own outcomes, exactly as the BT semantics say, so ticking it behaves like the BT.
//!
//! Two views: the nested [`Container`]s (what the runtime executes and SCXML nests), and the
//! flattened multigraph ([`FlatHfsm`]) the paper counts for metrics (17 vertices / 44 edges for
//! the baseline).

use petgraph::graph::{DiGraph, NodeIndex};
use policyc_syntax::Span;
use serde::Serialize;

use crate::bt::NodeId;
pub use crate::fsm::Outcome;
use crate::model::{GroundAction, GroundAtom, Model};

/// Index of a container in [`Hfsm::containers`]; equal to the index of the BT node it mimics
/// (containers are in the BT's pre-order, the root is 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct ContainerId(pub u32);

impl ContainerId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ContainerKind {
    /// Children in order; Success → next child, the last child's Success → Success;
    /// Failure and Running → the container's own outcome.
    Sequence,
    /// Children in order; Failure → next child, the last child's Failure → Failure;
    /// Success and Running → the container's own outcome.
    Fallback,
    /// A leaf that checks a condition: Success or Failure, never Running.
    Condition(GroundAtom),
    /// A leaf that runs a skill: Running, Success or Failure.
    Action(GroundAction),
}

impl ContainerKind {
    pub fn kind_name(&self) -> &'static str {
        match self {
            ContainerKind::Sequence => "Sequence",
            ContainerKind::Fallback => "Fallback",
            ContainerKind::Condition(_) => "Condition",
            ContainerKind::Action(_) => "Action",
        }
    }

    pub fn is_leaf(&self) -> bool {
        matches!(self, ContainerKind::Condition(_) | ContainerKind::Action(_))
    }

    /// The outcomes a container of this kind can report (a Condition never reports Running).
    pub fn outcomes(&self) -> &'static [Outcome] {
        match self {
            ContainerKind::Condition(_) => &[Outcome::Success, Outcome::Failure],
            _ => &Outcome::ALL,
        }
    }
}

/// Where a child's outcome leads inside its parent container.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WireTarget {
    /// Enter the parent's child at this position.
    Child(u32),
    /// The parent reports this outcome.
    Exit(Outcome),
}

/// One transition inside a container: child at position `child` reported `outcome`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub struct Wire {
    pub child: u32,
    pub outcome: Outcome,
    pub target: WireTarget,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Container {
    pub kind: ContainerKind,
    /// Boxed slices, not vectors: a container is written once, and 140k of them at 10k goals
    /// are smaller without a capacity each.
    pub children: Box<[ContainerId]>,
    pub parent: Option<ContainerId>,
    /// For control containers: every (child, outcome) pair the child can report, sorted by
    /// child position, then Running/Success/Failure. Empty for leaves. Execution enters child 0
    /// first.
    pub wiring: Box<[Wire]>,
    /// The BT node this container mimics.
    pub bt_node: NodeId,
    pub span: Span,
}

impl Container {
    /// Where `outcome` of the child at `position` leads.
    pub fn maybe_wire(&self, position: usize, outcome: Outcome) -> Option<WireTarget> {
        // Wires are sorted by child position (at most 3 per child): binary search, then scan.
        let start = self.wiring.partition_point(|w| (w.child as usize) < position);
        self.wiring[start..]
            .iter()
            .take_while(|w| w.child as usize == position)
            .find(|w| w.outcome == outcome)
            .map(|w| w.target)
    }
}

/// A vertex of the flattened multigraph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FlatVertex {
    /// One per container (BT node).
    Container(ContainerId),
    /// The root's Running / Success / Failure outcome.
    RootOutcome(Outcome),
}

/// What an edge of the flattened multigraph stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FlatEdgeKind {
    /// A control container enters its first child.
    Entry,
    /// The source reports this outcome.
    Outcome(Outcome),
}

impl FlatEdgeKind {
    /// `entry`, `running`, `success`, `failure`: the edge label of labeled GED and emitters.
    pub fn name(self) -> &'static str {
        match self {
            FlatEdgeKind::Entry => "entry",
            FlatEdgeKind::Outcome(outcome) => outcome.name(),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct FlatEdge {
    pub kind: FlatEdgeKind,
    /// The BT node whose container the edge leaves.
    pub bt_node: NodeId,
    pub span: Span,
}

/// The paper's graph view of the HFSM (SPEC §3.4 "graph convention"): one vertex per container
/// plus 3 root outcomes; an Action has 3 outcome edges, a Condition 2, a control container 3
/// plus an entry edge to its first child; an outcome edge goes to the next sibling when the
/// parent continues with it, else to the parent's vertex (the root's to its outcome vertex).
/// A directed multigraph: an Action that is a Sequence's last child has 3 parallel edges to it.
#[derive(Clone, Debug)]
pub struct FlatHfsm {
    pub graph: DiGraph<FlatVertex, FlatEdge>,
}

/// The HFSM target.
#[derive(Clone, Debug)]
pub struct Hfsm {
    pub task: String,
    /// In the BT's pre-order: `containers[i]` mimics BT node `i`.
    pub containers: Vec<Container>,
}

impl Hfsm {
    pub const ROOT: ContainerId = ContainerId(0);

    pub fn container(&self, id: ContainerId) -> &Container {
        &self.containers[id.index()]
    }

    /// Every container's name, in container order, unique within the HFSM: `Sequence#3`,
    /// `Fallback#0` for control containers (the number is the container id), the atom or
    /// action for leaves (`RobotAt(cube)`, `MoveTo(cube)`), with `#id` appended when an
    /// earlier leaf has the same name. Built on demand: only the emitters and GED's string
    /// graph need names. (A control's name carries `#`, a leaf's never does: names are
    /// identifiers, so the two never collide.)
    pub fn container_names(&self, model: &Model) -> Vec<String> {
        use std::fmt::Write;
        let mut leaf_names: crate::HashSet<String> = crate::HashSet::default();
        let mut names = Vec::with_capacity(self.containers.len());
        for (index, container) in self.containers.iter().enumerate() {
            let mut name = match &container.kind {
                ContainerKind::Sequence | ContainerKind::Fallback => {
                    let mut name = container.kind.kind_name().to_string();
                    let _ = write!(name, "#{index}");
                    names.push(name);
                    continue;
                }
                ContainerKind::Condition(atom) => model.atom_name(atom),
                ContainerKind::Action(action) => model.action_name(action),
            };
            if !leaf_names.insert(name.clone()) {
                let _ = write!(name, "#{index}");
            }
            names.push(name);
        }
        names
    }

    /// (vertices, edges) of the flattened multigraph ([`Hfsm::flat`]) without building it: one
    /// vertex per container plus the 3 root outcomes; per container its outcome edges and, for
    /// a container with children, the entry edge.
    pub fn flat_counts(&self) -> (usize, usize) {
        let edges = self
            .containers
            .iter()
            .map(|c| c.kind.outcomes().len() + usize::from(!c.children.is_empty()))
            .sum();
        (self.containers.len() + Outcome::ALL.len(), edges)
    }

    /// The flattened multigraph (SPEC §3.4 graph convention), built from the containers:
    /// container `i` is vertex `i`, then the root's three outcomes; each container's edges in
    /// container order, the entry into its first child first, then one per outcome, to where
    /// the parent's wiring sends it (the next sibling it enters, else the parent itself).
    pub fn flat(&self) -> FlatHfsm {
        let n = self.containers.len();
        let (vertices, edges) = self.flat_counts();
        let mut graph: DiGraph<FlatVertex, FlatEdge> = DiGraph::with_capacity(vertices, edges);
        for i in 0..n {
            graph.add_node(FlatVertex::Container(ContainerId(i as u32)));
        }
        let root_outcomes: Vec<NodeIndex> =
            Outcome::ALL.iter().map(|&o| graph.add_node(FlatVertex::RootOutcome(o))).collect();
        // Position of each container among its siblings (a root can have thousands of children).
        let mut position_in_parent = vec![0usize; n];
        for container in &self.containers {
            for (position, child) in container.children.iter().enumerate() {
                if let Some(slot) = position_in_parent.get_mut(child.index()) {
                    *slot = position;
                }
            }
        }
        for (index, container) in self.containers.iter().enumerate() {
            let vertex = NodeIndex::new(index);
            let edge = |kind| FlatEdge { kind, bt_node: container.bt_node, span: container.span };
            if let Some(first) = container.children.first() {
                graph.add_edge(vertex, NodeIndex::new(first.index()), edge(FlatEdgeKind::Entry));
            }
            for &outcome in container.kind.outcomes() {
                let target = match container.parent {
                    None => root_outcomes[Outcome::ALL.iter().position(|&o| o == outcome).unwrap_or(0)],
                    Some(parent) => {
                        let parent_container = self.container(parent);
                        let continue_on = match parent_container.kind {
                            ContainerKind::Sequence => Some(Outcome::Success),
                            ContainerKind::Fallback => Some(Outcome::Failure),
                            // A leaf has no wiring (a malformed tree could give one children).
                            _ => None,
                        };
                        let next = position_in_parent[index] + 1;
                        match parent_container.children.get(next) {
                            Some(sibling) if continue_on == Some(outcome) => NodeIndex::new(sibling.index()),
                            _ => NodeIndex::new(parent.index()),
                        }
                    }
                };
                graph.add_edge(vertex, target, edge(FlatEdgeKind::Outcome(outcome)));
            }
        }
        FlatHfsm { graph }
    }

    /// `Fallback`, `Action MoveTo(cube)`: the vertex label of labeled GED, like the BT's.
    pub fn container_label(&self, model: &Model, id: ContainerId) -> String {
        let container = self.container(id);
        match &container.kind {
            ContainerKind::Sequence | ContainerKind::Fallback => container.kind.kind_name().to_string(),
            ContainerKind::Condition(atom) => format!("Condition {}", model.atom_name(atom)),
            ContainerKind::Action(action) => format!("Action {}", model.action_name(action)),
        }
    }

    /// `Outcome Running`, or the container label: the label of a flattened-graph vertex.
    pub fn vertex_label(&self, model: &Model, vertex: FlatVertex) -> String {
        match vertex {
            FlatVertex::Container(id) => self.container_label(model, id),
            FlatVertex::RootOutcome(outcome) => format!("Outcome {}", outcome.name()),
        }
    }
}
