//! Every `--emit py-trees` module is a Python module py_trees builds exactly policyc's tree
//! from — every example, every tree of the UI suite that compiles, and policies whose names are
//! Python keywords, non-ASCII or py_trees' own class names — and `create_tree` refuses factories
//! that break its contract with a clear exception.

mod common;

use std::path::{Path, PathBuf};

use common::*;
use policyc_ir::emit::py_trees::module;
use policyc_pytrees::Stop;
use policyc_sema::{Options, Stdlib};

fn collect_pol_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|err| panic!("{}: {err}", dir.display())) {
        let path = entry.unwrap_or_else(|err| panic!("{}: {err}", dir.display())).path();
        if path.is_dir() {
            collect_pol_files(&path, out);
        } else if path.extension().is_some_and(|ext| ext == "pol") {
            out.push(path);
        }
    }
}

#[test]
fn every_example_builds_in_py_trees_as_policyc_built_it() {
    let Some(env) = py_trees("every_example_builds_in_py_trees_as_policyc_built_it") else { return };
    let examples = examples();
    let paths: Vec<PathBuf> =
        examples.iter().map(|example| env.write_module(&example.module_name(), &example.module())).collect();
    let outlines = env.outlines(&paths);
    for (example, outline) in examples.iter().zip(outlines) {
        let outline =
            outline.unwrap_or_else(|err| panic!("{}: py_trees could not build it:\n{err}", example.file));
        let (text, nodes) = expected_outline(example.model(), example.bt());
        assert_eq!(outline.text, text, "{}: py_trees' tree differs from policyc's", example.file);
        assert_eq!(outline.nodes, nodes, "{}", example.file);
    }
    // The paper's baseline: policyc's 14 nodes, one py_trees behaviour each.
    let fetch = examples.iter().position(|e| e.file == "fetch.pol").expect("examples/fetch.pol");
    assert_eq!(expected_outline(examples[fetch].model(), examples[fetch].bt()).1, 14);
    // The decorated one: each MoveTo under Retry > Attempt > [Backoff, Timeout > MoveTo].
    let retry = examples.iter().find(|e| e.file == "decorators/fetch_retry.pol").expect("fetch_retry.pol");
    let (text, _) = expected_outline(retry.model(), retry.bt());
    assert!(text.contains("Retry(num_failures=3)/RetryWithBackoff Retry(2, backoff 1s)\n"), "{text}");
    assert!(text.contains("Timeout(duration=60.0) Timeout(60s)\n"), "{text}");
}

#[test]
fn every_suite_file_that_compiles_builds_in_py_trees_as_policyc_built_it() {
    let Some(env) = py_trees("every_suite_file_that_compiles_builds_in_py_trees_as_policyc_built_it") else {
        return;
    };
    // tests/suite holds the odd shapes (side effects, unreached achievers, several tasks...).
    let mut files = Vec::new();
    collect_pol_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../suite"), &mut files);
    files.sort();
    let mut trees = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap_or_else(|err| panic!("{}: {err}", path.display()));
        let analysis = policyc_sema::analyze("suite.pol", &text, &Stdlib, Options { allow_chattering: true });
        if analysis.has_errors() {
            continue;
        }
        for (task, bt) in analysis.bts.iter().enumerate() {
            let Some(bt) = bt else { continue };
            let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let file = env.write_module(&format!("suite_{stem}_{task}"), &module(&analysis.model, bt));
            trees.push((
                format!("{} ({})", path.display(), bt.task),
                file,
                expected_outline(&analysis.model, bt),
            ));
        }
    }
    assert!(trees.len() >= 20, "only {} trees of tests/suite compiled", trees.len());
    let paths: Vec<PathBuf> = trees.iter().map(|(_, path, _)| path.clone()).collect();
    for ((what, _, expected), outline) in trees.iter().zip(env.outlines(&paths)) {
        let outline = outline.unwrap_or_else(|err| panic!("{what}: py_trees could not build it:\n{err}"));
        assert_eq!((&outline.text, outline.nodes), (&expected.0, expected.1), "{what}");
    }
}

/// Names Python would misread as code if they were ever written as identifiers, non-ASCII
/// names, py_trees' own class names, and a task named like a skill.
const ODD_NAMES: &str = "\
type class
type Größe: class
entity None: Größe
entity lambda: class
condition def(yield: class) exclusive
condition Timeout(o: Größe)
condition Sequence(o: Größe)
skill import(yield: class) {
    post def(yield)
    retry 1
    backoff 500ms
}
skill Selector(o: Größe) {
    pre  def(o)
    post Timeout(o)
    timeout 2s
}
skill Retry(o: Größe) {
    pre  Timeout(o)
    post Sequence(o)
}
task import {
    goal Sequence(None)
}
";

