//! `policyc run` / `policyc batch` check the policy's skills and conditions against what the
//! world implements before the first tick: one test per kind of mismatch (unknown skill, wrong
//! arity, wrong argument kind, unknown condition), all of them listed at once, every
//! `--message-format`, and the paper's parameterless Search accepted by the lab.

mod common;
use common::{policyc, stderr, stdout};
use std::path::PathBuf;

/// Write `source` to a fresh temporary directory; returns (dir, file).
fn policy_file(name: &str, source: &str) -> (PathBuf, String) {
    let dir = std::env::temp_dir().join(format!("policyc-binding-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join(format!("{name}.pol"));
    std::fs::write(&file, source).expect("policy written");
    (dir, file.display().to_string())
}

/// A self-contained fetch domain the lab implements exactly, with `{pick}` as Pick's
/// declaration and `{extra}` appended (entities, tasks).
fn domain(pick: &str, extra: &str) -> String {
    format!(
        "type Location\ntype Object: Location\n\
         condition RobotAt(target: Location) exclusive\ncondition InHand(o: Object)\n\
         condition ObjectAt(o: Object, at: Location)\n\
         skill MoveTo(target: Location) {{ post RobotAt(target) }}\n\
         {pick}\n\
         {PLACE}\n\
         {extra}"
    )
}

const PLACE: &str =
    "skill Place(o: Object, at: Location) { pre InHand(o), RobotAt(at) post ObjectAt(o, at) del InHand(o) }";
/// Place without its location (the one-argument form the lab does not implement).
const PLACE_ONE: &str =
    "skill Place(o: Object) { pre InHand(o), RobotAt(delivery) post ObjectAt(o, delivery) del InHand(o) }";
const PICK: &str = "skill Pick(o: Object) { pre RobotAt(o) post InHand(o) del ObjectAt(o, _) }";
const FETCH: &str =
    "entity cube: Object\nentity delivery: Location\ntask Fetch { goal ObjectAt(cube, delivery) }\n";

/// Run `source` as a BT in the lab with a trace file; assert it was refused before any tick
/// (exit 1, no summary, no trace written) and return (stdout, stderr).
fn refused(name: &str, source: &str, format: &str) -> (String, String) {
    let (dir, file) = policy_file(name, source);
    let trace = dir.join("trace.jsonl");
    let out = policyc(&[
        "run",
        &file,
        "--target",
        "bt",
        "--trace",
        &trace.display().to_string(),
        "--message-format",
        format,
    ]);
    assert_eq!(out.status.code(), Some(1), "{name}: {}{}", stdout(&out), stderr(&out));
    assert!(!trace.exists(), "{name}: nothing ran, so no trace is written");
    assert!(!stdout(&out).contains("ticks"), "{name}: no run summary: {}", stdout(&out));
    let _ = std::fs::remove_dir_all(&dir);
    (stdout(&out), stderr(&out))
}

#[test]
fn the_fetch_domain_of_these_tests_runs_in_the_lab() {
    // Without this, every refusal below could come from a mistake in `domain`.
    let (dir, file) = policy_file("clean", &domain(PICK, FETCH));
    let out = policyc(&["run", &file, "--target", "bt"]);
    assert_eq!(out.status.code(), Some(0), "{}{}", stdout(&out), stderr(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unknown_skill_is_refused_at_its_declaration() {
    let source =
        domain(PICK, "skill Teleport(o: Object, at: Location) { post ObjectAt(o, at) cost 0 }\n") + FETCH;
    let (_, err) = refused("unknown-skill", &source, "human");
    assert!(err.contains("[unimplemented-skill] Error"), "{err}");
    assert!(err.contains("the lab has no implementation of skill `Teleport`"), "{err}");
    assert!(
        err.contains("`Pick(o: Object)`") && err.contains("`Search`"),
        "the note lists the lab's skills: {err}"
    );
    assert!(err.contains("Help: use one of the skills the lab implements"), "{err}");
}

#[test]
fn a_wrong_arity_shows_the_labs_signature_and_the_policys() {
    let (_, err) = refused("arity", &(domain(PICK, "") + FETCH).replace(PLACE, PLACE_ONE), "short");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "exactly one mismatch: {err}");
    assert!(lines[0].contains(":8:7: error[implementation-arity-mismatch]"), "{err}");
    assert!(
        lines[0].contains(
            "the lab's `Place` takes (o: Object, at: Location); this policy declares `Place(o: Object)`"
        ),
        "{err}"
    );
}

#[test]
fn a_parameter_type_that_is_not_the_labs_kind_is_refused() {
    let pick = "skill Pick(o: Location) { pre RobotAt(o) post InHand(o) }";
    // InHand(o) needs an Object argument, so keep the model well typed: InHand over Location.
    let source = domain(pick, FETCH).replace("condition InHand(o: Object)", "condition InHand(o: Location)");
    let (_, err) = refused("kind", &source, "human");
    assert!(err.contains("[implementation-kind-mismatch] Error"), "{err}");
    assert!(
        err.contains("the lab's `Pick` takes (o: Object); this policy declares `Pick(o: Location)`"),
        "{err}"
    );
    assert!(
        err.contains("the lab's `InHand` takes (o: Object); this policy declares `InHand(o: Location)`"),
        "{err}"
    );
    assert!(err.contains("`Location` is not `Object` or a subtype of it"), "{err}");
}

#[test]
fn an_entity_the_lab_binds_to_the_wrong_kind_of_object_is_refused() {
    // `fetch_table1` is declared an Object, so the model is well typed, but it names a table.
    let source = domain(
        PICK,
        "entity fetch_table1: Object\nentity delivery: Location\ntask Fetch { goal ObjectAt(fetch_table1, delivery) }\n",
    );
    let (_, err) = refused("entity-kind", &source, "short");
    assert!(err.contains("error[implementation-kind-mismatch]"), "{err}");
    assert!(
        err.contains("`fetch_table1` cannot be the `o: Object` of the lab's `Pick`: `fetch_table1` is a fetch table of the lab, not a cube")
            || err.contains("`fetch_table1` cannot be the `o: Object` of the lab's `Place`")
            || err.contains("`fetch_table1` cannot be the `o: Object` of the lab's `ObjectAt`"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "one entity, one kind: reported once: {err}");
}

#[test]
fn an_unknown_condition_is_refused_at_its_declaration() {
    let source = domain(PICK, FETCH)
        .replace("condition InHand(o: Object)", "condition Holding(o: Object)")
        .replace("InHand(o)", "Holding(o)");
    let (_, err) = refused("unknown-condition", &source, "human");
    assert!(err.contains("[unimplemented-condition] Error"), "{err}");
    assert!(err.contains("the lab has no implementation of condition `Holding`"), "{err}");
}

#[test]
fn every_mismatch_is_listed_at_once_in_json() {
    let source = domain(PICK, "condition GripperOpen\nskill OpenGripper { post GripperOpen }\n")
        .replace(PLACE, PLACE_ONE)
        .replace("pre InHand(o), RobotAt(delivery)", "pre GripperOpen, InHand(o), RobotAt(delivery)")
        + "entity fetch_table1: Object\nentity delivery: Location\ntask Fetch { goal ObjectAt(fetch_table1, delivery) }\n";
    let (out, _) = refused("all", &source, "json");
    let records: serde_json::Value = serde_json::from_str(&out).expect("one JSON document on stdout");
    let mut codes: Vec<String> = records
        .as_array()
        .expect("an array of diagnostics")
        .iter()
        .filter(|r| r["severity"] == "error")
        .map(|r| r["code"].as_str().unwrap_or_default().to_string())
        .collect();
    codes.sort();
    assert_eq!(
        codes,
        [
            "implementation-arity-mismatch", // Place
            "implementation-kind-mismatch",  // fetch_table1 as Pick's / ObjectAt's object
            "unimplemented-condition",       // GripperOpen
            "unimplemented-skill",           // OpenGripper
        ],
        "{out}"
    );
}

#[test]
fn batch_refuses_a_mismatch_once_before_any_episode() {
    let (dir, file) = policy_file("batch", &(domain(PICK, "") + FETCH).replace(PLACE, PLACE_ONE));
    let out =
        policyc(&["batch", &file, "--targets", "bt,fsm", "--episodes", "3", "--message-format", "short"]);
    assert_eq!(out.status.code(), Some(1), "{}{}", stdout(&out), stderr(&out));
    assert_eq!(stderr(&out).matches("error[implementation-arity-mismatch]").count(), 1, "{}", stderr(&out));
    assert!(!stdout(&out).contains("episodes"), "no episode ran: {}", stdout(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_symbolic_world_implements_exactly_what_the_policy_declares() {
    let (dir, file) = policy_file("symbolic", &(domain(PICK, "") + FETCH).replace(PLACE, PLACE_ONE));
    let out = policyc(&["run", &file, "--target", "bt", "--world", "symbolic"]);
    assert_eq!(out.status.code(), Some(0), "{}{}", stdout(&out), stderr(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_papers_search_is_bound_in_the_lab() {
    // The reproducer of issue #11: this used to run to the tick limit with every Search failing.
    let source = "type Object\ncondition Found\nskill Search { post Found }\n\
                  entity cube1, cube2, cube3, cube4, cube5: Object\ntask Look { goal Found }\n";
    let (dir, file) = policy_file("search", source);
    let out = policyc(&["run", &file, "--target", "bt", "--max-time", "300"]);
    assert_eq!(out.status.code(), Some(0), "{}{}", stdout(&out), stderr(&out));
    let _ = std::fs::remove_dir_all(&dir);
}
