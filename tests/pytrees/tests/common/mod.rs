//! What the py_trees tests share: every example compiled with the library crates (as
//! `policyc compile --target bt --emit py-trees` does), the outline py_trees should build from
//! each, and runs of a policy on policyc's own runtime and in py_trees over the same symbolic
//! rule.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use policyc_ir::bt::{Bt, NodeKind};
use policyc_ir::emit::py_trees as py_trees_emit;
use policyc_ir::model::{format_duration_ms, Model};
use policyc_pytrees::{world_spec, PyRun, PyTrees, RunRequest, Stop, Timed};
use policyc_runtime::symbolic::{DEFAULT_DURATION, DEFAULT_DURATIONS};
use policyc_runtime::{MemoryTrace, Outcome, Policy, RunConfig, Scenario, SymbolicWorld};
use policyc_sema::{Analysis, Options, Stdlib};

pub const TMP: &str = env!("CARGO_TARGET_TMPDIR");

pub fn tmp() -> &'static Path {
    Path::new(TMP)
}

/// One example's task, analysed.
pub struct Example {
    /// `fetch.pol`, `decorators/fetch_retry.pol`.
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

    /// What `policyc compile FILE --target bt --emit py-trees [--task T]` writes.
    pub fn module(&self) -> String {
        py_trees_emit::module(self.model(), self.bt())
    }

    /// A file name for the module: `fetch_pol_0`.
    pub fn module_name(&self) -> String {
        format!("{}_{}", self.file.replace(['/', '.'], "_"), self.task)
    }

    /// The chattering example never reaches its goal: its runs are compared over policyc's
    /// ticks, until policyc's detector stops it.
    pub fn chatters(&self) -> bool {
        self.file.contains("chatter")
    }
}

fn pol_files(dir: &Path) -> Vec<PathBuf> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|err| panic!("{}: {err}", dir.display()))
        .filter_map(|entry| entry.ok().map(|entry| entry.path()))
        .filter(|path| path.extension().is_some_and(|ext| ext == "pol"))
        .collect();
    paths.sort();
    paths
}

