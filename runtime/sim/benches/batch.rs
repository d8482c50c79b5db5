//! Batch throughput: episodes per second of the five-cube task with recharge
//! (`examples/five_cubes_recharge.pol`) × {bt, fsm, hfsm} × {nominal, battery-drain}, run
//! through [`policyc_sim::run_episode`] on a rayon pool of two threads, as `policyc batch
//! --jobs 2` runs them (one seed per episode, no trace). The rate is printed for one and two
//! threads before Criterion measures the two-thread batch.
//!
//! `cargo bench -p policyc-sim --bench batch -- --warm-up-time 1 --measurement-time 5`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use policyc_ir::bt::Bt;
use policyc_ir::lower::{lower_fsm, lower_hfsm};
use policyc_ir::model::Model;
use policyc_runtime::{NoTrace, Policy, RunConfig};
use policyc_sim::{run_episode, Lab, Scenario};
use rayon::prelude::*;
use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

/// Seeds per target × scenario in one batch: 3 × 2 × 4 = 24 episodes, 12 per thread.
const SEEDS_PER_CASE: u64 = 4;
const JOBS: usize = 2;

fn compile(file: &str) -> (Model, Bt) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
    let analysis =
        policyc_sema::analyze(file, &text, &policyc_sema::Stdlib, policyc_sema::Options::default());
    assert!(!analysis.has_errors(), "{file}: {:?}", analysis.diagnostics);
    let bt = analysis.bts.first().cloned().flatten().unwrap_or_else(|| panic!("{file}: no BT"));
    (analysis.model, bt)
}

/// Run every episode of the batch on `pool`; returns the simulated seconds, summed.
fn run_batch(
    pool: &rayon::ThreadPool,
    lab: &Arc<Lab>,
    model: &Model,
    episodes: &[(Policy<'_>, &Scenario, u64)],
) -> f64 {
    let config = RunConfig { max_ticks: policyc_sim::ticks_for(900.0), ..RunConfig::default() };
    pool.install(|| {
        episodes
            .par_iter()
            .map(|(policy, scenario, seed)| {
                let episode = run_episode(policy, model, lab.clone(), scenario, *seed, &config, &mut NoTrace)
                    .expect("the lab has everything the example names");
                assert!(episode.summary.is_success(), "{}", episode.summary.reason);
                episode.stats.sim_time
            })
            .sum()
    })
}

fn batch(c: &mut Criterion) {
    let lab = Lab::default_lab().expect("lab");
    let (model, bt) = compile("five_cubes_recharge.pol");
    let fsm = lower_fsm(&bt, &model);
    let hfsm = lower_hfsm(&bt, &model);
    let scenarios: Vec<Scenario> = ["nominal", "battery-drain"]
        .iter()
        .map(|name| Scenario::named(name).expect("a built-in scenario"))
        .collect();
    let mut episodes = Vec::new();
    let mut seed = 0;
    for policy in [Policy::Bt(&bt), Policy::Fsm(&fsm), Policy::Hfsm(&hfsm)] {
        for scenario in &scenarios {
            for _ in 0..SEEDS_PER_CASE {
                episodes.push((policy, scenario, seed));
                seed += 1;
            }
        }
    }

    let pool_of =
        |threads: usize| rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
    for threads in [1, JOBS] {
        let pool = pool_of(threads);
        let started = Instant::now();
        let sim_time = run_batch(&pool, &lab, &model, &episodes);
        let wall = started.elapsed().as_secs_f64();
        eprintln!(
            "batch five_cubes_recharge bt,fsm,hfsm × nominal,battery-drain: {} episodes on {threads} thread(s) in {:.3} s: {:.1} episodes/s, {:.0}x real time",
            episodes.len(),
            wall,
            episodes.len() as f64 / wall,
            sim_time / wall
        );
    }

    let pool = pool_of(JOBS);
    let mut group = c.benchmark_group("batch_five_cubes_recharge");
    group.sample_size(10);
    group.throughput(Throughput::Elements(episodes.len() as u64));
    group.bench_function("jobs2", |b| b.iter(|| black_box(run_batch(&pool, &lab, &model, &episodes))));
    group.finish();
}

criterion_group!(benches, batch);
criterion_main!(benches);
