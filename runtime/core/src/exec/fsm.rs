//! The FSM executor, for both the fault-tolerant FSM and the sequential FSM (SPEC §5): the
//! difference between the two is entirely in the IR's states and transitions.
//!
//! On each tick, starting from the current state:
//! 1. the state's preemptions (transitions into connected states, highest priority first) are
//!    checked; when one fires, the running skill is cancelled and the connected state entered;
//! 2. otherwise the state runs: a skill state ticks its skill (start or poll) and follows the
//!    transition for the skill's outcome; SELECTOR enters the first target whose guard holds
//!    (it decides within the tick); reaching SUCCESS ends the run; a skill outcome with no
//!    transition (the sequential FSM's failure) ends the run with a failure.
//!
//! A state entered during the tick runs in the same tick (a Success chains into the next step
//! just as a BT Sequence goes on to its next child), but each skill state runs at most once per
//! tick, like a BT node: when the chain comes back to one that already ran, the tick ends there.

use std::borrow::Cow;

use policyc_ir::fsm::{
    Fsm, GuardId, GuardRole, GuardSyntax, Guards, Outcome as IrOutcome, StateKind, Trigger,
};
use policyc_ir::model::Model;

use crate::engine::{CancelReason, Catalog, Engine};
use crate::exec::bt::status_name;
use crate::exec::guards::{CompiledGuards, Leaf};
use crate::skill::{Status, World};
use crate::trace::{Outcome, TraceEvent, TraceSink};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Runs the engine's action.
    Skill(u32),
    Selector,
    Success,
    Failure,
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct FlatTransition {
    pub(crate) target: u32,
    /// `None` for an outcome transition.
    guard: Option<u32>,
    outcome: Option<Status>,
    /// The same outcome as the IR names it (for the label).
    ir_outcome: Option<IrOutcome>,
    role: Option<GuardRole>,
}

#[derive(Debug)]
struct FlatState {
    kind: Kind,
    /// Preemptions first (in priority order), then the state's own transitions.
    transitions: (u32, u32),
}

/// What one FSM tick led to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum FsmTick {
    Running,
    Ended(Outcome, String),
}

pub(crate) struct FsmExecutor {
    states: Vec<FlatState>,
    names: Vec<String>,
    transitions: Vec<FlatTransition>,
    /// The IR's guards and the model, to write a transition's label (`not BatteryOk`) only
    /// when a trace or a cancellation asks for it: rendering every label up front was cubic in
    /// the `always` goals (a 1,000-goal FSM has half a million guarded transitions).
    ir_guards: Guards,
    model: Model,
    guards: CompiledGuards,
    current: u32,
    /// `ran_at[s] == tick + 1` when state `s` ran its skill during this tick.
    ran_at: Vec<u64>,
    /// Per engine action: the guard of [`Fsm::give_up_scopes`] (`u32::MAX`: none).
    give_up_scope: Vec<u32>,
    sequential: bool,
}

impl FsmExecutor {
    pub(crate) fn new(fsm: &Fsm, model: &Model, catalog: &mut Catalog) -> FsmExecutor {
        let guards = CompiledGuards::new(&fsm.guards, catalog);
        let mut buckets: Vec<Vec<usize>> = vec![Vec::new(); fsm.states.len()];
        for (index, transition) in fsm.transitions.iter().enumerate() {
            if let Some(bucket) = buckets.get_mut(transition.source.index()) {
                bucket.push(index);
            }
        }
        let mut transitions = Vec::with_capacity(fsm.transitions.len());
        let mut states = Vec::with_capacity(fsm.states.len());
        for (state, bucket) in fsm.states.iter().zip(&buckets) {
            let kind = match &state.kind {
                StateKind::Step { action, .. }
                | StateKind::Alternative { action, .. }
                | StateKind::Connected { action, .. } => Kind::Skill(catalog.action(action)),
                StateKind::Selector => Kind::Selector,
                StateKind::Success => Kind::Success,
                StateKind::Failure => Kind::Failure,
            };
            let start = transitions.len() as u32;
            // Preemptions are checked before everything else, whatever order the IR lists them in.
            let ordered = bucket
                .iter()
                .filter(|&&i| is_preemption(&fsm.transitions[i].trigger))
                .chain(bucket.iter().filter(|&&i| !is_preemption(&fsm.transitions[i].trigger)));
            for &index in ordered {
                let transition = &fsm.transitions[index];
                if transition.target.index() >= fsm.states.len() {
                    continue;
                }
                let (guard, outcome, role) = match transition.trigger {
                    Trigger::Outcome(outcome) => (None, Some(outcome), None),
                    Trigger::Guard { guard, role } => (Some(guard.0), None, Some(role)),
                };
                transitions.push(FlatTransition {
                    target: transition.target.0,
                    guard,
                    outcome: outcome.map(status_of),
                    ir_outcome: outcome,
                    role,
                });
            }
            states.push(FlatState { kind, transitions: (start, transitions.len() as u32) });
        }
        let state_count = states.len();
        let mut give_up_scope = Vec::new();
        for (action, guard) in &fsm.give_up_scopes {
            let index = catalog.action(action) as usize;
            if give_up_scope.len() <= index {
                give_up_scope.resize(index + 1, u32::MAX);
            }
            give_up_scope[index] = guard.0;
        }
        FsmExecutor {
            give_up_scope,
            states,
            names: fsm.states.iter().map(|s| s.name.clone()).collect(),
            transitions,
            ir_guards: fsm.guards.clone(),
            model: model.clone(),
            guards,
            current: fsm.initial.0.min(state_count.saturating_sub(1) as u32),
            ran_at: vec![0; state_count],
            sequential: fsm.flavor == policyc_ir::fsm::FsmFlavor::Sequential,
        }
    }

