//! Benchmark of human rendering at scale: 10,000 `unknown-type` diagnostics of a 10,000-line
//! file, rendered (human, with ariadne) and, for comparison, in the short format. Human
//! output prints the first `MAX_HUMAN_DIAGNOSTICS` reports and counts the rest, from
//! excerpts of the lines each report points at, so its cost no longer grows with the file
//! for every report. Also: one diagnostic on a 400 KB line.

#![allow(clippy::unwrap_used)]

#[allow(dead_code)] // The bench uses only the writer of the CLI's rendering module.
#[path = "../src/render.rs"]
mod render;

use criterion::{criterion_group, criterion_main, Criterion};
use render::{write_diagnostics, MessageFormat};

fn unknown_types(count: usize) -> String {
    let mut text = String::from("use moma\n\n");
    for i in 0..count {
        text += &format!("entity thing{i}: NoSuchType{i}\n");
    }
    text
}

fn bench_rendering(c: &mut Criterion) {
    let options = policyc_sema::Options::default();
    let analysis =
        policyc_sema::analyze("unknown.pol", &unknown_types(10_000), &policyc_sema::Stdlib, options);
    assert_eq!(analysis.diagnostics.len(), 10_000);
    let mut group = c.benchmark_group("render");
    group.sample_size(20);
    for (name, format) in [("human_10k", MessageFormat::Human), ("short_10k", MessageFormat::Short)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut out = Vec::new();
                write_diagnostics(&mut out, &analysis.sources, &analysis.diagnostics, format, false).unwrap();
                out.len()
            })
        });
    }
    let long_line = "/*".repeat(100_000) + &"*/".repeat(100_000);
    let analysis = policyc_sema::analyze("comments.pol", &long_line, &policyc_sema::Stdlib, options);
    assert!(!analysis.diagnostics.is_empty());
    group.bench_function("human_400kb_line", |b| {
        b.iter(|| {
            let mut out = Vec::new();
            write_diagnostics(
                &mut out,
                &analysis.sources,
                &analysis.diagnostics,
                MessageFormat::Human,
                false,
            )
            .unwrap();
            out.len()
        })
    });
    group.finish();
}

criterion_group!(benches, bench_rendering);
criterion_main!(benches);
