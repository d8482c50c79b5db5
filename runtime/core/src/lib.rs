//! The shared runtime: every target (BT, FSM, seq-FSM, HFSM) runs the same skill objects
//! against the same world through one interface, so "same skills, different container"
//! holds by construction. This crate never depends on a physics engine.
//!
//! # Running a policy
//!
//! ```text
//! let analysis = policyc_sema::analyze(name, text, &Stdlib, Options::default());
//! let bt = analysis.bts[task].as_ref()?;                // or an Fsm / Hfsm lowered from it
//! let scenario = Scenario::parse(&toml_text, &analysis.model)?;   // or Scenario::default()
//! let mut world = SymbolicWorld::new(&analysis.model, &scenario, seed);
//! let mut trace = JsonlTrace::new(BufWriter::new(File::create(path)?));  // or NoTrace
//! let summary = run(&Policy::Bt(bt), &analysis.model, &mut world, &RunConfig::default(), &mut trace)?;
//! trace.finish()?;
//! std::process::exit(if summary.is_success() { 0 } else { 1 });
//! ```
//!
//! [`run`] binds every skill and condition the policy uses to the world's implementations by
//! name (one skill object per ground action, shared by every node or state that runs it). It
//! first checks the policy's declarations against the world's signatures
//! ([`World::implemented`]: name, arity, argument kinds, and the kind of every entity passed)
//! and refuses to start with a [`BindingError`] listing every mismatch
//! ([`BindingError::diagnostics`] gives one diagnostic each, at the policy's declaration).
//! It then ticks until the run ends, and returns a [`RunSummary`]:
//! - BT and HFSM: [`Outcome::Success`] once the root returns Success with no scripted
//!   disturbance still pending ([`World::disturbances_pending`]); they keep ticking after
//!   Success until then, and react to what the world does;
//! - FSM and seq-FSM: [`Outcome::Success`] when the SUCCESS state is reached (the FSM ends and
//!   reacts to nothing after); the seq-FSM ends with [`Outcome::Failure`] at the first failure;
//! - BT and HFSM: [`Outcome::Failure`] when the root fails because a skill with `retry` gave
//!   up (its last attempt failed and no alternative remains); the FSM when its SELECTOR finds
//!   the same (its FAILURE state). The reason names the skill, its attempts and its last
//!   failure reason. A skill without `retry` is restarted on a later tick instead, as before;
//! - any target: [`Outcome::TickLimit`] after [`RunConfig::max_ticks`], and
//!   [`Outcome::Chattering`] when two actions keep undoing each other's work through their
//!   declared effects ([`ChatterLimit`], the rule in [`chatter`]); the reason names both.
//!
//! The reported outcome is then made to agree with the world: a policy that says it is done
//! while a goal does not hold ends with [`Outcome::PlanEndedGoalFalse`], and a run that ends
//! without success while the world's emergency stop is pressed with
//! [`Outcome::StoppedByEmergency`]. So [`Outcome::Success`] means "every goal holds at the end"
//! and [`RunSummary::is_success`] is just that (what `policyc run` exits 0 for);
//! `summary.goal_holds` is kept for the other outcomes (a tick limit with the goal holding).
//!
//! For benchmarks and live displays, [`Session`] runs one tick at a time.
//!
//! Within a tick: condition changes are traced and a cancelled skill that is still stopping is
//! asked whether it has ([`Skill::poll_cancel`]); the executor runs (starting, polling and
//! cancelling skills through the engine's single slot: a skill is always cancelled before
//! another starts, so two skills never run at once); the end conditions are checked; then the
//! world advances one tick. The same policy, world, scenario and seed give a byte-identical
//! trace.
//!
//! # Cancels that take time, real-time runs, your own world
//!
//! A cancel is a request: a skill that cannot stop at once answers
//! [`CancelStatus::Cancelling`] and keeps the slot until it has stopped. The executors keep
//! ticking meanwhile; the action they choose waits (reported Running, not started) and starts
//! in the first tick the slot is free if it is still chosen. The trace says `skill_cancel` for
//! a cancel that takes no time and `cancel_requested` … `cancelled` for one that does. A run
//! that ends while a skill stops ticks the world alone until it has stopped, at most
//! [`RunConfig::max_stop_ticks`] ticks ([`RunSummary::still_cancelling`] otherwise).
//!
//! [`RunConfig::rate`] paces the ticks on the wall clock ([`realtime`]); by default a run goes
//! as fast as it can. A world of one's own implements [`World`] and [`Skill`], and looks the
//! entity ids its skills and conditions receive up in an [`Entities`] table; the README's
//! "Your own robot" walks through `examples/custom_robot/`, a complete one. Everything runs on
//! the thread that calls [`run`] or [`Session::step`]; worlds and skills need not be `Send`.
//!
//! # Where the targets differ, by design
//!
//! In the nominal run the BT, the FSM, the seq-FSM and the HFSM start the same skills at the
//! same ticks, and with any one ground action failing once the BT, the FSM and the HFSM start
//! the same skills (the HFSM tick for tick like the BT). The differences the tests pin down:
//! - After the goal holds, the BT and HFSM keep ticking and redo what an outside agent undoes
//!   (the cube moved back); the FSM and seq-FSM have ended at SUCCESS and do nothing.
//! - A failing primary achiever with an alternative (MoveTo / SafeMoveTo): the BT's memoryless
//!   Fallback starts the alternative, then on the next tick retries the primary first and
//!   cancels the alternative; the FSM stays in the alternative state until it ends. With one
//!   failure the BT starts one extra `MoveTo`; with a primary that keeps failing the BT never
//!   lets the alternative finish and retries until the primary succeeds or the tick limit (a
//!   retry loop, not chattering: neither undoes the other's work), while the FSM completes the
//!   task through the alternative.
//! - The seq-FSM ends at the first failure, and has no connected states: when `BatteryOk`
//!   drops it carries on with its plan and ends with `goal_holds == false`.
//! - An FSM lowered from a chattering BT follows its nominal plan as far as the lowering cut it;
//!   it does not loop as the BT does, so it is not the detector that ends it.

