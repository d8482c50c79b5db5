//! `policyc compile --emit py-trees`: the py_trees module of the BT target, written to stdout
//! or `-o`, of the task `--task` selects; refused for the FSM targets. (The module itself is
//! built and ticked in the real py_trees by the tests of `tests/pytrees`.)

mod common;
use common::{policyc, stderr, stdout};

#[test]
fn the_baseline_as_a_py_trees_module() {
    let out = policyc(&["compile", "examples/fetch.pol", "--target", "bt", "--emit", "py-trees"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let module = stdout(&out);
    assert!(
        module.starts_with("\"\"\"Task `Fetch` of a policyc policy as a py_trees behaviour tree.\n"),
        "{module}"
    );
    for needle in [
        "\nimport py_trees\n",
        "\nTASK = \"Fetch\"\n",
        "\nSKILLS = {\n    \"MoveTo\": (\"target\",),\n    \"Pick\": (\"o\",),\n    \"Place\": (\"o\", \"at\"),\n}\n",
        "\ndef create_tree(skills, conditions):\n",
        "py_trees.composites.Selector(name=label, memory=False, children=below)",
        "py_trees.composites.Sequence(name=label, memory=False, children=below)",
        "return py_trees.trees.BehaviourTree(nodes[0])",
    ] {
        assert!(module.contains(needle), "missing {needle:?} in\n{module}");
    }
    // The tree: policyc's BT (`--emit text`) one node per line, in pre-order.
    let tree = "\
TREE = (
    (-1, \"fallback\", \"Fallback\"),
        (0, \"condition\", \"ObjectAt(cube, delivery)\", \"ObjectAt\", (\"cube\", \"delivery\")),
        (0, \"sequence\", \"Sequence\"),
            (2, \"fallback\", \"Fallback\"),
                (3, \"condition\", \"InHand(cube)\", \"InHand\", (\"cube\",)),
                (3, \"sequence\", \"Sequence\"),
                    (5, \"fallback\", \"Fallback\"),
                        (6, \"condition\", \"RobotAt(cube)\", \"RobotAt\", (\"cube\",)),
                        (6, \"action\", \"MoveTo(cube)\", \"MoveTo\", (\"cube\",)),
                    (5, \"action\", \"Pick(cube)\", \"Pick\", (\"cube\",)),
            (2, \"fallback\", \"Fallback\"),
                (10, \"condition\", \"RobotAt(delivery)\", \"RobotAt\", (\"delivery\",)),
                (10, \"action\", \"MoveTo(delivery)\", \"MoveTo\", (\"delivery\",)),
            (2, \"action\", \"Place(cube, delivery)\", \"Place\", (\"cube\", \"delivery\")),
)
";
    assert!(module.contains(tree), "{module}");
    // The same bytes every time.
    let again = policyc(&["compile", "examples/fetch.pol", "--target", "bt", "--emit", "py-trees"]);
    assert_eq!(stdout(&again), module);
}

#[test]
fn decorators_become_retry_and_timeout_lines_above_the_action() {
    let out =
        policyc(&["compile", "examples/decorators/fetch_retry.pol", "--target", "bt", "--emit", "py-trees"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let module = stdout(&out);
    let lines = "\
                        (6, \"retry\", \"Retry(2, backoff 1s)\", 2, 1.0, \"Backoff(1s)\"),
                            (8, \"timeout\", \"Timeout(60s)\", 60.0),
                                (9, \"action\", \"MoveTo(cube)\", \"MoveTo\", (\"cube\",)),
";
    assert!(module.contains(lines), "{module}");
    assert!(module.contains("    MoveTo(target)  (retry 2, backoff 1s, timeout 60s)\n"), "{module}");
}

#[test]
fn the_task_flag_picks_the_tree_and_the_file_gets_it() {
    let dir = common::fresh_dir("py-trees", "task");
    let file = dir.join("policy.pol");
    std::fs::write(
        &file,
        "use moma\nentity cube: Object\nentity delivery: Location\n\
         task Fetch { goal ObjectAt(cube, delivery) }\ntask Hold { goal InHand(cube) }\n",
    )
    .expect("write");
    let module = dir.join("hold.py");
    let out = policyc(&[
        "compile",
        &file.display().to_string(),
        "--target",
        "bt",
        "--emit",
        "py-trees",
        "--task",
        "Hold",
        "-o",
        &module.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(stdout(&out), "", "with -o nothing goes to stdout");
    let text = std::fs::read_to_string(&module).expect("written");
    assert!(text.contains("\nTASK = \"Hold\"\n"), "{text}");
    assert!(!text.contains("\"Place\""), "only the Hold tree's skills: {text}");
}

#[test]
fn py_trees_is_refused_for_the_fsm_targets() {
    for target in ["fsm", "seq-fsm", "hfsm"] {
        let out = policyc(&["compile", "examples/fetch.pol", "--target", target, "--emit", "py-trees"]);
        assert_eq!(out.status.code(), Some(2), "{target}: a usage error");
        assert_eq!(stdout(&out), "");
        assert!(
            stderr(&out).contains(&format!("`--emit py-trees` is not available for `--target {target}`")),
            "{target}: {}",
            stderr(&out)
        );
    }
}
