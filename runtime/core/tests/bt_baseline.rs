//! The BT executor on the hand-built baseline (SPEC §3.1's 14-node tree) over the symbolic
//! world: the nominal run tick by tick, the paper's reactivity cases, binding refusals,
//! tick limits, traces and determinism.

mod common;

use common::*;
use policyc_runtime::{
    run, JsonlTrace, MemoryTrace, NoTrace, Outcome, Policy, RunConfig, Scenario, SymbolicWorld, TraceEvent,
};

fn run_bt(
    model: &policyc_ir::model::Model,
    bt: &policyc_ir::bt::Bt,
    scenario: &str,
) -> (policyc_runtime::RunSummary, MemoryTrace, SymbolicWorld) {
    let scenario = Scenario::parse(scenario, model).expect("scenario parses");
    let mut world = SymbolicWorld::new(model, &scenario, 1);
    let mut trace = MemoryTrace::default();
    let summary = run(&Policy::Bt(bt), model, &mut world, &RunConfig::default(), &mut trace).expect("binds");
    (summary, trace, world)
}

#[test]
fn nominal_run_reaches_the_goal_tick_by_tick() {
    let model = baseline_model();
    let bt = baseline_bt();
    assert_eq!(bt.len(), 14);
    let (summary, trace, world) = run_bt(&model, &bt, "");
    assert_eq!(summary.outcome, Outcome::Success);
    assert!(summary.goal_holds);
    assert_eq!(summary.ticks, 13);
    assert_eq!(
        trace.skill_events(),
        vec![
            (0, "start", "MoveTo(cube)".to_string()),
            (4, "success", "MoveTo(cube)".to_string()),
            (4, "start", "Pick(cube)".to_string()),
            (6, "success", "Pick(cube)".to_string()),
            (6, "start", "MoveTo(delivery)".to_string()),
            (10, "success", "MoveTo(delivery)".to_string()),
            (10, "start", "Place(cube, delivery)".to_string()),
            (12, "success", "Place(cube, delivery)".to_string()),
        ]
    );
    assert_eq!(
        world.facts(&model),
        vec!["ObjectAt(cube, delivery)".to_string(), "RobotAt(delivery)".to_string()]
    );
    assert_eq!(summary.preemptions, 0);
    assert_eq!(summary.recoveries, 0);
    assert_eq!(summary.skill_starts, 4);
    assert_eq!(summary.skills["Pick(cube)"].successes, 1);
}

#[test]
fn the_trace_shows_the_active_path_and_condition_changes() {
    let model = baseline_model();
    let bt = baseline_bt();
    let (_, trace, _) = run_bt(&model, &bt, "");
    // Tick 0: MoveTo(cube) runs under Fallback(0) > Sequence(2) > Fallback(3) > Sequence(5) > Fallback(6).
    let first_tick = trace.events.iter().find_map(|event| match event {
        TraceEvent::Tick { tick: 0, status, active, path, .. } => {
            Some((status.to_string(), active.to_string(), path.to_vec()))
        }
        _ => None,
    });
    assert_eq!(first_tick, Some(("running".to_string(), "MoveTo(cube)".to_string(), vec![0, 2, 3, 5, 6, 8])));
    let changes: Vec<(u64, String, bool)> = trace
        .events
        .iter()
        .filter_map(|event| match event {
            TraceEvent::Condition { tick, atom, value } if *tick > 0 => {
                Some((*tick, atom.to_string(), *value))
            }
            _ => None,
        })
        .collect();
    assert_eq!(
        changes,
        vec![
            // Each in the tick its skill succeeded, the last one included.
            (4, "RobotAt(cube)".to_string(), true),
            (6, "InHand(cube)".to_string(), true),
            (10, "RobotAt(cube)".to_string(), false),
            (10, "RobotAt(delivery)".to_string(), true),
            (12, "ObjectAt(cube, delivery)".to_string(), true),
            (12, "InHand(cube)".to_string(), false),
        ]
    );
    assert!(matches!(trace.events.first(), Some(TraceEvent::Begin { .. })));
    assert_eq!(trace.summary().map(|s| s.outcome), Some(Outcome::Success));
}

#[test]
fn cube_moved_back_after_completion_is_redone() {
    let model = baseline_model();
    let bt = baseline_bt();
    let (summary, trace, world) =
        run_bt(&model, &bt, "[[event]]\ntick = 20\nclear = \"ObjectAt(cube, _)\"\n");
    assert_eq!(summary.outcome, Outcome::Success);
    assert!(summary.goal_holds);
    assert_eq!(summary.ticks, 33, "the BT idles until tick 20, then redoes the 12-tick task");
    assert_eq!(
        trace.skill_starts(),
        ["MoveTo(cube)", "Pick(cube)", "MoveTo(delivery)", "Place(cube, delivery)"].repeat(2)
    );
    assert!(world.holds(&atom(OBJECT_AT, &[CUBE, DELIVERY])));
}