pub mod chatter;
mod engine;
pub mod entities;
mod exec;
pub mod realtime;
pub mod rng;
pub mod skill;
pub mod symbolic;
pub mod trace;
pub mod verify;

use policyc_ir::bt::Bt;
use policyc_ir::fsm::{Fsm, FsmFlavor};
use policyc_ir::hfsm::Hfsm;
use policyc_ir::model::{GroundAtom, Model};
use policyc_ir::{Lowered, Target};

pub use chatter::ChatterLimit;
pub use engine::{
    BindingError, Declared, Mismatch, MissingImplementations, RunConfig, DEFAULT_MAX_STOP_TICKS,
};
pub use entities::{Entities, EntitiesError, Entity};
/// The id of one of the policy's entities, as skills and conditions receive it.
pub use policyc_ir::model::EntityId;
pub use realtime::{RealTimeStats, TickRate};
pub use skill::{CancelStatus, ConditionFn, Implemented, ParamSignature, Signature, Skill, Status, World};
pub use symbolic::{Scenario, ScenarioError, SymbolicWorld};
pub use trace::{
    failure_lines, merge_failures, round_time, FailureCount, JsonlTrace, MemoryTrace, NoTrace, NodeStatus,
    Outcome, RunSummary, SkillCounts, TraceEvent, TraceSink, ViewTrace,
};
pub use verify::{verify, verify_executors, BtDecider};

use engine::{CancelReason, Cancelling, Catalog, Engine};
use exec::bt::{BtExecutor, FlatBt};
use exec::fsm::{FsmExecutor, FsmTick};
use exec::hfsm::HfsmExecutor;
use realtime::Pacer;

