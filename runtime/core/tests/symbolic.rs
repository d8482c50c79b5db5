//! The symbolic world on its own: effects (`del` then `post`, exclusive conditions, `_`),
//! pre-condition checks, durations, scripted and random failures, and scenario files with
//! their errors (each with the line it refers to).

mod common;

use common::*;
use policyc_runtime::skill::{Status, World};
use policyc_runtime::{Scenario, SymbolicWorld};

fn world(scenario: &str) -> SymbolicWorld {
    let model = baseline_model();
    let scenario = Scenario::parse(scenario, &model).expect("scenario parses");
    SymbolicWorld::new(&model, &scenario, 3)
}

/// Start `skill` with `args` and poll until it ends; the status and the polls it took.
fn call(
    world: &mut SymbolicWorld,
    skill: &str,
    args: &[policyc_ir::model::EntityId],
) -> (Status, u32, Option<String>) {
    let mut implementation = world.maybe_skill(skill).expect("implemented");
    implementation.start(world, args);
    for polls in 1..=1_000 {
        let status = implementation.poll(world);
        if status != Status::Running {
            return (status, polls, implementation.failure_reason().map(str::to_string));
        }
    }
    panic!("{skill} never ended");
}

#[test]
fn effects_apply_after_the_duration_del_then_post_with_exclusive_conditions() {
    let model = baseline_model();
    let mut world = world("");
    assert!(world.facts(&model).is_empty(), "no `always` goal: nothing holds at first");
    assert_eq!(call(&mut world, "MoveTo", &[CUBE]), (Status::Success, 5, None));
    assert_eq!(world.facts(&model), ["RobotAt(cube)"]);
    world.set_fact(&atom(OBJECT_AT, &[CUBE, DELIVERY]));
    assert_eq!(call(&mut world, "Pick", &[CUBE]).0, Status::Success);
    // Pick: del ObjectAt(o, _), post InHand(o).
    assert_eq!(world.facts(&model), ["InHand(cube)", "RobotAt(cube)"]);
    // RobotAt is exclusive: reaching the station leaves the cube.
    assert_eq!(call(&mut world, "MoveTo", &[DELIVERY]).0, Status::Success);
    assert_eq!(world.facts(&model), ["InHand(cube)", "RobotAt(delivery)"]);
    assert_eq!(call(&mut world, "Place", &[CUBE, DELIVERY]), (Status::Success, 3, None));
    assert_eq!(world.facts(&model), ["ObjectAt(cube, delivery)", "RobotAt(delivery)"]);
    // Recharge: del RobotAt(_).
    assert_eq!(call(&mut world, "Recharge", &[]).0, Status::Success);
    assert_eq!(world.facts(&model), ["BatteryOk", "ObjectAt(cube, delivery)"]);
}

#[test]
fn a_call_whose_preconditions_do_not_hold_fails_at_once_with_the_reason() {
    let mut world = world("");
    let (status, polls, reason) = call(&mut world, "Place", &[CUBE, DELIVERY]);
    assert_eq!((status, polls), (Status::Failure, 1));
    assert_eq!(reason.as_deref(), Some("pre-condition InHand(cube) does not hold"));
}

#[test]
fn a_cancelled_call_has_no_effect() {
    let model = baseline_model();
    let mut world = world("");
    let mut move_to = world.maybe_skill("MoveTo").expect("implemented");
    move_to.start(&mut world, &[CUBE]);
    assert_eq!(move_to.poll(&mut world), Status::Running);
    move_to.cancel(&mut world);
    assert!(world.facts(&model).is_empty());
}

#[test]
fn scripted_failures_hit_the_next_calls_from_their_tick_on() {
    let scenario = "[[event]]\ntick = 2\nfail = \"MoveTo(cube)\"\ncount = 2\nreason = \"path blocked\"\n";
    let mut world = world(scenario);
    assert_eq!(call(&mut world, "MoveTo", &[CUBE]).0, Status::Success, "before tick 2");
    world.advance();
    world.advance();
    assert_eq!(call(&mut world, "MoveTo", &[DELIVERY]).0, Status::Success, "other arguments");
    let failed = call(&mut world, "MoveTo", &[CUBE]);
    assert_eq!((failed.0, failed.2.as_deref()), (Status::Failure, Some("path blocked")));
    assert_eq!(call(&mut world, "MoveTo", &[CUBE]).0, Status::Failure);
    assert_eq!(call(&mut world, "MoveTo", &[CUBE]).0, Status::Success, "count = 2 is used up");
}