/// Every task of every `examples/*.pol` and `examples/decorators/*.pol`, sorted by file; the
/// chattering example compiled as with `--allow chattering` (the only way it compiles).
pub fn examples() -> Vec<Example> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut paths = pol_files(&root);
    assert!(paths.len() >= 10, "examples/ has {} .pol files", paths.len());
    let decorators = pol_files(&root.join("decorators"));
    assert!(!decorators.is_empty(), "examples/decorators/ has no .pol file");
    paths.extend(decorators);
    let mut out = Vec::new();
    for path in paths {
        let file = path.strip_prefix(&root).unwrap_or(&path).to_string_lossy().replace('\\', "/");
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

/// Seconds as Python's `repr` writes `ms / 1000` (the emitter writes exact literals).
fn seconds(ms: u64) -> String {
    let (whole, fraction) = (ms / 1000, ms % 1000);
    if fraction == 0 {
        format!("{whole}.0")
    } else {
        format!("{whole}.{}", format!("{fraction:03}").trim_end_matches('0'))
    }
}

/// The outline py_trees should build from policyc's `bt` (the driver's format: py_trees class
/// and attributes, `/Own` for the module's classes, then the node's name), and its node count.
pub fn expected_outline(model: &Model, bt: &Bt) -> (String, usize) {
    let mut lines: Vec<String> = Vec::new();
    let mut line = |depth: usize, text: String| lines.push(format!("{}{text}", "    ".repeat(depth)));
    if bt.is_empty() {
        line(0, "Sequence(memory=False) Sequence".to_string());
    }
    let mut stack = if bt.is_empty() { Vec::new() } else { vec![(Bt::ROOT, 0usize)] };
    while let Some((id, depth)) = stack.pop() {
        let node = bt.node(id);
        match &node.kind {
            NodeKind::Sequence => line(depth, "Sequence(memory=False) Sequence".to_string()),
            NodeKind::Fallback => line(depth, "Selector(memory=False) Fallback".to_string()),
            NodeKind::Condition(atom) => {
                line(depth, format!("Behaviour/Condition {}", model.atom_name(atom)))
            }
            NodeKind::Action(action) => {
                let d = model.skill(action.skill).decorators;
                let mut level = depth;
                if let Some(retry) = d.retry {
                    if retry > 0 && d.backoff_ms > 0 {
                        let backoff = format_duration_ms(d.backoff_ms);
                        line(
                            level,
                            format!(
                                "Retry(num_failures={})/RetryWithBackoff Retry({retry}, backoff {backoff})",
                                retry + 1
                            ),
                        );
                        line(level + 1, "Sequence(memory=True) Attempt".to_string());
                        line(
                            level + 2,
                            format!(
                                "Behaviour(seconds={})/Backoff Backoff({backoff})",
                                seconds(d.backoff_ms)
                            ),
                        );
                        level += 2;
                    } else {
                        let label = match d.backoff_ms {
                            0 => format!("Retry({retry})"),
                            ms => format!("Retry({retry}, backoff {})", format_duration_ms(ms)),
                        };
                        line(level, format!("Retry(num_failures={}) {label}", retry + 1));
                        level += 1;
                    }
                }
                if let Some(timeout) = d.timeout_ms {
                    line(
                        level,
                        format!(
                            "Timeout(duration={}) Timeout({})",
                            seconds(timeout),
                            format_duration_ms(timeout)
                        ),
                    );
                    level += 1;
                }
                line(level, format!("Behaviour/Skill {}", model.action_name(action)));
            }
        }
        for &child in node.children.iter().rev() {
            stack.push((child, depth + 1));
        }
    }
    let count = lines.len();
    (lines.iter().map(|l| format!("{l}\n")).collect(), count)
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

/// A scripted failure: the next `count` calls of `action` (`MoveTo(cube)`) fail.
#[derive(Clone, Debug)]
pub struct Fail {
    pub action: String,
    pub count: u32,
}

/// A policyc run, reduced to what both executors can say.
#[derive(Debug)]
pub struct PolicycRun {
    pub events: Vec<Timed>,
    pub ticks: u64,
    pub outcome: Outcome,
    pub reason: String,
}

impl PolicycRun {
    pub fn succeeded(&self) -> bool {
        self.outcome == Outcome::Success
    }
}

pub fn starts(events: &[Timed]) -> Vec<String> {
    events.iter().filter(|(_, kind, _)| kind == "start").map(|(_, _, label)| label.clone()).collect()
}

pub fn timed_starts(events: &[Timed]) -> Vec<(u64, String)> {
    events
        .iter()
        .filter(|(_, kind, _)| kind == "start")
        .map(|(tick, _, label)| (*tick, label.clone()))
        .collect()
}

/// `example` on policyc's runtime (BT executor, symbolic world), every skill taking its
/// `durations`, with `fail` failing the next calls of a ground action.
pub fn run_policyc(example: &Example, durations: &Durations, fail: Option<&Fail>) -> PolicycRun {
    let mut scenario = String::from("durations = { ");
    let entries: Vec<String> = durations.iter().map(|(name, ticks)| format!("{name} = {ticks}")).collect();
    scenario.push_str(&entries.join(", "));
    scenario.push_str(" }\n");
    if let Some(fail) = fail {
        scenario.push_str(&format!(
            "[[event]]\ntick = 0\nfail = \"{}\"\ncount = {}\nreason = \"scripted failure\"\n",
            fail.action, fail.count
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
    let events =
        trace.skill_events().into_iter().map(|(tick, kind, label)| (tick, kind.to_string(), label)).collect();
    PolicycRun { events, ticks: summary.ticks, outcome: summary.outcome, reason: summary.reason.clone() }
}

/// `MoveTo(cube)` → `("MoveTo", ["cube"])`; `Recharge` → `("Recharge", [])`.
pub fn parse_label(text: &str) -> (String, Vec<String>) {
    match text.split_once('(') {
        Some((name, rest)) => {
            let inner = rest.trim_end().trim_end_matches(')');
            let args =
                inner.split(',').map(|arg| arg.trim().to_string()).filter(|arg| !arg.is_empty()).collect();
            (name.trim().to_string(), args)
        }
        None => (text.trim().to_string(), Vec::new()),
    }
}

/// The py_trees run of `module` (written for `example`) with the same durations and failure.
pub fn py_request(
    example: &Example,
    module: PathBuf,
    durations: &Durations,
    fail: Option<&Fail>,
    max_ticks: u64,
    stop: Stop,
) -> RunRequest {
    let failures = fail
        .map(|fail| {
            let (name, args) = parse_label(&fail.action);
            vec![(name, Some(args), fail.count)]
        })
        .unwrap_or_default();
    RunRequest {
        module,
        world: world_spec(example.model()),
        durations: durations.clone(),
        default_duration: DEFAULT_DURATION,
        failures,
        max_ticks,
        stop,
    }
}

/// py_trees' events with every halt made during a tick moved before the starts of the same tick
/// that directly precede it, and how many halts moved; the halts of the run's end stay.
/// py_trees' memoryless composites tick the child that becomes RUNNING (starting its action) and
/// only then stop the children after it (the action that was running), where policyc's runtime
/// cancels the running skill before it starts another: the one reordering the comparison allows.
pub fn halts_before_starts(run: &PyRun) -> (Vec<Timed>, usize) {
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
    Some(format!("first difference at event {index}\npolicyc:\n{}\npy_trees:\n{}", window(a), window(b)))
}

/// The environment, or `None` to skip (see `policyc_pytrees::skip_without_py_trees`).
pub fn py_trees(test: &str) -> Option<&'static PyTrees> {
    policyc_pytrees::skip_without_py_trees(test, tmp())
}
