//! Executor speed on the symbolic world, without tracing: ns per BT tick and per visited node
//! for the 14-node baseline and a 1k-goal (14k-node) BT, ns per FSM and HFSM step.
//!
//! Every case is measured in steady state: one skill runs "forever" (a duration of 10^9 ticks)
//! so each iteration is one full tick from the root to that skill and one poll. For the 1k-goal
//! tree, the first 999 goals already hold, so a tick checks all of them and then walks the last
//! goal's subtree down to its MoveTo: 2 008 visited nodes per tick.
//!
//! `cargo bench -p policyc-runtime --bench tick -- --warm-up-time 1 --measurement-time 3`

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use common::*;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use policyc_runtime::{NoTrace, RunConfig, Scenario, Session, SymbolicWorld};

fn session(case: &Compiled, target: &str, scenario: &str) -> (Session<SymbolicWorld>, SymbolicWorld) {
    let scenario = Scenario::parse(scenario, &case.model).expect("scenario");
    let mut world = SymbolicWorld::new(&case.model, &scenario, 0);
    let config = RunConfig { max_ticks: u64::MAX, ..RunConfig::default() };
    let mut session = Session::new(&case.policy(target), &case.model, &world, &config).expect("binds");
    // Reach steady state (the long skill has started).
    for _ in 0..3 {
        session.step(&mut world, &mut NoTrace);
    }
    (session, world)
}

const FOREVER: &str = "durations = { MoveTo = 1000000000 }\n";

fn large_case(goals: usize) -> (Compiled, String) {
    let (model, bt) = many_goals(goals);
    // Every goal but the last already holds.
    let initial: Vec<String> = (0..goals - 1).map(|i| format!("\"ObjectAt(cube{i}, delivery)\"")).collect();
    let scenario = format!("{FOREVER}initial = [{}]\n", initial.join(", "));
    (Compiled::new(&format!("{goals} goals"), model, bt), scenario)
}

fn bench_bt(c: &mut Criterion) {
    let baseline = Compiled::new("baseline", baseline_model(), baseline_bt());
    let (large, large_scenario) = large_case(1_000);
    let mut group = c.benchmark_group("bt_tick");
    for (name, case, scenario) in
        [("baseline_14_nodes", &baseline, FOREVER), ("1k_goals_14k_nodes", &large, large_scenario.as_str())]
    {
        let (mut session, mut world) = session(case, "bt", scenario);
        let visited = session.last_visited();
        eprintln!("{name}: {} nodes, {visited} visited per tick", session.size());
        // Throughput in elements = visited nodes: criterion prints nodes/s; 1e9 / that = ns/node.
        group.throughput(Throughput::Elements(visited));
        group.bench_function(name, |b| b.iter(|| black_box(session.step(&mut world, &mut NoTrace))));
    }
    group.finish();
}

fn bench_fsm(c: &mut Criterion) {
    let baseline = Compiled::new("baseline", baseline_model(), baseline_bt());
    let (model, bt) = recharge_model_and_bt();
    let recharge = Compiled::new("recharge", model, bt);
    let (large, large_scenario) = large_case(1_000);
    let mut group = c.benchmark_group("step");
    group.throughput(Throughput::Elements(1));
    for (name, case, target, scenario) in [
        ("fsm_baseline", &baseline, "fsm", FOREVER),
        ("fsm_recharge_preempt_check", &recharge, "fsm", FOREVER),
        ("seq_fsm_baseline", &baseline, "seq-fsm", FOREVER),
        ("fsm_1k_goals", &large, "fsm", large_scenario.as_str()),
        ("hfsm_baseline", &baseline, "hfsm", FOREVER),
        ("hfsm_1k_goals", &large, "hfsm", large_scenario.as_str()),
    ] {
        let (mut session, mut world) = session(case, target, scenario);
        eprintln!("{name}: {} states/containers", session.size());
        group.bench_function(name, |b| b.iter(|| black_box(session.step(&mut world, &mut NoTrace))));
    }
    group.finish();
}

criterion_group!(benches, bench_bt, bench_fsm);
criterion_main!(benches);
