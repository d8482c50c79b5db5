//! `retry`, `backoff` and `timeout` (README "Retry, backoff, timeout") in the real py_trees, on
//! the world's clock (one second per tick, as policyc's symbolic world): where the mapping
//! (README "py_trees") keeps policyc's semantics, py_trees starts the same skills at the same
//! ticks; where py_trees' own decorators differ, the test pins exactly the documented difference.

mod common;

use common::*;
use policyc_pytrees::{PyRun, PyTrees, Stop, Timed};

/// A policy whose MoveTo has `clauses`.
fn policy(clauses: &str) -> String {
    format!(
        "type Location\ntype Object: Location\n\
         condition RobotAt(target: Location) exclusive\ncondition InHand(o: Object)\n\
         entity cube: Object\n\
         skill MoveTo(target: Location) {{\n    post RobotAt(target)\n{clauses}}}\n\
         skill Pick(o: Object) {{\n    pre  RobotAt(o)\n    post InHand(o)\n}}\n\
         task Grab {{\n    goal InHand(cube)\n}}\n"
    )
}

fn example(clauses: &str) -> Example {
    let analysis =
        policyc_sema::analyze("grab.pol", &policy(clauses), &policyc_sema::Stdlib, Default::default());
    let errors: Vec<_> = analysis.diagnostics.iter().filter(|d| d.is_error()).collect();
    assert!(errors.is_empty(), "{clauses}: {errors:#?}");
    Example { file: "grab.pol".to_string(), analysis, task: 0 }
}

/// One run in py_trees (its own driver run).
fn py_run(
    env: &PyTrees,
    example: &Example,
    name: &str,
    durations: &Durations,
    fail: Option<&Fail>,
    ticks: u64,
    stop: Stop,
) -> PyRun {
    let path = env.write_module(name, &example.module());
    let request = py_request(example, path, durations, fail, ticks, stop);
    env.runs(&[request]).remove(0).unwrap_or_else(|err| panic!("{name}: {err}"))
}

fn during(run: &PyRun) -> Vec<Timed> {
    run.events[..run.during_ticks].to_vec()
}

#[test]
fn retry_and_backoff_start_every_attempt_at_policycs_ticks_and_give_up_as_documented() {
    let Some(env) =
        py_trees("retry_and_backoff_start_every_attempt_at_policycs_ticks_and_give_up_as_documented")
    else {
        return;
    };
    let clauses = [
        "    retry 0\n",
        "    retry 1\n",
        "    retry 2\n",
        "    retry 2\n    backoff 500ms\n",
        "    retry 2\n    backoff 1s\n",
        "    retry 3\n    backoff 3s\n",
        "    retry 1\n    backoff 2s\n    timeout 60s\n",
    ];
    // Every case first, then one driver run for all of them.
    let mut cases = Vec::new();
    let mut requests = Vec::new();
    for (index, clause) in clauses.iter().enumerate() {
        let example = example(clause);
        let path = env.write_module(&format!("grab_{index}"), &example.module());
        for ticks in [1, 2, 5] {
            for count in [1, 2, 100] {
                let what =
                    format!("{} MoveTo {ticks} ticks, failing {count}×", clause.trim().replace('\n', ","));
                let durations = uniform_durations(example.model(), ticks);
                let fail = Fail { action: "MoveTo(cube)".to_string(), count };
                let policyc = run_policyc(&example, &durations, Some(&fail));
                // A run policyc gives up is ticked once more in py_trees.
                let (max_ticks, stop) = if policyc.succeeded() {
                    (policyc.ticks + 50, Stop::Success)
                } else {
                    (policyc.ticks + 1, Stop::Never)
                };
                requests.push(py_request(&example, path.clone(), &durations, Some(&fail), max_ticks, stop));
                cases.push((what, policyc));
            }
        }
    }
    let mut compared = 0;
    let mut gave_up = 0;
    for ((what, policyc), py) in cases.into_iter().zip(env.runs(&requests)) {
        let py = py.unwrap_or_else(|err| panic!("{what}: {err}"));
        if policyc.succeeded() {
            assert_eq!(during(&py), policyc.events, "{what}");
            assert_eq!(py.statuses.len() as u64, policyc.ticks, "{what}: the root succeeds in the same tick");
            assert_eq!(py.statuses.last().map(String::as_str), Some("SUCCESS"), "{what}");
            compared += 1;
            continue;
        }
        // policyc gives up: the root fails through the exhausted retry and the run ends.
        assert_eq!(policyc.outcome, policyc_runtime::Outcome::Failure, "{what}: {}", policyc.reason);
        assert!(policyc.reason.contains("MoveTo(cube) failed"), "{what}: {}", policyc.reason);
        // py_trees fails its root in the same tick, after the same attempts at the same ticks;
        // ticked once more, its Retry starts over (README "py_trees").
        let end = policyc.ticks;
        let before: Vec<Timed> = py.events.iter().filter(|e| e.0 < end).cloned().collect();
        assert_eq!(before, policyc.events, "{what}");
        assert_eq!(py.statuses[end as usize - 1], "FAILURE", "{what}: {:?}", py.statuses);
        let next = py.events.iter().find(|e| e.0 >= end).map(|e| (e.0, e.1.as_str(), e.2.as_str()));
        assert_eq!(
            next,
            Some((end, "start", "MoveTo(cube)")),
            "{what}: py_trees' Retry starts over on the next tick"
        );
        gave_up += 1;
    }
    assert!(compared >= 20 && gave_up >= 20, "{compared} successful and {gave_up} exhausted runs compared");
}

#[test]
fn a_timeout_fires_one_tick_later_in_py_trees_as_documented() {
    let Some(env) = py_trees("a_timeout_fires_one_tick_later_in_py_trees_as_documented") else { return };
    // MoveTo would take 10 ticks; each attempt is cut at 3 s (3 ticks); two attempts in all.
    let example = example("    retry 1\n    timeout 3s\n");
    let durations = uniform_durations(example.model(), 10);
    let policyc = run_policyc(&example, &durations, None);
    let at = |events: &[Timed]| -> Vec<(u64, String)> { events.iter().map(|e| (e.0, e.1.clone())).collect() };
    let pairs = |list: &[(u64, &str)]| -> Vec<(u64, String)> {
        list.iter().map(|(t, k)| (*t, k.to_string())).collect()
    };
    // policyc cancels an attempt in the tick its timeout is reached, before polling it.
    assert_eq!(at(&policyc.events), pairs(&[(0, "start"), (3, "cancel"), (4, "start"), (7, "cancel")]));
    assert_eq!(policyc.ticks, 8);
    // py_trees' Timeout polls the attempt in that tick and fails once the clock is past it.
    let py = py_run(env, &example, "grab_timeout", &durations, None, 100, Stop::Completed);
    assert_eq!(at(&py.events), pairs(&[(0, "start"), (4, "cancel"), (5, "start"), (9, "cancel")]));
    assert_eq!(py.statuses.len(), 10);
    assert_eq!(py.statuses.last().map(String::as_str), Some("FAILURE"));
}
