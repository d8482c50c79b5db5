//! The reactive BT executor (SPEC §5, py_trees semantics without its halting race).
//!
//! Every tick starts at the root; a Sequence returns its first non-Success child's status, a
//! Fallback its first non-Failure child's; nothing is remembered between ticks except which
//! skill runs. A node that was Running last tick and is not reached this tick is halted: its
//! skill is cancelled before any other skill starts (the engine's single slot), or at the end of
//! the tick when no other skill starts.
//!
//! The tree is flattened once into a pre-order array of 12-byte nodes where a node's subtree ends
//! at `end`, so the next sibling of child `c` is `end[c]`. A tick walks it with an explicit stack
//! allocated at load time (bounded by the tree's depth): no recursion, no allocation per tick.

use policyc_ir::bt::{Bt, NodeId, NodeKind};

use crate::engine::{Catalog, Engine};
use crate::skill::{Status, World};
use crate::trace::TraceSink;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Op {
    Sequence,
    Fallback,
    /// Payload: the engine's atom index.
    Condition,
    /// Payload: the engine's action index.
    Action,
}

#[derive(Clone, Copy, Debug)]
struct FlatNode {
    op: Op,
    payload: u32,
    /// One past the last node of this node's subtree (pre-order).
    end: u32,
}

/// A BT flattened for execution. Indices are pre-order positions; `ir_ids` maps them back to the
/// IR's node ids, which the trace uses.
#[derive(Debug)]
pub(crate) struct FlatBt {
    nodes: Vec<FlatNode>,
    ir_ids: Vec<u32>,
    depth: usize,
}

impl FlatBt {
    /// Flatten `bt`, registering its actions and atoms in `catalog`. Bounded by the node count:
    /// a malformed tree with a cycle is cut off rather than looping.
    pub(crate) fn new(bt: &Bt, catalog: &mut Catalog) -> FlatBt {
        let mut nodes: Vec<FlatNode> = Vec::with_capacity(bt.len());
        let mut ir_ids = Vec::with_capacity(bt.len());
        let mut depth = 0;
        if !bt.is_empty() {
            // (IR node, depth, index of the FlatNode whose `end` waits for this subtree).
            let mut stack: Vec<(NodeId, usize, bool)> = vec![(Bt::ROOT, 1, false)];
            let mut open: Vec<usize> = Vec::new();
            while let Some((id, level, closing)) = stack.pop() {
                if closing {
                    if let Some(index) = open.pop() {
                        nodes[index].end = nodes.len() as u32;
                    }
                    continue;
                }
                if nodes.len() >= bt.len() {
                    break;
                }
                depth = depth.max(level);
                let node = bt.node(id);
                let (op, payload) = match &node.kind {
                    NodeKind::Sequence => (Op::Sequence, 0),
                    NodeKind::Fallback => (Op::Fallback, 0),
                    NodeKind::Condition(atom) => (Op::Condition, catalog.atom(atom)),
                    NodeKind::Action(action) => (Op::Action, catalog.action(action)),
                };
                let index = nodes.len();
                nodes.push(FlatNode { op, payload, end: index as u32 + 1 });
                ir_ids.push(id.0);
                if matches!(op, Op::Sequence | Op::Fallback) {
                    open.push(index);
                    stack.push((id, level, true));
                    for &child in node.children.iter().rev() {
                        stack.push((child, level + 1, false));
                    }
                }
            }
            // A cut-off walk leaves composites open: close them at the end.
            while let Some(index) = open.pop() {
                nodes[index].end = nodes.len() as u32;
            }
        }
        FlatBt { nodes, ir_ids, depth }
    }

    pub(crate) fn len(&self) -> usize {
        self.nodes.len()
    }
}

/// The BT executor's state: the flat tree, the walk stack, and the path of the active leaf.
pub(crate) struct BtExecutor {
    tree: FlatBt,
    stack: Vec<u32>,
    active_path: Vec<u32>,
    active_leaf: Option<u32>,
    /// Nodes visited by the last tick (benchmarks report ns per visited node).
    pub(crate) visited: u64,
    /// The last leaf the walk evaluated was a skill that gave up (an exhausted `retry`): when the
    /// root fails, its failure is final.
    last_leaf_gave_up: bool,
}

