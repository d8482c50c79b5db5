//! Every example compiled and run by the shared runtime's executors against the physics
//! world: each target reaches the goal in the nominal scenario, the reactive targets recover
//! from the paper's disturbances where the sequential FSM fails, and a run is the same twice.

use policyc_ir::bt::Bt;
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};
use policyc_ir::model::Model;
use policyc_runtime::{run, MemoryTrace, Outcome, Policy, RunConfig, RunSummary};
use policyc_sim::{Lab, Scenario, SimWorld};
use std::sync::Arc;

struct Example {
    name: String,
    model: Model,
    bt: Bt,
}

/// Every task of every example except the chattering ones (refused without a flag).
fn examples() -> Vec<Example> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .map(|entries| entries.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    paths.retain(|p| p.extension().is_some_and(|e| e == "pol"));
    paths.sort();
    let mut out = Vec::new();
    for path in paths {
        let file = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        if file.contains("chatter") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        let analysis =
            policyc_sema::analyze(&file, &text, &policyc_sema::Stdlib, policyc_sema::Options::default());
        assert!(!analysis.has_errors(), "{file}: {:?}", analysis.diagnostics);
        for (task, bt) in analysis.model.tasks.iter().zip(&analysis.bts) {
            let bt = bt.clone().unwrap_or_else(|| panic!("{file}: task {} has no BT", task.name));
            out.push(Example { name: format!("{file}:{}", task.name), model: analysis.model.clone(), bt });
        }
    }
    assert!(out.len() >= 8, "the examples are there: {}", out.len());
    out
}

fn example(prefix: &str) -> Example {
    examples()
        .into_iter()
        .find(|e| e.name.starts_with(prefix))
        .unwrap_or_else(|| panic!("no example {prefix}"))
}

fn config() -> RunConfig {
    RunConfig { max_ticks: 20_000, ..RunConfig::default() }
}

/// Run `example` compiled to `target` in the lab under `scenario`.
fn run_in_lab(
    lab: &Arc<Lab>,
    example: &Example,
    target: &str,
    scenario: &str,
    seed: u64,
) -> (RunSummary, SimWorld, MemoryTrace) {
    // The fixed set-up: the assertions name exact episodes.
    let scenario = Scenario::named(scenario).expect("scenario").fixed();
    let mut world = SimWorld::new(Arc::clone(lab), &scenario, seed).expect("world");
    world.bind(&example.model).unwrap_or_else(|e| panic!("{}: {e}", example.name));
    let mut trace = MemoryTrace::default();
    let (fsm, seq, hfsm);
    let policy = match target {
        "bt" => Policy::Bt(&example.bt),
        "fsm" => {
            fsm = lower_fsm(&example.bt, &example.model);
            Policy::Fsm(&fsm)
        }
        "seq-fsm" => {
            seq = lower_seq_fsm(&example.bt, &example.model);
            Policy::Fsm(&seq)
        }
        "hfsm" => {
            hfsm = lower_hfsm(&example.bt, &example.model);
            Policy::Hfsm(&hfsm)
        }
        other => panic!("unknown target {other}"),
    };
    let summary = run(&policy, &example.model, &mut world, &config(), &mut trace)
        .unwrap_or_else(|e| panic!("{}: {target}: {e}", example.name));
    (summary, world, trace)
}

fn lab() -> Arc<Lab> {
    Lab::default_lab().expect("lab")
}

#[test]
fn every_example_reaches_its_goal_on_every_target_in_the_nominal_scenario() {
    let lab = lab();
    for example in examples() {
        for target in ["bt", "fsm", "hfsm", "seq-fsm"] {
            let (summary, world, _) = run_in_lab(&lab, &example, target, "nominal", 0);
            assert!(
                summary.is_success(),
                "{}: {target}: {:?} {} after {:.1} s",
                example.name,
                summary.outcome,
                summary.reason,
                summary.time
            );
            assert!(summary.time > 5.0, "{}: {target}: the robot took time", example.name);
            assert_eq!(
                summary.skill_failures, 0,
                "{}: {target}: nothing fails in the nominal run",
                example.name
            );
            assert!(world.stats().distance_driven > 1.0);
        }
    }
}

