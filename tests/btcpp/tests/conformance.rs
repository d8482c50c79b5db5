//! Conformance of BT.CPP 4.10 with policyc's runtime: every example's XML ticked in the real
//! BehaviorTree.CPP against a symbolic world of the policy's model
//! (`policyc_btcpp::model_world`) starts the same skills, with the same arguments, at the same
//! ticks as policyc's own BT executor on its symbolic world, ends in the same tick, and
//! halts what policyc cancels. Both worlds follow one rule (declared effects after a duration,
//! a call with unmet pre-conditions fails at once), with the same durations: every skill 2
//! ticks, and the defaults of `policyc run --world symbolic`.
//!
//! The one difference allowed, and counted: within a tick, BT.CPP starts the action that
//! becomes RUNNING before it halts the one that was running (its reactive nodes tick the child
//! first, then halt the others), where policyc cancels first (at most one skill runs at any
//! instant). See `common::halts_before_starts`.

mod common;

use common::*;
use policyc_btcpp::skip_without_btcpp;

/// The two duration schemes both worlds are built with.
fn schemes(example: &Example) -> [(&'static str, Durations); 2] {
    [
        ("every skill 2 ticks", uniform_durations(example.model(), 2)),
        ("policyc's default durations", policyc_default_durations(example.model())),
    ]
}

/// Compare every example under `fail_of(example)`, print a table, and list every mismatch.
fn compare_all(what: &str, fail_of: impl Fn(&Example) -> Option<String>) {
    let mut mismatches = Vec::new();
    let mut compared = 0;
    println!("{what}: example, durations, failing action, skills started, ticks, start-before-halt");
    for example in examples() {
        let fail = fail_of(&example);
        for (scheme, durations) in schemes(&example) {
            match compare(&example, &Script::new(durations).failing(fail.as_deref())) {
                Ok(found) => {
                    compared += 1;
                    println!(
                        "  {:<36} {:<28} {:<18} {:>3} {:>4} {:>2}",
                        example.file,
                        scheme,
                        fail.as_deref().unwrap_or("-"),
                        found.starts,
                        found.ticks,
                        found.start_before_halt
                    );
                }
                Err(error) => mismatches.push(format!("{} ({scheme}, fail {fail:?}): {error}", example.file)),
            }
        }
    }
    assert!(mismatches.is_empty(), "{what}: BT.CPP and policyc differ:\n\n{}", mismatches.join("\n\n"));
    assert!(compared >= 20, "{what}: only {compared} comparisons");
}

#[test]
fn the_nominal_run_of_every_example_starts_the_same_skills_in_btcpp() {
    if skip_without_btcpp("the_nominal_run_of_every_example_starts_the_same_skills_in_btcpp") {
        return;
    }
    compare_all("nominal", |_| None);
}

/// The first MoveTo of the nominal run (or its first skill, for a policy without MoveTo).
fn first_move(example: &Example) -> Option<String> {
    let nominal = run_policyc(example, &uniform_durations(example.model(), 2), None);
    let starts = nominal.starts();
    starts.iter().find(|label| label.starts_with("MoveTo(")).or(starts.first()).cloned()
}

#[test]
fn when_the_first_move_fails_once_every_example_starts_the_same_skills_in_btcpp() {
    if skip_without_btcpp("when_the_first_move_fails_once_every_example_starts_the_same_skills_in_btcpp") {
        return;
    }
    compare_all("first MoveTo fails once", first_move);
}
