//! The ticking API on hand-written trees: what BT.CPP 4.10's reactive nodes do when another
//! child becomes RUNNING, its built-in decorators (`RetryUntilSuccessful`, `Timeout`,
//! `Delay` — the BT.CPP nodes of policyc's `retry` / `timeout` / `backoff`) around our
//! actions, ticks spaced in wall time, and errors raised while ticking.

mod common;

use std::time::{Duration, Instant};

use common::examples;
use policyc_btcpp::model_world::ModelWorld;
use policyc_btcpp::{
    run, run_with, skip_without_btcpp, EventKind, RunOptions, ScriptedWorld, Status, StopWhen, Tree,
};
use policyc_ir::model::Model;

/// The model of `examples/fetch.pol` (MoveTo, Pick, Place; RobotAt, InHand, ObjectAt).
fn fetch_model() -> Model {
    examples().into_iter().find(|e| e.file == "fetch.pol").expect("examples/fetch.pol").model().clone()
}

/// A file with `body` as the main tree and fetch's Actions and Conditions in the model.
fn tree(body: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="T">
    <BehaviorTree ID="T">
{body}
    </BehaviorTree>
    <TreeNodesModel>
        <Action ID="MoveTo"><input_port name="target" type="std::string"/></Action>
        <Action ID="Pick"><input_port name="o" type="std::string"/></Action>
        <Action ID="Place"><input_port name="o" type="std::string"/><input_port name="at" type="std::string"/></Action>
        <Condition ID="RobotAt"><input_port name="target" type="std::string"/></Condition>
        <Condition ID="InHand"><input_port name="o" type="std::string"/></Condition>
        <Condition ID="ObjectAt"><input_port name="o" type="std::string"/><input_port name="at" type="std::string"/></Condition>
    </TreeNodesModel>
</root>
"#
    )
}

/// `(tick, kind, label)` of every event.
fn events(log: &policyc_btcpp::RunLog) -> Vec<(usize, EventKind, String)> {
    log.events.iter().map(|e| (e.tick, e.kind, e.label())).collect()
}

#[test]
fn a_reactive_fallback_starts_the_new_running_child_before_it_halts_the_old_one() {
    if skip_without_btcpp("a_reactive_fallback_starts_the_new_running_child_before_it_halts_the_old_one") {
        return;
    }
    // safe_move.pol's Fallback: MoveTo fails once, SafeMoveTo (the second achiever) runs, and
    // on the next tick the memoryless Fallback gives MoveTo another go. BT.CPP ticks MoveTo
    // (onStart: RUNNING) and only then halts every other child, SafeMoveTo included.
    // Pick stands in for SafeMoveTo (any second action shows the order); InHand(cube) stays
    // false, so the Fallback never ends through its condition, and RobotAt(cube) holds, so
    // Pick's pre-condition does.
    let xml = tree(
        r#"        <ReactiveFallback>
            <InHand o="cube"/>
            <MoveTo target="cube"/>
            <Pick o="cube"/>
        </ReactiveFallback>"#,
    );
    let mut world =
        ModelWorld::new(&fetch_model(), 3).fail_next("MoveTo(cube)", 1).with_fact("RobotAt(cube)");
    let log = run(&xml, &mut world, 10).expect("runs");
    let order = events(&log);
    let start_move = (3, EventKind::Start, "MoveTo(cube)".to_string());
    let halt_pick = (3, EventKind::Halt, "Pick(cube)".to_string());
    assert_eq!(
        &order[..6],
        [
            (0, EventKind::Start, "MoveTo(cube)".to_string()),
            (2, EventKind::Failure, "MoveTo(cube)".to_string()),
            (2, EventKind::Start, "Pick(cube)".to_string()),
            start_move,
            halt_pick,
            (5, EventKind::Success, "MoveTo(cube)".to_string()),
        ],
        "{order:#?}"
    );
    // For an instant two actions ran: the world saw MoveTo start while Pick was running.
    let overlaps = world.overlaps();
    assert_eq!(overlaps.len(), 1, "{overlaps:?}");
    assert_eq!((overlaps[0].tick, overlaps[0].started.as_str()), (3, "MoveTo(cube)"));
    assert_eq!(overlaps[0].still_running, ["Pick(cube)"]);
    assert_eq!(log.statuses.last(), Some(&Status::Success));
}