impl BtExecutor {
    pub(crate) fn new(tree: FlatBt) -> BtExecutor {
        let depth = tree.depth + 1;
        BtExecutor {
            tree,
            stack: Vec::with_capacity(depth),
            active_path: Vec::with_capacity(depth),
            active_leaf: None,
            visited: 0,
            last_leaf_gave_up: false,
        }
    }

    pub(crate) fn node_count(&self) -> usize {
        self.tree.len()
    }

    /// One tick from the root. Halts the previously running skill if it was not reached.
    pub(crate) fn tick<W: World + ?Sized>(
        &mut self,
        engine: &mut Engine<W>,
        world: &mut W,
        trace: &mut dyn TraceSink,
    ) -> Status {
        let status = self.walk(engine, world, trace);
        engine.halt_unreached(world, trace);
        engine.end_activations(&mut |_| false);
        let running_action = self.active_leaf.map(|leaf| self.tree.nodes[leaf as usize].payload);
        engine.trace_tree_tick(world, trace, status, running_action, &self.active_path);
        status
    }

    /// Whether the last tick's Failure is final: it came from a skill that gave up.
    pub(crate) fn failed_finally(&self, status: Status) -> bool {
        status == Status::Failure && self.last_leaf_gave_up
    }

    fn walk<W: World + ?Sized>(
        &mut self,
        engine: &mut Engine<W>,
        world: &mut W,
        trace: &mut dyn TraceSink,
    ) -> Status {
        let nodes = &self.tree.nodes;
        if nodes.is_empty() {
            return Status::Success;
        }
        self.stack.clear();
        self.active_leaf = None;
        self.last_leaf_gave_up = false;
        let report = trace.wants_statuses();
        let mut visited = 0u64;
        let mut current = 0usize;
        loop {
            // Descend: evaluate `current`, pushing composites until a leaf gives a status.
            visited += 1;
            let node = nodes[current];
            let result = match node.op {
                Op::Condition => {
                    self.last_leaf_gave_up = false;
                    if engine.holds(world, node.payload) {
                        Status::Success
                    } else {
                        Status::Failure
                    }
                }
                Op::Action => {
                    let status = engine.tick_action(world, node.payload, self.tree.ir_ids[current], trace);
                    self.last_leaf_gave_up = status == Status::Failure && engine.gave_up(node.payload);
                    if status == Status::Running {
                        self.active_leaf = Some(current as u32);
                        self.active_path.clear();
                        self.active_path.extend(self.stack.iter().map(|&n| self.tree.ir_ids[n as usize]));
                        self.active_path.push(self.tree.ir_ids[current]);
                    }
                    status
                }
                Op::Sequence | Op::Fallback => {
                    if node.end as usize > current + 1 {
                        self.stack.push(current as u32);
                        current += 1;
                        continue;
                    }
                    // A composite without children: the neutral result of its kind.
                    if node.op == Op::Sequence {
                        Status::Success
                    } else {
                        Status::Failure
                    }
                }
            };
            if report {
                trace.node_status(self.tree.ir_ids[current], result);
            }
            // Ascend: hand `result` to the parents until one continues with a next sibling.
            loop {
                let Some(&parent) = self.stack.last() else {
                    self.visited = visited;
                    return result;
                };
                let parent_node = nodes[parent as usize];
                let continues = match parent_node.op {
                    Op::Sequence => result == Status::Success,
                    _ => result == Status::Failure,
                };
                let next = nodes[current].end;
                if continues && next < parent_node.end {
                    current = next as usize;
                    break;
                }
                // The parent returns the same status: its last child's when exhausted, else the
                // child's that stopped it.
                self.stack.pop();
                current = parent as usize;
                if report {
                    trace.node_status(self.tree.ir_ids[current], result);
                }
            }
        }
    }
}

pub(crate) fn status_name(status: Status) -> &'static str {
    match status {
        Status::Running => "running",
        Status::Success => "success",
        Status::Failure => "failure",
    }
}
