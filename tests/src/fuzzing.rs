//! The checks behind the fuzz targets in `fuzz/` (cargo-fuzz, nightly). They live in this
//! ordinary crate so the fuzz targets and the stable replay test (`tests/tests/fuzz_replay.rs`,
//! which runs every file of `fuzz/corpus/**` and `fuzz/artifacts/**`) run the same code: a
//! minimized crash committed to the repository keeps failing `cargo test` until it is fixed.
//!
//! Each check takes the fuzzer's bytes and panics when a property is violated; an input that
//! is simply invalid (not UTF-8, a policy with errors) is accepted and checked for not
//! panicking only.

use std::collections::BTreeMap;

use policyc_ir::analysis::ged::{brute_force_ged, ged, EditScript, GedOptions, Graph};
use policyc_ir::analysis::verify::VerifyOptions;
use policyc_ir::fsm::{Fsm, PlanEnd};
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};
use policyc_runtime::{run, MemoryTrace, Policy, RunConfig, Scenario, SymbolicWorld, TraceEvent};
use policyc_sema::{analyze, Options, Stdlib};
use policyc_syntax::format::format_source;
use policyc_syntax::FileId;

/// Reads the fuzzer's bytes as small numbers; past the end every read is 0, so any input
/// (even an empty one) generates something.
pub struct Bytes<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8]) -> Bytes<'a> {
        Bytes { data, at: 0 }
    }

    pub fn byte(&mut self) -> u8 {
        let value = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        value
    }

    /// A number in `0..bound` (`bound` ≥ 1).
    pub fn below(&mut self, bound: usize) -> usize {
        self.byte() as usize % bound.max(1)
    }

    /// A bit set over `0..count` (count ≤ 8).
    pub fn bits(&mut self, count: usize) -> Vec<usize> {
        let byte = self.byte();
        (0..count.min(8)).filter(|&i| byte >> i & 1 == 1).collect()
    }
}

/// `parse_check`: any bytes → the front end and the checker never panic; a clean file
/// (UTF-8, no error) formats, the formatted text is clean too and formats to itself.
pub fn check_parse(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let analysis = analyze("fuzz.pol", text, &Stdlib, Options::default());
    if analysis.has_errors() {
        return;
    }
    let formatted = match format_source(FileId(0), text) {
        Ok(formatted) => formatted,
        Err(errors) => panic!("a clean file does not format: {errors:?}"),
    };
    let again = analyze("fuzz.pol", &formatted, &Stdlib, Options::default());
    assert!(!again.has_errors(), "the formatted text has errors:\n{formatted}");
    assert_eq!(
        again.bts.iter().filter(|bt| bt.is_some()).count(),
        analysis.bts.iter().filter(|bt| bt.is_some()).count(),
        "formatting changed the tasks:\n{formatted}"
    );
    match format_source(FileId(0), &formatted) {
        Ok(twice) => assert_eq!(twice, formatted, "the formatter is not idempotent"),
        Err(errors) => panic!("the formatted text does not format: {errors:?}"),
    }
}

/// The policy `compile_all` generates from `data`: up to 6 conditions without parameters,
/// up to 5 skills (random `pre`, `post`, `del`), one task of up to 3 `goal`/`always` lines,
/// and a scenario (initial facts). Small, well-typed by construction.
pub fn generate_policy(data: &[u8]) -> (String, String) {
    let mut bytes = Bytes::new(data);
    let conditions = 2 + bytes.below(5);
    let name = |i: usize| format!("C{i}");
    let mut text = String::new();
    for i in 0..conditions {
        text.push_str(&format!("condition {}\n", name(i)));
    }
    let skills = 1 + bytes.below(5);
    for s in 0..skills {
        let pre = bytes.bits(conditions);
        let mut post = bytes.bits(conditions);
        if post.is_empty() {
            post.push(bytes.below(conditions));
        }
        let del: Vec<usize> = bytes.bits(conditions).into_iter().filter(|c| !post.contains(c)).collect();
        let list = |items: &[usize]| items.iter().map(|&i| name(i)).collect::<Vec<_>>().join(", ");
        text.push_str(&format!("skill S{s} {{\n"));
        if !pre.is_empty() {
            text.push_str(&format!("    pre  {}\n", list(&pre)));
        }
        text.push_str(&format!("    post {}\n", list(&post)));
        if !del.is_empty() {
            text.push_str(&format!("    del  {}\n", list(&del)));
        }
        text.push_str("}\n");
    }
    text.push_str("task T {\n");
    let goals = 1 + bytes.below(3);
    let mut used = Vec::new();
    for _ in 0..goals {
        let atom = bytes.below(conditions);
        if used.contains(&atom) {
            continue;
        }
        used.push(atom);
        let keyword = if bytes.below(3) == 0 { "always" } else { "goal" };
        text.push_str(&format!("    {keyword} {}\n", name(atom)));
    }
    text.push_str("}\n");
    let initial: Vec<String> =
        bytes.bits(conditions).into_iter().map(|i| format!("\"{}\"", name(i))).collect();
    (text, format!("initial = [{}]\n", initial.join(", ")))
}

