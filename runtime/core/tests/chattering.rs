//! The chattering example (Place's pre-conditions in the wrong order), compiled with
//! `--allow chattering`: the runtime detector stops every reactive target and names the two
//! actions that keep undoing each other.

mod common;

use common::*;
use policyc_runtime::{ChatterLimit, Outcome, RunConfig};

#[test]
fn the_runtime_detector_stops_the_chattering_example_and_names_both_moves() {
    let cases = examples(true);
    assert_eq!(cases.len(), 1, "examples/chattering.pol compiles with --allow chattering");
    let case = &cases[0];
    assert_eq!(case.bt.len(), 14);
    for target in ["bt", "hfsm", "fsm"] {
        let run = case.run(target, "", 0, &RunConfig::default());
        if target == "fsm" && fsm_plan_ends_in_success(case) {
            // The lowering cut the nominal plan where the BT came back to a state it had been in
            // (`PlanEnd::Repeats`) and wired the last step to SUCCESS: this FSM does not loop,
            // it ends "successfully" after two moves with the goal false. The runtime reports
            // exactly that: `plan-ended-goal-false`, so `policyc run` exits non-zero.
            assert_eq!(run.summary.outcome, Outcome::PlanEndedGoalFalse, "{}", run.summary.reason);
            assert!(!run.summary.goal_holds);
            assert!(!run.summary.is_success());
            assert_eq!(run.trace.skill_starts(), ["MoveTo(delivery)", "MoveTo(cube)"]);
            continue;
        }
        assert_eq!(run.summary.outcome, Outcome::Chattering, "{target}: {}", run.summary.reason);
        assert!(!run.summary.goal_holds);
        let reason = &run.summary.reason;
        assert!(
            reason.contains("MoveTo(delivery) and MoveTo(cube)")
                || reason.contains("MoveTo(cube) and MoveTo(delivery)"),
            "{target}: {reason}"
        );
        assert!(reason.contains("keep preempting each other"), "{reason}");
        // It stops within a few rounds of the loop, far from the tick limit.
        assert!(run.summary.ticks < 100, "{target}: {} ticks", run.summary.ticks);
        let starts = run.trace.skill_starts();
        assert_eq!(&starts[..3], ["MoveTo(delivery)", "MoveTo(cube)", "Pick(cube)"], "{target}");
        assert_eq!(starts[3], "MoveTo(delivery)", "{target}: back to the station: the loop");
    }
}

/// Whether the FSM's nominal plan was cut short (the BT repeats a state) and its last step's
/// Success leads straight to SUCCESS.
fn fsm_plan_ends_in_success(case: &Compiled) -> bool {
    use policyc_ir::fsm::{Outcome as IrOutcome, PlanEnd, StateKind, Trigger};
    let Some(success) = case.fsm.maybe_success() else { return false };
    // The state of the plan's last step (the lowering may add steps the plan never reaches).
    let last_index = case.fsm.plan.steps.len().checked_sub(1);
    let last_step = case.fsm.state_ids().find(
        |&id| matches!(case.fsm.state(id).kind, StateKind::Step { index, .. } if Some(index) == last_index),
    );
    case.fsm.plan.end == PlanEnd::Repeats
        && last_step.is_some_and(|last| {
            case.fsm.transitions.iter().any(|t| {
                t.source == last && t.target == success && t.trigger == Trigger::Outcome(IrOutcome::Success)
            })
        })
}

#[test]
fn the_sequential_fsm_of_the_chattering_example_does_not_reach_the_goal() {
    let case = &examples(true)[0];
    let run = case.run("seq-fsm", "", 0, &RunConfig::default());
    assert!(!run.summary.is_success(), "{:?}", run.summary);
    assert!(!run.summary.goal_holds);
}

#[test]
fn without_the_detector_the_chattering_example_runs_into_the_tick_limit() {
    let cases = examples(true);
    let case = &cases[0];
    let config = RunConfig { max_ticks: 300, chatter: None, ..RunConfig::default() };
    let run = case.run("bt", "", 0, &config);
    assert_eq!(run.summary.outcome, Outcome::TickLimit);
    assert_eq!(run.summary.ticks, 300);
    let moves = run.summary.skills["MoveTo(delivery)"].starts;
    assert!(moves > 20, "the robot drove to the station {moves} times");
}

