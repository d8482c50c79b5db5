//! The executors' status reports, as `ViewTrace` writes them for `policyc view`: per tick, the
//! nodes that changed status; the running ones are exactly the active path the `tick` event
//! names; a node running before and not ticked now is `halted`, in the tick its skill is
//! cancelled; and asking for statuses changes nothing else in the trace.

mod common;

use std::collections::BTreeMap;

use common::*;
use policyc_runtime::trace::PolicyGraph;
use policyc_runtime::{
    run, MemoryTrace, NodeStatus, RunConfig, Scenario, SymbolicWorld, TraceEvent, ViewTrace,
};

/// Run `target` with statuses; the events, and every tick's full status map (replayed deltas).
fn traced(
    case: &Compiled,
    target: &str,
    scenario: &str,
) -> (Vec<TraceEvent<'static>>, Vec<BTreeMap<u32, NodeStatus>>) {
    let scenario = Scenario::parse(scenario, &case.model).expect("scenario");
    let mut world = SymbolicWorld::new(&case.model, &scenario, 0);
    let policy = case.policy(target);
    let mut trace = ViewTrace::new(MemoryTrace::default())
        .with_header(PolicyGraph::of(&policy, &case.model).into_event());
    run(&policy, &case.model, &mut world, &RunConfig::default(), &mut trace).expect("binds");
    let events = trace.into_inner().events;
    let mut now: BTreeMap<u32, NodeStatus> = BTreeMap::new();
    let mut per_tick = Vec::new();
    for event in &events {
        match event {
            TraceEvent::Statuses { set, .. } => {
                for &(id, status) in set.iter() {
                    now.insert(id, status);
                }
            }
            TraceEvent::Tick { tick, .. } => {
                assert_eq!(*tick as usize, per_tick.len(), "one tick event per tick");
                per_tick.push(
                    now.iter().filter(|(_, s)| **s != NodeStatus::Idle).map(|(&i, &s)| (i, s)).collect(),
                );
            }
            _ => {}
        }
    }
    (events, per_tick)
}

fn with(statuses: &BTreeMap<u32, NodeStatus>, wanted: NodeStatus) -> Vec<u32> {
    statuses.iter().filter(|(_, &s)| s == wanted).map(|(&id, _)| id).collect()
}

#[test]
fn the_header_follows_begin_and_statuses_come_before_their_tick() {
    let case = Compiled::new("baseline", baseline_model(), baseline_bt());
    let (events, _) = traced(&case, "bt", "");
    assert!(matches!(events[0], TraceEvent::Begin { trace_version: 2, .. }));
    match &events[1] {
        TraceEvent::Graph(graph) => {
            assert_eq!((graph.shape, graph.nodes.len()), ("bt", case.bt.len()));
            assert_eq!(graph.nodes[8].label, "MoveTo(cube)");
        }
        other => panic!("the graph second, not {other:?}"),
    }
    for pair in events.windows(2) {
        if let TraceEvent::Statuses { tick, .. } = &pair[0] {
            assert!(matches!(&pair[1], TraceEvent::Tick { tick: t, .. } if t == tick), "{pair:?}");
        }
    }
}

#[test]
fn the_running_nodes_are_the_active_path_of_every_tick_on_every_tree_target() {
    for case in cases() {
        for target in ["bt", "hfsm"] {
            let (events, per_tick) = traced(&case, target, "");
            let mut checked = 0;
            for event in &events {
                let TraceEvent::Tick { tick, status, path, .. } = event else { continue };
                let running = with(&per_tick[*tick as usize], NodeStatus::Running);
                if status == "running" {
                    let mut on_path = path.to_vec();
                    on_path.sort_unstable();
                    assert_eq!(running, on_path, "{} {target} tick {tick}", case.name);
                    checked += 1;
                } else {
                    assert!(running.is_empty(), "{} {target} tick {tick}: {running:?}", case.name);
                }
            }
            assert!(checked > 5, "{} {target}", case.name);
        }
    }
}

#[test]
fn the_fsm_marks_the_state_it_is_in_running() {
    for case in cases() {
        for target in ["fsm", "seq-fsm"] {
            let (events, per_tick) = traced(&case, target, "");
            for event in &events {
                let TraceEvent::Tick { tick, status, path, .. } = event else { continue };
                let running = with(&per_tick[*tick as usize], NodeStatus::Running);
                if status == "running" {
                    assert_eq!(running, path.to_vec(), "{} {target} tick {tick}", case.name);
                }
            }
        }
    }
}

#[test]
fn a_node_whose_skill_is_halted_is_grey_in_that_tick_and_idle_after() {
    // The battery drops one tick into the third skill (in transport): it is halted for Recharge.
    let case = cases().into_iter().find(Compiled::has_battery_goal).expect("a recharge case");
    let nominal = case.run("bt", "", 0, &RunConfig::default());
    let third = nominal.trace.skill_events().into_iter().filter(|(_, kind, _)| *kind == "start").nth(2);
    let drop_at = third.expect("three skills in the nominal run").0 + 1;
    let scenario = format!("[[event]]\ntick = {drop_at}\ndrop_battery = true\n");
    for target in ["bt", "hfsm", "fsm"] {
        let (events, per_tick) = traced(&case, target, &scenario);
        let (tick, node) = events
            .iter()
            .find_map(|e| match e {
                TraceEvent::SkillCancel { tick, node, reason, .. } if !reason.contains("run ended") => {
                    Some((*tick, *node))
                }
                _ => None,
            })
            .unwrap_or_else(|| panic!("{target}: a skill is cancelled"));
        let tick = tick as usize;
        assert_eq!(per_tick[tick - 1].get(&node), Some(&NodeStatus::Running), "{target}: running before");
        assert_eq!(per_tick[tick].get(&node), Some(&NodeStatus::Halted), "{target}: halted at tick {tick}");
        assert_ne!(per_tick[tick + 1].get(&node), Some(&NodeStatus::Halted), "{target}: not halted again");
    }
}

#[test]
fn asking_for_statuses_changes_nothing_else() {
    for case in cases() {
        for target in TARGETS {
            let scenario = "random_failures = 0.3\n";
            let (events, _) = traced(&case, target, scenario);
            let parsed = Scenario::parse(scenario, &case.model).expect("scenario");
            let mut world = SymbolicWorld::new(&case.model, &parsed, 0);
            let mut plain = MemoryTrace::default();
            run(&case.policy(target), &case.model, &mut world, &RunConfig::default(), &mut plain)
                .expect("binds");
            let rest: Vec<_> = events
                .into_iter()
                .filter(|e| !matches!(e, TraceEvent::Statuses { .. } | TraceEvent::Graph(_)))
                .collect();
            assert_eq!(rest, plain.events, "{} {target}", case.name);
        }
    }
}
