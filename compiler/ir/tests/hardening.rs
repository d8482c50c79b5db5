//! Lowering bugs found by fuzzing (issue 13), as hand-built models of the reproducers in
//! `tests/suite/lower/` (the end-to-end versions, through the front end and the runtime, are
//! in policyc-tests): an alternative the SELECTOR could not reach, an `always` goal deleted by
//! the last step, and FSM text / `verify` growing as O(n³) in the `always` goals.

mod common;

use common::{backchain, many_always, Case, Domain};
use policyc_ir::analysis::verify::{VerifyOptions, VerifyReport};
use policyc_ir::emit::fsm::{fsm_json, fsm_scxml, fsm_text};
use policyc_ir::fsm::{GuardRole, StateKind, Trigger};
use policyc_ir::lower::lower_fsm;
use policyc_ir::model::GoalKind;

/// `policyc verify` (on the runtime's executors).
fn verify(bt: &policyc_ir::bt::Bt, model: &policyc_ir::model::Model, options: VerifyOptions) -> VerifyReport {
    policyc_runtime::verify(policyc_ir::Compiled::new(model, bt), options).expect("the check's world binds")
}

/// alt_unreached.pol: `A` (pre P) and `B` (pre Q) both achieve G; no skill achieves P or Q.
fn alt_unreached() -> Case {
    let mut d = Domain::new();
    d.condition("G", &[], false).condition("P", &[], false).condition("Q", &[], false);
    d.skill("A", &[], &[("P", &[])], &[("G", &[])], &[], 1.0);
    d.skill("B", &[], &[("Q", &[])], &[("G", &[])], &[], 1.0);
    let goal = d.atom("G", &[]);
    let bt = backchain(&d.model, "T", &[(GoalKind::Achieve, goal)]);
    Case { name: "alt_unreached", model: d.model, bt }
}

/// always_deleted.pol: `goal Done` (Work, which deletes Ok), then `always Ok` (Fix).
fn always_deleted() -> Case {
    let mut d = Domain::new();
    d.condition("Done", &[], false).condition("Ok", &[], false);
    d.skill("Work", &[], &[], &[("Done", &[])], &[("Ok", &[])], 1.0);
    d.skill("Fix", &[], &[], &[("Ok", &[])], &[], 1.0);
    let (done, ok) = (d.atom("Done", &[]), d.atom("Ok", &[]));
    let bt = backchain(&d.model, "T", &[(GoalKind::Achieve, done), (GoalKind::Always, ok)]);
    Case { name: "always_deleted", model: d.model, bt }
}

#[test]
fn every_alternative_the_bt_can_tick_is_a_selector_choice() {
    let case = alt_unreached();
    let fsm = lower_fsm(&case.bt, &case.model);
    let selector = fsm.maybe_selector().expect("selector");
    let b = fsm.maybe_state_named("B").expect("state B");
    assert!(matches!(fsm.state(b).kind, StateKind::Alternative { .. }));
    assert!(
        fsm.outgoing(selector)
            .any(|t| t.target == b && matches!(t.trigger, Trigger::Guard { role: GuardRole::Select, .. })),
        "{}",
        fsm_text(&fsm, &case.model)
    );
    let report = verify(&case.bt, &case.model, VerifyOptions::default());
    assert_eq!(report.counterexample, None);
    assert!(report.exhaustive);
}

#[test]
fn an_alternative_the_bt_never_reaches_gets_no_selector_transition() {
    // safe_move: SafeMoveTo has MoveTo's pre-conditions, so the BT never ticks it on a
    // memoryless tick and the paper's FSM (7 states, 21 transitions) is unchanged.
    let case = common::fetch_case(common::Step::SafeMove);
    let fsm = lower_fsm(&case.bt, &case.model);
    assert_eq!((fsm.states.len(), fsm.transitions.len()), (7, 21));
}

#[test]
fn a_last_step_that_deletes_an_always_goal_goes_back_to_selector() {
    let case = always_deleted();
    let fsm = lower_fsm(&case.bt, &case.model);
    let work = fsm.maybe_state_named("Work").expect("state Work");
    let selector = fsm.maybe_selector().expect("selector");
    assert_eq!(
        fsm.maybe_next_on_outcome(work, policyc_ir::fsm::Outcome::Success),
        Some(selector),
        "{}",
        fsm_text(&fsm, &case.model)
    );
    assert_eq!(verify(&case.bt, &case.model, VerifyOptions::default()).counterexample, None);
}

#[test]
fn a_last_step_that_keeps_the_always_goals_still_ends_the_task() {
    let case = common::fetch_case(common::Step::Recharge);
    let fsm = lower_fsm(&case.bt, &case.model);
    let last = fsm.plan.steps.len() - 1;
    let step = fsm
        .state_ids()
        .find(|&id| matches!(fsm.state(id).kind, StateKind::Step { index, .. } if index == last))
        .expect("last step");
    let success = fsm.maybe_success().expect("success");
    assert_eq!(fsm.maybe_next_on_outcome(step, policyc_ir::fsm::Outcome::Success), Some(success));
}

#[test]
fn fsm_text_grows_with_the_transitions_not_cubically() {
    // One line per transition (n²/2 preemptions) plus one definition per shared formula:
    // doubling the goals at most quadruples the text (printed in full it grew 8×).
    let sizes: Vec<usize> = [100, 200]
        .into_iter()
        .map(|n| {
            let case = many_always(n);
            let fsm = lower_fsm(&case.bt, &case.model);
            fsm_text(&fsm, &case.model).len()
        })
        .collect();
    assert!(sizes[1] < sizes[0] * 9 / 2, "{sizes:?}");
    assert!(sizes[1] < 2_000_000, "{sizes:?}");
}

#[test]
fn large_guards_print_as_references_to_shared_definitions() {
    let case = many_always(60);
    let fsm = lower_fsm(&case.bt, &case.model);
    let text = fsm_text(&fsm, &case.model);
    let definitions =
        text.split("\nguards (shared sub-formulas of the guards above)\n").nth(1).expect("guards");
    // Each referenced name is defined exactly once, and every definition is short.
    for line in definitions.lines() {
        let (name, body) = line.trim().split_once(" = ").expect("definition");
        assert!(name.starts_with('g'), "{line}");
        assert!(body.split(" and ").count() <= 2 * 24 + 1, "{line}");
        assert_eq!(text.matches(&format!("\n  {name} = ")).count(), 1, "{name}");
    }
    // The same references in JSON and SCXML (as ECMAScript functions).
    let json = fsm_json(&fsm, &case.model);
    assert!(json["guards"].as_object().is_some_and(|g| !g.is_empty()));
    let scxml = fsm_scxml(&fsm, &case.model);
    assert!(scxml.contains("<script>") && scxml.contains("function g"), "{}", &scxml[..2000]);
    // A small FSM prints exactly as before: no definitions.
    let small = many_always(3);
    let fsm = lower_fsm(&small.bt, &small.model);
    assert!(!fsm_text(&fsm, &small.model).contains("guards ("));
    assert!(fsm_json(&fsm, &small.model).get("guards").is_none());
}

#[test]
fn verify_of_many_always_goals_passes() {
    let case = many_always(100);
    let options = VerifyOptions { samples: 256, ..VerifyOptions::default() };
    let report = verify(&case.bt, &case.model, options);
    assert_eq!(report.counterexample.map(|c| c.describe(&case.bt, &case.model)), None);
}