#[test]
fn a_larger_limit_lets_the_loop_run_longer_before_stopping() {
    let case = &examples(true)[0];
    let strict = case.run("bt", "", 0, &RunConfig::default()).summary.ticks;
    let lenient = RunConfig {
        chatter: Some(ChatterLimit { max_preemptions: 10, window_ticks: 1_000 }),
        ..RunConfig::default()
    };
    let relaxed = case.run("bt", "", 0, &lenient);
    assert_eq!(relaxed.summary.outcome, Outcome::Chattering);
    assert!(relaxed.summary.ticks > strict, "{} vs {strict}", relaxed.summary.ticks);
}

#[test]
fn the_chattering_message_is_one_readable_sentence() {
    let case = &examples(true)[0];
    let run = case.run("bt", "", 0, &RunConfig::default());
    assert_eq!(
        run.summary.reason,
        "MoveTo(delivery) and MoveTo(cube) keep preempting each other (4 times within 1000 ticks): \
         MoveTo(delivery) undid RobotAt(cube), which MoveTo(cube) had achieved"
    );
}

/// The false alarm, in the symbolic world: the cube slips from the gripper during every
/// transport (and the robot has left it), six times in a row. Each time the BT and the HFSM
/// cancel `MoveTo(delivery)` and fetch the cube again — a recovery, not chattering: nothing the
/// policy did undid its own work. The old detector blamed each restart on the last skill that
/// had succeeded and stopped the run as "MoveTo(cube) and Pick(cube) keep preempting each other".
#[test]
fn a_disturbance_that_keeps_undoing_the_work_is_recovered_from_not_called_chattering() {
    let case = &example("recharge.pol")[0];
    let config = RunConfig::default();
    // Place each slip two ticks into a transport of the BT, one round at a time.
    let mut events = String::new();
    let mut slips = Vec::new();
    for _ in 0..6 {
        let run = case.run("bt", &events, 0, &config);
        let transport = run
            .trace
            .skill_events()
            .into_iter()
            .find(|(tick, kind, action)| {
                *kind == "start" && action == "MoveTo(delivery)" && slips.iter().all(|&slip| *tick >= slip)
            })
            .map(|(tick, _, _)| tick)
            .expect("the BT carries the cube to the delivery station");
        let slip = transport + 2;
        slips.push(slip);
        events += &format!("[[event]]\ntick = {slip}\nclear = \"InHand(cube)\"\n");
        events += &format!("[[event]]\ntick = {slip}\nclear = \"RobotAt(cube)\"\n");
    }
    for target in ["bt", "hfsm", "fsm"] {
        let run = case.run(target, &events, 0, &config);
        assert_ne!(run.summary.outcome, Outcome::Chattering, "{target}: {}", run.summary.reason);
        assert!(run.summary.is_success(), "{target}: {}", run.summary.reason);
        if target != "fsm" {
            // Every slip interrupted a transport, and the robot fetched the cube again each time.
            assert_eq!(run.summary.skills["MoveTo(delivery)"].cancels, 6, "{target}");
            assert_eq!(run.summary.skills["Pick(cube)"].successes, 7, "{target}");
        }
    }
    // The same slips with a detector that fires on the first preemption: still none counted.
    let strict =
        RunConfig { chatter: Some(ChatterLimit { max_preemptions: 0, window_ticks: 10_000 }), ..config };
    for target in ["bt", "hfsm", "fsm"] {
        let run = case.run(target, &events, 0, &strict);
        assert!(run.summary.is_success(), "{target}: {}", run.summary.reason);
    }
}

/// A battery drop makes `Recharge` preempt the fetch, and `Recharge` declares `del RobotAt(_)`:
/// it undoes `RobotAt(cube)`, which `Pick` had not used yet. But the battery was lost to the
/// world, and undoing the fetch to recharge is the recovery: even a detector that fires on the
/// first preemption lets every target finish.
#[test]
fn what_a_recovery_undoes_is_not_blamed_on_it() {
    let case = &example("recharge.pol")[0];
    // MoveTo(cube) takes ticks 0-4; Pick starts at tick 4; the battery drops at tick 5.
    let events = "[[event]]\ntick = 5\ndrop_battery = true\n";
    let strict = RunConfig {
        chatter: Some(ChatterLimit { max_preemptions: 0, window_ticks: 1_000 }),
        ..RunConfig::default()
    };
    for target in ["bt", "hfsm", "fsm"] {
        let run = case.run(target, events, 0, &strict);
        assert!(run.summary.is_success(), "{target}: {}", run.summary.reason);
        assert_eq!(run.summary.skills["Recharge"].successes, 1, "{target}");
        assert_eq!(run.summary.skills["MoveTo(cube)"].starts, 2, "{target}: the recharge undid the move");
    }
}
