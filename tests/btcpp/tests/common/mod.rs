//! What the BT.CPP tests share: every example compiled with the library crates (as
//! `policyc compile --target bt --emit btcpp` does), the outline BT.CPP should build from each,
//! and runs of a policy on policyc's own runtime and on BT.CPP over the same symbolic rule.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::PathBuf;

use policyc_btcpp::model_world::ModelWorld;
use policyc_btcpp::{EventKind, RunLog, RunOptions, StopWhen};
use policyc_ir::bt::{Bt, NodeKind};
use policyc_ir::emit::bt as bt_emit;
use policyc_ir::emit::btcpp_names::BtcppNames;
use policyc_ir::model::Model;
use policyc_runtime::symbolic::{DEFAULT_DURATION, DEFAULT_DURATIONS};
use policyc_runtime::{MemoryTrace, Outcome, Policy, RunConfig, Scenario, SymbolicWorld};
use policyc_sema::{Analysis, Options, Stdlib};

/// One example's task, analysed.
pub struct Example {
    pub file: String,
    pub analysis: Analysis,
    pub task: usize,
}

impl Example {
    /// Task `task` of a policy given as text (`file` names it in messages); `None` with the
    /// errors when policyc refuses it.
    pub fn from_source(file: &str, source: &str, task: usize) -> Result<Example, String> {
        let analysis = policyc_sema::analyze(file, source, &Stdlib, Options::default());
        let errors: Vec<_> = analysis.diagnostics.iter().filter(|d| d.is_error()).collect();
        if !errors.is_empty() {
            return Err(format!("{file}: policyc refuses it: {errors:#?}\n{source}"));
        }
        if analysis.bts.get(task).is_none_or(Option::is_none) {
            return Err(format!("{file}: no task {task}"));
        }
        Ok(Example { file: file.to_string(), analysis, task })
    }

    pub fn model(&self) -> &Model {
        &self.analysis.model
    }

    pub fn bt(&self) -> &Bt {
        self.analysis.bts[self.task].as_ref().expect("a task without errors has a BT")
    }

    /// What `policyc compile FILE --target bt --emit btcpp` writes (`commands::emit`): every
    /// tree of the file, the selected task's as the main tree.
    pub fn xml(&self) -> String {
        let bts: Vec<&Bt> = self.analysis.bts.iter().flatten().collect();
        bt_emit::btcpp(self.model(), &bts, &self.bt().task)
    }

    /// What `policyc compile FILE --target bt --emit btcpp-nodes` writes, in `namespace`.
    pub fn header(&self, namespace: &str) -> String {
        let bts: Vec<&Bt> = self.analysis.bts.iter().flatten().collect();
        policyc_ir::emit::btcpp_nodes::btcpp_nodes(self.model(), &bts, &self.bt().task, namespace)
    }

    /// The BT.CPP names of this policy's nodes, ports and trees.
    pub fn names(&self) -> BtcppNames {
        let bts: Vec<&Bt> = self.analysis.bts.iter().flatten().collect();
        BtcppNames::new(self.model(), bts.iter().map(|bt| bt.task.as_str()))
    }

    /// The chattering example never reaches its goal: its runs are compared over policyc's
    /// ticks, until policyc's detector stops it.
    pub fn chatters(&self) -> bool {
        self.file.contains("chatter")
    }
}