#[test]
fn reactive_targets_recover_from_each_disturbance_and_the_sequential_fsm_does_not() {
    let lab = lab();
    let fetch = example("fetch.pol");
    for scenario in ["nav-blocked", "grasp-failure", "cube-dropped"] {
        for target in ["bt", "fsm", "hfsm"] {
            let (summary, _, _) = run_in_lab(&lab, &fetch, target, scenario, 0);
            assert!(summary.is_success(), "{scenario}: {target}: {:?} {}", summary.outcome, summary.reason);
            assert!(
                summary.recoveries >= 1 || scenario == "cube-dropped",
                "{scenario}: {target}: {summary:?}"
            );
        }
        let (summary, _, _) = run_in_lab(&lab, &fetch, "seq-fsm", scenario, 0);
        assert_eq!(summary.outcome, Outcome::Failure, "{scenario}: seq-fsm: {}", summary.reason);
        assert!(!summary.goal_holds, "{scenario}: seq-fsm");
    }
}

#[test]
fn with_a_recharge_behaviour_a_battery_drop_in_transport_is_handled() {
    let lab = lab();
    let recharge = example("recharge.pol");
    for target in ["bt", "fsm", "hfsm"] {
        let (summary, world, _) = run_in_lab(&lab, &recharge, target, "battery-drain", 0);
        assert!(summary.is_success(), "{target}: {:?} {}", summary.outcome, summary.reason);
        assert_eq!(world.stats().recharges, 1, "{target}");
        assert!(
            summary.skills.get("Recharge").is_some_and(|c| c.successes >= 1),
            "{target}: {:?}",
            summary.skills
        );
    }
}

#[test]
fn after_the_cube_is_moved_back_the_bt_fetches_it_again_and_the_fsm_has_ended() {
    let lab = lab();
    let fetch = example("fetch.pol");
    let (bt, world, _) = run_in_lab(&lab, &fetch, "bt", "cube-moved-after-done", 0);
    assert!(bt.is_success(), "{:?} {}", bt.outcome, bt.reason);
    assert_eq!(bt.skills.get("Pick(cube)").map(|c| c.successes), Some(2), "fetched twice: {:?}", bt.skills);
    assert!(world
        .recorder()
        .events
        .iter()
        .any(|e| e.text.contains("a person puts `cube1` on `fetch_table2`")));
    let (fsm, _, _) = run_in_lab(&lab, &fetch, "fsm", "cube-moved-after-done", 0);
    assert_eq!(fsm.outcome, Outcome::Success, "the FSM reached SUCCESS before the person came");
    assert_eq!(fsm.skills.get("Pick(cube)").map(|c| c.successes), Some(1));
}

/// The JSONL trace of one run, as `--trace` writes it.
fn jsonl_trace(lab: &Arc<Lab>, example: &Example, scenario: &str, seed: u64) -> Vec<u8> {
    let mut world =
        SimWorld::new(Arc::clone(lab), &Scenario::named(scenario).expect("scenario"), seed).expect("world");
    world.bind(&example.model).expect("bound");
    let mut trace = policyc_runtime::JsonlTrace::new(Vec::new());
    let summary =
        run(&Policy::Bt(&example.bt), &example.model, &mut world, &config(), &mut trace).expect("runs");
    assert!(summary.is_success(), "{}", summary.reason);
    trace.finish().expect("in memory")
}

#[test]
fn the_same_seed_gives_a_byte_identical_trace_twice() {
    let lab = lab();
    let example = example("five_cubes_recharge.pol");
    let first = jsonl_trace(&lab, &example, "random-faults", 3);
    assert!(first.len() > 1000);
    assert_eq!(first, jsonl_trace(&lab, &example, "random-faults", 3));
}

