//! Real-time factor of the simulator: the paper's five-cube task with recharge
//! (`examples/five_cubes_recharge.pol`) run by the shared runtime against the physics lab,
//! under the `battery-drain` scenario (one recharge), per target. The goal is at least 500×
//! real time on one core. Criterion times whole episodes; the factor (simulated seconds per
//! wall-clock second) is printed before the measurements.
//!
//! A second group runs the same task in the `nominal` scenario with seeded variation on (the
//! base's body, perception misses and noise, varied set-ups): the BT on one core, seeds 1..=8
//! per iteration. Its goal is at least 2,000× real time.
//!
//! `cargo bench -p policyc-sim --bench realtime`

use criterion::{criterion_group, criterion_main, Criterion};
use policyc_ir::bt::Bt;
use policyc_ir::lower::{lower_fsm, lower_hfsm};
use policyc_ir::model::Model;
use policyc_runtime::{run, NoTrace, Policy, RunConfig, RunSummary};
use policyc_sim::{Lab, Scenario, SimWorld};
use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

fn compile(file: &str) -> (Model, Bt) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
    let analysis =
        policyc_sema::analyze(file, &text, &policyc_sema::Stdlib, policyc_sema::Options::default());
    assert!(!analysis.has_errors(), "{file}: {:?}", analysis.diagnostics);
    let bt = analysis.bts.first().cloned().flatten().unwrap_or_else(|| panic!("{file}: no BT"));
    (analysis.model, bt)
}

fn episode(lab: &Arc<Lab>, model: &Model, policy: &Policy<'_>, scenario: &Scenario) -> RunSummary {
    episode_with_seed(lab, model, policy, scenario, 1)
}

fn episode_with_seed(
    lab: &Arc<Lab>,
    model: &Model,
    policy: &Policy<'_>,
    scenario: &Scenario,
    seed: u64,
) -> RunSummary {
    let mut world = SimWorld::new(Arc::clone(lab), scenario, seed).expect("world");
    world.bind(model).expect("bound");
    let config = RunConfig { max_ticks: 50_000, ..RunConfig::default() };
    let summary = run(policy, model, &mut world, &config, &mut NoTrace).expect("runs");
    assert!(summary.is_success(), "{}", summary.reason);
    summary
}

fn realtime(c: &mut Criterion) {
    let lab = Lab::default_lab().expect("lab");
    let (model, bt) = compile("five_cubes_recharge.pol");
    let fsm = lower_fsm(&bt, &model);
    let hfsm = lower_hfsm(&bt, &model);
    let scenario = Scenario::named("battery-drain").expect("scenario");
    let policies = [("bt", Policy::Bt(&bt)), ("fsm", Policy::Fsm(&fsm)), ("hfsm", Policy::Hfsm(&hfsm))];

    for (name, policy) in &policies {
        let episodes = 20;
        let started = Instant::now();
        let mut sim_time = 0.0;
        let mut ticks = 0;
        for _ in 0..episodes {
            let summary = episode(&lab, &model, policy, &scenario);
            sim_time += summary.time;
            ticks += summary.ticks;
        }
        let wall = started.elapsed().as_secs_f64();
        eprintln!(
            "five_cubes_recharge {name} battery-drain: {:.1} s simulated per episode ({} ticks), {:.2} ms wall per episode, real-time factor {:.0}x",
            sim_time / episodes as f64,
            ticks / episodes,
            wall * 1000.0 / episodes as f64,
            sim_time / wall
        );
    }

    let mut group = c.benchmark_group("five_cubes_recharge_battery_drain");
    group.sample_size(20);
    for (name, policy) in &policies {
        group.bench_function(*name, |b| b.iter(|| black_box(episode(&lab, &model, policy, &scenario))));
    }
    group.finish();
}

/// Seeds 1..=8 of the nominal scenario with variation on; returns the simulated seconds.
fn varied_episodes(lab: &Arc<Lab>, model: &Model, policy: &Policy<'_>, scenario: &Scenario) -> f64 {
    (1..=8).map(|seed| episode_with_seed(lab, model, policy, scenario, seed).time).sum()
}

fn realtime_with_body_and_noise(c: &mut Criterion) {
    let lab = Lab::default_lab().expect("lab");
    let (model, bt) = compile("five_cubes_recharge.pol");
    let scenario = Scenario::named("nominal").expect("scenario");
    assert!(scenario.randomize, "variation on");
    let policy = Policy::Bt(&bt);
    let started = Instant::now();
    let sim_time = varied_episodes(&lab, &model, &policy, &scenario);
    let wall = started.elapsed().as_secs_f64();
    eprintln!(
        "five_cubes_recharge bt nominal, body and noise on, seeds 1..=8: {:.1} s simulated per episode, {:.2} ms wall per episode, real-time factor {:.0}x",
        sim_time / 8.0,
        wall * 1000.0 / 8.0,
        sim_time / wall
    );
    let mut group = c.benchmark_group("five_cubes_recharge_nominal_varied");
    group.sample_size(20);
    group.bench_function("bt_8_seeds", |b| {
        b.iter(|| black_box(varied_episodes(&lab, &model, &policy, &scenario)))
    });
    group.finish();
}

criterion_group!(benches, realtime, realtime_with_body_and_noise);
criterion_main!(benches);