/// At most one skill runs at any time: every start comes after the previous skill ended
/// (success, failure or cancel).
fn assert_one_skill_at_a_time(trace: &MemoryTrace, what: &str) {
    let mut running: Option<String> = None;
    for event in &trace.events {
        match event {
            TraceEvent::SkillStart { action, .. } => {
                assert!(running.is_none(), "{what}: {action} started while {running:?} runs");
                running = Some(action.to_string());
            }
            TraceEvent::SkillSuccess { .. }
            | TraceEvent::SkillFailure { .. }
            | TraceEvent::SkillCancel { .. } => {
                running = None;
            }
            _ => {}
        }
    }
}

/// `compile_all`: a generated policy that checks compiles to every target; metrics and every
/// emitter run; `verify` finds no counterexample; every target runs on the symbolic world
/// (the generated initial facts) with one skill at a time, and an FSM that reaches SUCCESS
/// leaves every goal holding.
pub fn check_compile_all(data: &[u8]) {
    let (text, scenario_text) = generate_policy(data);
    let analysis = analyze("fuzz.pol", &text, &Stdlib, Options::default());
    if analysis.has_errors() {
        return;
    }
    let model = &analysis.model;
    let scenario = match Scenario::parse(&scenario_text, model) {
        Ok(scenario) => scenario,
        Err(error) => panic!("generated scenario refused: {error}\n{scenario_text}"),
    };
    for bt in analysis.bts.iter().flatten() {
        let fsm = lower_fsm(bt, model);
        let seq = lower_seq_fsm(bt, model);
        let hfsm = lower_hfsm(bt, model);
        let _ = policyc_ir::analysis::metrics::task_metrics(bt, model);
        for machine in [&fsm, &seq] {
            let _ = policyc_ir::emit::fsm::fsm_text(machine, model);
            let _ = policyc_ir::emit::fsm::fsm_dot(machine, model);
            let _ = policyc_ir::emit::fsm::fsm_json(machine, model);
            let _ = policyc_ir::emit::fsm::fsm_scxml(machine, model);
        }
        let report = policyc_runtime::verify(policyc_ir::Compiled::new(model, bt), VerifyOptions::default())
            .expect("binds");
        if let Some(counterexample) = &report.counterexample {
            panic!("verify: {}\n{text}", counterexample.describe(bt, model));
        }
        let policies: [(&str, Policy); 4] = [
            ("bt", Policy::Bt(bt)),
            ("fsm", Policy::Fsm(&fsm)),
            ("seq-fsm", Policy::Fsm(&seq)),
            ("hfsm", Policy::Hfsm(&hfsm)),
        ];
        let config = RunConfig { max_ticks: 400, ..RunConfig::default() };
        let mut outcomes = BTreeMap::new();
        for (target, policy) in policies {
            let mut world = SymbolicWorld::new(model, &scenario, 7);
            let mut trace = MemoryTrace::default();
            let summary = match run(&policy, model, &mut world, &config, &mut trace) {
                Ok(summary) => summary,
                Err(missing) => panic!("{target}: the symbolic world lacks {missing:?}\n{text}"),
            };
            assert_one_skill_at_a_time(&trace, target);
            outcomes.insert(target, summary);
        }
        if let Some(summary) = outcomes.get("fsm") {
            if summary.outcome == policyc_runtime::Outcome::Success {
                assert!(summary.goal_holds, "fsm reached SUCCESS with a goal false\n{text}{scenario_text}");
            }
        }
        check_plan_end(&fsm, &text);
    }
}

