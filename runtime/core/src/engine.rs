//! What every executor shares: the skills and conditions of one policy bound to a world's
//! implementations, the single running-skill slot, and the bookkeeping of a run (counts,
//! preemptions, recoveries, the chattering detector).
//!
//! Executors only say "tick this ground action on behalf of node N"; the engine starts, polls
//! and cancels the one [`Skill`] object bound to that ground action. Because there is one slot,
//! a running skill is always cancelled before another one starts, whatever the target: at most
//! one skill runs at any instant by construction.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt;

use policyc_ir::model::{EntityId, GroundAction, GroundAtom, Model};

use crate::chatter::{ChatterDetector, ChatterLimit};
use crate::skill::{ConditionFn, Skill, Status, World};
use crate::trace::{merge_failures, FailureCount, Outcome, RunSummary, SkillCounts, TraceEvent, TraceSink};

/// What the trace and the summary say when a skill fails without giving a reason.
const NO_FAILURE_REASON: &str = "the skill reported failure";

/// The skills and conditions a run cannot start without: the world implements none of these.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MissingImplementations {
    /// Skill names, sorted.
    pub skills: Vec<String>,
    /// Condition names, sorted.
    pub conditions: Vec<String>,
}

impl fmt::Display for MissingImplementations {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn quoted(names: &[String]) -> String {
            names.iter().map(|name| format!("`{name}`")).collect::<Vec<_>>().join(", ")
        }
        write!(f, "the world has no implementation of")?;
        if !self.skills.is_empty() {
            let noun = if self.skills.len() == 1 { "skill" } else { "skills" };
            write!(f, " {noun} {}", quoted(&self.skills))?;
        }
        if !self.conditions.is_empty() {
            let joiner = if self.skills.is_empty() { "" } else { " and" };
            let noun = if self.conditions.len() == 1 { "condition" } else { "conditions" };
            write!(f, "{joiner} {noun} {}", quoted(&self.conditions))?;
        }
        Ok(())
    }
}

impl std::error::Error for MissingImplementations {}

/// The ground actions and atoms a policy uses, each given a dense index once.
#[derive(Debug, Default)]
pub(crate) struct Catalog {
    actions: BTreeMap<GroundAction, u32>,
    action_order: Vec<GroundAction>,
    atoms: BTreeMap<GroundAtom, u32>,
    atom_order: Vec<GroundAtom>,
}

impl Catalog {
    pub(crate) fn action(&mut self, action: &GroundAction) -> u32 {
        if let Some(&index) = self.actions.get(action) {
            return index;
        }
        let index = self.action_order.len() as u32;
        self.actions.insert(action.clone(), index);
        self.action_order.push(action.clone());
        index
    }

    pub(crate) fn atom(&mut self, atom: &GroundAtom) -> u32 {
        if let Some(&index) = self.atoms.get(atom) {
            return index;
        }
        let index = self.atom_order.len() as u32;
        self.atoms.insert(atom.clone(), index);
        self.atom_order.push(atom.clone());
        index
    }
}

/// One ground action of the policy bound to one skill object of the world. Every node or state
/// that runs this ground action shares it ("same skills, different container").
struct BoundAction<W: ?Sized> {
    skill: Box<dyn Skill<W>>,
    args: Vec<EntityId>,
    label: String,
}

/// One ground atom of the policy: which condition implementation, with which arguments.
struct BoundAtom {
    function: u32,
    args_start: u32,
    args_end: u32,
}

/// The skill currently running and the node or state that started it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RunningSkill {
    pub action: u32,
    pub node: u32,
}

/// Options common to every executor.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// The run ends with [`Outcome::TickLimit`] after this many ticks.
    pub max_ticks: u64,
    /// `None` turns the runtime chattering detector off.
    pub chatter: Option<ChatterLimit>,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig { max_ticks: 10_000, chatter: Some(ChatterLimit::default()) }
    }
}

