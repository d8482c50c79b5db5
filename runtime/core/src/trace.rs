//! What a run records: per-tick events (active node path or state, skill start / success /
//! failure / cancel, conditions that changed), the final [`RunSummary`], and the sinks that
//! receive them (nothing, memory, or JSON Lines for `policyc run --trace OUT`).
//!
//! # The trace format (`--trace OUT.jsonl`), version 2
//!
//! One JSON object per line, tagged by `"event"`: `begin` (`trace_version` — [`TRACE_VERSION`],
//! `target`, `task`), `condition`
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
//! What `policyc view` needs is recorded through [`ViewTrace`] (`policyc run --trace` always
//! does): right after `begin`, `graph` (the compiled policy with the executors' node ids:
//! [`PolicyGraph`]) and, for the simulated lab, `map` (`svg`, `width`, `height`, `origin`,
//! `scale`, `robot_radius`, `cubes`: the room's top view and where it puts world coordinates);
//! before each `tick`, `statuses` (`tick`, `set`: `[node, status]` pairs for the nodes whose
//! [`NodeStatus`] changed since the last tick — deltas, so a long run stays small); and from a
//! world with geometry, `pose` (`tick`, `x`, `y`, `yaw`: where the robot is when tick `tick`
//! begins, written when it moved), `cube` (`tick`, `cube` — an index into `map.cubes` —, `x`,
//! `y`) and `world` (`tick`, `kind`: `disturbance` or `note`, `text`). Version 1 traces (before
//! `trace_version`) had none of these. A run stopped before its end (Ctrl-C on `--serve`) has
//! no `end`.
//!
//! Events borrow the labels the executor computed once when it bound the policy, so recording
//! costs no allocation in the executor; a sink that is not [`TraceSink::enabled`] costs nothing
//! at all, which is what benchmarks use.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{self, Write};

use serde::{Deserialize, Serialize};

use crate::skill::Status;

mod graph;

pub use graph::{GraphEdge, GraphNode, PolicyGraph, MAX_GRAPH_EDGES, MAX_GRAPH_NODES};

/// The trace format written by this runtime (`begin`'s `trace_version`). 2: `trace_version`
/// itself, and the `graph`, `map`, `statuses`, `pose`, `cube` and `world` events.
pub const TRACE_VERSION: u32 = 2;

/// One thing that happened in a run. Serialised as one JSON object per line, tagged by `event`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum TraceEvent<'a> {
    /// First event of a run: the format's version ([`TRACE_VERSION`]) and which target runs
    /// which task.
    Begin {
        trace_version: u32,
        target: Cow<'a, str>,
        task: Cow<'a, str>,
    },
    /// The compiled policy, with the ids the other events use (right after `begin`, when
    /// recorded through [`ViewTrace`]).
    Graph(Cow<'a, PolicyGraph>),
    /// The world's top view (right after `graph`): an SVG of `width × height` pixels that puts
    /// world point (x, y) at pixel (`origin[0]` + x·`scale`, `origin[1]` − y·`scale`); the
    /// robot's radius in metres and the cubes' names, which `cube` events index.
    Map {
        svg: Cow<'a, str>,
        width: u32,
        height: u32,
        origin: [f64; 2],
        scale: f64,
        robot_radius: f64,
        cubes: Cow<'a, [String]>,
    },
    /// Before a `tick`: the nodes whose status changed since the previous tick, by id, in id
    /// order ([`NodeStatus`]; a node not listed keeps its status).
    Statuses {
        tick: u64,
        set: Cow<'a, [(u32, NodeStatus)]>,
    },
    /// Where the robot is when tick `tick` begins (metres, radians), when it moved since the
    /// last `pose`.
    Pose {
        tick: u64,
        x: f64,
        y: f64,
        yaw: f64,
    },
    /// Where cube `cube` (an index into the map's `cubes`) is when tick `tick` begins, when it
    /// moved.
    Cube {
        tick: u64,
        cube: u32,
        x: f64,
        y: f64,
    },
    /// Something the world did by itself during tick `tick` (`kind`: `disturbance`, `note`).
    World {
        tick: u64,
        kind: Cow<'a, str>,
        text: Cow<'a, str>,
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
            TraceEvent::Begin { trace_version, target, task } => {
                TraceEvent::Begin { trace_version, target: own(target), task: own(task) }
            }
            TraceEvent::Graph(graph) => TraceEvent::Graph(Cow::Owned(graph.into_owned())),
            TraceEvent::Map { svg, width, height, origin, scale, robot_radius, cubes } => TraceEvent::Map {
                svg: own(svg),
                width,
                height,
                origin,
                scale,
                robot_radius,
                cubes: Cow::Owned(cubes.into_owned()),
            },
            TraceEvent::Statuses { tick, set } => {
                TraceEvent::Statuses { tick, set: Cow::Owned(set.into_owned()) }
            }
            TraceEvent::Pose { tick, x, y, yaw } => TraceEvent::Pose { tick, x, y, yaw },
            TraceEvent::Cube { tick, cube, x, y } => TraceEvent::Cube { tick, cube, x, y },
            TraceEvent::World { tick, kind, text } => {
                TraceEvent::World { tick, kind: own(kind), text: own(text) }
            }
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
    /// `true` when the sink wants every node's status per tick ([`TraceSink::node_status`]):
    /// only then do the executors report them (asked once per tick, so other sinks pay one call).
    fn wants_statuses(&self) -> bool {
        false
    }
    /// The executor visited `node` (BT node id, FSM state, HFSM container) in the current tick
    /// and it returned `status` — in visit order, before the tick's `tick` event.
    fn node_status(&mut self, node: u32, status: Status) {
        let _ = (node, status);
    }
}

/// A node's status in one tick, as the page colours it: `running` (yellow), `success`
/// (green), `failure` (red), `halted` (grey: it was running the tick before and was not
/// ticked in this one, so its skill was halted or preempted), or `idle` (not ticked).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NodeStatus {
    Idle,
    Running,
    Success,
    Failure,
    Halted,
}

