//! The HFSM executor: runs the container IR (Colledanchise & Ögren's BT-mimicking HFSM), not
//! the BT. Each tick enters the root container; a control container enters its first child,
//! and every outcome a child reports is routed by the container's wiring — to another child,
//! or out as the container's own outcome — until the root reports one. A leaf runs a skill or
//! checks a condition through the same engine as every other target, and the skill of a leaf
//! that ran last tick but was not entered this tick is halted, as in the BT.
//!
//! The wiring is copied once into flat tables (three entries per child slot, one per outcome),
//! and the walk uses a stack allocated at load time: no allocation per tick.

use policyc_ir::hfsm::{ContainerKind, Hfsm, Outcome as IrOutcome, WireTarget};

use crate::engine::{Catalog, Engine};
use crate::skill::{Status, World};
use crate::trace::TraceSink;

/// A wire table entry: `0..EXIT_RUNNING` enter that child position; else exit or no wire.
const EXIT_RUNNING: u32 = u32::MAX - 3;
const EXIT_SUCCESS: u32 = u32::MAX - 2;
const EXIT_FAILURE: u32 = u32::MAX - 1;
const NO_WIRE: u32 = u32::MAX;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Op {
    Sequence,
    Fallback,
    Condition,
    Action,
}

#[derive(Clone, Copy, Debug)]
struct FlatContainer {
    op: Op,
    payload: u32,
    /// Children in `children[start..end]`; their wires in `wires[3 * start..3 * end]`.
    start: u32,
    end: u32,
}

pub(crate) struct HfsmExecutor {
    containers: Vec<FlatContainer>,
    children: Vec<u32>,
    wires: Vec<u32>,
    stack: Vec<(u32, u32)>,
    active_path: Vec<u32>,
    active_leaf: Option<u32>,
    /// As in the BT: the last leaf entered was a skill that gave up.
    last_leaf_gave_up: bool,
}

fn outcome_slot(status: Status) -> usize {
    match status {
        Status::Running => 0,
        Status::Success => 1,
        Status::Failure => 2,
    }
}

impl HfsmExecutor {
    pub(crate) fn new(hfsm: &Hfsm, catalog: &mut Catalog) -> HfsmExecutor {
        let count = hfsm.containers.len();
        let mut containers = Vec::with_capacity(count);
        let mut children = Vec::new();
        let mut wires = Vec::new();
        for container in &hfsm.containers {
            let (op, payload) = match &container.kind {
                ContainerKind::Sequence => (Op::Sequence, 0),
                ContainerKind::Fallback => (Op::Fallback, 0),
                ContainerKind::Condition(atom) => (Op::Condition, catalog.atom(atom)),
                ContainerKind::Action(action) => (Op::Action, catalog.action(action)),
            };
            let start = children.len() as u32;
            let valid: Vec<u32> =
                container.children.iter().map(|c| c.0).filter(|&c| (c as usize) < count).collect();
            for position in 0..valid.len() {
                for outcome in [IrOutcome::Running, IrOutcome::Success, IrOutcome::Failure] {
                    let code = match container.maybe_wire(position, outcome) {
                        Some(WireTarget::Child(next)) if (next as usize) < valid.len() => next,
                        Some(WireTarget::Exit(IrOutcome::Running)) => EXIT_RUNNING,
                        Some(WireTarget::Exit(IrOutcome::Success)) => EXIT_SUCCESS,
                        Some(WireTarget::Exit(IrOutcome::Failure)) => EXIT_FAILURE,
                        _ => NO_WIRE,
                    };
                    wires.push(code);
                }
            }
            children.extend(valid);
            containers.push(FlatContainer { op, payload, start, end: children.len() as u32 });
        }
        // Every container is entered at most once per tick, so the stack never exceeds the count.
        HfsmExecutor {
            containers,
            children,
            wires,
            stack: Vec::with_capacity(count + 1),
            active_path: Vec::with_capacity(count + 1),
            active_leaf: None,
            last_leaf_gave_up: false,
        }
    }

    pub(crate) fn container_count(&self) -> usize {
        self.containers.len()
    }

    pub(crate) fn tick<W: World + ?Sized>(
        &mut self,
        engine: &mut Engine<W>,
        world: &mut W,
        trace: &mut dyn TraceSink,
    ) -> Status {
        let status = self.walk(engine, world, trace);
        engine.halt_unreached(world, trace);
        engine.end_activations(&mut |_| false);
        let running_action = self.active_leaf.map(|leaf| self.containers[leaf as usize].payload);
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
        if self.containers.is_empty() {
            return Status::Failure;
        }
        self.stack.clear();
        self.active_leaf = None;
        self.last_leaf_gave_up = false;
        let report = trace.wants_statuses();
        let mut current = 0u32;
        let bound = 2 * self.containers.len() + 2;
        for _ in 0..bound {
            let container = self.containers[current as usize];
            let mut outcome = match container.op {
                Op::Condition => {
                    self.last_leaf_gave_up = false;
                    if engine.holds(world, container.payload) {
                        Status::Success
                    } else {
                        Status::Failure
                    }
                }
                Op::Action => {
                    let status = engine.tick_action(world, container.payload, current, trace);
                    self.last_leaf_gave_up = status == Status::Failure && engine.gave_up(container.payload);
                    if status == Status::Running {
                        self.active_leaf = Some(current);
                        self.active_path.clear();
                        self.active_path.extend(self.stack.iter().map(|&(c, _)| c));
                        self.active_path.push(current);
                    }
                    status
                }
                Op::Sequence | Op::Fallback => {
                    if container.end > container.start {
                        self.stack.push((current, 0));
                        current = self.children[container.start as usize];
                        continue;
                    }
                    if container.op == Op::Sequence {
                        Status::Success
                    } else {
                        Status::Failure
                    }
                }
            };
            if report {
                trace.node_status(current, outcome);
            }
            // Route the outcome through the parents' wiring until one enters a child.
            loop {
                let Some((parent, position)) = self.stack.pop() else {
                    return outcome;
                };
                let parent_container = self.containers[parent as usize];
                let wire = (parent_container.start + position) as usize * 3 + outcome_slot(outcome);
                match self.wires.get(wire).copied().unwrap_or(NO_WIRE) {
                    EXIT_RUNNING => outcome = Status::Running,
                    EXIT_SUCCESS => outcome = Status::Success,
                    EXIT_FAILURE => outcome = Status::Failure,
                    // An outcome the container does not wire is reported as the container's own.
                    NO_WIRE => {}
                    next => {
                        self.stack.push((parent, next));
                        current = self.children[(parent_container.start + next) as usize];
                        break;
                    }
                }
                // The parent exits with `outcome`.
                if report {
                    trace.node_status(parent, outcome);
                }
            }
        }
        Status::Failure
    }
}
