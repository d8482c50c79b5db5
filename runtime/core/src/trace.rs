//! What a run records: per-tick events (active node path or state, skill start / success /
//! failure / cancel, conditions that changed), the final [`RunSummary`], and the sinks that
//! receive them (nothing, memory, or JSON Lines for `policyc run --trace OUT`).
//!
//! # The trace format (`--trace OUT.jsonl`)
//!
//! One JSON object per line, tagged by `"event"`: `begin` (`target`, `task`), `condition`
//! (`tick`, `atom`, `value`), `skill_start` / `skill_success` (`tick`, `action`, `node`),
//! `skill_failure` / `skill_cancel` (the same plus `reason`), `cancel_requested` (the same as
//! `skill_cancel`) and `cancelled` (`tick`, `action`, `node`, `requested`: the tick of the
//! request), `transition` (`tick`, `from`,
//! `to`, `label`), `retry` (`tick`, `action`, `node`, `attempt` — the attempt that comes next —,
//! `attempts` — how many the skill's `retry` allows in all —, `wait` in seconds), `give_up`
//! (`tick`, `action`, `node`, `attempts`, `reason`: the skill's last failure reason), `tick`
//! (`tick`, `time`, `status`, `active`, `path`) and last `end`
//! (`summary`: the [`RunSummary`]). Times are world times rounded to the microsecond
//! ([`round_time`]: `0.3`, not `0.30000000000000004`). The summary's `outcome` is one of the
//! [`Outcome`] names, `success`, `failure`, `plan-ended-goal-false`, `tick-limit`,
//! `chattering`, `stopped-by-emergency`, spelled as `policyc run` and batch records spell them;
//! its `failures` list `{skill, reason, count}` per ground action and reason, sorted.
//!
//! A cancel is one `skill_cancel` when the skill stops within the tick (every skill that keeps
//! the default [`crate::Skill::poll_cancel`]), or a `cancel_requested` … `cancelled` pair when
//! it takes time; in between no `skill_start` occurs (one skill at a time holds through slow
//! cancels). A run that ends while a skill is stopping waits for its `cancelled` (see
//! [`crate::RunConfig::max_stop_ticks`]) before `end`.
//!
//! The wall-clock measurements of a paced run ([`RunSummary::real_time`]) are not written into
//! the trace, so a paced run's trace has the same bytes as the unpaced run's.
//!
//! Events borrow the labels the executor computed once when it bound the policy, so recording
//! costs no allocation in the executor; a sink that is not [`TraceSink::enabled`] costs nothing
//! at all, which is what benchmarks use.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{self, Write};

use serde::{Deserialize, Serialize};

/// One thing that happened in a run. Serialised as one JSON object per line, tagged by `event`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum TraceEvent<'a> {
    /// First event of a run: which target runs which task.
    Begin {
        target: Cow<'a, str>,
        task: Cow<'a, str>,
    },
    /// A condition the policy uses changed value since it was last reported (or its initial
    /// value, at tick 0). Reported when a tick begins, and right after a skill ends or is
    /// cancelled within a tick: a skill's effect is logged in the tick the policy first sees
    /// it, before the next skill that tick starts.
    Condition {
        tick: u64,
        atom: Cow<'a, str>,
        value: bool,
    },
    /// A skill was started by the node or state `node` (BT node id, FSM state index or HFSM vertex).
    SkillStart {
        tick: u64,
        action: Cow<'a, str>,
        node: u32,
    },
    SkillSuccess {
        tick: u64,
        action: Cow<'a, str>,
        node: u32,
    },
    SkillFailure {
        tick: u64,
        action: Cow<'a, str>,
        node: u32,
        reason: Cow<'a, str>,
    },
    /// A running skill was cancelled by the executor (preempted, halted, timed out, or the run
    /// ended) and stopped within the tick: the one event of a cancel that takes no time, which
    /// every skill's cancel was before cancels could take time. `reason` says why.
    SkillCancel {
        tick: u64,
        action: Cow<'a, str>,
        node: u32,
        reason: Cow<'a, str>,
    },
    /// A running skill was cancelled (for `reason`, as in [`TraceEvent::SkillCancel`]) but did
    /// not stop within the tick ([`crate::CancelStatus::Cancelling`]): it keeps the one skill
    /// slot, and no skill starts until its [`TraceEvent::Cancelled`].
    CancelRequested {
        /// The tick of the request.
        tick: u64,
        /// The ground action cancelled, `MoveTo(cube)`.
        action: Cow<'a, str>,
        /// The node or state that ran it.
        node: u32,
        /// Why it was cancelled (`preempted by Recharge`, `timed out after 60s`, …).
        reason: Cow<'a, str>,
    },
    /// A skill whose cancel was requested at tick `requested` has stopped: the slot is free
    /// (a skill the executor chose meanwhile can start in this tick).
    Cancelled {
        /// The tick in which the skill reported it had stopped.
        tick: u64,
        /// The ground action, as in its `cancel_requested`.
        action: Cow<'a, str>,
        /// The node or state that ran it.
        node: u32,
        /// The tick of its `cancel_requested`.
        requested: u64,
    },
    /// A skill with `retry` failed with attempts left: the next attempt starts after `wait`
    /// seconds of world time (its `backoff`), unless the policy moves elsewhere first.
    Retry {
        tick: u64,
        action: Cow<'a, str>,
        node: u32,
        /// The attempt that comes next (2 after the first failure).
        attempt: u32,
        /// 1 + the skill's `retry N`.
        attempts: u32,
        #[serde(serialize_with = "serialize_time")]
        wait: f64,
    },
    /// A skill with `retry` failed its last attempt: its failure is final for this activation
    /// (the Fallback above moves on; at the root the run ends with `failure`).
    GiveUp {
        tick: u64,
        action: Cow<'a, str>,
        node: u32,
        attempts: u32,
        reason: Cow<'a, str>,
    },
    /// An FSM transition taken during the tick (SELECTOR decisions, connected-state guards).
    Transition {
        tick: u64,
        from: Cow<'a, str>,
        to: Cow<'a, str>,
        label: Cow<'a, str>,
    },
    /// End of a tick: the status the policy returned, the leaf or state that is active and the
    /// path to it (BT node ids from the root, HFSM vertex ids; an FSM gives its state index).
    Tick {
        tick: u64,
        /// World time at the end of the tick, rounded to the microsecond ([`round_time`]).
        #[serde(serialize_with = "serialize_time")]
        time: f64,
        status: Cow<'a, str>,
        active: Cow<'a, str>,
        path: Cow<'a, [u32]>,
    },
    /// Last event of a run.
    End {
        summary: Cow<'a, RunSummary>,
    },
}