    /// Back to the initial state with no state marked as run (the executor check of `verify`
    /// starts every valuation from SELECTOR).
    pub(crate) fn restart(&mut self, initial: u32) {
        self.current = initial.min(self.states.len().saturating_sub(1) as u32);
        self.ran_at.iter_mut().for_each(|stamp| *stamp = 0);
    }

    /// For tests of `verify`: one state's transitions in the executor's own table (preemptions
    /// first, then the state's own in check order), to corrupt.
    #[cfg(test)]
    pub(crate) fn transitions_of_mut(&mut self, state: u32) -> &mut [FlatTransition] {
        let range = self.transitions_of(state);
        &mut self.transitions[range]
    }

    pub(crate) fn state_count(&self) -> usize {
        self.states.len()
    }

    pub(crate) fn current_name(&self) -> &str {
        self.names.get(self.current as usize).map_or("", String::as_str)
    }

    /// The label of transition `index`: its outcome (`success`) or its guard's text.
    fn label(&self, index: usize) -> String {
        let transition = self.transitions[index];
        match (transition.guard, transition.ir_outcome) {
            (Some(guard), _) => self.ir_guards.display(GuardId(guard), &self.model, GuardSyntax::Words),
            (None, Some(outcome)) => outcome.name().to_string(),
            (None, None) => String::new(),
        }
    }

    fn transitions_of(&self, state: u32) -> std::ops::Range<usize> {
        let (start, end) = self.states[state as usize].transitions;
        start as usize..end as usize
    }

    /// The first preemption (`preemption`) or own guarded transition of `state` whose guard holds.
    fn first_firing<W: World + ?Sized>(
        &mut self,
        state: u32,
        preemption: bool,
        engine: &Engine<W>,
        world: &W,
    ) -> Option<usize> {
        self.guards.new_decision();
        for index in self.transitions_of(state) {
            let transition = self.transitions[index];
            let Some(guard) = transition.guard else { continue };
            let is_preemption = transition.role == Some(GuardRole::Preempt);
            if preemption && !is_preemption {
                // Preemptions come first: past them, nothing more to check.
                break;
            }
            if !preemption && is_preemption {
                continue;
            }
            if self.guards.holds(guard, |leaf| leaf_holds(engine, world, leaf)) {
                return Some(index);
            }
        }
        None
    }

    fn record_transition(&self, engine_tick: u64, from: u32, index: usize, trace: &mut dyn TraceSink) {
        if trace.enabled() {
            let transition = self.transitions[index];
            trace.record(&TraceEvent::Transition {
                tick: engine_tick,
                from: Cow::Borrowed(&self.names[from as usize]),
                to: Cow::Borrowed(&self.names[transition.target as usize]),
                label: Cow::Owned(self.label(index)),
            });
        }
    }

    pub(crate) fn tick<W: World + ?Sized>(
        &mut self,
        engine: &mut Engine<W>,
        world: &mut W,
        trace: &mut dyn TraceSink,
    ) -> FsmTick {
        let result = self.run_chain(engine, world, trace);
        // A skill that gave up stays given up while the tree would still reach it (the FSM does
        // not tick it from other states, but the BT it mimics would fail it on every tick).
        let (scopes, guards) = (&self.give_up_scope, &mut self.guards);
        let holds = |engine: &Engine<W>, guards: &mut CompiledGuards, action: u32| {
            let Some(&guard) = scopes.get(action as usize).filter(|&&g| g != u32::MAX) else { return false };
            guards.new_decision();
            guards.holds(guard, |leaf| leaf_holds(engine, world, leaf))
        };
        let keep: Vec<u32> = engine.given_up().filter(|&action| holds(engine, guards, action)).collect();
        engine.end_activations(&mut |action| keep.contains(&action));
        if trace.enabled() {
            let status = match &result {
                FsmTick::Running => Status::Running,
                FsmTick::Ended(Outcome::Success, _) => Status::Success,
                FsmTick::Ended(..) => Status::Failure,
            };
            let path = [self.current];
            trace.record(&TraceEvent::Tick {
                tick: engine.tick,
                time: world.time(),
                status: Cow::Borrowed(status_name(status)),
                active: Cow::Borrowed(self.current_name()),
                path: Cow::Borrowed(&path),
            });
        }
        result
    }

