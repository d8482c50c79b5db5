//! Lowering + metrics on large tasks (SPEC: linear scaling): `n` copies of the baseline fetch
//! shape over distinct entities, lowered to the FSM, seq-FSM and HFSM, then measured
//! (including the effort GED). Run: `cargo bench -p policyc-ir --bench lowering`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use policyc_ir::analysis::metrics::{task_metrics_of, CompiledTargets};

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

/// `always P(x) for x: T` over n entities, then `goal G` (issue 13's always_N.pol): lowering to
/// the FSM and writing its text, whose guards repeat every earlier `always` goal. Printed in
/// full the text was O(n³) (1,000 goals: 1.97 GB in 38 s); by reference it is one line per
/// transition. Run: `cargo bench -p policyc-ir --bench lowering -- always`.
fn always_goals_to_fsm_text(c: &mut Criterion) {
    let mut group = c.benchmark_group("always->fsm text");
    group.sample_size(10);
    for goals in [100usize, 1_000] {
        let case = common::many_always(goals);
        group.throughput(Throughput::Elements(goals as u64));
        group.bench_with_input(BenchmarkId::from_parameter(goals), &case, |b, case| {
            b.iter(|| {
                let fsm = policyc_ir::lower::lower_fsm(&case.bt, &case.model);
                let text = policyc_ir::emit::fsm::fsm_text(&fsm, &case.model);
                black_box(text.len())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, lowering_and_metrics, always_goals_to_fsm_text);
criterion_main!(benches);