impl TraceEvent<'_> {
    /// A copy that owns its strings, for sinks that keep events.
    pub fn into_owned(self) -> TraceEvent<'static> {
        fn own(text: Cow<'_, str>) -> Cow<'static, str> {
            Cow::Owned(text.into_owned())
        }
        match self {
            TraceEvent::Begin { target, task } => TraceEvent::Begin { target: own(target), task: own(task) },
            TraceEvent::Condition { tick, atom, value } => {
                TraceEvent::Condition { tick, atom: own(atom), value }
            }
            TraceEvent::SkillStart { tick, action, node } => {
                TraceEvent::SkillStart { tick, action: own(action), node }
            }
            TraceEvent::SkillSuccess { tick, action, node } => {
                TraceEvent::SkillSuccess { tick, action: own(action), node }
            }
            TraceEvent::SkillFailure { tick, action, node, reason } => {
                TraceEvent::SkillFailure { tick, action: own(action), node, reason: own(reason) }
            }
            TraceEvent::SkillCancel { tick, action, node, reason } => {
                TraceEvent::SkillCancel { tick, action: own(action), node, reason: own(reason) }
            }
            TraceEvent::CancelRequested { tick, action, node, reason } => {
                TraceEvent::CancelRequested { tick, action: own(action), node, reason: own(reason) }
            }
            TraceEvent::Cancelled { tick, action, node, requested } => {
                TraceEvent::Cancelled { tick, action: own(action), node, requested }
            }
            TraceEvent::Retry { tick, action, node, attempt, attempts, wait } => {
                TraceEvent::Retry { tick, action: own(action), node, attempt, attempts, wait }
            }
            TraceEvent::GiveUp { tick, action, node, attempts, reason } => {
                TraceEvent::GiveUp { tick, action: own(action), node, attempts, reason: own(reason) }
            }
            TraceEvent::Transition { tick, from, to, label } => {
                TraceEvent::Transition { tick, from: own(from), to: own(to), label: own(label) }
            }
            TraceEvent::Tick { tick, time, status, active, path } => TraceEvent::Tick {
                tick,
                time,
                status: own(status),
                active: own(active),
                path: Cow::Owned(path.into_owned()),
            },
            TraceEvent::End { summary } => TraceEvent::End { summary: Cow::Owned(summary.into_owned()) },
        }
    }
}

