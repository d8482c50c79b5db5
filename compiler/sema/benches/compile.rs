//! Benchmark of `compile --target bt --emit json` without I/O: generated tasks of 1k and 10k
//! goals (n cubes delivered with one `for` goal, 14 nodes each, 14n + 1 in all) from source
//! text to the BT's JSON. ISSUE 3's goal: 1k goals (14k nodes) in at most 5 ms, and linear
//! scaling (10× the goals at most ~10× the time).
//!
//! Two groups: `compile` (lex, parse, resolve, plan, chattering check, JSON) and `plan` (the
//! planner and the JSON emitter alone, on an already resolved model), so a regression can be
//! placed in the front end or the back end.
//!
//! Run: `cargo bench -p policyc-sema --bench compile -- --warm-up-time 1 --measurement-time 3`

use std::fmt::Write;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use policyc_ir::emit::bt::json;
use policyc_sema::{analyze, plan::plan, Options, Stdlib};

/// The `policyc` binary's allocator, so the benchmark measures what users run.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// `use moma`, `goals` cubes (ten per `entity` line) and one delivery, one `for` goal.
fn generated_task(goals: usize) -> String {
    let mut text = String::from("// Generated for the compile benchmark.\nuse moma\n\n");
    let names: Vec<String> = (0..goals).map(|i| format!("cube{i}")).collect();
    for line in names.chunks(10) {
        let _ = writeln!(text, "entity {}: Object", line.join(", "));
    }
    text.push_str(
        "entity delivery: Location\n\ntask DeliverAll {\n    goal ObjectAt(o, delivery) for o: Object\n}\n",
    );
    text
}

fn bench_compile(c: &mut Criterion) {
    let mut compile = c.benchmark_group("compile");
    for goals in [1_000, 10_000] {
        let text = generated_task(goals);
        // Only meaningful if the file compiles to the expected tree.
        let analysis = analyze("bench.pol", &text, &Stdlib, Options::default());
        assert!(!analysis.has_errors(), "{:#?}", analysis.diagnostics.first());
        let nodes = analysis.bts[0].as_ref().map_or(0, |bt| bt.len());
        assert_eq!(nodes, 14 * goals + 1);
        compile.throughput(Throughput::Elements(goals as u64));
        compile.bench_with_input(BenchmarkId::new("source_to_json", goals), &text, |b, text| {
            b.iter(|| {
                let analysis = analyze("bench.pol", black_box(text), &Stdlib, Options::default());
                let bt = analysis.bts[0].as_ref().map(|bt| json(&analysis.model, bt));
                black_box(bt)
            })
        });
    }
    compile.finish();

    let mut planner = c.benchmark_group("plan");
    for goals in [1_000, 10_000] {
        let analysis = analyze("bench.pol", &generated_task(goals), &Stdlib, Options::default());
        let (model, task) = (&analysis.model, &analysis.model.tasks[0]);
        planner.throughput(Throughput::Elements(goals as u64));
        planner.bench_function(BenchmarkId::new("plan_and_json", goals), |b| {
            b.iter(|| {
                let planned = plan(black_box(model), task, Options::default());
                black_box(planned.bt.as_ref().map(|bt| json(model, bt)))
            })
        });
    }
    planner.finish();
}

criterion_group!(benches, bench_compile);
criterion_main!(benches);