pub(crate) struct Engine<W: ?Sized> {
    actions: Vec<BoundAction<W>>,
    condition_functions: Vec<ConditionFn<W>>,
    atoms: Vec<BoundAtom>,
    atom_args: Vec<EntityId>,
    atom_labels: Vec<String>,
    /// Values at the last scan, to report changes in the trace.
    atom_values: Vec<Option<bool>>,
    goal_atoms: Vec<u32>,
    running: Option<RunningSkill>,
    /// Whether the running skill was polled during the current tick (BT halting).
    running_polled: bool,
    pub(crate) tick: u64,
    counts: Vec<SkillCounts>,
    preemptions: u64,
    recoveries: u64,
    /// A skill failed and no skill has started since: the next start is a recovery.
    failure_unanswered: bool,
    /// How often each (action, reason its skill gave) failed, for the summary's `failures`.
    failure_reasons: BTreeMap<(u32, String), u64>,
    detector: ChatterDetector,
    /// Set when the engine itself decides the run must end (chattering).
    stop: Option<(Outcome, String)>,
}

impl<W: World + ?Sized> Engine<W> {
    /// Bind every action and condition of `catalog` to `world`, or list all that are missing.
    pub(crate) fn bind(
        model: &Model,
        catalog: Catalog,
        goals: &[GroundAtom],
        world: &W,
        config: &RunConfig,
    ) -> Result<Engine<W>, MissingImplementations> {
        let mut catalog = catalog;
        let goal_atoms: Vec<u32> = goals.iter().map(|goal| catalog.atom(goal)).collect();
        let mut missing = MissingImplementations::default();

        let mut skills = BTreeMap::new();
        let mut actions = Vec::with_capacity(catalog.action_order.len());
        for action in &catalog.action_order {
            let name = &model.skill(action.skill).name;
            match world.maybe_skill(name) {
                Some(skill) => actions.push(BoundAction {
                    skill,
                    args: action.args.clone(),
                    label: model.action_name(action),
                }),
                None => {
                    skills.insert(name.clone(), ());
                }
            }
        }

        let mut function_of_condition = BTreeMap::new();
        let mut condition_functions = Vec::new();
        let mut conditions = BTreeMap::new();
        let mut atoms = Vec::with_capacity(catalog.atom_order.len());
        let mut atom_args = Vec::new();
        let mut atom_labels = Vec::with_capacity(catalog.atom_order.len());
        for atom in &catalog.atom_order {
            let name = &model.condition(atom.condition).name;
            let function = match function_of_condition.get(&atom.condition) {
                Some(&function) => Some(function),
                None => match world.maybe_condition(name) {
                    Some(implementation) => {
                        let function = condition_functions.len() as u32;
                        condition_functions.push(implementation);
                        function_of_condition.insert(atom.condition, function);
                        Some(function)
                    }
                    None => {
                        conditions.insert(name.clone(), ());
                        None
                    }
                },
            };
            let args_start = atom_args.len() as u32;
            atom_args.extend_from_slice(&atom.args);
            let args_end = atom_args.len() as u32;
            atoms.push(BoundAtom { function: function.unwrap_or(0), args_start, args_end });
            atom_labels.push(model.atom_name(atom));
        }

        if !skills.is_empty() || !conditions.is_empty() {
            missing.skills = skills.into_keys().collect();
            missing.conditions = conditions.into_keys().collect();
            return Err(missing);
        }
        let action_count = actions.len();
        let atom_count = atoms.len();
        Ok(Engine {
            actions,
            condition_functions,
            atoms,
            atom_args,
            atom_labels,
            atom_values: vec![None; atom_count],
            goal_atoms,
            running: None,
            running_polled: false,
            tick: 0,
            counts: vec![SkillCounts::default(); action_count],
            preemptions: 0,
            recoveries: 0,
            failure_unanswered: false,
            failure_reasons: BTreeMap::new(),
            detector: ChatterDetector::new(config.chatter, action_count),
            stop: None,
        })
    }

    /// Does the policy's ground atom `atom` hold in the world now?
    #[inline]
    pub(crate) fn holds(&self, world: &W, atom: u32) -> bool {
        let bound = &self.atoms[atom as usize];
        let args = &self.atom_args[bound.args_start as usize..bound.args_end as usize];
        (self.condition_functions[bound.function as usize])(world, args)
    }