/// Every task of every `examples/*.pol`, sorted by file; the chattering example compiled as
/// with `--allow chattering` (the only way it compiles).
pub fn examples() -> Vec<Example> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|err| panic!("{}: {err}", dir.display()))
        .filter_map(|entry| entry.ok().map(|entry| entry.path()))
        .filter(|path| path.extension().is_some_and(|ext| ext == "pol"))
        .collect();
    paths.sort();
    assert!(paths.len() >= 10, "examples/ has {} .pol files", paths.len());
    let mut out = Vec::new();
    for path in paths {
        let file = path.file_name().map(|name| name.to_string_lossy().into_owned()).unwrap_or_default();
        let text = std::fs::read_to_string(&path).unwrap_or_else(|err| panic!("{file}: {err}"));
        let options = Options { allow_chattering: file.contains("chatter") };
        let analyze = || {
            let analysis = policyc_sema::analyze(&file, &text, &Stdlib, options);
            let errors: Vec<_> = analysis.diagnostics.iter().filter(|d| d.is_error()).collect();
            assert!(errors.is_empty(), "{file}: {errors:#?}");
            analysis
        };
        let first = analyze();
        let tasks = first.bts.len();
        assert!(tasks > 0, "{file} has no task");
        out.push(Example { file: file.clone(), analysis: first, task: 0 });
        for task in 1..tasks {
            out.push(Example { file: file.clone(), analysis: analyze(), task });
        }
    }
    out
}

/// The outline BT.CPP should build from policyc's `bt` (the format of
/// `policyc_btcpp::Outline::text`), and its node count, under the BT.CPP names of `model`
/// (`BtcppNames`: the node IDs and port names the XML uses).
pub fn expected_outline(model: &Model, bt: &Bt) -> (usize, String) {
    expected_outline_named(model, bt, &BtcppNames::new(model, [bt.task.as_str()]))
}

/// [`expected_outline`] with the names given.
pub fn expected_outline_named(model: &Model, bt: &Bt, names: &BtcppNames) -> (usize, String) {
    let mut text = String::new();
    let mut nodes = 0;
    if bt.is_empty() {
        return (0, text);
    }
    let mut stack = vec![(Bt::ROOT, 0usize)];
    while let Some((id, depth)) = stack.pop() {
        let node = bt.node(id);
        let indent = "    ".repeat(depth);
        nodes += 1;
        match &node.kind {
            NodeKind::Sequence | NodeKind::Fallback => {
                let tag =
                    if node.kind == NodeKind::Sequence { "ReactiveSequence" } else { "ReactiveFallback" };
                text.push_str(&format!("{indent}{tag}\n"));
                if node.children.is_empty() {
                    text.push_str(&format!("{indent}    AlwaysSuccess\n"));
                    nodes += 1;
                }
            }
            NodeKind::Condition(atom) => {
                let (id, ports) = (names.condition(atom.condition), names.condition_ports(atom.condition));
                text.push_str(&leaf_line(&indent, id, ports, &atom.args, model));
            }
            NodeKind::Action(action) => {
                let skill = model.skill(action.skill);
                let (id, ports) = (names.skill(action.skill), names.skill_ports(action.skill));
                let leaf = |indent: &str| leaf_line(indent, id, ports, &action.args, model);
                if skill.decorators.is_plain() {
                    text.push_str(&leaf(&indent));
                } else {
                    // README "Retry, backoff, timeout": RetryUntilSuccessful > [Fallback >]
                    // Timeout > the action [, ForceFailure > Delay > AlwaysSuccess].
                    let d = skill.decorators;
                    let mut level = depth;
                    let at = |level: usize| "    ".repeat(level);
                    let backoff = d.retry.is_some() && d.backoff_ms > 0;
                    if let Some(retry) = d.retry {
                        text.push_str(&format!(
                            "{}RetryUntilSuccessful num_attempts={}\n",
                            at(level),
                            retry + 1
                        ));
                        nodes += 1;
                        level += 1;
                    }
                    let fallback_level = level;
                    if backoff {
                        text.push_str(&format!("{}Fallback\n", at(level)));
                        nodes += 1;
                        level += 1;
                    }
                    if let Some(timeout) = d.timeout_ms {
                        text.push_str(&format!("{}Timeout msec={timeout}\n", at(level)));
                        nodes += 1;
                        level += 1;
                    }
                    text.push_str(&leaf(&at(level)));
                    if backoff {
                        let l = fallback_level + 1;
                        text.push_str(&format!("{}ForceFailure\n", at(l)));
                        text.push_str(&format!("{}Delay delay_msec={}\n", at(l + 1), d.backoff_ms));
                        text.push_str(&format!("{}AlwaysSuccess\n", at(l + 2)));
                        nodes += 3;
                    }
                }
            }
        }
        for &child in node.children.iter().rev() {
            stack.push((child, depth + 1));
        }
    }
    (nodes, text)
}