/// Receives the events of a run.
pub trait TraceSink {
    /// `false` lets executors skip building events and scanning conditions for changes.
    fn enabled(&self) -> bool {
        true
    }
    fn record(&mut self, event: &TraceEvent<'_>);
}

/// Records nothing and tells executors not to build events (benchmarks, batch runs).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoTrace;

impl TraceSink for NoTrace {
    fn enabled(&self) -> bool {
        false
    }
    fn record(&mut self, _event: &TraceEvent<'_>) {}
}

/// Keeps every event in memory (tests, the CLI's plot).
#[derive(Clone, Debug, Default)]
pub struct MemoryTrace {
    pub events: Vec<TraceEvent<'static>>,
}

impl TraceSink for MemoryTrace {
    fn record(&mut self, event: &TraceEvent<'_>) {
        self.events.push(event.clone().into_owned());
    }
}

impl MemoryTrace {
    /// The ground actions started, in order: what "the robot does" regardless of the target.
    pub fn skill_starts(&self) -> Vec<String> {
        self.events
            .iter()
            .filter_map(|event| match event {
                TraceEvent::SkillStart { action, .. } => Some(action.to_string()),
                _ => None,
            })
            .collect()
    }

    /// `(tick, event name, action)` of every skill event, for readable assertions: `start`,
    /// `success`, `failure`, `cancel` (stopped at once), `cancel_requested`, `cancelled`.
    pub fn skill_events(&self) -> Vec<(u64, &'static str, String)> {
        self.events
            .iter()
            .filter_map(|event| match event {
                TraceEvent::SkillStart { tick, action, .. } => Some((*tick, "start", action.to_string())),
                TraceEvent::SkillSuccess { tick, action, .. } => Some((*tick, "success", action.to_string())),
                TraceEvent::SkillFailure { tick, action, .. } => Some((*tick, "failure", action.to_string())),
                TraceEvent::SkillCancel { tick, action, .. } => Some((*tick, "cancel", action.to_string())),
                TraceEvent::CancelRequested { tick, action, .. } => {
                    Some((*tick, "cancel_requested", action.to_string()))
                }
                TraceEvent::Cancelled { tick, action, .. } => Some((*tick, "cancelled", action.to_string())),
                _ => None,
            })
            .collect()
    }

    pub fn summary(&self) -> Option<&RunSummary> {
        self.events.iter().rev().find_map(|event| match event {
            TraceEvent::End { summary } => Some(summary.as_ref()),
            _ => None,
        })
    }
}

/// Writes one JSON object per event and line (`policyc run --trace OUT.jsonl`).
///
/// An I/O error stops further writing and is kept for [`JsonlTrace::finish`], so a full disk
/// does not abort the robot's run but is still reported.
pub struct JsonlTrace<Out: Write> {
    out: Out,
    error: Option<io::Error>,
}

impl<Out: Write> JsonlTrace<Out> {
    pub fn new(out: Out) -> Self {
        JsonlTrace { out, error: None }
    }

    /// Flush and hand back the writer, or the first I/O error met while writing.
    pub fn finish(mut self) -> io::Result<Out> {
        if let Some(error) = self.error.take() {
            return Err(error);
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

impl<Out: Write> TraceSink for JsonlTrace<Out> {
    fn record(&mut self, event: &TraceEvent<'_>) {
        if self.error.is_some() {
            return;
        }
        let written = serde_json::to_writer(&mut self.out, event)
            .map_err(io::Error::from)
            .and_then(|()| self.out.write_all(b"\n"));
        if let Err(error) = written {
            self.error = Some(error);
        }
    }
}

/// How a run ended: the one vocabulary `policyc run`, the trace, batch records and
/// `policyc report` share, spelled by [`Outcome::name`] (kebab-case) everywhere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// The policy ended its run and every goal of the task holds in the world (BT, HFSM: the
    /// root succeeded and no disturbance is pending; FSM, seq-FSM: the SUCCESS state).
    Success,
    /// The policy gave up (the sequential FSM after a skill failure).
    Failure,
    /// The policy says it is done (an FSM or seq-FSM reached SUCCESS, a plan ran to its end)
    /// but a goal of the task does not hold in the world.
    PlanEndedGoalFalse,
    /// `max_ticks` ran out first.
    TickLimit,
    /// The runtime chattering detector stopped two actions that kept undoing each other.
    Chattering,
    /// The run ended without success while the world's emergency stop was pressed
    /// ([`crate::World::emergency_stop_pressed`]): the robot was held still, not failing.
    StoppedByEmergency,
}

impl Outcome {
    /// Every outcome, in the order reports list them.
    pub const ALL: [Outcome; 6] = [
        Outcome::Success,
        Outcome::Failure,
        Outcome::PlanEndedGoalFalse,
        Outcome::TickLimit,
        Outcome::Chattering,
        Outcome::StoppedByEmergency,
    ];

    /// The kebab-case name, the same as the serialised form.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::Failure => "failure",
            Outcome::PlanEndedGoalFalse => "plan-ended-goal-false",
            Outcome::TickLimit => "tick-limit",
            Outcome::Chattering => "chattering",
            Outcome::StoppedByEmergency => "stopped-by-emergency",
        }
    }