/// A compiled policy in one of the targets. The FSM variant covers both `fsm` and `seq-fsm`:
/// the two differ only in their states and transitions ([`Fsm::flavor`]), which the one FSM
/// executor follows.
#[derive(Clone, Copy, Debug)]
pub enum Policy<'a> {
    Bt(&'a Bt),
    Fsm(&'a Fsm),
    Hfsm(&'a Hfsm),
}

/// The runtime's view of a lowered policy ([`policyc_ir::Compiled::lower`]).
impl<'a> From<&'a Lowered<'a>> for Policy<'a> {
    fn from(lowered: &'a Lowered<'a>) -> Policy<'a> {
        match lowered {
            Lowered::Bt(bt) => Policy::Bt(bt),
            Lowered::Fsm(fsm) => Policy::Fsm(fsm),
            Lowered::Hfsm(hfsm) => Policy::Hfsm(hfsm),
        }
    }
}

impl Policy<'_> {
    /// `bt`, `fsm`, `seq-fsm` or `hfsm`: the `--target` name.
    pub fn target_name(&self) -> &'static str {
        self.target().name()
    }

    pub fn target(&self) -> Target {
        match self {
            Policy::Bt(_) => Target::Bt,
            Policy::Fsm(fsm) if fsm.flavor == FsmFlavor::Sequential => Target::SeqFsm,
            Policy::Fsm(_) => Target::Fsm,
            Policy::Hfsm(_) => Target::Hfsm,
        }
    }

    pub fn task_name(&self) -> &str {
        match self {
            Policy::Bt(bt) => &bt.task,
            Policy::Fsm(fsm) => &fsm.task,
            Policy::Hfsm(hfsm) => &hfsm.task,
        }
    }
}

enum Executor {
    Bt(BtExecutor),
    /// Boxed: the FSM executor's tables are several times the size of the others'.
    Fsm(Box<FsmExecutor>),
    Hfsm(HfsmExecutor),
}

/// What one [`Session::step`] led to.
// `Ended` is made once per run; boxing it would change every caller's pattern for nothing the
// tick benchmark can see.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// The run goes on; the policy returned this status on the tick.
    Continue(Status),
    /// The run is over (the summary is also the trace's last event).
    Ended(RunSummary),
}

/// A policy bound to a world, run one tick at a time. [`run`] is the usual entry point.
///
/// A session, its world and its skills stay on the thread that created them (the skill and
/// condition objects are not required to be `Send`); run one session per thread to run
/// episodes in parallel.
pub struct Session<W: World> {
    engine: Engine<W>,
    executor: Executor,
    target: &'static str,
    task: String,
    max_ticks: u64,
    max_stop_ticks: u64,
    pacer: Option<Pacer>,
    ended: bool,
}

impl<W: World> Session<W> {
    /// Bind `policy` to `world` (see [`run`]); nothing runs yet.
    pub fn new(
        policy: &Policy<'_>,
        model: &Model,
        world: &W,
        config: &RunConfig,
    ) -> Result<Self, BindingError> {
        let mut catalog = Catalog::default();
        let executor = match policy {
            Policy::Bt(bt) => Executor::Bt(BtExecutor::new(FlatBt::new(bt, &mut catalog))),
            Policy::Fsm(fsm) => Executor::Fsm(Box::new(FsmExecutor::new(fsm, model, &mut catalog))),
            Policy::Hfsm(hfsm) => Executor::Hfsm(HfsmExecutor::new(hfsm, &mut catalog)),
        };
        let goals = goal_atoms(policy, model);
        let engine = Engine::bind(model, catalog, &goals, world, config)?;
        Ok(Session {
            engine,
            executor,
            target: policy.target_name(),
            task: policy.task_name().to_string(),
            max_ticks: config.max_ticks,
            max_stop_ticks: config.max_stop_ticks,
            pacer: config.rate.map(Pacer::new),
            ended: false,
        })
    }

    /// With a tick rate: how the ticks so far kept the wall-clock schedule.
    pub fn real_time(&self) -> Option<RealTimeStats> {
        self.pacer.as_ref().map(Pacer::stats)
    }