    pub(crate) fn goal_holds(&self, world: &W) -> bool {
        self.goal_atoms.iter().all(|&atom| self.holds(world, atom))
    }

    pub(crate) fn action_label(&self, action: u32) -> &str {
        &self.actions[action as usize].label
    }

    /// Trace the end of a tick of a tree-shaped executor (BT, HFSM): its status, and while it is
    /// Running the action of the leaf that runs and the path of node ids down to it.
    pub(crate) fn trace_tree_tick(
        &self,
        world: &W,
        trace: &mut dyn TraceSink,
        status: Status,
        running_action: Option<u32>,
        path: &[u32],
    ) {
        if !trace.enabled() {
            return;
        }
        let running = status == Status::Running;
        let active = match running_action {
            Some(action) if running => self.action_label(action),
            _ => "",
        };
        trace.record(&TraceEvent::Tick {
            tick: self.tick,
            time: world.time(),
            status: Cow::Borrowed(crate::exec::bt::status_name(status)),
            active: Cow::Borrowed(active),
            path: Cow::Borrowed(if running { path } else { &[] }),
        });
    }

    pub(crate) fn running(&self) -> Option<RunningSkill> {
        self.running
    }

    /// Why the last call of `action` failed, as its skill says.
    pub(crate) fn failure_reason(&self, action: u32) -> Option<&str> {
        self.actions[action as usize].skill.failure_reason()
    }

    /// Called at the start of every tick: reports conditions that changed (when tracing).
    pub(crate) fn begin_tick(&mut self, world: &W, trace: &mut dyn TraceSink) {
        self.running_polled = false;
        if !trace.enabled() {
            return;
        }
        for atom in 0..self.atoms.len() {
            let value = self.holds(world, atom as u32);
            if self.atom_values[atom] != Some(value) {
                self.atom_values[atom] = Some(value);
                trace.record(&TraceEvent::Condition {
                    tick: self.tick,
                    atom: Cow::Borrowed(&self.atom_labels[atom]),
                    value,
                });
            }
        }
    }

    /// Run ground action `action` for `node` this tick: poll it if `node` is the one running it,
    /// otherwise cancel whatever runs and start it. Returns the skill's status after this tick.
    pub(crate) fn tick_action(
        &mut self,
        world: &mut W,
        action: u32,
        node: u32,
        trace: &mut dyn TraceSink,
    ) -> Status {
        let wanted = RunningSkill { action, node };
        if self.running != Some(wanted) {
            // Cancel first, so two skills never run at the same instant.
            self.cancel_running(world, trace, CancelReason::PreemptedBy(action));
            self.start(world, wanted, trace);
        }
        self.running_polled = true;
        let status = self.actions[action as usize].skill.poll(world);
        match status {
            Status::Running => {}
            Status::Success => {
                self.running = None;
                self.counts[action as usize].successes += 1;
                self.detector.on_success(action);
                if trace.enabled() {
                    trace.record(&TraceEvent::SkillSuccess {
                        tick: self.tick,
                        action: Cow::Borrowed(&self.actions[action as usize].label),
                        node,
                    });
                }
            }
            Status::Failure => {
                self.running = None;
                self.counts[action as usize].failures += 1;
                self.failure_unanswered = true;
                self.detector.on_failure(action);
                // Counted even without a trace: the summary says why skills failed.
                let reason = self.actions[action as usize].skill.failure_reason().unwrap_or(NO_FAILURE_REASON);
                *self.failure_reasons.entry((action, reason.to_string())).or_insert(0) += 1;
                if trace.enabled() {
                    let bound = &self.actions[action as usize];
                    let reason = bound.skill.failure_reason().unwrap_or(NO_FAILURE_REASON);
                    trace.record(&TraceEvent::SkillFailure {
                        tick: self.tick,
                        action: Cow::Borrowed(&bound.label),
                        node,
                        reason: Cow::Borrowed(reason),
                    });
                }
            }
        }
        status
    }