/// A plan that ends in success leads its FSM to SUCCESS.
fn check_plan_end(fsm: &Fsm, text: &str) {
    if fsm.plan.end == PlanEnd::Success && !fsm.plan.steps.is_empty() {
        assert!(fsm.maybe_success().is_some(), "no SUCCESS state\n{text}");
    }
}

/// A graph by node names: sorted (name, label) nodes and (source, target, label) edges; labels
/// left out when `labeled` is false.
type Named = (Vec<(String, String)>, Vec<(String, String, String)>);

fn named(graph: &Graph, labeled: bool) -> Named {
    let label = |l: &str| if labeled { l.to_string() } else { String::new() };
    let mut nodes: Vec<(String, String)> =
        graph.nodes.iter().map(|n| (n.name.clone(), label(&n.label))).collect();
    let name = |i: usize| graph.nodes[i].name.clone();
    let mut edges: Vec<(String, String, String)> =
        graph.edges.iter().map(|e| (name(e.source), name(e.target), label(&e.label))).collect();
    nodes.sort();
    edges.sort();
    (nodes, edges)
}

/// The random multigraph `ged` builds: up to 4 nodes with labels from a set of 2, and up to 8
/// edges (self-loops and parallel edges allowed) with labels from a set of 2.
pub fn generate_graph(bytes: &mut Bytes) -> Graph {
    let mut graph = Graph::default();
    let nodes = bytes.below(5);
    for i in 0..nodes {
        let label = if bytes.below(2) == 0 { "Step A" } else { "Selector" };
        graph.add_node(label, format!("n{i}"));
    }
    if nodes > 0 {
        for _ in 0..bytes.below(9) {
            let (source, target) = (bytes.below(nodes), bytes.below(nodes));
            let label = if bytes.below(2) == 0 { "success" } else { "failure" };
            graph.add_edge(source, target, label);
        }
    }
    graph
}

/// `ged`: on two random multigraphs the search's bounds contain the brute-force distance, a
/// proved result equals it (labeled and unlabeled), the mapping's edit script turns g1 into g2
/// with as many edits as the upper bound, and a graph is at distance 0 from itself.
pub fn check_ged(data: &[u8]) {
    let mut bytes = Bytes::new(data);
    let g1 = generate_graph(&mut bytes);
    let g2 = generate_graph(&mut bytes);
    for labeled in [false, true] {
        let options = GedOptions { labeled, budget: GedOptions::DEFAULT_BUDGET };
        let exact = brute_force_ged(&g1, &g2, labeled);
        let result = ged(&g1, &g2, options);
        let bounds = result.bounds;
        assert!(
            bounds.lower <= exact && exact <= bounds.upper,
            "labeled={labeled}: {bounds:?} vs {exact}\n{g1:?}\n{g2:?}"
        );
        if bounds.exact {
            assert_eq!(bounds.ged, exact, "labeled={labeled}\n{g1:?}\n{g2:?}");
        }
        assert_eq!(
            policyc_ir::analysis::ged::mapping_cost(&g1, &g2, &result.mapping, labeled),
            bounds.upper,
            "the mapping does not cost the upper bound"
        );
        // The mapping's edit script has as many edits, and applied to g1 (then renamed) gives g2.
        let script = EditScript::new(&g1, &g2, &result.mapping, labeled);
        assert_eq!(script.edits.len() as u64, bounds.upper, "labeled={labeled}: {:?}", script.lines());
        let applied = script.apply(&g1).unwrap_or_else(|e| panic!("labeled={labeled}: {e}\n{g1:?}\n{g2:?}"));
        assert_eq!(named(&applied, labeled), named(&g2, labeled), "labeled={labeled}: {:?}", script.lines());
        assert_eq!(ged(&g1, &g1, options).bounds.ged, 0, "a graph is at distance 0 from itself");
    }
}
