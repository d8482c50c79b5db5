//! Every target (BT, fault-tolerant FSM, sequential FSM, HFSM) on every case — the hand-built
//! baseline variants and every example that compiles — over a monitored symbolic world: the
//! nominal run, the paper's reactivity cases, trace equivalence between the targets, and no
//! two skills ever running at once.

mod common;

use common::*;
use policyc_runtime::{Outcome, RunConfig, TraceEvent};

fn config() -> RunConfig {
    RunConfig::default()
}

/// Checks every run must pass whatever the scenario: the world never saw two skills at once,
/// no skill was polled or cancelled while not running, and the trace agrees.
fn assert_one_skill_at_a_time(case: &Compiled, target: &str, run: &Outcome3) {
    assert!(
        run.world.max_active <= 1,
        "{}: {target}: {} skills ran at once",
        case.name,
        run.world.max_active
    );
    assert_eq!(run.world.misuse, 0, "{}: {target}: a skill was polled or cancelled while idle", case.name);
    assert_eq!(run.world.active, 0, "{}: {target}: a skill was left running after the run", case.name);
    let mut running: Option<String> = None;
    for event in &run.trace.events {
        match event {
            TraceEvent::SkillStart { action, tick, .. } => {
                assert!(
                    running.is_none(),
                    "{}: {target}: {action} started at {tick} while {running:?} runs",
                    case.name
                );
                running = Some(action.to_string());
            }
            TraceEvent::SkillSuccess { .. }
            | TraceEvent::SkillFailure { .. }
            | TraceEvent::SkillCancel { .. } => {
                assert!(
                    running.take().is_some(),
                    "{}: {target}: a skill ended that was not running",
                    case.name
                );
            }
            _ => {}
        }
    }
}

#[test]
fn every_example_compiles_once_the_planner_is_ready() {
    let examples = examples(false);
    let fetch = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/fetch.pol"))
        .expect("fetch.pol");
    let analysis =
        policyc_sema::analyze("fetch.pol", &fetch, &policyc_sema::Stdlib, policyc_sema::Options::default());
    let planner_ready = analysis.bts.iter().any(Option::is_some);
    if planner_ready {
        let files = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples"))
            .expect("examples dir")
            .filter_map(|e| e.ok())
            .filter(|e| {
                let name = e.file_name().to_string_lossy().to_string();
                name.ends_with(".pol") && !name.contains("chatter")
            })
            .count();
        let compiled: std::collections::BTreeSet<String> =
            examples.iter().map(|c| c.name.split(':').next().unwrap_or("").to_string()).collect();
        assert_eq!(compiled.len(), files, "examples that did not compile: compiled only {compiled:?}");
    } else {
        assert!(examples.is_empty());
    }
}

#[test]
fn nominal_runs_reach_the_goal_and_every_target_runs_the_same_skills() {
    for case in cases() {
        let bt = case.run("bt", "", 0, &config());
        assert_eq!(bt.summary.outcome, Outcome::Success, "{}: bt: {}", case.name, bt.summary.reason);
        assert!(bt.summary.goal_holds, "{}", case.name);
        assert_one_skill_at_a_time(&case, "bt", &bt);
        let expected = bt.trace.skill_starts();
        assert!(!expected.is_empty(), "{}", case.name);
        for target in TARGETS {
            let run = case.run(target, "", 0, &config());
            assert_eq!(
                run.summary.outcome,
                Outcome::Success,
                "{}: {target}: {}",
                case.name,
                run.summary.reason
            );
            assert!(run.summary.goal_holds, "{}: {target}", case.name);
            assert_one_skill_at_a_time(&case, target, &run);
            assert_eq!(
                run.trace.skill_starts(),
                expected,
                "{}: {target} ran other skills than the BT",
                case.name
            );
            // Nominal: the same skills at the same ticks, whatever the container.
            assert_eq!(run.trace.skill_events(), bt.trace.skill_events(), "{}: {target}", case.name);
            assert_eq!(run.summary.preemptions, 0, "{}: {target}", case.name);
        }
    }
}

