//! Benchmark of `check` (lex + parse + resolve + type-check + plan) on generated valid files
//! of 1k, 10k and 100k lines, reported as bytes per second (ISSUE 2: at least 50 MB/s, and
//! 10× the input at most 11× the time).
//!
//! The files are declaration-heavy (types, entities, conditions, skills) with one small task,
//! because the planner is benchmarked on its own: this measures the front end's scaling.
//!
//! Run: `cargo bench -p policyc-sema --bench check -- --warm-up-time 1 --measurement-time 3`

use std::fmt::Write;
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use policyc_sema::{analyze, Options, Stdlib};

/// The `policyc` binary's allocator, so the benchmark measures what users run.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Lines of one generated block (see [`generated_file`]).
const BLOCK_LINES: usize = 12;

/// A valid file of about `lines` lines: `use moma`, then blocks that each declare a type,
/// two entities, a condition and a skill using them, and one task at the end.
fn generated_file(lines: usize) -> String {
    let mut text = String::from("// Generated for the check benchmark.\nuse moma\n\nentity cube: Object\nentity delivery: Location\n\n");
    for i in 0..lines.saturating_sub(8) / BLOCK_LINES {
        // Each block is BLOCK_LINES lines.
        let _ = write!(
            text,
            "// Block {i}: a crate type, two crates and a way to seal one.\n\
             type Crate{i}: Object\n\
             entity crate{i}a, crate{i}b: Crate{i}\n\
             condition Sealed{i}(c: Crate{i}, at: Location) exclusive\n\
             skill Seal{i}(c: Crate{i}, at: Location) {{\n    \
                 pre  RobotAt(crate{i}a), InHand(c)\n    \
                 post Sealed{i}(c, at)\n    \
                 del  ObjectAt(crate{i}b, _), Sealed{i}(crate{i}a, _)\n    \
                 cost 2\n\
             }}\n\
             /* sealing is slow */\n\
             \n"
        );
    }
    text.push_str("task Fetch {\n    goal ObjectAt(cube, delivery)\n}\n");
    text
}

fn bench_check(c: &mut Criterion) {
    let mut group = c.benchmark_group("check");
    for lines in [1_000, 10_000, 100_000] {
        let text = generated_file(lines);
        // The benchmark is only meaningful on a file the front end accepts.
        let analysis = analyze("bench.pol", &text, &Stdlib, Options::default());
        if let Some(error) = analysis.diagnostics.iter().find(|d| d.is_error()) {
            eprintln!("generated file of {lines} lines has an error: {}: {}", error.code, error.message);
            std::process::exit(1);
        }
        eprintln!(
            "{lines} lines: {} bytes, {} lines, {} warnings",
            text.len(),
            text.lines().count(),
            analysis.diagnostics.len()
        );
        group.throughput(Throughput::Bytes(text.len() as u64));
        if lines >= 100_000 {
            group.sample_size(10);
        }
        group.bench_with_input(BenchmarkId::from_parameter(lines), &text, |b, text| {
            b.iter(|| analyze("bench.pol", black_box(text), &Stdlib, Options::default()))
        });
    }
    group.finish();
}

/// The same files through the stages separately, to see where the time of `check` goes:
/// parsing alone, and resolving alone (on a tree parsed outside the measurement).
fn bench_stages(c: &mut Criterion) {
    let mut group = c.benchmark_group("stages");
    group.sample_size(10);
    for lines in [10_000, 100_000] {
        let text = generated_file(lines);
        group.throughput(Throughput::Bytes(text.len() as u64));
        group.bench_with_input(BenchmarkId::new("parse", lines), &text, |b, text| {
            b.iter(|| policyc_syntax::parser::parse(policyc_syntax::FileId(0), black_box(text)))
        });
        group.bench_with_input(BenchmarkId::new("resolve", lines), &text, |b, text| {
            b.iter_batched(
                || {
                    let mut sources = policyc_syntax::SourceMap::new();
                    let file = sources.add("bench.pol", text.as_str());
                    let (tree, _) = policyc_syntax::parser::parse(file, text);
                    (sources, vec![(file, tree)])
                },
                // The trees are returned so that freeing them is not measured.
                |(mut sources, mut asts)| {
                    let resolved = policyc_sema::resolve::resolve(&mut sources, &mut asts, &Stdlib);
                    (resolved, sources, asts)
                },
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, bench_check, bench_stages);
criterion_main!(benches);