#[test]
fn the_same_seed_gives_the_same_trace_twice() {
    let lab = lab();
    let fetch = example("fetch.pol");
    let (a, world_a, trace_a) = run_in_lab(&lab, &fetch, "fsm", "cube-dropped", 9);
    let (b, world_b, trace_b) = run_in_lab(&lab, &fetch, "fsm", "cube-dropped", 9);
    assert_eq!(a, b);
    assert_eq!(format!("{:?}", trace_a.events), format!("{:?}", trace_b.events));
    assert_eq!(world_a.state_digest(), world_b.state_digest());
    assert_eq!(world_a.recorder().path, world_b.recorder().path);
}

#[test]
fn the_emergency_stop_shuts_the_robot_down_and_the_task_resumes_after_release() {
    let lab = lab();
    let example = example("emergency_stop.pol");
    for target in ["bt", "fsm", "hfsm"] {
        let (summary, world, _) = run_in_lab(&lab, &example, target, "emergency", 0);
        assert!(summary.is_success(), "{target}: {:?} {}", summary.outcome, summary.reason);
        assert_eq!(
            summary.skills.get("ShutDown").map(|c| c.successes),
            Some(1),
            "{target}: {:?}",
            summary.skills
        );
        assert!(summary.preemptions >= 1, "{target}: the running skill was stopped for the emergency");
        assert!(world.recorder().events.iter().any(|e| e.text == "emergency stop released"), "{target}");
    }
}

#[test]
fn the_five_cube_task_searches_fetches_every_cube_and_docks() {
    let lab = lab();
    let example = example("five_cubes_per_object.pol");
    let (summary, world, _) = run_in_lab(&lab, &example, "bt", "nominal", 0);
    assert!(summary.is_success(), "{}", summary.reason);
    let spec = &world.lab().spec;
    let delivery = spec.maybe_surface("delivery").expect("delivery");
    for c in 0..spec.cubes.len() {
        assert_eq!(world.surface_under_cube(c), Some(delivery), "{} delivered", spec.cubes[c].name);
    }
    assert!(world.docked());
    assert!(summary.skills.keys().any(|k| k.starts_with("Search(")), "{:?}", summary.skills);
}

/// The paper's Experiment 4 (`five_cubes.pol`, `five_cubes_recharge.pol`): one parameterless
/// Search for every marker. Both reach their goal in the lab on every reactive target, with
/// exactly one successful Search that found all five cubes; the recharge variant also under
/// `battery-drain` (`five_cubes.pol` has no Recharge and runs the battery flat there, see
/// `matrix.rs`).
#[test]
fn the_papers_five_cube_tasks_search_once_for_every_marker_on_every_reactive_target() {
    let lab = lab();
    let cases = [
        ("five_cubes.pol", "nominal"),
        ("five_cubes_recharge.pol", "nominal"),
        ("five_cubes_recharge.pol", "battery-drain"),
    ];
    for (file, scenario) in cases {
        let example = example(file);
        assert_eq!(example.bt.len(), if file == "five_cubes.pol" { 77 } else { 80 }, "{file}");
        for target in ["bt", "fsm", "hfsm"] {
            let what = format!("{file} {target} {scenario}");
            let (summary, world, _) = run_in_lab(&lab, &example, target, scenario, 0);
            assert!(summary.is_success(), "{what}: {:?} {}", summary.outcome, summary.reason);
            let search =
                summary.skills.get("Search").unwrap_or_else(|| panic!("{what}: {:?}", summary.skills));
            assert_eq!((search.successes, search.failures), (1, 0), "{what}: one tour found every marker");
            assert!(world.all_found(), "{what}");
            let spec = &world.lab().spec;
            let delivery = spec.maybe_surface("delivery").expect("delivery");
            for c in 0..spec.cubes.len() {
                assert_eq!(
                    world.surface_under_cube(c),
                    Some(delivery),
                    "{what}: {} delivered",
                    spec.cubes[c].name
                );
            }
            assert!(world.docked(), "{what}");
            if scenario == "battery-drain" {
                assert!(world.stats().recharges >= 1, "{what}: the drained battery was recharged");
            }
        }
    }
}