    fn start(&mut self, world: &mut W, wanted: RunningSkill, trace: &mut dyn TraceSink) {
        let action = wanted.action as usize;
        if self.failure_unanswered {
            self.failure_unanswered = false;
            self.recoveries += 1;
        }
        self.counts[action].starts += 1;
        if let Some(pair) = self.detector.on_start(wanted.action, self.tick) {
            if self.stop.is_none() {
                self.stop = Some((Outcome::Chattering, self.chatter_message(pair)));
            }
        }
        if trace.enabled() {
            trace.record(&TraceEvent::SkillStart {
                tick: self.tick,
                action: Cow::Borrowed(&self.actions[action].label),
                node: wanted.node,
            });
        }
        let bound = &mut self.actions[action];
        bound.skill.start(world, &bound.args);
        self.running = Some(wanted);
    }

    fn chatter_message(&self, (first, second): (u32, u32)) -> String {
        let limit = self.detector.limit().unwrap_or_default();
        format!(
            "{} and {} keep preempting each other ({} times within {} ticks)",
            self.action_label(first),
            self.action_label(second),
            limit.max_preemptions + 1,
            limit.window_ticks
        )
    }

    /// Stop the running skill, if any.
    pub(crate) fn cancel_running(
        &mut self,
        world: &mut W,
        trace: &mut dyn TraceSink,
        reason: CancelReason<'_>,
    ) {
        let Some(running) = self.running.take() else { return };
        let action = running.action as usize;
        self.actions[action].skill.cancel(world);
        self.counts[action].cancels += 1;
        self.preemptions += 1;
        let by = match reason {
            CancelReason::PreemptedBy(other) => Some(other),
            _ => None,
        };
        self.detector.on_cancel(running.action, by);
        if trace.enabled() {
            let text: Cow<'_, str> = match reason {
                CancelReason::PreemptedBy(other) => {
                    Cow::Owned(format!("preempted by {}", self.action_label(other)))
                }
                CancelReason::NotReached => Cow::Borrowed("halted: not reached this tick"),
                CancelReason::Guard(guard) => Cow::Owned(format!("preempted by a connected state: {guard}")),
                CancelReason::RunEnded => Cow::Borrowed("the run ended"),
            };
            trace.record(&TraceEvent::SkillCancel {
                tick: self.tick,
                action: Cow::Borrowed(&self.actions[action].label),
                node: running.node,
                reason: text,
            });
        }
    }

    /// BT/HFSM halting: a skill that was running but whose node was not reached this tick.
    pub(crate) fn halt_unreached(&mut self, world: &mut W, trace: &mut dyn TraceSink) {
        if self.running.is_some() && !self.running_polled {
            self.cancel_running(world, trace, CancelReason::NotReached);
        }
    }

    /// Why the engine wants the run to end now (the chattering detector fired).
    pub(crate) fn stop_request(&self) -> Option<&(Outcome, String)> {
        self.stop.as_ref()
    }

    pub(crate) fn summary(&self, world: &W, target: &str, outcome: Outcome, reason: String) -> RunSummary {
        let mut skills = BTreeMap::new();
        for (bound, counts) in self.actions.iter().zip(&self.counts) {
            skills.insert(bound.label.clone(), *counts);
        }
        let failures: Vec<FailureCount> = self
            .failure_reasons
            .iter()
            .map(|((action, reason), &count)| FailureCount {
                skill: self.action_label(*action).to_string(),
                reason: reason.clone(),
                count,
            })
            .collect();
        RunSummary {
            target: target.to_string(),
            outcome,
            reason,
            ticks: self.tick,
            time: world.time(),
            goal_holds: self.goal_holds(world),
            skill_starts: self.counts.iter().map(|c| c.starts).sum(),
            skill_failures: self.counts.iter().map(|c| c.failures).sum(),
            skills,
            preemptions: self.preemptions,
            recoveries: self.recoveries,
            failures: merge_failures(&failures),
        }
    }
}

/// Why the engine cancelled a running skill (written into the trace).
#[derive(Clone, Copy, Debug)]
pub(crate) enum CancelReason<'a> {
    /// Another ground action is started in its place.
    PreemptedBy(u32),
    /// BT/HFSM: its node was not reached this tick.
    NotReached,
    /// FSM: a connected state's guard fired (its text, `not BatteryOk`).
    Guard(&'a str),
    RunEnded,
}
