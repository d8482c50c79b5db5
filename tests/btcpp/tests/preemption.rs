//! The battery preemption case in BehaviorTree.CPP 4.10's default mode, against policyc's
//! runtime: `examples/recharge.pol` (`always BatteryOk` before `goal ObjectAt(cube,
//! delivery)`, so the root is a ReactiveSequence whose first child is
//! `ReactiveFallback(BatteryOk, Recharge)`), with the battery dropping while MoveTo runs —
//! once on the way to the cube and once on the way to the delivery table.
//!
//! What BT.CPP does (README "BehaviorTree.CPP, for real"): in the tick the battery drops, the
//! root ReactiveSequence ticks its first child again, the inner ReactiveFallback finds
//! BatteryOk false and ticks Recharge, whose `onStart` returns RUNNING; only then does the
//! ReactiveSequence halt its other children, and MoveTo's `onHalted` runs — after Recharge
//! has started, in the same tick. policyc's runtime cancels MoveTo first and then starts
//! Recharge. Otherwise the two agree tick for tick: the same skills start and stop at the same
//! ticks, and MoveTo starts over after the recharge.

mod common;

use common::{compare, run_btcpp_script, run_policyc_script, Example, Script, Timed};
use policyc_btcpp::skip_without_btcpp;

/// `examples/recharge.pol`, and every skill 2 ticks but MoveTo 6 (`recharge_symbolic.toml`'s).
fn recharge() -> (Example, Script) {
    let example =
        common::examples().into_iter().find(|e| e.file == "recharge.pol").expect("examples/recharge.pol");
    let mut durations = common::uniform_durations(example.model(), 2);
    durations.insert("MoveTo".to_string(), 6);
    (example, Script::new(durations))
}

/// The events of tick `tick`.
fn at(events: &[Timed], tick: u64) -> Vec<(&'static str, String)> {
    events.iter().filter(|(t, _, _)| *t == tick).map(|(_, kind, label)| (*kind, label.clone())).collect()
}

fn event(kind: &'static str, label: &str) -> (&'static str, String) {
    (kind, label.to_string())
}

#[test]
fn btcpp_starts_recharge_before_it_halts_the_running_move() {
    if skip_without_btcpp("btcpp_starts_recharge_before_it_halts_the_running_move") {
        return;
    }
    let (example, script) = recharge();
    // Two ticks into a MoveTo, with four of its six to go, the battery drops: first on the way
    // to the cube, then on the way to the delivery table (when that MoveTo starts after the
    // first recharge).
    let last_start = |script: &Script, target: &str| {
        let run = run_policyc_script(&example, script);
        let label = format!("MoveTo({target})");
        run.timed_starts().into_iter().rev().find(|(_, l)| *l == label).map(|(tick, _)| tick).expect(target)
    };
    let first = last_start(&script, "cube") + 2;
    let script = script.clearing(first, "BatteryOk");
    let second = last_start(&script, "delivery") + 2;
    let script = script.clearing(second, "BatteryOk");

    let policyc = run_policyc_script(&example, &script);
    let (btcpp, log, world) = run_btcpp_script(&example, &script, policyc.ticks + 100);
    println!("policyc: {:#?}\nBT.CPP: {:#?}", policyc.events, btcpp.events);

    // At the first drop: policyc cancels MoveTo(cube), then starts Recharge; BT.CPP starts
    // Recharge, then halts MoveTo(cube) — in the same tick.
    assert_eq!(
        at(&policyc.events, first),
        [event("cancel", "MoveTo(cube)"), event("start", "Recharge")],
        "policyc at tick {first}"
    );
    assert_eq!(
        at(&btcpp.events, first),
        [event("start", "Recharge"), event("cancel", "MoveTo(cube)")],
        "BT.CPP at tick {first}"
    );
    // For that instant both ran: the world saw Recharge start while MoveTo(cube) was running.
    let overlaps = world.overlaps();
    assert!(!overlaps.is_empty(), "BT.CPP started Recharge with MoveTo still running");
    assert_eq!(
        (overlaps[0].tick, overlaps[0].started.as_str(), overlaps[0].still_running.clone()),
        (first, "Recharge", vec!["MoveTo(cube)".to_string()])
    );
    // The second drop, with the cube in hand: MoveTo(delivery) is halted the same way.
    assert_eq!(
        at(&policyc.events, second),
        [event("cancel", "MoveTo(delivery)"), event("start", "Recharge")],
        "policyc at tick {second}"
    );
    assert_eq!(
        at(&btcpp.events, second),
        [event("start", "Recharge"), event("cancel", "MoveTo(delivery)")],
        "BT.CPP at tick {second}"
    );
    assert_eq!(log.halts(), ["MoveTo(cube)", "MoveTo(delivery)"], "nothing else is halted");
    assert_eq!(overlaps.len(), 2, "{overlaps:?}");
    assert_eq!(
        (overlaps[1].tick, overlaps[1].started.as_str(), overlaps[1].still_running.clone()),
        (second, "Recharge", vec!["MoveTo(delivery)".to_string()])
    );

    // Tick for tick otherwise: the same starts at the same ticks, the same events once BT.CPP's
    // halts are moved before the start of their tick, the same end.
    let compared = compare(&example, &script).unwrap_or_else(|err| panic!("{err}"));
    assert_eq!(compared.start_before_halt, 2);
    assert_eq!(btcpp.timed_starts(), policyc.timed_starts());
    assert!(policyc.succeeded && btcpp.succeeded);
    let recharges = policyc.starts().iter().filter(|label| *label == "Recharge").count();
    assert_eq!(recharges, 2);
}
