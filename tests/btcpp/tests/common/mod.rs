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
/// `policyc_btcpp::Outline::text`), and its node count.
pub fn expected_outline(model: &Model, bt: &Bt) -> (usize, String) {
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
                let condition = model.condition(atom.condition);
                text.push_str(&leaf_line(&indent, &condition.name, &condition.params, &atom.args, model));
            }
            NodeKind::Action(action) => {
                let skill = model.skill(action.skill);
                let leaf = |indent: &str| leaf_line(indent, &skill.name, &skill.params, &action.args, model);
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
    name: &str,
    params: &[policyc_ir::model::ParamDef],
    args: &[policyc_ir::model::EntityId],
    model: &Model,
) -> String {
    let mut line = format!("{indent}{name}");
    for (param, &arg) in params.iter().zip(args) {
        line.push_str(&format!(" {}={}", param.name, model.entity(arg).name));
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

/// `example` on policyc's runtime (BT executor, symbolic world), every skill taking its
/// `durations`, and with `fail` (a ground action's label) failing its first call.
pub fn run_policyc(example: &Example, durations: &Durations, fail: Option<&str>) -> Run {
    let mut scenario = String::from("durations = { ");
    let entries: Vec<String> = durations.iter().map(|(name, ticks)| format!("{name} = {ticks}")).collect();
    scenario.push_str(&entries.join(", "));
    scenario.push_str(" }\n");
    if let Some(action) = fail {
        scenario.push_str(&format!(
            "[[event]]\ntick = 0\nfail = \"{action}\"\ncount = 1\nreason = \"scripted failure\"\n"
        ));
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
    let mut world = ModelWorld::new(example.model(), 1);
    for (name, &ticks) in durations {
        world = world.with_duration(name, ticks);
    }
    if let Some(action) = fail {
        world = world.fail_next(action, 1);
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