#[test]
fn after_completion_an_outside_agent_undoes_the_goal_the_bt_redoes_it_the_fsm_has_ended() {
    for case in cases() {
        let nominal = case.run("bt", "", 0, &config());
        let done_at = nominal.summary.ticks;
        // The last `goal` of the task is undone a few ticks after the nominal run is over.
        let Some(goal) =
            case.model.tasks[0].goals.iter().rev().find(|g| g.kind == policyc_ir::model::GoalKind::Achieve)
        else {
            continue;
        };
        let label = case.model.atom_name(&goal.atom);
        let disturbed_at = done_at + 5;
        let scenario = format!("[[event]]\ntick = {disturbed_at}\nclear = \"{label}\"\n");
        for target in ["bt", "hfsm"] {
            let run = case.run(target, &scenario, 0, &config());
            assert_eq!(
                run.summary.outcome,
                Outcome::Success,
                "{}: {target}: {}",
                case.name,
                run.summary.reason
            );
            assert!(run.summary.goal_holds, "{}: {target} did not redo {label}", case.name);
            assert!(
                run.summary.ticks > disturbed_at,
                "{}: {target} stopped before the disturbance",
                case.name
            );
            let redone: Vec<_> =
                run.trace.skill_events().into_iter().filter(|(tick, _, _)| *tick >= disturbed_at).collect();
            assert!(!redone.is_empty(), "{}: {target} did nothing after the disturbance", case.name);
            assert_one_skill_at_a_time(&case, target, &run);
        }
        for target in ["fsm", "seq-fsm"] {
            let mut run = case.run(target, &scenario, 0, &config());
            assert_eq!(run.summary.outcome, Outcome::Success, "{}: {target}", case.name);
            assert_eq!(run.summary.ticks, done_at, "{}: {target} ends when it reaches SUCCESS", case.name);
            // The FSM has ended: time goes on without it and the goal stays undone.
            while run.world.inner.tick() <= disturbed_at {
                policyc_runtime::World::advance(&mut run.world);
            }
            assert!(!run.world.inner.holds(&goal.atom), "{}: {target}", case.name);
        }
    }
}

#[test]
fn the_paper_cube_moved_back_case_on_the_baseline() {
    let case = Compiled::new("baseline", baseline_model(), baseline_bt());
    let scenario = "[[event]]\ntick = 20\nclear = \"ObjectAt(cube, delivery)\"\n";
    let bt = case.run("bt", scenario, 0, &config());
    assert_eq!(
        bt.trace.skill_starts(),
        ["MoveTo(cube)", "Pick(cube)", "MoveTo(delivery)", "Place(cube, delivery)"].repeat(2)
    );
    let fsm = case.run("fsm", scenario, 0, &config());
    assert_eq!(
        fsm.trace.skill_starts(),
        ["MoveTo(cube)", "Pick(cube)", "MoveTo(delivery)", "Place(cube, delivery)"]
    );
    assert_eq!(fsm.summary.ticks, 13);
}

