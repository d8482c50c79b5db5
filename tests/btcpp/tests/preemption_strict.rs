//! The battery preemption case of `preemption.rs` with BT.CPP's reactive nodes in their
//! strict mode, `ReactiveSequence::EnableException(true)` (and ReactiveFallback's): a
//! reactive node whose child other than the one running returns RUNNING throws. That is a
//! process-wide switch, so this test binary holds this one test only.
//!
//! In the tick the battery drops, the root ReactiveSequence's first child (the recharge
//! Fallback) returns RUNNING while the second (the fetch subtree, MoveTo) was the running one:
//! Recharge has started, the sequence halts MoveTo and then throws "only a single child can
//! return RUNNING". policyc's trees rely on exactly this switch of running child (every
//! `always` goal preempts that way), so they need BT.CPP's default mode.

mod common;

use policyc_btcpp::model_world::ModelWorld;
use policyc_btcpp::{set_reactive_exceptions, skip_without_btcpp, EventKind, Status, Tree};

#[test]
fn in_strict_mode_btcpp_throws_when_recharge_preempts_move() {
    if skip_without_btcpp("in_strict_mode_btcpp_throws_when_recharge_preempts_move") {
        return;
    }
    let example = common::examples().into_iter().find(|e| e.file == "recharge.pol").expect("recharge.pol");
    // MoveTo(cube) starts at tick 0 and takes 6 ticks; the battery drops at tick 2.
    let mut world = ModelWorld::new(example.model(), 2).with_duration("MoveTo", 6).clear_at(2, "BatteryOk");
    let xml = example.xml();
    set_reactive_exceptions(true);
    let result = (|| {
        let mut tree = Tree::load(&xml, &mut world)?;
        let mut statuses = Vec::new();
        let mut events = Vec::new();
        let error = loop {
            match tree.tick() {
                Ok(status) => statuses.push(status),
                Err(error) => break error,
            }
            events.extend(tree.take_events());
            if tree.ticks() >= 10 {
                return Err("no exception within 10 ticks".to_string());
            }
            tree.advance();
        };
        events.extend(tree.take_events());
        Ok((statuses, events, error, tree.ticks()))
    })();
    set_reactive_exceptions(false);
    let (statuses, events, error, ticks) = result.expect("runs until the exception");
    assert_eq!(statuses, [Status::Running, Status::Running], "ticks 0 and 1 run MoveTo");
    assert_eq!(ticks, 3, "the third tick (2) throws");
    assert!(error.contains("only a single child can return RUNNING"), "{error}");
    let in_tick_2: Vec<(EventKind, String)> =
        events.iter().filter(|e| e.tick == 2).map(|e| (e.kind, e.label())).collect();
    assert_eq!(
        in_tick_2,
        [(EventKind::Start, "Recharge".to_string()), (EventKind::Halt, "MoveTo(cube)".to_string())],
        "Recharge started and MoveTo halted before the throw"
    );
}