#[test]
fn battery_drop_in_transport_cancels_moveto_and_recharges_first() {
    let (model, bt) = recharge_model_and_bt();
    let (summary, trace, _) = run_bt(&model, &bt, "[[event]]\ntick = 8\ndrop_battery = true\n");
    assert_eq!(summary.outcome, Outcome::Success);
    assert_eq!(
        trace.skill_events(),
        vec![
            (0, "start", "MoveTo(cube)".to_string()),
            (4, "success", "MoveTo(cube)".to_string()),
            (4, "start", "Pick(cube)".to_string()),
            (6, "success", "Pick(cube)".to_string()),
            (6, "start", "MoveTo(delivery)".to_string()),
            (8, "cancel", "MoveTo(delivery)".to_string()),
            (8, "start", "Recharge".to_string()),
            (13, "success", "Recharge".to_string()),
            (13, "start", "MoveTo(delivery)".to_string()),
            (17, "success", "MoveTo(delivery)".to_string()),
            (17, "start", "Place(cube, delivery)".to_string()),
            (19, "success", "Place(cube, delivery)".to_string()),
        ]
    );
    assert_eq!(summary.preemptions, 1);
    let cancel_reason = trace.events.iter().find_map(|event| match event {
        TraceEvent::SkillCancel { reason, .. } => Some(reason.to_string()),
        _ => None,
    });
    assert_eq!(cancel_reason.as_deref(), Some("preempted by Recharge"));
}

#[test]
fn a_failed_skill_is_retried_on_the_next_tick() {
    let model = baseline_model();
    let bt = baseline_bt();
    let scenario = "[[event]]\nfail = \"MoveTo(cube)\"\nreason = \"path blocked\"\n";
    let (summary, trace, _) = run_bt(&model, &bt, scenario);
    assert_eq!(summary.outcome, Outcome::Success);
    assert_eq!(summary.recoveries, 1);
    assert_eq!(summary.skill_failures, 1);
    let failure = trace.events.iter().find_map(|event| match event {
        TraceEvent::SkillFailure { tick, action, reason, .. } => {
            Some((*tick, action.to_string(), reason.to_string()))
        }
        _ => None,
    });
    assert_eq!(failure, Some((4, "MoveTo(cube)".to_string(), "path blocked".to_string())));
    assert_eq!(
        trace.skill_starts(),
        ["MoveTo(cube)", "MoveTo(cube)", "Pick(cube)", "MoveTo(delivery)", "Place(cube, delivery)"]
    );
    assert_eq!(summary.ticks, 18);
}

#[test]
fn a_run_refuses_to_start_listing_every_missing_implementation() {
    let model = baseline_model();
    let bt = baseline_bt();
    let mut world =
        SymbolicWorld::new(&model, &Scenario::default(), 0).without_skill("Pick").without_skill("Place");
    let error = run(&Policy::Bt(&bt), &model, &mut world, &RunConfig::default(), &mut NoTrace)
        .expect_err("must refuse");
    let unimplemented: Vec<&str> = error
        .mismatches
        .iter()
        .map(|m| match m {
            policyc_runtime::Mismatch::Unimplemented { declared, .. } => declared.name.as_str(),
            other => panic!("only missing skills: {other:?}"),
        })
        .collect();
    assert_eq!(unimplemented, ["Pick", "Place"]);
    assert_eq!(
        error.to_string(),
        "the symbolic world has no implementation of skill `Pick`; the symbolic world has no implementation of skill `Place`"
    );
    assert_eq!(world.tick(), 0, "nothing ran");
    assert!(world.calls().is_empty());
}

#[test]
fn the_tick_limit_ends_a_run_with_a_reason() {
    let model = baseline_model();
    let bt = baseline_bt();
    let mut world = SymbolicWorld::new(&model, &Scenario::default(), 0);
    let config = RunConfig { max_ticks: 7, ..RunConfig::default() };
    let mut trace = MemoryTrace::default();
    let summary = run(&Policy::Bt(&bt), &model, &mut world, &config, &mut trace).expect("binds");
    assert_eq!(summary.outcome, Outcome::TickLimit);
    assert_eq!(summary.ticks, 7);
    assert!(!summary.goal_holds);
    assert!(summary.reason.contains("tick limit (7)"), "{}", summary.reason);
    // MoveTo(delivery) was running when the run ended: it is cancelled, never left running.
    assert_eq!(trace.skill_events().last(), Some(&(6, "cancel", "MoveTo(delivery)".to_string())));
}

#[test]
fn same_seed_same_bytes_and_random_failures_depend_on_the_seed() {
    let model = baseline_model();
    let bt = baseline_bt();
    let scenario = Scenario::parse("random_failures = 0.3\n", &model).expect("parses");
    let trace_of = |seed: u64| {
        let mut world = SymbolicWorld::new(&model, &scenario, seed);
        let mut trace = JsonlTrace::new(Vec::new());
        run(&Policy::Bt(&bt), &model, &mut world, &RunConfig::default(), &mut trace).expect("binds");
        trace.finish().expect("in memory")
    };
    let first = trace_of(42);
    assert_eq!(first, trace_of(42));
    assert_ne!(first, trace_of(43));
    let text = String::from_utf8(first).expect("utf-8");
    for line in text.lines() {
        let value: serde_json::Value = serde_json::from_str(line).expect("one JSON object per line");
        assert!(value.get("event").is_some());
    }
    assert!(text.contains("\"event\":\"skill_failure\""), "a 30% failure rate over a run fails something");
    assert!(text.lines().last().is_some_and(|line| line.starts_with("{\"event\":\"end\"")));
}
