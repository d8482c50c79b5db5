//! Skills that end: the reproducer (`five_cubes_recharge.pol`, BT, `random-faults`,
//! seed 24 — cube5 dropped next to the partition, `MoveTo(cube5)` Running for 789 s with the
//! robot standing still) no longer hangs in the fixed set-up where it happened, and seeded
//! random-faults runs never reach the tick limit.

use policyc_runtime::{MemoryTrace, Policy, RunConfig, TraceEvent};
use policyc_sim::{run_episode, Lab, Scenario};

fn five_cubes_recharge() -> (policyc_ir::model::Model, policyc_ir::bt::Bt) {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/five_cubes_recharge.pol");
    let text = std::fs::read_to_string(&path).expect("example");
    let analysis = policyc_sema::analyze(
        "five_cubes_recharge.pol",
        &text,
        &policyc_sema::Stdlib,
        policyc_sema::Options::default(),
    );
    assert!(!analysis.has_errors(), "{:?}", analysis.diagnostics);
    let bt = analysis.bts[0].clone().expect("a BT");
    (analysis.model, bt)
}

/// `(action, reason)` of every skill failure of the run.
fn failures(trace: &MemoryTrace) -> Vec<(String, String)> {
    trace
        .events
        .iter()
        .filter_map(|e| match e {
            TraceEvent::SkillFailure { action, reason, .. } => Some((action.to_string(), reason.to_string())),
            _ => None,
        })
        .collect()
}

fn run(scenario: &Scenario, seed: u64) -> (policyc_runtime::RunSummary, Vec<(String, String)>) {
    run_target(scenario, seed, false)
}

/// Run the BT, or with `fsm` the fault-tolerant FSM.
fn run_target(
    scenario: &Scenario,
    seed: u64,
    fsm: bool,
) -> (policyc_runtime::RunSummary, Vec<(String, String)>) {
    let (model, bt) = five_cubes_recharge();
    let lowered = policyc_ir::lower::lower_fsm(&bt, &model);
    let policy = if fsm { Policy::Fsm(&lowered) } else { Policy::Bt(&bt) };
    let lab = Lab::default_lab().expect("lab");
    // `policyc run`'s default budget: 900 s.
    let config = RunConfig { max_ticks: policyc_sim::ticks_for(900.0), ..RunConfig::default() };
    let mut trace = MemoryTrace::default();
    let episode = run_episode(&policy, &model, lab, scenario, seed, &config, &mut trace).expect("runs");
    (episode.summary, failures(&trace))
}

#[test]
fn the_seed_24_hang_no_longer_happens_the_run_ends_long_before_the_tick_limit() {
    // The cause was a path that did not end at the goal when the goal lay in the robot's own
    // grid cell (`nav::tests::a_goal_in_the_start_cell_still_ends_the_path`); MoveTo's stall
    // detection is the safety net (`world::tests::a_move_to_whose_body_is_stopped_...`).
    let scenario = Scenario::named("random-faults").expect("named").fixed();
    let (summary, failures) = run(&scenario, 24);
    assert_ne!(summary.outcome, policyc_runtime::Outcome::TickLimit, "{}; {failures:?}", summary.reason);
    assert!(summary.time < 300.0, "ended after {} s: {}", summary.time, summary.reason);
    assert!(!failures.iter().any(|(_, reason)| reason.starts_with("stalled")), "{failures:?}");
}

#[test]
fn random_faults_with_variation_never_runs_a_bt_to_the_tick_limit() {
    let scenario = Scenario::named("random-faults").expect("named");
    for seed in 0..6 {
        let (summary, failures) = run(&scenario, seed);
        assert_ne!(
            summary.outcome,
            policyc_runtime::Outcome::TickLimit,
            "seed {seed}: {}; {failures:?}",
            summary.reason
        );
    }
}

/// Seed 1472 of `random-faults` (found in a 200-episode batch): `cube4` slipped from the gripper
/// onto the rim of the base, in front of the arm. It lay neither on a top nor on the floor, so
/// `MoveTo(cube4)` failed at once with "not lying anywhere the robot can reach" and the FSM
/// restarted it 7,707 times until the tick limit. A cube within reach from where the base
/// stands is worked at from there: the FSM picks it up and delivers all five.
#[test]
fn a_cube_that_slipped_onto_the_base_is_picked_from_where_the_robot_stands() {
    let scenario = Scenario::named("random-faults").expect("named");
    let (summary, failures) = run_target(&scenario, 1472, true);
    assert!(summary.is_success(), "{:?}: {}; {} failures", summary.outcome, summary.reason, failures.len());
    let lying_nowhere = failures.iter().filter(|(_, reason)| reason.contains("not lying anywhere")).count();
    assert_eq!(lying_nowhere, 0, "{failures:?}");
}
