//! The warehouse robot on every target: what it does nominally, how a failing lift is
//! recovered, how a battery drop preempts a drive whose base needs 5 ticks to brake, and the
//! errors a user meets before the first tick.

use policyc_example_custom_robot::{compile, run, Program, Setup, SetupError, POLICY};
use policyc_ir::Target;
use policyc_runtime::{JsonlTrace, MemoryTrace, Outcome, RunConfig, TickRate, TraceEvent};

const TARGETS: [Target; 4] = Target::ALL;

fn compiled() -> Program {
    compile("warehouse.pol", POLICY).unwrap_or_else(|errors| panic!("{errors}"))
}

fn run_traced(
    compiled: &Program,
    target: Target,
    setup: &Setup,
) -> (policyc_runtime::RunSummary, MemoryTrace) {
    let mut trace = MemoryTrace::default();
    let (summary, _) = run(compiled, target, setup, &RunConfig::default(), &mut trace)
        .unwrap_or_else(|error| panic!("{target}: {error}"));
    (summary, trace)
}

#[test]
fn every_target_delivers_the_tote() {
    let compiled = compiled();
    for target in TARGETS {
        let (summary, trace) = run_traced(&compiled, target, &Setup::default());
        assert_eq!(summary.outcome, Outcome::Success, "{target}: {}", summary.reason);
        assert_eq!(
            trace.skill_starts(),
            ["Drive(tote7)", "Lift(tote7)", "Drive(packing)", "Lower(tote7, packing)"],
            "{target}"
        );
        assert_eq!(summary.skill_failures, 0, "{target}");
    }
}

#[test]
fn a_misaligned_tote_is_lifted_again_after_the_backoff_on_every_target() {
    let compiled = compiled();
    let setup = Setup { misaligned_lifts: 1, ..Setup::default() };
    for target in TARGETS {
        let (summary, trace) = run_traced(&compiled, target, &setup);
        assert_eq!(summary.outcome, Outcome::Success, "{target}: {}", summary.reason);
        assert_eq!(
            trace.skill_starts(),
            ["Drive(tote7)", "Lift(tote7)", "Lift(tote7)", "Drive(packing)", "Lower(tote7, packing)"],
            "{target}"
        );
        assert_eq!(summary.failures.len(), 1, "{target}");
        assert_eq!(summary.failures[0].reason, "tote7 is misaligned on the forks", "{target}");
        // `retry 1, backoff 1s`: the second lift starts 1 s (10 ticks) after the failure.
        let events = trace.skill_events();
        let failed = events.iter().find(|e| e.1 == "failure").expect("the lift failed").0;
        let lifts: Vec<u64> =
            events.iter().filter(|e| e.1 == "start" && e.2 == "Lift(tote7)").map(|e| e.0).collect();
        assert_eq!(lifts[1], failed + 10, "{target}: {events:?}");
        assert!(trace.events.iter().any(|e| matches!(e, TraceEvent::Retry { attempt: 2, .. })), "{target}");
    }
}

#[test]
fn a_tote_that_stays_misaligned_makes_the_run_give_up_with_the_reason() {
    let compiled = compiled();
    let setup = Setup { misaligned_lifts: 2, ..Setup::default() };
    for target in TARGETS {
        let (summary, trace) = run_traced(&compiled, target, &setup);
        assert_eq!(summary.outcome, Outcome::Failure, "{target}: {}", summary.reason);
        assert_eq!(trace.skill_starts(), ["Drive(tote7)", "Lift(tote7)", "Lift(tote7)"], "{target}");
        assert!(summary.reason.contains("tote7 is misaligned on the forks"), "{target}: {}", summary.reason);
        // The tree-shaped targets and the FSM name the attempts; the sequential FSM says it
        // has no recovery.
        if target != Target::SeqFsm {
            assert!(
                summary.reason.contains("Lift(tote7) failed all 2 attempts"),
                "{target}: {}",
                summary.reason
            );
        }
    }
}

