//! The lowering suite: every `tests/suite/lower/*.pol` is analysed (its diagnostics are the
//! UI suite's business, `tests/tests/ui.rs`), every task is lowered and `verify`d, and each
//! target named in a directive is run on the symbolic world:
//!
//! ```text
//! // scenario: initial = ["Q"]          (TOML lines of the scenario, joined)
//! // apply-fix                          (first apply the first diagnostic's fix)
//! // run fsm: success goal=true started=2 preempted=0
//! ```
//!
//! `run TARGET: OUTCOME` then optional `goal=`, `started=` (skills started) and `preempted=`
//! (skills cancelled) checks. This is where the lowering bugs fuzzing found are kept.
//!
//! Each file also has an insta snapshot (`tests/tests/snapshots/lowering__<file>.snap`) of every
//! task's BT, FSM, seq-FSM and HFSM text and its metrics JSON, so a change in what the back end
//! builds shows as a reviewed diff.

use std::path::PathBuf;

use policyc_ir::analysis::metrics::task_metrics;
use policyc_ir::analysis::verify::VerifyOptions;
use policyc_ir::emit;
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};
use policyc_runtime::{run, NoTrace, Policy, RunConfig, RunSummary, Scenario, SymbolicWorld};
use policyc_sema::{analyze, Analysis, Options, Stdlib};

#[derive(Debug)]
struct Run {
    target: String,
    outcome: String,
    checks: Vec<(String, String)>,
    written_on: usize,
}

#[derive(Debug, Default)]
struct LowerFile {
    scenario: String,
    apply_fix: bool,
    runs: Vec<Run>,
}

fn parse(text: &str) -> Result<LowerFile, String> {
    let mut file = LowerFile::default();
    for (index, line) in text.lines().enumerate() {
        let Some(comment) = line.trim_start().strip_prefix("//") else { continue };
        let comment = comment.trim();
        if let Some(toml) = comment.strip_prefix("scenario:") {
            file.scenario.push_str(toml.trim());
            file.scenario.push('\n');
        } else if comment == "apply-fix" {
            file.apply_fix = true;
        } else if let Some(rest) = comment.strip_prefix("run ") {
            let (target, expected) =
                rest.split_once(':').ok_or(format!("line {}: write `run TARGET: OUTCOME`", index + 1))?;
            let mut words = expected.split_whitespace();
            let outcome = words.next().ok_or(format!("line {}: no outcome", index + 1))?.to_string();
            let checks = words
                .map(|w| {
                    w.split_once('=')
                        .map(|(k, v)| (k.to_string(), v.to_string()))
                        .ok_or(format!("line {}: `{w}` is not KEY=VALUE", index + 1))
                })
                .collect::<Result<_, _>>()?;
            file.runs.push(Run { target: target.trim().to_string(), outcome, checks, written_on: index + 1 });
        }
    }
    Ok(file)
}

/// The text with the first diagnostic's fix applied (edits from the end, so spans stay valid).
fn with_fix(analysis: &Analysis, text: &str) -> String {
    let fix = analysis.diagnostics.iter().find_map(|d| d.fix.as_ref()).expect("a diagnostic with a fix");
    let mut edits = fix.edits.clone();
    edits.sort_by_key(|e| std::cmp::Reverse(e.span.start));
    let mut out = text.to_string();
    for edit in edits {
        out.replace_range(edit.span.start as usize..edit.span.end as usize, &edit.replacement);
    }
    out
}

fn check_run(summary: &RunSummary, run: &Run) -> Result<(), String> {
    let outcome = summary.outcome.name();
    let mut problems = Vec::new();
    if outcome != run.outcome {
        problems.push(format!("outcome {outcome} ({}), expected {}", summary.reason, run.outcome));
    }
    for (key, value) in &run.checks {
        let actual = match key.as_str() {
            "goal" => summary.goal_holds.to_string(),
            "started" => summary.skill_starts.to_string(),
            "preempted" => summary.preemptions.to_string(),
            other => return Err(format!("unknown check `{other}`")),
        };
        if &actual != value {
            problems.push(format!("{key}={actual}, expected {value}"));
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!("line {}: run {}: {}", run.written_on, run.target, problems.join("; ")))
    }
}

fn check_file(path: &PathBuf) -> Result<usize, String> {
    let original = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let file = parse(&original)?;
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let mut analysis = analyze(&name, &original, &Stdlib, Options::default());
    if file.apply_fix {
        let fixed = with_fix(&analysis, &original);
        analysis = analyze(&name, &fixed, &Stdlib, Options::default());
    }
    if analysis.has_errors() {
        return Err(format!("errors: {:?}", analysis.diagnostics));
    }
    let scenario = Scenario::parse(&file.scenario, &analysis.model).map_err(|e| e.to_string())?;
    let model = &analysis.model;
    let mut problems = Vec::new();
    let mut snapshot = String::new();
    for bt in analysis.bts.iter().flatten() {
        let report = policyc_runtime::verify(policyc_ir::Compiled::new(model, bt), VerifyOptions::default())
            .expect("binds");
        if let Some(counterexample) = report.counterexample {
            problems.push(format!("verify: {}", counterexample.describe(bt, model)));
        }
        let (fsm, seq, hfsm) = (lower_fsm(bt, model), lower_seq_fsm(bt, model), lower_hfsm(bt, model));
        let metrics = serde_json::to_string_pretty(&task_metrics(bt, model)).map_err(|e| e.to_string())?;
        snapshot.push_str(&format!(
            "== task {}\n-- bt\n{}-- fsm\n{}-- seq-fsm\n{}-- hfsm\n{}-- metrics\n{metrics}\n",
            bt.task,
            emit::bt::text(model, bt),
            emit::fsm::fsm_text(&fsm, model),
            emit::fsm::fsm_text(&seq, model),
            emit::fsm::hfsm_text(&hfsm, model),
        ));
        for run_directive in &file.runs {
            let policy = match run_directive.target.as_str() {
                "bt" => Policy::Bt(bt),
                "fsm" => Policy::Fsm(&fsm),
                "seq-fsm" => Policy::Fsm(&seq),
                "hfsm" => Policy::Hfsm(&hfsm),
                other => return Err(format!("unknown target `{other}`")),
            };
            let mut world = SymbolicWorld::new(model, &scenario, 0);
            let summary = run(&policy, model, &mut world, &RunConfig::default(), &mut NoTrace)
                .map_err(|missing| format!("{missing:?}"))?;
            if let Err(problem) = check_run(&summary, run_directive) {
                problems.push(problem);
            }
        }
    }
    let stem = path.file_stem().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    insta::with_settings!({ snapshot_suffix => stem, prepend_module_to_snapshot => false }, {
        insta::assert_snapshot!("lowering", snapshot);
    });
    if problems.is_empty() {
        Ok(file.runs.len())
    } else {
        Err(problems.join("\n"))
    }
}

#[test]
fn lowering_suite() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("suite/lower");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "pol"))
        .collect();
    files.sort();
    assert!(files.len() >= 4, "the lowering suite is missing files");
    let mut failures = Vec::new();
    for path in &files {
        match check_file(path) {
            Ok(0) => failures.push(format!("{}: no `// run` directive", path.display())),
            Ok(_) => {}
            Err(problem) => failures.push(format!("{}:\n{problem}", path.display())),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
