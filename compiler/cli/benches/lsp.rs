//! Benchmark of the language server's reaction time while typing: from a `didChange` of a
//! 10,000-line file to the `publishDiagnostics` for that version (goal: at most 50 ms).
//! It drives the real `policyc lsp` binary over stdio, so JSON encoding, the analysis thread
//! and the conversion to UTF-16 ranges are all included.

#![allow(clippy::unwrap_used)]

#[path = "../tests/lsp_client/mod.rs"]
mod lsp_client;

use criterion::{criterion_group, criterion_main, Criterion};
use lsp_client::Client;
use std::fmt::Write;

const URI: &str = "file:///tmp/policyc-lsp-bench/large.pol";

/// A 10,000-line policy in which every declaration is used: 100 types, 400 entities, 1,200
/// conditions and 1,200 skills (with doc comments) forming 24 chains of 50 skills, and a task
/// of 400 goals, each of which backchains through a whole chain; comment lines pad it to
/// exactly 10,000 lines. It checks without diagnostics, so the time is the front end, the
/// planner and the protocol, not the encoding of thousands of warnings.
pub fn large_policy() -> String {
    let mut text = String::from("// A large generated domain for the LSP benchmark.\nuse moma\n\n");
    for i in 0..100 {
        let _ = writeln!(text, "type Part{i}: Object");
    }
    for i in 0..400 {
        let _ = writeln!(text, "entity part{i}: Part{}", i % 100);
    }
    for i in 0..1_200 {
        let _ = writeln!(text, "condition Stage{i}(o: Object)");
    }
    for i in 0..1_200 {
        let pre = if i % 50 == 0 { "RobotAt(o)".to_string() } else { format!("Stage{}(o)", i - 1) };
        let _ = writeln!(
            text,
            "// Stage {i} of the assembly line.\nskill Work{i}(o: Object) {{\n    pre  {pre}\n    post Stage{i}(o)\n    cost 2\n}}"
        );
    }
    text.push_str("\ntask Assemble {\n    always BatteryOk\n");
    for i in 0..400 {
        let _ = writeln!(text, "    goal Stage{}(part{i})", 49 + 50 * (i % 24));
    }
    text.push_str("}\n");
    while text.lines().count() < 10_000 {
        text.push_str("// padding\n");
    }
    text
}

/// The worst case for the protocol: the same size, but 3,000 entities and most skills unused,
/// so every check publishes about 3,300 `unused-declaration` warnings (~1 MB of JSON).
pub fn large_policy_with_warnings() -> String {
    let mut text = String::from("// A large generated domain full of unused declarations.\nuse moma\n\n");
    for i in 0..500 {
        let _ = writeln!(text, "type Part{i}: Object");
    }
    for i in 0..3_000 {
        let _ = writeln!(text, "entity part{i}: Part{}", i % 500);
    }
    for i in 0..800 {
        let _ = writeln!(text, "condition Stage{i}(o: Object)");
    }
    for i in 0..800 {
        let pre = if i % 50 == 0 { "RobotAt(o)".to_string() } else { format!("Stage{}(o)", i - 1) };
        let _ = writeln!(
            text,
            "skill Work{i}(o: Object) {{\n    pre  {pre}\n    post Stage{i}(o)\n    cost 2\n}}"
        );
    }
    text.push_str("\ntask Assemble {\n    always BatteryOk\n");
    for i in 0..200 {
        let _ = writeln!(text, "    goal Stage{}(part{i})", 19 + 50 * (i % 16));
    }
    text.push_str("}\n");
    while text.lines().count() < 10_000 {
        text.push_str("// padding\n");
    }
    text
}

/// The compiler alone on the same text, for comparison: what the server cannot make faster.
fn analyze_only(c: &mut Criterion) {
    let text = large_policy();
    let options = policyc_sema::Options::default();
    c.bench_function("policyc_sema::analyze (10k lines)", |b| {
        b.iter(|| policyc_sema::analyze("large.pol", &text, &policyc_sema::Stdlib, options).diagnostics.len())
    });
}

/// Time from a one-character `didChange` to the `publishDiagnostics` of that version.
fn bench_typing(c: &mut Criterion, name: &str, text: &str) {
    assert_eq!(text.lines().count(), 10_000);
    let (mut client, _) = Client::start(env!("CARGO_BIN_EXE_policyc"));
    client.open(URI, 1, text);
    let first = client.diagnostics(URI, 1);
    eprintln!("{name}: {} lines, {} bytes, {} diagnostics", text.lines().count(), text.len(), first.len());
    let mut version = 1;
    c.bench_function(name, |b| {
        b.iter(|| {
            version += 1;
            // A one-character edit, as when typing: the text differs in every version.
            let edited = text.replacen("// padding", &format!("// padding {}", version % 10), 1);
            client.change(URI, version, &edited);
            client.diagnostics(URI, version)
        })
    });
    let status = client.shutdown();
    assert!(status.success(), "the server exited with {status}");
}

fn did_change_to_diagnostics(c: &mut Criterion) {
    bench_typing(c, "lsp didChange→publishDiagnostics (10k lines)", &large_policy());
}

fn did_change_to_many_warnings(c: &mut Criterion) {
    bench_typing(
        c,
        "lsp didChange→publishDiagnostics (10k lines, 3k warnings)",
        &large_policy_with_warnings(),
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = did_change_to_diagnostics, analyze_only, did_change_to_many_warnings
}
criterion_main!(benches);
