//! `retry`/`backoff`/`timeout` from the command line, in the lab: the README's example of a
//! navigation that gives up (`examples/decorators/fetch_retry.pol` under a way that stays
//! blocked) ends with `failure`, the reason and exit 3 on bt, fsm and hfsm; without the clauses
//! the same policy behaves as before.

mod common;
use common::{fresh_dir, policyc, stdout};

const POLICY: &str = "examples/decorators/fetch_retry.pol";
const BLOCKED: &str = "examples/decorators/nav_blocked_long.toml";

/// `MoveTo(cube): 3 started, …` → 3.
fn starts_of(out: &str, action: &str) -> u64 {
    let line = out
        .lines()
        .find(|line| line.trim_start().starts_with(&format!("{action}:")))
        .unwrap_or_else(|| panic!("no line for {action} in\n{out}"));
    let after = line.split_once(": ").map(|(_, rest)| rest).unwrap_or("");
    after.split_whitespace().next().and_then(|n| n.parse().ok()).unwrap_or_else(|| panic!("{line}"))
}

#[test]
fn a_navigation_that_gives_up_ends_the_run_with_failure_on_every_reactive_target() {
    for target in ["bt", "fsm", "hfsm"] {
        let out = policyc(&["run", POLICY, "--target", target, "--scenario", BLOCKED]);
        let text = stdout(&out);
        assert_eq!(out.status.code(), Some(3), "{target}: {text}");
        assert!(
            text.starts_with(
                "outcome: failure — MoveTo(cube) failed all 3 attempts (retry 2); last failure: path blocked"
            ),
            "{target}: {text}"
        );
        assert_eq!(starts_of(&text, "MoveTo(cube)"), 3, "{target}: {text}");
        assert!(!text.contains("Pick(cube)"), "{target}: nothing else ran: {text}");
    }
}

#[test]
fn the_same_policy_without_the_clauses_runs_as_before() {
    let dir = fresh_dir("decorators", "plain");
    let source = std::fs::read_to_string(common::root().join(POLICY)).expect("example");
    let decorator =
        |line: &&str| ["retry", "backoff", "timeout"].iter().any(|k| line.trim_start().starts_with(k));
    let plain: String = source.lines().filter(|line| !decorator(line)).collect::<Vec<_>>().join("\n");
    assert_eq!(source.lines().count() - plain.lines().count(), 3, "the three clauses are gone");
    let path = dir.join("fetch_plain.pol");
    std::fs::write(&path, plain).expect("write");
    let path = path.to_string_lossy().into_owned();
    for target in ["bt", "fsm", "hfsm"] {
        // The stdlib's fetch under the same scenario is what "as before" means.
        let before =
            stdout(&policyc(&["run", "examples/fetch.pol", "--target", target, "--scenario", BLOCKED]));
        let out = policyc(&["run", &path, "--target", target, "--scenario", BLOCKED]);
        let text = stdout(&out);
        assert_eq!(out.status.code(), Some(0), "{target}: {text}");
        assert!(text.starts_with("outcome: success"), "{target}: {text}");
        assert!(starts_of(&text, "MoveTo(cube)") > 3, "{target}: restarted until the obstacle left: {text}");
        assert_eq!(starts_of(&text, "MoveTo(cube)"), starts_of(&before, "MoveTo(cube)"), "{target}");
        let outcome_line = |t: &str| t.lines().take(2).collect::<Vec<_>>().join("\n");
        assert_eq!(
            outcome_line(&text),
            outcome_line(&before),
            "{target}: same outcome and time as fetch.pol"
        );
    }
}

#[test]
fn the_trace_shows_each_retry_and_the_give_up() {
    let dir = fresh_dir("decorators", "trace");
    let trace = dir.join("run.jsonl");
    let trace_arg = trace.to_string_lossy().into_owned();
    let out = policyc(&["run", POLICY, "--target", "bt", "--scenario", BLOCKED, "--trace", &trace_arg]);
    assert_eq!(out.status.code(), Some(3));
    let text = std::fs::read_to_string(&trace).expect("trace");
    let retries: Vec<&str> = text.lines().filter(|line| line.contains("\"event\":\"retry\"")).collect();
    assert_eq!(retries.len(), 2, "{retries:?}");
    assert!(retries[0].contains("\"attempt\":2") && retries[0].contains("\"attempts\":3"), "{}", retries[0]);
    assert!(retries[0].contains("\"wait\":1.0"), "{}", retries[0]);
    let give_up: Vec<&str> = text.lines().filter(|line| line.contains("\"event\":\"give_up\"")).collect();
    assert_eq!(give_up.len(), 1);
    assert!(give_up[0].contains("path blocked"), "{}", give_up[0]);
}

#[test]
fn verify_covers_the_give_ups() {
    let out = policyc(&["verify", POLICY]);
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(0), "{text}");
    // 4 conditions and 2 ground MoveTo actions that can give up.
    assert!(text.contains("on all 64 valuations of 4 conditions and 2 skills that can give up"), "{text}");
}
