//! FSM guards compiled for the runtime: the IR's hash-consed formula arena with atoms replaced
//! by the engine's atom indices, evaluated with short-circuiting, a memo valid for one decision
//! and an explicit stack allocated once — no recursion (shared goal-prefix chains can be
//! thousands deep) and no allocation per evaluation.

use policyc_ir::fsm::{Formula, GuardId, Guards};

use crate::engine::Catalog;

#[derive(Clone, Copy, Debug)]
enum Op {
    Const(bool),
    Atom(u32),
    /// Payload: the engine's action index (its skill gave up).
    GaveUp(u32),
    /// Children in `children[start..end]`.
    Not(u32, u32),
    And(u32, u32),
    Or(u32, u32),
}

/// A leaf a guard reads: a condition, or whether a skill gave up (engine indices).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Leaf {
    Atom(u32),
    GaveUp(u32),
}

#[derive(Debug)]
pub(crate) struct CompiledGuards {
    ops: Vec<Op>,
    children: Vec<u32>,
    memo_stamp: Vec<u32>,
    memo_value: Vec<bool>,
    stamp: u32,
    stack: Vec<(u32, u32)>,
}

impl CompiledGuards {
    pub(crate) fn new(guards: &Guards, catalog: &mut Catalog) -> CompiledGuards {
        let mut ops = Vec::with_capacity(guards.len());
        let mut children = Vec::new();
        for index in 0..guards.len() {
            let op = match guards.formula(GuardId(index as u32)) {
                Formula::Const(value) => Op::Const(*value),
                Formula::Atom(atom) => Op::Atom(catalog.atom(atom)),
                Formula::GaveUp(action) => Op::GaveUp(catalog.action(action)),
                Formula::Not(inner) => {
                    let start = children.len() as u32;
                    children.push(inner.0);
                    Op::Not(start, start + 1)
                }
                Formula::And(list) | Formula::Or(list) => {
                    let start = children.len() as u32;
                    children.extend(list.iter().map(|id| id.0));
                    let end = children.len() as u32;
                    if matches!(guards.formula(GuardId(index as u32)), Formula::And(_)) {
                        Op::And(start, end)
                    } else {
                        Op::Or(start, end)
                    }
                }
            };
            ops.push(op);
        }
        let len = ops.len();
        CompiledGuards {
            ops,
            children,
            memo_stamp: vec![0; len],
            memo_value: vec![false; len],
            stamp: 0,
            stack: Vec::with_capacity(len + 1),
        }
    }

    /// Start a new decision: the world may have changed, so forget memoised values.
    pub(crate) fn new_decision(&mut self) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            // Wrapped: stamps from 2^32 decisions ago must not look current.
            self.memo_stamp.iter_mut().for_each(|s| *s = 0);
            self.stamp = 1;
        }
    }

    fn known(&self, id: u32) -> Option<bool> {
        (self.memo_stamp[id as usize] == self.stamp).then(|| self.memo_value[id as usize])
    }

    fn remember(&mut self, id: u32, value: bool) {
        self.memo_stamp[id as usize] = self.stamp;
        self.memo_value[id as usize] = value;
    }

    /// Value of a leaf, or of anything already known in this decision.
    fn maybe_leaf(&mut self, id: u32, holds: &mut impl FnMut(Leaf) -> bool) -> Option<bool> {
        if let Some(value) = self.known(id) {
            return Some(value);
        }
        let value = match self.ops[id as usize] {
            Op::Const(value) => value,
            Op::Atom(atom) => holds(Leaf::Atom(atom)),
            Op::GaveUp(action) => holds(Leaf::GaveUp(action)),
            _ => return None,
        };
        self.remember(id, value);
        Some(value)
    }

    /// Does guard `id` hold? `holds` answers the engine's atom (and action) indices.
    pub(crate) fn holds(&mut self, id: u32, mut holds: impl FnMut(Leaf) -> bool) -> bool {
        if id as usize >= self.ops.len() {
            return false;
        }
        if let Some(value) = self.maybe_leaf(id, &mut holds) {
            return value;
        }
        self.stack.clear();
        self.stack.push((id, 0));
        let mut returned: Option<bool> = None;
        while let Some(&(node, position)) = self.stack.last() {
            let (start, end, kind) = match self.ops[node as usize] {
                Op::Not(start, end) => (start, end, 0),
                Op::And(start, end) => (start, end, 1),
                Op::Or(start, end) => (start, end, 2),
                Op::Const(_) | Op::Atom(_) | Op::GaveUp(_) => (0, 0, 3),
            };
            if let Some(value) = returned.take() {
                let decided = match kind {
                    0 => Some(!value),
                    1 if !value => Some(false),
                    2 if value => Some(true),
                    _ => None,
                };
                if let Some(decided) = decided {
                    self.remember(node, decided);
                    self.stack.pop();
                    returned = Some(decided);
                    continue;
                }
            }
            let child_index = start + position;
            if child_index >= end {
                // Every operand was neutral: an And of trues, an Or of falses.
                let value = kind == 1;
                self.remember(node, value);
                self.stack.pop();
                returned = Some(value);
                continue;
            }
            if let Some(top) = self.stack.last_mut() {
                top.1 += 1;
            }
            let child = self.children[child_index as usize];
            match self.maybe_leaf(child, &mut holds) {
                Some(value) => returned = Some(value),
                None => {
                    if self.stack.len() > self.ops.len() {
                        // A cycle cannot occur in a topological arena; refuse rather than loop.
                        return false;
                    }
                    self.stack.push((child, 0));
                }
            }
        }
        returned.unwrap_or(false)
    }
}