    /// Ticks executed so far.
    pub fn ticks(&self) -> u64 {
        self.engine.tick
    }

    /// BT nodes, FSM states or HFSM containers of the policy.
    pub fn size(&self) -> usize {
        match &self.executor {
            Executor::Bt(bt) => bt.node_count(),
            Executor::Fsm(fsm) => fsm.state_count(),
            Executor::Hfsm(hfsm) => hfsm.container_count(),
        }
    }

    /// BT only: nodes visited by the last tick (benchmarks divide by it).
    pub fn last_visited(&self) -> u64 {
        match &self.executor {
            Executor::Bt(bt) => bt.visited,
            _ => 0,
        }
    }

    /// Execute one tick, then advance the world (unless the run ended on this tick). With a
    /// tick rate, first wait until the tick is due.
    ///
    /// When the run ends while a cancelled skill is still stopping, this call goes on ticking
    /// the world — advancing it and polling the cancel, without the policy — until the skill has
    /// stopped or [`RunConfig::max_stop_ticks`] have passed, so a run never ends with the robot
    /// still moving without saying so ([`RunSummary::still_cancelling`]).
    pub fn step(&mut self, world: &mut W, trace: &mut dyn TraceSink) -> Step {
        if self.ended {
            let summary =
                self.engine.summary(world, self.target, Outcome::Failure, "the run has ended".to_string());
            return Step::Ended(summary);
        }
        if let Some(pacer) = &mut self.pacer {
            pacer.before_tick();
        }
        if self.engine.tick == 0 && trace.enabled() {
            trace.record(&TraceEvent::Begin {
                trace_version: trace::TRACE_VERSION,
                target: std::borrow::Cow::Borrowed(self.target),
                task: std::borrow::Cow::Borrowed(&self.task),
            });
        }
        self.engine.begin_tick(world, trace);
        let gave_up = |engine: &Engine<W>| {
            let reason = engine.give_up_reason().unwrap_or("a skill gave up").to_string();
            Some((Outcome::Failure, reason))
        };
        let (status, executor_end) = match &mut self.executor {
            Executor::Bt(bt) => {
                let status = bt.tick(&mut self.engine, world, trace);
                (status, if bt.failed_finally(status) { gave_up(&self.engine) } else { None })
            }
            Executor::Hfsm(hfsm) => {
                let status = hfsm.tick(&mut self.engine, world, trace);
                (status, if hfsm.failed_finally(status) { gave_up(&self.engine) } else { None })
            }
            Executor::Fsm(fsm) => match fsm.tick(&mut self.engine, world, trace) {
                FsmTick::Running => (Status::Running, None),
                FsmTick::Ended(outcome, reason) => {
                    let status = if outcome == Outcome::Success { Status::Success } else { Status::Failure };
                    (status, Some((outcome, reason)))
                }
            },
        };
        let executed = self.engine.tick + 1;

        let tree_like = !matches!(self.executor, Executor::Fsm(_));
        let end = if let Some((outcome, reason)) = self.engine.stop_request().cloned() {
            Some((outcome, reason))
        } else if executor_end.is_some() {
            executor_end
        } else if tree_like
            && status == Status::Success
            && self.engine.running().is_none()
            && !world.disturbances_pending()
        {
            Some((Outcome::Success, "the root returned Success: every goal holds".to_string()))
        } else if executed >= self.max_ticks {
            Some((
                Outcome::TickLimit,
                format!("the tick limit ({}) was reached before the goal", self.max_ticks),
            ))
        } else {
            None
        };

        match end {
            None => {
                self.engine.tick = executed;
                world.advance();
                Step::Continue(status)
            }
            Some((outcome, reason)) => {
                self.ended = true;
                self.engine.cancel_running(world, trace, CancelReason::RunEnded);
                self.engine.tick = executed;
                let unstopped = self.wait_for_stop(world, trace);
                if let Some(pacer) = &mut self.pacer {
                    pacer.finish();
                }
                let (outcome, mut reason) =
                    final_outcome(outcome, reason, self.engine.goal_holds(world), world);
                if let Some(cancelling) = unstopped {
                    reason = format!(
                        "{reason}; {} had still not stopped {} ticks after its cancel at tick {}",
                        self.engine.action_label(cancelling.action),
                        self.engine.tick - cancelling.requested,
                        cancelling.requested
                    );
                }
                let mut summary = self.engine.summary(world, self.target, outcome, reason);
                summary.still_cancelling =
                    unstopped.map(|cancelling| self.engine.action_label(cancelling.action).to_string());
                summary.real_time = self.real_time();
                if trace.enabled() {
                    trace.record(&TraceEvent::End { summary: std::borrow::Cow::Borrowed(&summary) });
                }
                Step::Ended(summary)
            }
        }
    }
}

