//! Conformance of py_trees 2.x with policyc's runtime: every example's `--emit py-trees` module
//! (`examples/*.pol` and `examples/decorators/*.pol`), ticked in the real py_trees against a
//! symbolic world of the policy's model (`driver.py`), starts the same skills, with the same
//! arguments, at the same ticks as policyc's own BT executor on its symbolic world, ends in the
//! same tick, and halts what policyc cancels. Both worlds follow one rule (declared effects after
//! a duration, a call with unmet pre-conditions fails at once, world time one second per tick),
//! with the same durations: every skill 2 ticks, and the defaults of `policyc run --world
//! symbolic`; nominal, and with the first MoveTo failing once.
//!
//! The one difference allowed, and counted: within a tick, py_trees starts the action that
//! becomes RUNNING before it stops the one that was running (its composites tick the child
//! first, then stop the others), where policyc cancels first (at most one skill runs at any
//! instant). See `common::halts_before_starts`.

mod common;

use common::*;
use policyc_pytrees::{PyRun, Stop};

/// What one comparison found.
struct Compared {
    starts: usize,
    ticks: u64,
    /// Halts py_trees made after the start that replaced the halted action.
    start_before_halt: usize,
}

/// policyc's run and py_trees' run of one example; `Err` says exactly how they differ.
fn compare(example: &Example, policyc: &PolicycRun, py: &PyRun) -> Result<Compared, String> {
    if !example.chatters() && !policyc.succeeded() {
        return Err(format!("policyc's own run did not succeed: {:?}: {}", policyc.outcome, policyc.reason));
    }
    if starts(&py.events) != starts(&policyc.events) {
        return Err(format!(
            "different skills started\npolicyc:  {:?}\npy_trees: {:?}",
            starts(&policyc.events),
            starts(&py.events)
        ));
    }
    if timed_starts(&py.events) != timed_starts(&policyc.events) {
        return Err(format!(
            "the same skills started at different ticks\npolicyc:  {:?}\npy_trees: {:?}",
            timed_starts(&policyc.events),
            timed_starts(&py.events)
        ));
    }
    let (normalized, moved) = halts_before_starts(py);
    if let Some(difference) = first_difference(&policyc.events, &normalized) {
        return Err(format!(
            "different action events (py_trees' halts moved before its starts): {difference}"
        ));
    }
    if moved != py.overlaps.len() {
        return Err(format!(
            "{moved} halts came after a start, but the world saw {} starts while another call ran: {:?}",
            py.overlaps.len(),
            py.overlaps
        ));
    }
    let ticks = py.statuses.len() as u64;
    let succeeded = py.statuses.last().is_some_and(|status| status == "SUCCESS");
    if policyc.succeeded() && (!succeeded || ticks != policyc.ticks) {
        return Err(format!(
            "policyc's root succeeded at tick {}, py_trees' run ended after {ticks} ticks with success = {succeeded}",
            policyc.ticks
        ));
    }
    if !policyc.succeeded() && ticks != policyc.ticks {
        return Err(format!("policyc ran {} ticks ({:?}), py_trees {ticks}", policyc.ticks, policyc.outcome));
    }
    Ok(Compared { starts: starts(&policyc.events).len(), ticks: policyc.ticks, start_before_halt: moved })
}

/// The two duration schemes both worlds are built with.
fn schemes(example: &Example) -> [(&'static str, Durations); 2] {
    [
        ("every skill 2 ticks", uniform_durations(example.model(), 2)),
        ("policyc's default durations", policyc_default_durations(example.model())),
    ]
}

/// Compare every example under `fail_of(example)` in one driver run, print a table, and list
/// every mismatch.
fn compare_all(test: &str, what: &str, fail_of: impl Fn(&Example) -> Option<Fail>) {
    let Some(env) = py_trees(test) else { return };
    let examples = examples();
    let mut cases = Vec::new();
    let mut requests = Vec::new();
    for example in &examples {
        let module = env.write_module(&example.module_name(), &example.module());
        let fail = fail_of(example);
        for (scheme, durations) in schemes(example) {
            let policyc = run_policyc(example, &durations, fail.as_ref());
            // A run that succeeds gets room to show a later end; one that does not (the
            // chattering example, stopped by policyc's detector) is compared over policyc's ticks.
            let max_ticks = if policyc.succeeded() { policyc.ticks + 100 } else { policyc.ticks };
            requests.push(py_request(
                example,
                module.clone(),
                &durations,
                fail.as_ref(),
                max_ticks,
                Stop::Success,
            ));
            cases.push((example, scheme, fail.clone(), policyc));
        }
    }
    let runs = env.runs(&requests);
    let mut mismatches = Vec::new();
    let mut compared = 0;
    let mut decorated = 0;
    println!(
        "{what} (py_trees {}): example, durations, failing action, skills started, ticks, start-before-halt",
        env.version
    );
    for ((example, scheme, fail, policyc), py) in cases.into_iter().zip(runs) {
        let failing = fail.as_ref().map_or("-", |f| f.action.as_str()).to_string();
        let result = py.and_then(|py| compare(example, &policyc, &py));
        match result {
            Ok(found) => {
                compared += 1;
                if example.file.starts_with("decorators/") {
                    decorated += 1;
                }
                println!(
                    "  {:<36} {:<28} {:<18} {:>3} {:>4} {:>2}",
                    example.file, scheme, failing, found.starts, found.ticks, found.start_before_halt
                );
            }
            Err(error) => mismatches
                .push(format!("{} task {} ({scheme}, fail {failing}): {error}", example.file, example.task)),
        }
    }
    assert!(mismatches.is_empty(), "{what}: py_trees and policyc differ:\n\n{}", mismatches.join("\n\n"));
    assert!(compared >= 24, "{what}: only {compared} comparisons");
    assert!(decorated >= 2, "{what}: examples/decorators was not compared");
}

#[test]
fn the_nominal_run_of_every_example_starts_the_same_skills_in_py_trees() {
    compare_all("the_nominal_run_of_every_example_starts_the_same_skills_in_py_trees", "nominal", |_| None);
}

/// The first MoveTo of the nominal run (or its first skill, for a policy without MoveTo).
fn first_move(example: &Example) -> Option<Fail> {
    let nominal = run_policyc(example, &uniform_durations(example.model(), 2), None);
    let starts = starts(&nominal.events);
    let action = starts.iter().find(|label| label.starts_with("MoveTo(")).or(starts.first()).cloned()?;
    Some(Fail { action, count: 1 })
}

#[test]
fn when_the_first_move_fails_once_every_example_starts_the_same_skills_in_py_trees() {
    compare_all(
        "when_the_first_move_fails_once_every_example_starts_the_same_skills_in_py_trees",
        "first MoveTo fails once",
        first_move,
    );
}