#[test]
fn a_reactive_sequence_restarts_a_finished_action_child_and_halts_the_running_one_after() {
    if skip_without_btcpp(
        "a_reactive_sequence_restarts_a_finished_action_child_and_halts_the_running_one_after",
    ) {
        return;
    }
    // Two actions directly under a ReactiveSequence: MoveTo succeeds, Pick starts, and the
    // RUNNING Pick makes the sequence reset MoveTo to IDLE; the next tick starts MoveTo again
    // (a second child's RUNNING while another runs: no exception by default), and halts Pick
    // after that start. (policyc never emits this shape: a Sequence's children are Fallbacks
    // whose Condition is what the action achieved.)
    let xml = tree(
        r#"        <ReactiveSequence>
            <MoveTo target="cube"/>
            <Pick o="cube"/>
        </ReactiveSequence>"#,
    );
    let mut world = ModelWorld::new(&fetch_model(), 2);
    let log = run(&xml, &mut world, 4).expect("runs");
    assert_eq!(
        events(&log)[..5],
        [
            (0, EventKind::Start, "MoveTo(cube)".to_string()),
            (1, EventKind::Success, "MoveTo(cube)".to_string()),
            (1, EventKind::Start, "Pick(cube)".to_string()),
            (2, EventKind::Start, "MoveTo(cube)".to_string()),
            (2, EventKind::Halt, "Pick(cube)".to_string()),
        ]
    );
    assert_eq!(log.statuses, [Status::Running; 4]);
}

#[test]
fn retry_until_successful_restarts_a_failed_action_in_the_same_tick() {
    if skip_without_btcpp("retry_until_successful_restarts_a_failed_action_in_the_same_tick") {
        return;
    }
    let xml = tree(
        r#"        <ReactiveFallback>
            <RobotAt target="cube"/>
            <RetryUntilSuccessful num_attempts="3">
                <MoveTo target="cube"/>
            </RetryUntilSuccessful>
        </ReactiveFallback>"#,
    );
    let outline = policyc_btcpp::check(&xml).expect("loads");
    assert!(
        outline.text.contains("    RetryUntilSuccessful num_attempts=3\n        MoveTo target=cube\n"),
        "{}",
        outline.text
    );

    // Two failures, then success: three starts, the retries in the tick of the failure.
    let mut world = ModelWorld::new(&fetch_model(), 2).fail_next("MoveTo(cube)", 2);
    let log = run(&xml, &mut world, 20).expect("runs");
    assert_eq!(
        log.timed_starts(),
        [(0, "MoveTo(cube)".into()), (1, "MoveTo(cube)".into()), (2, "MoveTo(cube)".into())]
    );
    assert_eq!(log.statuses, [Status::Running, Status::Running, Status::Running, Status::Success]);
    assert!(world.holds("RobotAt(cube)"));

    // Three failures exhaust the attempts: the root fails.
    let mut world = ModelWorld::new(&fetch_model(), 2).fail_next("MoveTo(cube)", 3);
    let options = RunOptions { max_ticks: 20, tick_interval: None, stop_when: StopWhen::Completed };
    let log = run_with(&xml, &mut world, &options).expect("runs");
    assert_eq!(log.starts().len(), 3);
    assert_eq!(log.statuses.last(), Some(&Status::Failure));
}

/// A world that notes the wall-clock time of every start.
struct Clocked {
    inner: ModelWorld,
    begun: Instant,
    starts: Vec<(String, Duration)>,
}

impl ScriptedWorld for Clocked {
    fn condition(&mut self, name: &str, args: &[String]) -> bool {
        self.inner.condition(name, args)
    }
    fn start(&mut self, name: &str, args: &[String]) -> Status {
        self.starts.push((policyc_btcpp::label(name, args), self.begun.elapsed()));
        self.inner.start(name, args)
    }
    fn running(&mut self, name: &str, args: &[String]) -> Status {
        self.inner.running(name, args)
    }
    fn halted(&mut self, name: &str, args: &[String]) {
        self.inner.halted(name, args)
    }
    fn advance(&mut self) {
        self.inner.advance()
    }
}