impl<W: World> Session<W> {
    /// The run has ended: tick the world alone while a cancelled skill is still stopping, at
    /// most `max_stop_ticks` ticks. Returns the skill if it has not stopped by then.
    fn wait_for_stop(&mut self, world: &mut W, trace: &mut dyn TraceSink) -> Option<Cancelling> {
        for _ in 0..self.max_stop_ticks {
            self.engine.cancelling()?;
            world.advance();
            if let Some(pacer) = &mut self.pacer {
                pacer.before_tick();
            }
            self.engine.begin_tick(world, trace);
            self.engine.tick += 1;
        }
        self.engine.cancelling()
    }
}

/// Run `policy` on `world` until it ends (see the crate documentation for when), recording
/// events into `trace`. Fails before the first tick when the world lacks an implementation of
/// a skill or condition the policy uses, listing every one.
pub fn run<W: World>(
    policy: &Policy<'_>,
    model: &Model,
    world: &mut W,
    config: &RunConfig,
    trace: &mut dyn TraceSink,
) -> Result<RunSummary, BindingError> {
    let mut session = Session::new(policy, model, world, config)?;
    // `step` ends the run at `max_ticks`; the extra bound only guards against a bug there.
    for _ in 0..=config.max_ticks {
        if let Step::Ended(summary) = session.step(world, trace) {
            return Ok(summary);
        }
    }
    let summary = session.engine.summary(world, session.target, Outcome::TickLimit, "tick limit".to_string());
    Ok(summary)
}

/// The outcome a run reports, from the one the executor or the engine ended it with: success
/// only when the goal holds ([`Outcome::PlanEndedGoalFalse`] when the policy says it is done
/// but it does not), and [`Outcome::StoppedByEmergency`] for a run that ends otherwise while
/// the world's emergency stop is pressed. Chattering stays chattering: that is the policy's
/// own doing, whatever the world does.
fn final_outcome<W: World>(
    outcome: Outcome,
    reason: String,
    goal_holds: bool,
    world: &W,
) -> (Outcome, String) {
    match outcome {
        Outcome::Success if goal_holds => (outcome, reason),
        Outcome::Chattering => (outcome, reason),
        _ if world.emergency_stop_pressed() => {
            (Outcome::StoppedByEmergency, format!("{reason}, while the emergency stop was pressed"))
        }
        Outcome::Success => (Outcome::PlanEndedGoalFalse, format!("{reason}, but the goal does not hold")),
        _ => (outcome, reason),
    }
}

/// The task's goals, whose truth at the end is `RunSummary::goal_holds`.
fn goal_atoms(policy: &Policy<'_>, model: &Model) -> Vec<GroundAtom> {
    if let Some(task) = model.maybe_task(policy.task_name()) {
        return task.goals.iter().map(|goal| goal.atom.clone()).collect();
    }
    match policy {
        Policy::Bt(bt) => bt.goals.iter().map(|goal| goal.atom.clone()).collect(),
        _ => Vec::new(),
    }
}
