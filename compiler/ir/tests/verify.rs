//! BT ≡ FSM ≡ HFSM verification (on the runtime's executors, ticking the lowered structures):
//! passes on the paper's tasks, catches a corrupted SELECTOR guard and a corrupted HFSM wire,
//! samples with a seed above the exhaustive limit.

mod common;

use common::{fetch_case, five_cubes_case, Step};
use policyc_ir::analysis::verify::{Checked, Decision, VerifyOptions};
use policyc_ir::fsm::{GuardRole, Trigger};
use policyc_ir::hfsm::{Outcome, WireTarget};
use policyc_ir::lower::{lower_fsm, lower_hfsm};
use policyc_runtime::verify_executors;

fn verify(
    bt: &policyc_ir::bt::Bt,
    model: &policyc_ir::model::Model,
    options: VerifyOptions,
) -> policyc_ir::analysis::verify::VerifyReport {
    policyc_runtime::verify(policyc_ir::Compiled::new(model, bt), options).expect("the check's world binds")
}

#[test]
fn verify_passes_on_the_development_steps() {
    for step in [Step::Baseline, Step::Tuck, Step::SafeMove, Step::Dock, Step::Recharge, Step::RechargeDock] {
        let case = fetch_case(step);
        let report = verify(&case.bt, &case.model, VerifyOptions::default());
        assert_eq!(report.counterexample, None, "{step:?}");
        assert!(report.exhaustive);
        assert_eq!(report.valuations, 1 << (report.conditions + report.give_ups));
    }
    let baseline = fetch_case(Step::Baseline);
    let report = verify(&baseline.bt, &baseline.model, VerifyOptions::default());
    assert_eq!((report.conditions, report.valuations), (4, 16));
}

#[test]
fn a_corrupted_selector_guard_is_caught() {
    let case = fetch_case(Step::Baseline);
    let mut fsm = lower_fsm(&case.bt, &case.model);
    let hfsm = lower_hfsm(&case.bt, &case.model);
    // Drop `not RobotAt(cube)` from the guard of SELECTOR → MoveTo(cube).
    let target = fsm.maybe_state_named("MoveTo(cube)").expect("state");
    let object_at = fsm.guards.atom(&case.bt.goals[0].atom);
    let not_object_at = fsm.guards.not(object_at);
    let in_hand = match &case.bt.nodes[4].kind {
        policyc_ir::bt::NodeKind::Condition(atom) => fsm.guards.atom(atom),
        other => panic!("{other:?}"),
    };
    let not_in_hand = fsm.guards.not(in_hand);
    let weakened = fsm.guards.and(not_object_at, not_in_hand);
    let transition = fsm
        .transitions
        .iter_mut()
        .find(|t| t.target == target && matches!(t.trigger, Trigger::Guard { role: GuardRole::Select, .. }))
        .expect("select transition");
    transition.trigger = Trigger::Guard { guard: weakened, role: GuardRole::Select };

    let report =
        verify_executors(&case.bt, &case.model, &fsm, &hfsm, VerifyOptions::default()).expect("binds");
    let counterexample = report.counterexample.expect("the corrupted guard must be caught");
    assert_eq!(counterexample.target, Checked::Fsm);
    // RobotAt(cube) true, InHand false, ObjectAt false: the BT picks, the FSM moves.
    assert_eq!(counterexample.bt, Decision::Action(policyc_ir::bt::NodeId(9)));
    assert_eq!(counterexample.other, Decision::Action(policyc_ir::bt::NodeId(8)));
    assert_eq!(
        counterexample.describe(&case.bt, &case.model),
        "ObjectAt(cube, delivery)=false, InHand(cube)=false, RobotAt(cube)=true, RobotAt(delivery)=false: \
         bt ticks Pick(cube), fsm ticks MoveTo(cube)"
    );
    assert_eq!(report.valuations, 5, "the first counterexample in enumeration order");
}

#[test]
fn a_corrupted_hfsm_wire_is_caught() {
    let case = fetch_case(Step::Baseline);
    let fsm = lower_fsm(&case.bt, &case.model);
    let mut hfsm = lower_hfsm(&case.bt, &case.model);
    // The root Fallback: make ObjectAt's Success continue to the Sequence instead of exiting.
    for wire in &mut hfsm.containers[0].wiring {
        if wire.child == 0 && wire.outcome == Outcome::Success {
            wire.target = WireTarget::Child(1);
        }
    }
    let report =
        verify_executors(&case.bt, &case.model, &fsm, &hfsm, VerifyOptions::default()).expect("binds");
    let counterexample = report.counterexample.expect("caught");
    assert_eq!(counterexample.target, Checked::Hfsm);
    assert_eq!(counterexample.bt, Decision::Success);
}

#[test]
fn above_the_exhaustive_limit_valuations_are_sampled_with_the_seed() {
    let case = five_cubes_case(5, true);
    let options = VerifyOptions { exhaustive_bits: 8, samples: 3000, seed: 7 };
    let report = verify(&case.bt, &case.model, options);
    assert!(report.conditions > 8);
    assert!(!report.exhaustive);
    assert_eq!((report.valuations, report.seed), (3000, Some(7)));
    assert_eq!(report.counterexample, None);
}