    /// The outcome called `name`, if any.
    pub fn maybe_from_name(name: &str) -> Option<Outcome> {
        Outcome::ALL.into_iter().find(|outcome| outcome.name() == name)
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A time for output: world times are whole ticks, but `ticks × 0.1` in binary floating point
/// prints as `0.30000000000000004`. Rounding to the microsecond gives back the decimal a
/// person expects (`0.3`) for any tick length that is a whole number of microseconds.
pub fn round_time(seconds: f64) -> f64 {
    (seconds * 1e6).round() / 1e6
}

fn serialize_time<S: serde::Serializer>(seconds: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_f64(round_time(*seconds))
}

/// How often one skill failed with one reason, in a run or over a batch cell.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct FailureCount {
    /// The ground action, `Search(cube)`.
    pub skill: String,
    /// What the skill said, `marker not found`.
    pub reason: String,
    pub count: u64,
}

/// Merge `counts` into one entry per (skill, reason), sorted by skill then reason, so the
/// order never depends on which episode or worker came first.
pub fn merge_failures<'a>(counts: impl IntoIterator<Item = &'a FailureCount>) -> Vec<FailureCount> {
    let mut merged: BTreeMap<(&str, &str), u64> = BTreeMap::new();
    for count in counts {
        *merged.entry((count.skill.as_str(), count.reason.as_str())).or_default() += count.count;
    }
    merged
        .into_iter()
        .map(|((skill, reason), count)| FailureCount {
            skill: skill.to_string(),
            reason: reason.to_string(),
            count,
        })
        .collect()
}

/// `Search(cube): 12 failed — marker not found ×12` lines, one per skill, for summaries.
pub fn failure_lines(failures: &[FailureCount]) -> Vec<String> {
    let mut lines = Vec::new();
    let mut index = 0;
    while index < failures.len() {
        let skill = &failures[index].skill;
        let end =
            failures[index..].iter().position(|f| &f.skill != skill).map_or(failures.len(), |n| index + n);
        let total: u64 = failures[index..end].iter().map(|f| f.count).sum();
        let reasons: Vec<String> =
            failures[index..end].iter().map(|f| format!("{} ×{}", f.reason, f.count)).collect();
        lines.push(format!("{skill}: {total} failed — {}", reasons.join(", ")));
        index = end;
    }
    lines
}

/// How often one ground action was started and how each call ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct SkillCounts {
    pub starts: u64,
    pub successes: u64,
    pub failures: u64,
    pub cancels: u64,
}

/// The result of a run: how it ended and what the robot did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// `bt`, `fsm`, `seq-fsm` or `hfsm`.
    pub target: String,
    pub outcome: Outcome,
    /// One sentence for people: "goal reached", "Pick(cube) failed: grasp slipped", ….
    pub reason: String,
    /// Ticks executed.
    pub ticks: u64,
    /// World time at the end (seconds in the simulator, ticks in the symbolic world),
    /// serialised rounded to the microsecond ([`round_time`]).
    #[serde(serialize_with = "serialize_time")]
    pub time: f64,
    /// Whether every goal of the task holds in the world when the run ends.
    pub goal_holds: bool,
    /// Per ground action (`MoveTo(cube)`), in name order.
    pub skills: BTreeMap<String, SkillCounts>,
    pub skill_starts: u64,
    pub skill_failures: u64,
    /// Running skills the executor cancelled to run something else (or to stop).
    pub preemptions: u64,
    /// Skill failures after which the policy went on and started another skill.
    pub recoveries: u64,
    /// Why skills failed: one entry per (ground action, reason), sorted ([`merge_failures`]).
    pub failures: Vec<FailureCount>,
    /// The ground action of a cancelled skill that had still not stopped when the run ended,
    /// [`crate::RunConfig::max_stop_ticks`] after the run's last policy tick (the reason says
    /// so too). Written into the trace only when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub still_cancelling: Option<String>,
    /// How a paced run ([`crate::RunConfig::rate`]) kept its wall-clock schedule. Not
    /// serialised: it differs from run to run, and the trace stays byte-identical.
    #[serde(skip)]
    pub real_time: Option<crate::realtime::RealTimeStats>,
}

impl RunSummary {
    /// A successful run, that is one whose goal holds at the end: what `policyc run` exits 0
    /// for. The runtime only ever reports [`Outcome::Success`] when the goal holds.
    pub fn is_success(&self) -> bool {
        self.outcome == Outcome::Success
    }
}
