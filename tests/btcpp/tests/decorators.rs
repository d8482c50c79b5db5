//! A policy with `retry`/`backoff`/`timeout` (README "Retry, backoff, timeout") in the real
//! BehaviorTree.CPP 4.10: its XML loads as policyc built it (RetryUntilSuccessful, Timeout, the
//! backoff's Delay), and ticking it against a world where MoveTo always fails starts MoveTo
//! exactly 1 + N times, spaced by the backoff in wall time, before the root fails.

mod common;

use std::time::{Duration, Instant};

use common::expected_outline;
use policyc_btcpp::model_world::ModelWorld;
use policyc_btcpp::{check, run_with, skip_without_btcpp, RunOptions, Status, StopWhen};

const POLICY: &str = "type Location\ntype Object: Location\n\
    condition RobotAt(target: Location) exclusive\ncondition InHand(o: Object)\n\
    entity cube: Object\n\
    skill MoveTo(target: Location) {\n    post RobotAt(target)\n    retry 2\n    backoff 30ms\n    timeout 2s\n}\n\
    skill Pick(o: Object) {\n    pre  RobotAt(o)\n    post InHand(o)\n}\n\
    task Grab {\n    goal InHand(cube)\n}\n";

#[test]
fn a_decorated_policy_loads_and_gives_up_after_its_attempts_in_btcpp() {
    if skip_without_btcpp("a_decorated_policy_loads_and_gives_up_after_its_attempts_in_btcpp") {
        return;
    }
    let analysis = policyc_sema::analyze("grab.pol", POLICY, &policyc_sema::Stdlib, Default::default());
    assert!(!analysis.has_errors(), "{:?}", analysis.diagnostics);
    let model = &analysis.model;
    let bt = analysis.bts[0].as_ref().expect("a BT");
    let xml = policyc_ir::emit::bt::btcpp(model, &[bt], &bt.task);
    let outline = check(&xml).unwrap_or_else(|err| panic!("BT.CPP refused the XML: {err}\n{xml}"));
    let (nodes, text) = expected_outline(model, bt);
    assert_eq!((outline.nodes, outline.text.clone()), (nodes, text));
    assert!(outline.text.contains("RetryUntilSuccessful num_attempts=3"), "{}", outline.text);

    // MoveTo fails every call (after one tick); ticks 5 ms apart in wall time.
    let mut world = ModelWorld::new(model, 1).fail_next("MoveTo(cube)", 100);
    let options = RunOptions {
        max_ticks: 2_000,
        tick_interval: Some(Duration::from_millis(5)),
        stop_when: StopWhen::Completed,
    };
    let begun = Instant::now();
    let log = run_with(&xml, &mut world, &options).expect("runs");
    let elapsed = begun.elapsed();
    assert_eq!(log.starts(), ["MoveTo(cube)", "MoveTo(cube)", "MoveTo(cube)"], "1 + retry 2 attempts");
    assert_eq!(log.statuses.last(), Some(&Status::Failure), "the root fails once the attempts are used");
    // BT.CPP waits the backoff after each failed attempt, the last one too (README).
    assert!(elapsed >= Duration::from_millis(90), "three backoffs of 30 ms; ended after {elapsed:?}");
}