#[test]
fn disturbances_set_and_clear_facts_at_their_tick() {
    let model = baseline_model();
    let scenario = r#"
initial = ["RobotAt(cube)", "BatteryOk"]

[[event]]
tick = 1
set = "ObjectAt(cube, delivery)"

[[event]]
tick = 2
drop_battery = true
set = "RobotAt(delivery)"

[[event]]
tick = 3
clear = "ObjectAt(_, delivery)"
"#;
    let mut world = world(scenario);
    assert_eq!(world.facts(&model), ["BatteryOk", "RobotAt(cube)"]);
    assert!(world.disturbances_pending());
    world.advance();
    assert_eq!(world.facts(&model), ["BatteryOk", "ObjectAt(cube, delivery)", "RobotAt(cube)"]);
    world.advance();
    assert_eq!(world.facts(&model), ["ObjectAt(cube, delivery)", "RobotAt(delivery)"]);
    world.advance();
    assert_eq!(world.facts(&model), ["RobotAt(delivery)"]);
    assert!(!world.disturbances_pending());
    assert_eq!(world.time(), 3.0);
}

#[test]
fn durations_can_be_overridden_and_random_failures_follow_the_seed() {
    let mut world = world("durations = { MoveTo = 2, Pick = 7 }\n");
    assert_eq!(call(&mut world, "MoveTo", &[CUBE]).1, 2);
    assert_eq!(call(&mut world, "Pick", &[CUBE]).1, 7);

    let outcomes = |seed: u64| {
        let model = baseline_model();
        let scenario = Scenario::parse("random_failures = 0.5\n", &model).expect("parses");
        let mut world = SymbolicWorld::new(&model, &scenario, seed);
        (0..40).map(|_| call(&mut world, "MoveTo", &[CUBE]).0 == Status::Success).collect::<Vec<bool>>()
    };
    let first = outcomes(11);
    assert_eq!(first, outcomes(11));
    assert_ne!(first, outcomes(12));
    let successes = first.iter().filter(|ok| **ok).count();
    assert!((8..=32).contains(&successes), "{successes} of 40 at p = 0.5");
}

/// The error for `text`, as `line:column: message`.
fn error(text: &str) -> String {
    Scenario::parse(text, &baseline_model()).expect_err("must be refused").to_string()
}

#[test]
fn scenario_errors_name_the_line() {
    assert_eq!(
        error("name = \"x\"\n\n[[event]]\ntick = 3\nsett = \"BatteryOk\"\n"),
        "5:1: unknown field `sett`, expected one of `tick`, `set`, `clear`, `fail`, `count`, `reason`, `drop_battery`"
    );
    assert!(error("seed = 4\n").starts_with("1:1: unknown field `seed`"), "{}", error("seed = 4\n"));
    assert_eq!(
        error("initial = [\"RobotAt(cube)\",\n  \"RobotAt(kitchen)\"]\n"),
        "2:3: unknown entity `kitchen`; the policy declares: cube, delivery"
    );
    assert_eq!(
        error("[[event]]\ntick = 1\nset = \"Flying(cube)\"\n"),
        "3:7: unknown condition `Flying`; the policy declares: RobotAt, InHand, ObjectAt, BatteryOk"
    );
    assert_eq!(
        error("[[event]]\nset = \"ObjectAt(cube)\"\n"),
        "2:7: `ObjectAt` takes 2 arguments, `ObjectAt(cube)` gives 1"
    );
    assert_eq!(
        error("[[event]]\nset = \"InHand(delivery)\"\n"),
        "2:7: `delivery` is a Location, but `o` expects an Object"
    );
    assert_eq!(error("[[event]]\nset = \"InHand(_)\"\n"), "2:7: `_` is only allowed in `clear`: `InHand(_)`");
    assert_eq!(
        error("[[event]]\ntick = 4\n"),
        "1:1: an event needs one of `set`, `clear`, `fail` or `drop_battery = true`"
    );
    assert_eq!(
        error("[[event]]\nfail = \"Fly\"\n"),
        "2:8: unknown skill `Fly`; the policy declares: MoveTo, Pick, Place, Recharge"
    );
    assert_eq!(error("[[event]]\nfail = \"Pick\"\ncount = 0\n"), "3:9: count must be at least 1, not 0");
    assert_eq!(
        error("random_failures = 1.5\n"),
        "1:19: random_failures must be a probability between 0 and 1, not 1.5"
    );
    assert_eq!(error("durations = { Pick = 0 }\n"), "1:22: a duration is at least 1 tick, not 0");
    assert_eq!(error("[[event]]\ntick = -1\nclear = \"BatteryOk\"\n"), "2:8: tick must be 0 or more, not -1");
    assert!(error("[[event]\n").starts_with("1:"), "{}", error("[[event]\n"));
    assert_eq!(error("[[event]]\nset = \"InHand(cube\"\n"), "2:7: `InHand(cube`: missing `)`");
}