#[test]
fn battery_drop_in_transport_cancels_the_running_skill_recharges_and_resumes() {
    let mut checked = 0;
    for case in cases().into_iter().filter(Compiled::has_battery_goal) {
        let nominal = case.run("bt", "", 0, &config());
        let starts: Vec<(u64, String)> = nominal
            .trace
            .skill_events()
            .into_iter()
            .filter(|(_, kind, _)| *kind == "start")
            .map(|(tick, _, action)| (tick, action))
            .collect();
        // Drop the battery one tick into the third skill of the nominal run (in transport).
        let Some((start, interrupted)) = starts.get(2).cloned() else { continue };
        let drop_at = start + 1;
        let scenario = format!("[[event]]\ntick = {drop_at}\ndrop_battery = true\n");
        for target in ["bt", "fsm", "hfsm"] {
            let run = case.run(target, &scenario, 0, &config());
            assert_eq!(
                run.summary.outcome,
                Outcome::Success,
                "{}: {target}: {}",
                case.name,
                run.summary.reason
            );
            assert!(run.summary.goal_holds, "{}: {target}", case.name);
            let events = run.trace.skill_events();
            let at_drop: Vec<_> = events.iter().filter(|(tick, _, _)| *tick == drop_at).cloned().collect();
            assert_eq!(
                at_drop,
                vec![(drop_at, "cancel", interrupted.clone()), (drop_at, "start", "Recharge".to_string())],
                "{}: {target}",
                case.name
            );
            // After recharging, the interrupted skill runs again: the task resumes.
            let resumed = events
                .iter()
                .any(|(tick, kind, action)| *tick > drop_at && *kind == "start" && *action == interrupted);
            assert!(resumed, "{}: {target} did not resume {interrupted}", case.name);
            assert_eq!(run.summary.preemptions, 1, "{}: {target}", case.name);
            assert_one_skill_at_a_time(&case, target, &run);
        }
        // The sequential FSM has no connected state: it never recharges. It completes its plan,
        // but the `always BatteryOk` goal is false at the end.
        let seq = case.run("seq-fsm", &scenario, 0, &config());
        assert!(!seq.trace.skill_starts().contains(&"Recharge".to_string()), "{}", case.name);
        assert!(!seq.summary.goal_holds, "{}", case.name);
        assert!(!seq.summary.is_success(), "{}", case.name);
        checked += 1;
    }
    assert!(checked >= 1, "no case with `always BatteryOk` was checked");
}

/// For every ground action the nominal run starts, a scenario where its first call fails.
#[test]
fn a_single_failure_bt_fsm_hfsm_recover_the_sequential_fsm_ends() {
    for case in cases() {
        let nominal = case.run("bt", "", 0, &config()).trace.skill_starts();
        let mut distinct: Vec<String> = nominal.clone();
        distinct.dedup();
        distinct.sort();
        distinct.dedup();
        for failing in &distinct {
            let scenario = format!("[[event]]\nfail = \"{failing}\"\nreason = \"scripted\"\n");
            let bt = case.run("bt", &scenario, 0, &config());
            let hfsm = case.run("hfsm", &scenario, 0, &config());
            let fsm = case.run("fsm", &scenario, 0, &config());
            let seq = case.run("seq-fsm", &scenario, 0, &config());
            for (target, run) in [("bt", &bt), ("hfsm", &hfsm), ("fsm", &fsm)] {
                assert!(
                    run.summary.is_success(),
                    "{}: {target} with {failing} failing: {}",
                    case.name,
                    run.summary.reason
                );
                assert_eq!(run.summary.skill_failures, 1, "{}: {target}", case.name);
                assert_eq!(run.summary.recoveries, 1, "{}: {target}", case.name);
                assert_one_skill_at_a_time(&case, target, run);
            }
            assert_one_skill_at_a_time(&case, "seq-fsm", &seq);
            assert_eq!(
                seq.summary.outcome,
                Outcome::Failure,
                "{}: seq-fsm with {failing} failing",
                case.name
            );
            assert!(seq.summary.reason.contains(failing.as_str()), "{}", seq.summary.reason);
            assert!(seq.summary.reason.contains("no recovery"), "{}", seq.summary.reason);

            // The HFSM mimics the BT exactly: same skill events at the same ticks.
            assert_eq!(hfsm.trace.skill_events(), bt.trace.skill_events(), "{}: {failing}", case.name);
            let bt_starts = bt.trace.skill_starts();
            let fsm_starts = fsm.trace.skill_starts();
            match case.alternative_of(failing) {
                None => assert_eq!(fsm_starts, bt_starts, "{}: fsm vs bt with {failing} failing", case.name),
                Some(alternative) => {
                    // By design: after the primary fails, the BT's memoryless Fallback starts the
                    // alternative, then on the next tick retries the primary first (cancelling
                    // the alternative); the FSM stays in the alternative state until it succeeds.
                    let failed_at = bt_starts.iter().position(|a| a == failing).expect("primary ran");
                    assert_eq!(bt_starts[failed_at + 1], alternative, "{}", case.name);
                    assert_eq!(
                        &bt_starts[failed_at + 2],
                        failing,
                        "{}: the BT retries the primary",
                        case.name
                    );
                    let mut expected = bt_starts.clone();
                    expected.remove(failed_at + 2);
                    assert_eq!(fsm_starts, expected, "{}: the FSM keeps the alternative", case.name);
                    let cancelled = bt
                        .trace
                        .skill_events()
                        .iter()
                        .any(|(_, kind, action)| *kind == "cancel" && *action == alternative);
                    assert!(cancelled, "{}: the BT cancels {alternative}", case.name);
                }
            }
        }
    }
}