#[test]
fn names_that_are_python_keywords_or_not_ascii_build_and_run_as_in_policyc() {
    let Some(env) = py_trees("names_that_are_python_keywords_or_not_ascii_build_and_run_as_in_policyc")
    else {
        return;
    };
    let analysis = policyc_sema::analyze("odd.pol", ODD_NAMES, &Stdlib, Options::default());
    let errors: Vec<_> = analysis.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert!(errors.is_empty(), "{errors:#?}");
    let example = Example { file: "odd.pol".to_string(), analysis, task: 0 };
    let text = example.module();
    // The names only ever appear as strings.
    assert!(text.contains("\"import\": (\"yield\",),"), "{text}");
    assert!(text.contains("\"action\", \"import(None)\", \"import\", (\"None\",)"), "{text}");
    assert!(text.contains("\"condition\", \"Timeout(None)\", \"Timeout\", (\"None\",)"), "{text}");
    assert!(text.contains("lambda arg0: MySkill(...)"), "a keyword parameter is not used as a name: {text}");
    let path = env.write_module("odd_names", &text);

    let outline = env.outlines(std::slice::from_ref(&path)).remove(0).unwrap_or_else(|err| panic!("{err}"));
    let (expected, nodes) = expected_outline(example.model(), example.bt());
    assert_eq!((outline.text, outline.nodes), (expected, nodes));

    for fail in [None, Some(Fail { action: "import(None)".to_string(), count: 1 })] {
        let durations = uniform_durations(example.model(), 2);
        let policyc = run_policyc(&example, &durations, fail.as_ref());
        assert!(policyc.succeeded(), "{:?}: {}", policyc.outcome, policyc.reason);
        let request =
            py_request(&example, path.clone(), &durations, fail.as_ref(), policyc.ticks + 50, Stop::Success);
        let py = env.runs(&[request]).remove(0).unwrap_or_else(|err| panic!("{err}"));
        assert_eq!(timed_starts(&py.events), timed_starts(&policyc.events), "fail {fail:?}");
        assert_eq!(py.statuses.len() as u64, policyc.ticks, "fail {fail:?}");
        assert!(py.facts.contains(&"Sequence(None)".to_string()), "{:?}", py.facts);
    }
}

#[test]
fn create_tree_refuses_factories_that_break_its_contract() {
    let Some(env) = py_trees("create_tree_refuses_factories_that_break_its_contract") else { return };
    let examples = examples();
    let fetch = examples.iter().find(|e| e.file == "fetch.pol").expect("examples/fetch.pol");
    let path = env.write_module("contract_fetch", &fetch.module());
    let found = env.contract_errors(&[path]).remove(0).unwrap_or_else(|err| panic!("{err}"));
    let raised = |case: &str| found.get(case).cloned().flatten().unwrap_or_default();
    assert_eq!(found.get("valid"), Some(&None), "valid factories build the tree: {found:?}");
    assert_eq!(
        raised("missing"),
        "ValueError: create_tree: no factory for skill MoveTo(target), skill Pick(o), skill Place(o, at), \
         condition InHand(o), condition ObjectAt(o, at), condition RobotAt(target)"
    );
    assert_eq!(
        raised("not_a_behaviour"),
        "TypeError: create_tree: skills['MoveTo']('cube') returned int, not a py_trees.behaviour.Behaviour"
    );
    assert_eq!(
        raised("not_callable"),
        "TypeError: create_tree: the skill factory for 'MoveTo' is not callable"
    );
    assert_eq!(
        raised("shared"),
        "ValueError: create_tree: skills['Pick'] returned for Pick(cube) a behaviour already in the tree \
         (as MoveTo(cube)): return a new behaviour per call"
    );
}

#[test]
fn the_module_is_the_same_bytes_every_time() {
    // No Python needed: determinism of the emitter, over two separate analyses.
    for (first, second) in examples().iter().zip(examples().iter()) {
        assert_eq!(first.module(), second.module(), "{}", first.file);
    }
}

#[test]
fn the_readme_example_delivers_the_cube() {
    let Some(env) = py_trees("the_readme_example_delivers_the_cube") else { return };
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).expect("README.md");
    let section = readme.split("\n### py_trees\n").nth(1).expect("a `### py_trees` section");
    let code = section
        .split("```python\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("a python block");
    let examples = examples();
    let fetch = examples.iter().find(|e| e.file == "fetch.pol").expect("examples/fetch.pol");
    // As the README's comment says: the module is `fetch_tree.py` beside the script.
    let dir = env.work.join("readme");
    std::fs::create_dir_all(&dir).expect("readme dir");
    std::fs::write(dir.join("fetch_tree.py"), fetch.module()).expect("fetch_tree.py");
    std::fs::write(dir.join("example.py"), code).expect("example.py");
    let out = std::process::Command::new(&env.python)
        .arg("example.py")
        .current_dir(&dir)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}\n{stdout}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("[o] Fallback\n    --> ObjectAt(cube, delivery)\n"), "{stdout}");
    assert!(stdout.contains("--> MoveTo(cube)"), "the behaviours carry policyc's labels: {stdout}");
    assert!(!stdout.contains("cancel"), "nothing is preempted in the nominal run: {stdout}");
    // MoveTo 3 ticks, Pick 2, MoveTo 3, Place 2; each starts in the tick the one before ends.
    assert!(stdout.ends_with("delivered after 7 ticks\n"), "{stdout}");
}