#[test]
fn a_low_battery_preempts_the_drive_and_charging_waits_for_the_base_to_stop() {
    let compiled = compiled();
    // 10 m to the tote use 0.1 of the battery; 2 m into the drive to packing it is low.
    let setup = Setup { battery: 0.32, ..Setup::default() };
    for target in [Target::Bt, Target::Fsm, Target::Hfsm] {
        let (summary, trace) = run_traced(&compiled, target, &setup);
        assert_eq!(summary.outcome, Outcome::Success, "{target}: {}", summary.reason);
        assert_eq!(
            trace.skill_starts(),
            [
                "Drive(tote7)",
                "Lift(tote7)",
                "Drive(packing)",
                "Charge",
                "Drive(packing)",
                "Lower(tote7, packing)"
            ],
            "{target}"
        );
        let events = trace.skill_events();
        let requested = events.iter().position(|e| e.1 == "cancel_requested").expect("a slow cancel");
        assert_eq!(events[requested].2, "Drive(packing)", "{target}");
        // Braking from top speed takes 5 ticks; Charge starts in the tick the base stands still.
        let (at, _, _) = &events[requested];
        assert_eq!(events[requested + 1], (at + 5, "cancelled", "Drive(packing)".to_string()), "{target}");
        assert_eq!(events[requested + 2], (at + 5, "start", "Charge".to_string()), "{target}");
        assert_eq!(summary.preemptions, 1, "{target}");
    }
    // The sequential FSM has no connected state: it delivers on a flat battery, and the run
    // says the `always Charged` goal does not hold.
    let (summary, trace) = run_traced(&compiled, Target::SeqFsm, &setup);
    assert_eq!(summary.outcome, Outcome::PlanEndedGoalFalse, "{}", summary.reason);
    assert!(!trace.skill_starts().contains(&"Charge".to_string()));
}

#[test]
fn runs_are_deterministic_and_can_be_paced_at_the_robots_rate() {
    let compiled = compiled();
    let setup = Setup { battery: 0.32, misaligned_lifts: 1, ..Setup::default() };
    let bytes = |config: &RunConfig| {
        let mut out = Vec::new();
        let mut trace = JsonlTrace::new(&mut out);
        run(&compiled, Target::Fsm, &setup, config, &mut trace).expect("runs");
        trace.finish().expect("in memory");
        out
    };
    let config = RunConfig { max_ticks: 30, ..RunConfig::default() };
    assert_eq!(bytes(&config), bytes(&config));
    // At 20× the robot's own 10 Hz, so the test stays short; the trace is the same.
    let paced = RunConfig { rate: Some(TickRate::new(200.0).expect("rate")), ..config.clone() };
    assert_eq!(bytes(&paced), bytes(&config));
    let mut trace = MemoryTrace::default();
    let (summary, world) = run(&compiled, Target::Bt, &setup, &paced, &mut trace).expect("runs");
    // The tick limit ends the run with the base at top speed: the run waits the 5 ticks it
    // brakes, so it never ends with the robot moving.
    assert_eq!((summary.outcome, summary.ticks), (Outcome::TickLimit, 35));
    assert_eq!(world.base.speed, 0.0);
    assert_eq!(summary.still_cancelling, None);
    let real_time = summary.real_time.expect("paced");
    assert_eq!(real_time.ticks, 35);
}

#[test]
fn what_the_robot_lacks_is_refused_before_the_first_tick() {
    let compiled = compiled();
    let no_tote = Setup { map: vec![("packing".to_string(), 4.0)], ..Setup::default() };
    let error = run(&compiled, Target::Bt, &no_tote, &RunConfig::default(), &mut MemoryTrace::default())
        .err()
        .expect("the map lacks tote7");
    assert!(matches!(error, SetupError::Map(_)));
    assert_eq!(error.to_string(), "`tote7`: the warehouse map has no tote `tote7`");

    let teleporting = POLICY.replace(
        "task Deliver {",
        "skill Teleport(to: Place) {\n    post At(to)\n    cost 0.5\n}\n\ntask Deliver {",
    );
    let compiled = compile("teleport.pol", &teleporting).expect("compiles");
    let error =
        run(&compiled, Target::Fsm, &Setup::default(), &RunConfig::default(), &mut MemoryTrace::default())
            .err()
            .expect("the robot cannot teleport");
    assert!(matches!(error, SetupError::Binding(_)));
    assert!(
        error.to_string().contains("the warehouse robot has no implementation of skill `Teleport`"),
        "{error}"
    );

    let error = compile("broken.pol", "task Deliver {\n    goal Nowhere(tote7)\n}\n").err().expect("errors");
    assert!(error.starts_with("broken.pol:2:"), "{error}");
}