#[test]
fn seeded_random_failures_every_target_stays_one_skill_at_a_time_and_deterministic() {
    for case in cases() {
        for target in TARGETS {
            for seed in 0..6 {
                let scenario = "random_failures = 0.25\n";
                let run = case.run(target, scenario, seed, &RunConfig { max_ticks: 2_000, ..config() });
                assert_one_skill_at_a_time(&case, target, &run);
                if target != "seq-fsm" && run.summary.outcome != Outcome::Chattering {
                    assert!(
                        run.summary.is_success(),
                        "{}: {target} seed {seed}: {}",
                        case.name,
                        run.summary.reason
                    );
                }
                let again = case.run(target, scenario, seed, &RunConfig { max_ticks: 2_000, ..config() });
                assert_eq!(again.trace.events, run.trace.events, "{}: {target} seed {seed}", case.name);
            }
        }
    }
}

#[test]
fn jsonl_traces_are_byte_identical_for_the_same_seed_on_every_target() {
    let cases = cases();
    let case = cases.iter().find(|c| c.has_battery_goal()).expect("a recharge case");
    let scenario = policyc_runtime::Scenario::parse(
        "random_failures = 0.2\n[[event]]\ntick = 9\ndrop_battery = true\n",
        &case.model,
    )
    .expect("parses");
    for target in TARGETS {
        let bytes = |seed: u64| {
            let mut world = policyc_runtime::SymbolicWorld::new(&case.model, &scenario, seed);
            let mut trace = policyc_runtime::JsonlTrace::new(Vec::new());
            policyc_runtime::run(&case.policy(target), &case.model, &mut world, &config(), &mut trace)
                .expect("binds");
            trace.finish().expect("in memory")
        };
        let first = bytes(5);
        assert!(!first.is_empty());
        assert_eq!(first, bytes(5), "{target}");
    }
}

#[test]
fn one_skill_object_per_ground_action_whatever_the_container() {
    let case = &example("five_cubes.pol")[0];
    let distinct: std::collections::BTreeSet<String> = case
        .bt
        .nodes
        .iter()
        .filter_map(|node| match &node.kind {
            policyc_ir::bt::NodeKind::Action(action) => Some(case.model.action_name(action)),
            _ => None,
        })
        .collect();
    // MoveTo(delivery) is five steps of the FSM, five nodes of the BT: still one skill object.
    let moves = case.fsm.states.iter().filter(|s| s.name.starts_with("MoveTo(delivery)")).count();
    assert_eq!(moves, 5);
    for target in TARGETS {
        let run = case.run(target, "", 0, &config());
        assert_eq!(run.world.skills_created.get() as usize, distinct.len(), "{target}");
        assert_eq!(run.summary.skills.len(), distinct.len(), "{target}");
        if target != "seq-fsm" {
            assert_eq!(run.summary.skills["MoveTo(delivery)"].starts, 5, "{target}");
        }
    }
}