    fn run_chain<W: World + ?Sized>(
        &mut self,
        engine: &mut Engine<W>,
        world: &mut W,
        trace: &mut dyn TraceSink,
    ) -> FsmTick {
        if self.states.is_empty() {
            return FsmTick::Ended(Outcome::Failure, "the FSM has no states".to_string());
        }
        let stamp = engine.tick + 1;
        let report = trace.wants_statuses();
        let bound = 2 * self.states.len() + 4;
        for _ in 0..bound {
            let state = self.current;
            if let Some(index) = self.first_firing(state, true, engine, world) {
                let label = if trace.enabled() { self.label(index) } else { String::new() };
                engine.cancel_running(world, trace, CancelReason::Guard(&label));
                self.record_transition(engine.tick, state, index, trace);
                self.current = self.transitions[index].target;
                continue;
            }
            match self.states[state as usize].kind {
                Kind::Success => {
                    if report {
                        trace.node_status(state, Status::Success);
                    }
                    return FsmTick::Ended(Outcome::Success, "the FSM reached SUCCESS".to_string());
                }
                Kind::Failure => {
                    if report {
                        trace.node_status(state, Status::Failure);
                    }
                    let reason = engine.give_up_reason().unwrap_or("a skill gave up").to_string();
                    return FsmTick::Ended(Outcome::Failure, reason);
                }
                Kind::Selector => match self.first_firing(state, false, engine, world) {
                    Some(index) => {
                        if report {
                            trace.node_status(state, Status::Success);
                        }
                        self.record_transition(engine.tick, state, index, trace);
                        self.current = self.transitions[index].target;
                    }
                    // Nothing to run: SELECTOR stays (its Running self-loop) and looks again next tick.
                    None => {
                        if report {
                            trace.node_status(state, Status::Running);
                        }
                        return FsmTick::Running;
                    }
                },
                Kind::Skill(action) => {
                    if self.ran_at[state as usize] == stamp {
                        return FsmTick::Running;
                    }
                    self.ran_at[state as usize] = stamp;
                    let status = engine.tick_action(world, action, state, trace);
                    if report {
                        trace.node_status(state, status);
                    }
                    if status == Status::Running {
                        return FsmTick::Running;
                    }
                    let next = self
                        .transitions_of(state)
                        .find(|&index| self.transitions[index].outcome == Some(status));
                    match next {
                        Some(index) => {
                            self.record_transition(engine.tick, state, index, trace);
                            self.current = self.transitions[index].target;
                        }
                        None => {
                            let label = engine.action_label(action);
                            let reason = match status {
                                Status::Failure => {
                                    let why =
                                        engine.failure_reason(action).unwrap_or("the skill reported failure");
                                    if self.sequential {
                                        format!("{label} failed ({why}); the sequential FSM has no recovery")
                                    } else {
                                        format!(
                                            "{label} failed ({why}) and state {} has no failure transition",
                                            self.names[state as usize]
                                        )
                                    }
                                }
                                _ => format!(
                                    "state {} has no transition for {}",
                                    self.names[state as usize],
                                    status_name(status)
                                ),
                            };
                            return FsmTick::Ended(Outcome::Failure, reason);
                        }
                    }
                }
            }
        }
        // The chain bound: only reachable through a cycle of guard transitions that all hold.
        FsmTick::Running
    }
}

/// A guard leaf's value now: a condition in the world, or whether a skill gave up.
fn leaf_holds<W: World + ?Sized>(engine: &Engine<W>, world: &W, leaf: Leaf) -> bool {
    match leaf {
        Leaf::Atom(atom) => engine.holds(world, atom),
        Leaf::GaveUp(action) => engine.gave_up(action),
    }
}

fn is_preemption(trigger: &Trigger) -> bool {
    matches!(trigger, Trigger::Guard { role: GuardRole::Preempt, .. })
}

fn status_of(outcome: IrOutcome) -> Status {
    match outcome {
        IrOutcome::Running => Status::Running,
        IrOutcome::Success => Status::Success,
        IrOutcome::Failure => Status::Failure,
    }
}