impl From<Status> for NodeStatus {
    fn from(status: Status) -> NodeStatus {
        match status {
            Status::Running => NodeStatus::Running,
            Status::Success => NodeStatus::Success,
            Status::Failure => NodeStatus::Failure,
        }
    }
}

impl PolicyGraph {
    /// The `graph` event of this graph.
    pub fn into_event(self) -> TraceEvent<'static> {
        TraceEvent::Graph(Cow::Owned(self))
    }
}

/// A sink adapter that records what `policyc view` needs on top of `inner`'s events: the
/// header events ([`ViewTrace::with_header`]: the `graph`, a `map`) right after `begin`, and
/// before each `tick` a `statuses` event with the node statuses the executors reported that
/// changed since the last tick (a node running before and not visited now is `halted`; one
/// not visited otherwise is `idle`). Events recorded before `begin` (a world's first `pose`)
/// are written right after the header, so `begin` stays the first line.
pub struct ViewTrace<S: TraceSink> {
    inner: S,
    header: Vec<TraceEvent<'static>>,
    early: Vec<TraceEvent<'static>>,
    begun: bool,
    visited: Vec<(u32, Status)>,
    /// Nodes whose status is not idle, as last written.
    current: BTreeMap<u32, NodeStatus>,
}

impl<S: TraceSink> ViewTrace<S> {
    pub fn new(inner: S) -> ViewTrace<S> {
        ViewTrace {
            inner,
            header: Vec::new(),
            early: Vec::new(),
            begun: false,
            visited: Vec::new(),
            current: BTreeMap::new(),
        }
    }

    /// Write `event` right after `begin` (in the order given).
    pub fn with_header(mut self, event: TraceEvent<'static>) -> ViewTrace<S> {
        self.header.push(event);
        self
    }

    pub fn inner(&self) -> &S {
        &self.inner
    }

    pub fn into_inner(self) -> S {
        self.inner
    }

    fn write_statuses(&mut self, tick: u64) {
        let mut next: BTreeMap<u32, NodeStatus> = self
            .current
            .iter()
            .map(|(&id, &status)| {
                (id, if status == NodeStatus::Running { NodeStatus::Halted } else { NodeStatus::Idle })
            })
            .collect();
        for &(id, status) in &self.visited {
            next.insert(id, status.into());
        }
        self.visited.clear();
        let mut set = Vec::new();
        for (id, status) in next {
            let before = self.current.get(&id).copied().unwrap_or(NodeStatus::Idle);
            if status != before {
                set.push((id, status));
            }
            if status == NodeStatus::Idle {
                self.current.remove(&id);
            } else {
                self.current.insert(id, status);
            }
        }
        if !set.is_empty() {
            self.inner.record(&TraceEvent::Statuses { tick, set: Cow::Owned(set) });
        }
    }
}

impl<S: TraceSink> TraceSink for ViewTrace<S> {
    fn enabled(&self) -> bool {
        self.inner.enabled()
    }

    fn wants_statuses(&self) -> bool {
        self.inner.enabled()
    }

    fn node_status(&mut self, node: u32, status: Status) {
        self.visited.push((node, status));
    }

    fn record(&mut self, event: &TraceEvent<'_>) {
        match event {
            TraceEvent::Begin { .. } if !self.begun => {
                self.begun = true;
                self.inner.record(event);
                for header in std::mem::take(&mut self.header) {
                    self.inner.record(&header);
                }
                for early in std::mem::take(&mut self.early) {
                    self.inner.record(&early);
                }
            }
            _ if !self.begun => self.early.push(event.clone().into_owned()),
            TraceEvent::Tick { tick, .. } => {
                self.write_statuses(*tick);
                self.inner.record(event);
            }
            _ => self.inner.record(event),
        }
    }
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
