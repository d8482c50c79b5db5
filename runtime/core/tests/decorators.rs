//! `retry`, `backoff` and `timeout` (README "Retry, backoff, timeout"), executed by the engine
//! for every target on the world's clock (the symbolic world's clock is its tick count: one
//! tick is one second).

use policyc_ir::fsm::Fsm;
use policyc_ir::hfsm::Hfsm;
use policyc_runtime::{
    MemoryTrace, Outcome, Policy, RunConfig, RunSummary, Scenario, SymbolicWorld, TraceEvent,
};

/// `Drive` is the cheaper achiever of `RobotAt(dock)`, `Crawl` its alternative.
fn parking(drive_clauses: &str) -> String {
    format!(
        "type Location\ncondition RobotAt(target: Location) exclusive\nentity dock: Location\n\
         skill Drive(target: Location) {{\n    post RobotAt(target)\n{drive_clauses}}}\n\
         skill Crawl(target: Location) {{\n    post RobotAt(target)\n    cost 2\n}}\n\
         task Park {{\n    goal RobotAt(dock)\n}}\n"
    )
}

/// `Drive` alone achieves `RobotAt(dock)`.
fn solo(drive_clauses: &str) -> String {
    format!(
        "type Location\ncondition RobotAt(target: Location) exclusive\nentity dock: Location\n\
         skill Drive(target: Location) {{\n    post RobotAt(target)\n{drive_clauses}}}\n\
         task Park {{\n    goal RobotAt(dock)\n}}\n"
    )
}

/// Run the policy's task on `target` in the symbolic world under `scenario` (TOML).
fn run(source: &str, target: &str, scenario: &str) -> (RunSummary, Vec<TraceEvent<'static>>) {
    let analysis = policyc_sema::analyze("t.pol", source, &policyc_sema::Stdlib, Default::default());
    assert!(!analysis.has_errors(), "{:#?}", analysis.diagnostics);
    let model = &analysis.model;
    let bt = analysis.bts[0].as_ref().expect("a BT");
    let (fsm, hfsm): (Fsm, Hfsm);
    let policy = match target {
        "bt" => Policy::Bt(bt),
        "fsm" => {
            fsm = policyc_ir::lower::lower_fsm(bt, model);
            Policy::Fsm(&fsm)
        }
        "hfsm" => {
            hfsm = policyc_ir::lower::lower_hfsm(bt, model);
            Policy::Hfsm(&hfsm)
        }
        other => panic!("no target {other}"),
    };
    let scenario = Scenario::parse(scenario, model).expect("scenario");
    let mut world = SymbolicWorld::new(model, &scenario, 0);
    let mut trace = MemoryTrace::default();
    let summary =
        policyc_runtime::run(&policy, model, &mut world, &RunConfig::default(), &mut trace).expect("binds");
    (summary, trace.events)
}

/// `(tick, "start Drive(dock)")`-style lines of the skill events, in order.
fn skill_events(events: &[TraceEvent]) -> Vec<(u64, String)> {
    events
        .iter()
        .filter_map(|event| match event {
            TraceEvent::SkillStart { tick, action, .. } => Some((*tick, format!("start {action}"))),
            TraceEvent::SkillSuccess { tick, action, .. } => Some((*tick, format!("success {action}"))),
            TraceEvent::SkillFailure { tick, action, reason, .. } => {
                Some((*tick, format!("failure {action}: {reason}")))
            }
            TraceEvent::SkillCancel { tick, action, reason, .. } => {
                Some((*tick, format!("cancel {action}: {reason}")))
            }
            TraceEvent::Retry { tick, action, attempt, .. } => {
                Some((*tick, format!("retry {action} #{attempt}")))
            }
            TraceEvent::GiveUp { tick, action, .. } => Some((*tick, format!("give up {action}"))),
            _ => None,
        })
        .collect()
}

const TARGETS: [&str; 3] = ["bt", "fsm", "hfsm"];