fn leaf_line(
    indent: &str,
    id: &str,
    ports: &[String],
    args: &[policyc_ir::model::EntityId],
    model: &Model,
) -> String {
    let mut line = format!("{indent}{id}");
    for (port, &arg) in ports.iter().zip(args) {
        line.push_str(&format!(" {port}={}", model.entity(arg).name));
    }
    line.push('\n');
    line
}

/// Ticks per call of every skill of `model`.
pub type Durations = BTreeMap<String, u32>;

/// Every skill takes `ticks` ticks.
pub fn uniform_durations(model: &Model, ticks: u32) -> Durations {
    model.skills.iter().map(|skill| (skill.name.clone(), ticks)).collect()
}

/// The durations `policyc run --world symbolic` uses without a scenario.
pub fn policyc_default_durations(model: &Model) -> Durations {
    model
        .skills
        .iter()
        .map(|skill| {
            let ticks = DEFAULT_DURATIONS
                .iter()
                .find(|(name, _)| *name == skill.name)
                .map_or(DEFAULT_DURATION, |(_, ticks)| *ticks);
            (skill.name.clone(), ticks)
        })
        .collect()
}

/// One action event: `(tick, kind, label)`, kinds as policyc's trace spells them (`start`,
/// `success`, `failure`, `cancel` — BT.CPP's halt is policyc's cancel).
pub type Timed = (u64, &'static str, String);

/// A run, reduced to what both executors can say.
#[derive(Debug)]
pub struct Run {
    pub events: Vec<Timed>,
    /// `events[..during_ticks]` happened in ticks, the rest when the run ended.
    pub during_ticks: usize,
    pub ticks: u64,
    /// Whether the run ended with the root returning SUCCESS.
    pub succeeded: bool,
    /// policyc only: the run's outcome and reason.
    pub outcome: Option<(Outcome, String)>,
}

impl Run {
    pub fn starts(&self) -> Vec<String> {
        self.events
            .iter()
            .filter(|(_, kind, _)| *kind == "start")
            .map(|(_, _, label)| label.clone())
            .collect()
    }

    pub fn timed_starts(&self) -> Vec<(u64, String)> {
        self.events
            .iter()
            .filter(|(_, kind, _)| *kind == "start")
            .map(|(tick, _, label)| (*tick, label.clone()))
            .collect()
    }
}

/// What both worlds of a comparison are made to do: every skill's duration, a ground action
/// whose first call fails, and facts that become false at a tick (a battery that drops).
#[derive(Clone, Debug, Default)]
pub struct Script {
    pub durations: Durations,
    /// A ground action's label (`MoveTo(cube)`): its first call fails.
    pub fail: Option<String>,
    /// `(tick, fact)`: `fact` (`BatteryOk`) becomes false at the start of tick `tick`.
    pub clears: Vec<(u64, String)>,
}

impl Script {
    pub fn new(durations: Durations) -> Script {
        Script { durations, fail: None, clears: Vec::new() }
    }

    pub fn failing(mut self, fail: Option<&str>) -> Script {
        self.fail = fail.map(str::to_string);
        self
    }

    pub fn clearing(mut self, tick: u64, fact: &str) -> Script {
        self.clears.push((tick, fact.to_string()));
        self
    }
}

/// `example` on policyc's runtime (BT executor, symbolic world), every skill taking its
/// `durations`, and with `fail` (a ground action's label) failing its first call.
pub fn run_policyc(example: &Example, durations: &Durations, fail: Option<&str>) -> Run {
    run_policyc_script(example, &Script::new(durations.clone()).failing(fail))
}

/// `example` on policyc's runtime (BT executor, symbolic world) under `script`.
pub fn run_policyc_script(example: &Example, script: &Script) -> Run {
    let mut scenario = String::from("durations = { ");
    let entries: Vec<String> =
        script.durations.iter().map(|(name, ticks)| format!("{name} = {ticks}")).collect();
    scenario.push_str(&entries.join(", "));
    scenario.push_str(" }\n");
    if let Some(action) = &script.fail {
        scenario.push_str(&format!(
            "[[event]]\ntick = 0\nfail = \"{action}\"\ncount = 1\nreason = \"scripted failure\"\n"
        ));
    }
    for (tick, fact) in &script.clears {
        scenario.push_str(&format!("[[event]]\ntick = {tick}\nclear = \"{fact}\"\n"));
    }
    let model = example.model();
    let scenario =
        Scenario::parse(&scenario, model).unwrap_or_else(|err| panic!("{}: scenario: {err}", example.file));
    let mut world = SymbolicWorld::new(model, &scenario, 0);
    let mut trace = MemoryTrace::default();
    let summary =
        policyc_runtime::run(&Policy::Bt(example.bt()), model, &mut world, &RunConfig::default(), &mut trace)
            .unwrap_or_else(|err| panic!("{}: binding: {err}", example.file));
    let events = trace.skill_events();
    Run {
        during_ticks: events.len(),
        events,
        ticks: summary.ticks,
        succeeded: summary.outcome == Outcome::Success,
        outcome: Some((summary.outcome, summary.reason.clone())),
    }
}

/// `example`'s XML in BT.CPP against a [`ModelWorld`] with the same `durations` and `fail`,
/// for at most `max_ticks` ticks (stopping at the first SUCCESS). The world is returned too.
pub fn run_btcpp(
    example: &Example,
    durations: &Durations,
    fail: Option<&str>,
    max_ticks: u64,
) -> (Run, RunLog, ModelWorld) {
    run_btcpp_script(example, &Script::new(durations.clone()).failing(fail), max_ticks)
}

/// `example`'s XML in BT.CPP against a [`ModelWorld`] under `script`, for at most `max_ticks`
/// ticks (stopping at the first SUCCESS). The world is returned too.
pub fn run_btcpp_script(example: &Example, script: &Script, max_ticks: u64) -> (Run, RunLog, ModelWorld) {
    let mut world = ModelWorld::new(example.model(), 1);
    for (name, &ticks) in &script.durations {
        world = world.with_duration(name, ticks);
    }
    if let Some(action) = &script.fail {
        world = world.fail_next(action, 1);
    }
    for (tick, fact) in &script.clears {
        world = world.clear_at(*tick, fact);
    }
    let options =
        RunOptions { max_ticks: max_ticks as usize, tick_interval: None, stop_when: StopWhen::Success };
    let log = policyc_btcpp::run_with(&example.xml(), &mut world, &options)
        .unwrap_or_else(|err| panic!("{}: BT.CPP: {err}", example.file));
    let events = log
        .events
        .iter()
        .map(|event| {
            let kind = match event.kind {
                EventKind::Start => "start",
                EventKind::Success => "success",
                EventKind::Failure => "failure",
                EventKind::Halt => "cancel",
            };
            (event.tick as u64, kind, event.label())
        })
        .collect();
    let run = Run {
        during_ticks: log.during_ticks,
        events,
        ticks: log.statuses.len() as u64,
        succeeded: log.statuses.last() == Some(&policyc_btcpp::Status::Success),
        outcome: None,
    };
    (run, log, world)
}

/// BT.CPP's events with every halt made during a tick moved before the starts of the same
/// tick that directly precede it, and how many halts moved; the halts of the run's end stay. BT.CPP's reactive nodes tick the child that becomes
/// RUNNING (starting its action) and only then halt the other children (the action that was
/// running), where policyc's runtime cancels the running skill before it starts another; this
/// is the one reordering the comparison allows.
pub fn halts_before_starts(run: &Run) -> (Vec<Timed>, usize) {
    let mut out: Vec<Timed> = run.events.clone();
    let mut moved = 0;
    let mut i = 1;
    while i < run.during_ticks {
        if out[i].1 == "cancel" {
            let mut j = i;
            while j > 0 && out[j - 1].1 == "start" && out[j - 1].0 == out[i].0 {
                j -= 1;
            }
            if j < i {
                let halt = out.remove(i);
                out.insert(j, halt);
                moved += 1;
            }
        }
        i += 1;
    }
    (out, moved)
}

/// The first index where `a` and `b` differ, with both sides around it, for messages.
pub fn first_difference(a: &[Timed], b: &[Timed]) -> Option<String> {
    let index = a
        .iter()
        .zip(b)
        .position(|(x, y)| x != y)
        .or_else(|| (a.len() != b.len()).then(|| a.len().min(b.len())))?;
    let window = |events: &[Timed]| {
        events
            .iter()
            .enumerate()
            .skip(index.saturating_sub(3))
            .take(7)
            .map(|(i, e)| format!("  {i}: {e:?}"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    Some(format!("first difference at event {index}\npolicyc:\n{}\nBT.CPP:\n{}", window(a), window(b)))
}

/// What one comparison found.
pub struct Compared {
    pub starts: usize,
    pub ticks: u64,
    /// Halts BT.CPP made after the start that replaced the halted action.
    pub start_before_halt: usize,
}

/// Run `example` under `script` on policyc's runtime and in BT.CPP and compare: the same skills
/// with the same arguments started at the same ticks, the same action events once BT.CPP's
/// halts are moved before the starts of their tick (and as many moved as the world saw
/// overlapping calls), the same end. `Err` says exactly how they differ.
pub fn compare(example: &Example, script: &Script) -> Result<Compared, String> {
    let policyc = run_policyc_script(example, script);
    let (outcome, reason) = policyc.outcome.clone().expect("policyc runs have an outcome");
    if !example.chatters() && !policyc.succeeded {
        return Err(format!("policyc's own run did not succeed: {outcome:?}: {reason}"));
    }
    // A run that succeeds gets room to show a later end; one that does not (the chattering
    // example, stopped by policyc's detector) is compared over policyc's ticks.
    let max_ticks = if policyc.succeeded { policyc.ticks + 100 } else { policyc.ticks };
    let (btcpp, _log, world) = run_btcpp_script(example, script, max_ticks);
    if btcpp.starts() != policyc.starts() {
        return Err(format!(
            "different skills started\npolicyc: {:?}\nBT.CPP:  {:?}",
            policyc.starts(),
            btcpp.starts()
        ));
    }
    if btcpp.timed_starts() != policyc.timed_starts() {
        return Err(format!(
            "the same skills started at different ticks\npolicyc: {:?}\nBT.CPP:  {:?}",
            policyc.timed_starts(),
            btcpp.timed_starts()
        ));
    }
    let (normalized, moved) = halts_before_starts(&btcpp);
    if let Some(difference) = first_difference(&policyc.events, &normalized) {
        return Err(format!(
            "different action events (BT.CPP's halts moved before its starts): {difference}"
        ));
    }
    if moved != world.overlaps().len() {
        return Err(format!(
            "{moved} halts came after a start, but the world saw {} starts while another call ran: {:?}",
            world.overlaps().len(),
            world.overlaps()
        ));
    }
    if policyc.succeeded && (!btcpp.succeeded || btcpp.ticks != policyc.ticks) {
        return Err(format!(
            "policyc's root succeeded at tick {}, BT.CPP's run ended after {} ticks with success = {}",
            policyc.ticks, btcpp.ticks, btcpp.succeeded
        ));
    }
    if !policyc.succeeded && btcpp.ticks != policyc.ticks {
        return Err(format!("policyc ran {} ticks ({outcome:?}), BT.CPP {}", policyc.ticks, btcpp.ticks));
    }
    Ok(Compared { starts: policyc.starts().len(), ticks: policyc.ticks, start_before_halt: moved })
}