#[test]
fn timeout_halts_an_action_that_outlasts_its_wall_clock_budget() {
    if skip_without_btcpp("timeout_halts_an_action_that_outlasts_its_wall_clock_budget") {
        return;
    }
    let xml = tree(
        r#"        <Timeout msec="40">
            <MoveTo target="cube"/>
        </Timeout>"#,
    );
    // MoveTo would take 10,000 ticks of 5 ms: the 40 ms timeout ends it long before.
    let mut world = ModelWorld::new(&fetch_model(), 10_000);
    let options = RunOptions {
        max_ticks: 5_000,
        tick_interval: Some(Duration::from_millis(5)),
        stop_when: StopWhen::Completed,
    };
    let begun = Instant::now();
    let log = run_with(&xml, &mut world, &options).expect("runs");
    let elapsed = begun.elapsed();
    assert_eq!(log.statuses.last(), Some(&Status::Failure), "{:?}", log.statuses);
    assert_eq!(log.starts(), ["MoveTo(cube)"]);
    assert_eq!(log.halts(), ["MoveTo(cube)"], "the timeout halts the action");
    assert!(elapsed >= Duration::from_millis(40), "ended after {elapsed:?}");
    assert!(!world.holds("RobotAt(cube)"));
}

#[test]
fn delay_starts_its_child_once_the_wall_clock_delay_has_passed() {
    if skip_without_btcpp("delay_starts_its_child_once_the_wall_clock_delay_has_passed") {
        return;
    }
    let xml = tree(
        r#"        <Delay delay_msec="40">
            <MoveTo target="cube"/>
        </Delay>"#,
    );
    let mut world =
        Clocked { inner: ModelWorld::new(&fetch_model(), 2), begun: Instant::now(), starts: Vec::new() };
    let options = RunOptions {
        max_ticks: 5_000,
        tick_interval: Some(Duration::from_millis(5)),
        stop_when: StopWhen::Success,
    };
    let log = run_with(&xml, &mut world, &options).expect("runs");
    assert_eq!(log.statuses.last(), Some(&Status::Success));
    assert_eq!(log.starts(), ["MoveTo(cube)"]);
    let (_, at) = &world.starts[0];
    assert!(*at >= Duration::from_millis(40), "MoveTo started after {at:?}");
    assert!(log.timed_starts()[0].0 >= 1, "the first tick only arms the delay");
    assert!(log.statuses.len() >= 3);
}

#[test]
fn the_tree_api_ticks_one_at_a_time_and_halts_on_request() {
    if skip_without_btcpp("the_tree_api_ticks_one_at_a_time_and_halts_on_request") {
        return;
    }
    let xml = tree(r#"        <MoveTo target="delivery"/>"#);
    let mut world = ModelWorld::new(&fetch_model(), 3);
    {
        let mut tree = Tree::load(&xml, &mut world).expect("loads");
        assert_eq!(tree.tick(), Ok(Status::Running));
        tree.advance();
        assert_eq!(tree.tick(), Ok(Status::Running));
        assert_eq!(tree.ticks(), 2);
        tree.halt().expect("halts");
        let kinds: Vec<(usize, EventKind)> = tree.take_events().iter().map(|e| (e.tick, e.kind)).collect();
        assert_eq!(kinds, [(0, EventKind::Start), (1, EventKind::Halt)]);
        assert_eq!(tree.outline().expect("outline").text, "MoveTo target=delivery\n");
    }
    assert!(!world.holds("RobotAt(delivery)"), "a halted call has no effect");
    assert_eq!(world.calls(), [(0, "MoveTo(delivery)".to_string())]);
}

#[test]
fn a_node_without_its_port_value_is_an_error_when_ticked() {
    if skip_without_btcpp("a_node_without_its_port_value_is_an_error_when_ticked") {
        return;
    }
    // BT.CPP loads a node whose attribute is missing; reading the port fails at the tick.
    let xml = tree(r#"        <MoveTo/>"#);
    policyc_btcpp::check(&xml).expect("BT.CPP loads it");
    let error = run(&xml, &mut ModelWorld::new(&fetch_model(), 2), 3).expect_err("a tick reads the port");
    assert!(error.contains("target") && error.contains("MoveTo"), "{error}");
}

#[test]
#[should_panic(expected = "BT.CPP asked for condition Lost")]
fn a_panic_in_the_world_comes_back_as_the_same_panic() {
    if skip_without_btcpp("a_panic_in_the_world_comes_back_as_the_same_panic") {
        panic!("BT.CPP asked for condition Lost (skipped)");
    }
    // fetch's model (with the stdlib) has no Lost: the world panics inside the tick, in a callback from C++.
    let xml = tree(r#"        <Lost/>"#).replace(
        "<Condition ID=\"RobotAt\">",
        "<Condition ID=\"Lost\"/>\n        <Condition ID=\"RobotAt\">",
    );
    let result = run(&xml, &mut ModelWorld::new(&fetch_model(), 2), 3);
    panic!("the world did not panic: {result:?}");
}
