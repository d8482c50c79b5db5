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

/// What one comparison found.
struct Compared {
    starts: usize,
    ticks: u64,
    /// Halts BT.CPP made after the start that replaced the halted action.
    start_before_halt: usize,
}

/// Run `example` on both executors and compare; `Err` says exactly how they differ.
fn compare(example: &Example, durations: &Durations, fail: Option<&str>) -> Result<Compared, String> {
    let policyc = run_policyc(example, durations, fail);
    let (outcome, reason) = policyc.outcome.clone().expect("policyc runs have an outcome");
    if !example.chatters() && !policyc.succeeded {
        return Err(format!("policyc's own run did not succeed: {outcome:?}: {reason}"));
    }
    // A run that succeeds gets room to show a later end; one that does not (the chattering
    // example, stopped by policyc's detector) is compared over policyc's ticks.
    let max_ticks = if policyc.succeeded { policyc.ticks + 100 } else { policyc.ticks };
    let (btcpp, _log, world) = run_btcpp(example, durations, fail, max_ticks);
    if btcpp.starts() != policyc.starts() {
        return Err(format!(
            "different skills started\npolicyc: {:?}\nBT.CPP:  {:?}",
            policyc.starts(),
            btcpp.starts()
        ));
    }
    if btcpp.timed_starts() != policyc.timed_starts() {
        return Err(format!(
            "the same skills started at different ticks\npolicyc: {:?}\nBT.CPP:  {:?}",
            policyc.timed_starts(),
            btcpp.timed_starts()
        ));
    }
    let (normalized, moved) = halts_before_starts(&btcpp);
    if let Some(difference) = first_difference(&policyc.events, &normalized) {
        return Err(format!(
            "different action events (BT.CPP's halts moved before its starts): {difference}"
        ));
    }
    if moved != world.overlaps().len() {
        return Err(format!(
            "{moved} halts came after a start, but the world saw {} starts while another call ran: {:?}",
            world.overlaps().len(),
            world.overlaps()
        ));
    }
    if policyc.succeeded && (!btcpp.succeeded || btcpp.ticks != policyc.ticks) {
        return Err(format!(
            "policyc's root succeeded at tick {}, BT.CPP's run ended after {} ticks with success = {}",
            policyc.ticks, btcpp.ticks, btcpp.succeeded
        ));
    }
    if !policyc.succeeded && btcpp.ticks != policyc.ticks {
        return Err(format!("policyc ran {} ticks ({outcome:?}), BT.CPP {}", policyc.ticks, btcpp.ticks));
    }
    Ok(Compared { starts: policyc.starts().len(), ticks: policyc.ticks, start_before_halt: moved })
}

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
            match compare(&example, &durations, fail.as_deref()) {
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
