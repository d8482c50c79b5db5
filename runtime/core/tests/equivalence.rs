//! Trace equivalence, one test per example: BT, fault-tolerant FSM and HFSM start the same
//! skills in the nominal run and whenever one ground action fails once (see
//! `common::check_trace_equivalence` for the one documented difference).

mod common;

use common::*;

macro_rules! per_example {
    ($($test:ident => $file:literal,)*) => {
        $(
            #[test]
            fn $test() {
                for case in example($file) {
                    check_trace_equivalence(&case);
                }
            }
        )*

        /// Every example (but the chattering one, which never reaches its goal) has a test above.
        #[test]
        fn every_example_has_an_equivalence_test() {
            let listed: std::collections::BTreeSet<&str> = [$($file),*].into_iter().collect();
            let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples");
            let files: std::collections::BTreeSet<String> = std::fs::read_dir(dir)
                .expect("examples")
                .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().to_string()))
                .filter(|name| name.ends_with(".pol") && !name.contains("chatter"))
                .collect();
            let listed: std::collections::BTreeSet<String> = listed.into_iter().map(str::to_string).collect();
            assert_eq!(files, listed, "add the new example to per_example! in tests/equivalence.rs");
        }
    };
}

per_example! {
    fetch => "fetch.pol",
    recharge => "recharge.pol",
    recharge_dock => "recharge_dock.pol",
    tuck_arm => "tuck_arm.pol",
    safe_move => "safe_move.pol",
    five_cubes => "five_cubes.pol",
    five_cubes_recharge => "five_cubes_recharge.pol",
    five_cubes_per_object => "five_cubes_per_object.pol",
    five_cubes_recharge_per_object => "five_cubes_recharge_per_object.pol",
    emergency_stop => "emergency_stop.pol",
}

#[test]
fn the_safe_move_example_shows_the_designed_difference() {
    let case = &example("safe_move.pol")[0];
    assert_eq!(case.alternative_of("MoveTo(cube)").as_deref(), Some("SafeMoveTo(cube)"));
    let scenario = "[[event]]\nfail = \"MoveTo(cube)\"\n";
    let config = policyc_runtime::RunConfig::default();
    let bt = case.run("bt", scenario, 0, &config).trace.skill_starts();
    let fsm = case.run("fsm", scenario, 0, &config).trace.skill_starts();
    assert_eq!(&bt[..4], ["MoveTo(cube)", "SafeMoveTo(cube)", "MoveTo(cube)", "Pick(cube)"]);
    assert_eq!(&fsm[..3], ["MoveTo(cube)", "SafeMoveTo(cube)", "Pick(cube)"]);
}

#[test]
fn a_primary_that_keeps_failing_makes_the_bt_oscillate_while_the_fsm_uses_the_alternative() {
    let case = &example("safe_move.pol")[0];
    let scenario = "[[event]]\nfail = \"MoveTo(cube)\"\ncount = 50\nreason = \"path blocked\"\n";
    let config = policyc_runtime::RunConfig::default();
    // The memoryless Fallback restarts MoveTo(cube) on the tick after it failed, cancelling
    // SafeMoveTo(cube) before it can finish. Neither undoes the other's work (their declared
    // effects are the same `RobotAt(cube)`): the world makes MoveTo fail, so this is a retry
    // loop, not chattering, and it lasts until the path is clear (the tick limit bounds it).
    let fsm = case.run("fsm", scenario, 0, &config);
    for target in ["bt", "hfsm"] {
        let run = case.run(target, scenario, 0, &config);
        assert!(run.summary.is_success(), "{target}: {}", run.summary.reason);
        assert_eq!(run.summary.skills["SafeMoveTo(cube)"].successes, 0, "{target}");
        assert_eq!(run.summary.skills["SafeMoveTo(cube)"].cancels, 50, "{target}");
        assert_eq!(run.summary.skills["MoveTo(cube)"].failures, 50, "{target}");
        assert!(
            run.summary.ticks > 5 * fsm.summary.ticks,
            "{target}: {} vs {}",
            run.summary.ticks,
            fsm.summary.ticks
        );
        // With a path that stays blocked, the run ends at the tick limit, not as chattering.
        let blocked = scenario.replace("count = 50", "count = 100000");
        let limited = policyc_runtime::RunConfig { max_ticks: 2_000, ..config.clone() };
        let run = case.run(target, &blocked, 0, &limited);
        assert_eq!(
            run.summary.outcome,
            policyc_runtime::Outcome::TickLimit,
            "{target}: {}",
            run.summary.reason
        );
    }
    // The FSM stays in the alternative state until it succeeds, and completes the task.
    assert!(fsm.summary.is_success(), "{}", fsm.summary.reason);
    assert_eq!(fsm.summary.skills["SafeMoveTo(cube)"].successes, 1);
    assert_eq!(fsm.summary.skills["MoveTo(cube)"].failures, 1);
}
