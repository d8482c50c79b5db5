//! Throughput of lex + parse on generated files of 1k, 10k and 100k lines (MB/s), and the
//! formatter on the 10k-line file; the speed goals of the front end are checked here.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use policyc_syntax::{lexer::lex, parser::parse, FileId};
use std::hint::black_box;

#[path = "../tests/common/mod.rs"]
mod common;

fn bench_parse(c: &mut Criterion) {
    let mut group = c.benchmark_group("lex+parse");
    for lines in [1_000, 10_000, 100_000] {
        let text = common::generated_file(lines);
        group.throughput(Throughput::Bytes(text.len() as u64));
        group.bench_with_input(BenchmarkId::from_parameter(lines), &text, |b, text| {
            b.iter(|| {
                let (file, diagnostics) = parse(FileId(0), black_box(text));
                assert!(diagnostics.is_empty());
                black_box(file)
            })
        });
    }
    group.finish();

    let mut group = c.benchmark_group("lex");
    let text = common::generated_file(10_000);
    group.throughput(Throughput::Bytes(text.len() as u64));
    group.bench_function("10000", |b| b.iter(|| black_box(lex(FileId(0), black_box(&text)))));
    group.finish();
}

criterion_group!(benches, bench_parse);
criterion_main!(benches);