#[test]
fn a_skill_that_never_finishes_is_cancelled_at_its_timeout_and_the_alternative_runs() {
    let source = parking("    retry 0\n    timeout 5s\n");
    // Drive would take 1000 ticks; Crawl takes 3.
    let scenario = "durations = { Drive = 1000, Crawl = 3 }\n";
    for target in TARGETS {
        let (summary, events) = run(&source, target, scenario);
        assert_eq!(summary.outcome, Outcome::Success, "{target}: {}", summary.reason);
        let lines = skill_events(&events);
        assert_eq!(
            lines,
            [
                (0, "start Drive(dock)".to_string()),
                (5, "cancel Drive(dock): timed out after 5s".to_string()),
                (5, "give up Drive(dock)".to_string()),
                (5, "start Crawl(dock)".to_string()),
                (7, "success Crawl(dock)".to_string()),
            ],
            "{target}"
        );
        assert_eq!(summary.skills["Drive(dock)"].starts, 1, "{target}");
        assert_eq!(summary.skills["Drive(dock)"].failures, 1, "{target}: the timeout counts as a failure");
        assert_eq!(summary.failures[0].reason, "timed out after 5s", "{target}");
    }
}

#[test]
fn retries_wait_for_the_backoff_then_a_final_failure_ends_the_run() {
    let source = solo("    retry 2\n    backoff 3s\n");
    let scenario = "[[event]]\ntick = 0\nfail = \"Drive\"\ncount = 10\nreason = \"wheel slip\"\n";
    for target in TARGETS {
        let (summary, events) = run(&source, target, scenario);
        assert_eq!(summary.outcome, Outcome::Failure, "{target}: {}", summary.reason);
        assert_eq!(
            summary.reason, "Drive(dock) failed all 3 attempts (retry 2); last failure: wheel slip",
            "{target}"
        );
        assert_eq!(summary.skills["Drive(dock)"].starts, 3, "{target}");
        let starts: Vec<u64> = skill_events(&events)
            .into_iter()
            .filter(|(_, line)| line.starts_with("start"))
            .map(|(tick, _)| tick)
            .collect();
        // A symbolic call fails after its duration (2 ticks); the next attempt starts 3 ticks
        // (the backoff) after that failure.
        assert_eq!(starts, [0, 5, 10], "{target}");
        assert!(summary.ticks < 20, "{target}: ended at once, not at the tick limit ({})", summary.ticks);
    }
}

#[test]
fn without_retry_a_failing_skill_is_restarted_as_before() {
    let source = solo("");
    let scenario = "[[event]]\ntick = 0\nfail = \"Drive\"\ncount = 4\nreason = \"wheel slip\"\n";
    for target in TARGETS {
        let (summary, _) = run(&source, target, scenario);
        assert_eq!(summary.outcome, Outcome::Success, "{target}: {}", summary.reason);
        assert_eq!(summary.skills["Drive(dock)"].starts, 5, "{target}: four failures, then a success");
    }
}

#[test]
fn a_condition_that_becomes_true_during_the_backoff_ends_the_wait() {
    let source = solo("    retry 3\n    backoff 10s\n");
    // The first call fails; someone pushes the robot onto the dock at tick 4.
    let scenario = "[[event]]\ntick = 0\nfail = \"Drive\"\nreason = \"wheel slip\"\n\n\
                    [[event]]\ntick = 4\nset = \"RobotAt(dock)\"\n";
    for target in ["bt", "hfsm"] {
        let (summary, events) = run(&source, target, scenario);
        assert_eq!(summary.outcome, Outcome::Success, "{target}: {}", summary.reason);
        assert_eq!(summary.ticks, 5, "{target}: done in the tick the goal became true");
        assert_eq!(summary.skills["Drive(dock)"].starts, 1, "{target}: the retry never started");
        assert!(skill_events(&events).contains(&(2, "retry Drive(dock) #2".to_string())), "{target}");
    }
    // The FSM waits in Drive's state (it is not reactive to the goal outside its SELECTOR), so
    // it retries after the backoff and ends when that attempt succeeds.
    let (summary, _) = run(&source, "fsm", scenario);
    assert_eq!(summary.outcome, Outcome::Success, "fsm: {}", summary.reason);
}
