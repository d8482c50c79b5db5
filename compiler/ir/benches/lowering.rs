//! Lowering + metrics on large tasks (SPEC: linear scaling): `n` copies of the baseline fetch
//! shape over distinct entities, lowered to the FSM, seq-FSM and HFSM, then measured
//! (including the effort GED). Run: `cargo bench -p policyc-ir --bench lowering`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use policyc_ir::metrics::{task_metrics_of, CompiledTargets};

/// The `policyc` binary's allocator, so the benchmark measures what users run.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn lowering_and_metrics(c: &mut Criterion) {
    let mut group = c.benchmark_group("lower+metrics");
    group.sample_size(10);
    for goals in [1_000usize, 10_000] {
        let case = common::many_goals_case(goals, false);
        group.throughput(Throughput::Elements(goals as u64));
        group.bench_with_input(BenchmarkId::from_parameter(goals), &case, |b, case| {
            b.iter(|| {
                let targets = CompiledTargets::new(&case.bt, &case.model);
                let metrics = task_metrics_of(&case.bt, &targets);
                assert!(metrics.effort_exact);
                black_box(metrics)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, lowering_and_metrics);
criterion_main!(benches);
