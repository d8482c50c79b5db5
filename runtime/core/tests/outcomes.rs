//! The one outcome vocabulary and the run summary: `success` only when the goal holds,
//! `plan-ended-goal-false` when a policy says it is done but the goal is false, failure
//! reasons counted per skill even without a trace, and times printed without float noise.

use policyc_runtime::{
    round_time, FailureCount, JsonlTrace, NoTrace, Outcome, Policy, RunConfig, Scenario, SymbolicWorld,
    TraceEvent,
};

const RECHARGE: &str = "use moma\nentity cube: Object\nentity delivery: Location\n\
                        task FetchRecharge { always BatteryOk\n goal ObjectAt(cube, delivery) }\n";

/// Run the task of `source` as `target` in the symbolic world under `scenario` (TOML).
fn run(
    target: &str,
    scenario: &str,
    trace: &mut dyn policyc_runtime::TraceSink,
) -> policyc_runtime::RunSummary {
    let analysis = policyc_sema::analyze("t.pol", RECHARGE, &policyc_sema::Stdlib, Default::default());
    assert!(!analysis.has_errors(), "{:?}", analysis.diagnostics);
    let model = &analysis.model;
    let bt = analysis.bts[0].as_ref().expect("a BT");
    let fsm;
    let policy = match target {
        "bt" => Policy::Bt(bt),
        "seq-fsm" => {
            fsm = policyc_ir::lower::lower_seq_fsm(bt, model);
            Policy::Fsm(&fsm)
        }
        _ => {
            fsm = policyc_ir::lower::lower_fsm(bt, model);
            Policy::Fsm(&fsm)
        }
    };
    let scenario = Scenario::parse(scenario, model).expect("scenario");
    let mut world = SymbolicWorld::new(model, &scenario, 0);
    policyc_runtime::run(&policy, model, &mut world, &RunConfig::default(), trace).expect("runs")
}

#[test]
fn failure_reasons_are_counted_per_skill_and_reason_without_a_trace() {
    let scenario = "[[event]]\ntick = 0\nfail = \"MoveTo(cube)\"\ncount = 2\nreason = \"path blocked\"\n";
    for target in ["bt", "fsm"] {
        let summary = run(target, scenario, &mut NoTrace);
        assert_eq!(summary.outcome, Outcome::Success, "{target}: {}", summary.reason);
        assert_eq!(
            summary.failures,
            [FailureCount { skill: "MoveTo(cube)".into(), reason: "path blocked".into(), count: 2 }],
            "{target}"
        );
        assert_eq!(
            policyc_runtime::failure_lines(&summary.failures),
            ["MoveTo(cube): 2 failed — path blocked ×2"]
        );
    }
}

#[test]
fn a_plan_that_ends_with_the_goal_false_is_not_a_success() {
    // The seq-FSM has no recharge state: after the battery drops it finishes its plan anyway.
    let scenario = "[[event]]\ntick = 3\ndrop_battery = true\n";
    let summary = run("seq-fsm", scenario, &mut NoTrace);
    assert_eq!(summary.outcome, Outcome::PlanEndedGoalFalse, "{}", summary.reason);
    assert!(!summary.is_success() && !summary.goal_holds);
    assert!(summary.reason.ends_with("but the goal does not hold"), "{}", summary.reason);
    // The reactive FSM recharges and succeeds.
    let fsm = run("fsm", scenario, &mut NoTrace);
    assert!(fsm.is_success(), "{}", fsm.reason);
}

#[test]
fn outcomes_are_spelled_the_same_in_the_trace_and_by_name() {
    for outcome in Outcome::ALL {
        let json = serde_json::to_string(&outcome).expect("serialises");
        assert_eq!(json, format!("\"{}\"", outcome.name()));
        assert_eq!(Outcome::maybe_from_name(outcome.name()), Some(outcome));
        assert!(outcome.name().chars().all(|c| c.is_ascii_lowercase() || c == '-'), "kebab-case");
    }
    let mut trace = JsonlTrace::new(Vec::new());
    let summary = run("seq-fsm", "[[event]]\ntick = 3\ndrop_battery = true\n", &mut trace);
    let text = String::from_utf8(trace.finish().expect("in memory")).expect("UTF-8");
    let end = text.lines().last().expect("an end event");
    assert!(end.contains("\"outcome\":\"plan-ended-goal-false\""), "{end}");
    assert_eq!(summary.outcome, Outcome::PlanEndedGoalFalse);
}

#[test]
fn times_are_printed_rounded_to_the_microsecond() {
    let noisy = 3.0 * 0.1;
    assert_ne!(noisy, 0.3, "the float noise this removes");
    assert_eq!(round_time(noisy), 0.3);
    let tick = TraceEvent::Tick {
        tick: 2,
        time: noisy,
        status: "running".into(),
        active: "".into(),
        path: std::borrow::Cow::Borrowed(&[]),
    };
    let json = serde_json::to_string(&tick).expect("serialises");
    assert!(json.contains("\"time\":0.3,"), "{json}");
}

/// A condition a skill made true is logged in the tick the skill succeeded, before the skill
/// the policy starts next in that tick (it used to appear one tick late, after that start).
/// (The seq-FSM checks no `RobotAt`, so its trace has no such condition.)
#[test]
fn a_skill_effect_is_logged_in_the_tick_it_is_observed() {
    for target in ["bt", "fsm"] {
        let mut trace = JsonlTrace::new(Vec::new());
        let summary = run(target, "", &mut trace);
        assert!(summary.is_success(), "{target}: {}", summary.reason);
        let text = String::from_utf8(trace.finish().expect("in memory")).expect("UTF-8");
        let events: Vec<serde_json::Value> =
            text.lines().map(|line| serde_json::from_str(line).expect("JSON line")).collect();
        let success = events
            .iter()
            .position(|e| e["event"] == "skill_success" && e["action"] == "MoveTo(cube)")
            .expect("MoveTo(cube) succeeds");
        let tick = &events[success]["tick"];
        let next_start = success
            + events[success..].iter().position(|e| e["event"] == "skill_start").expect("Pick(cube) starts");
        assert_eq!(events[next_start]["action"], "Pick(cube)", "{target}");
        assert_eq!(&events[next_start]["tick"], tick, "{target}: Pick starts in the same tick");
        let effect = events[success..next_start]
            .iter()
            .find(|e| e["event"] == "condition" && e["atom"] == "RobotAt(cube)")
            .unwrap_or_else(|| {
                panic!("{target}: RobotAt(cube) logged between the success and Pick's start:\n{text}")
            });
        assert_eq!(effect["value"], true);
        assert_eq!(&effect["tick"], tick, "{target}");
    }
}
