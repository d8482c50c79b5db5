#[path = "common/mod.rs"]
mod common;
use policyc_syntax::{lexer::lex, parser::parse, FileId};
fn cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}
#[test]
fn perf() {
    for lines in [1000, 10_000, 100_000] {
        let text = common::generated_file(lines);
        let reps = 2_000_000 / lines;
        let reps = reps.max(3);
        let t0 = cpu_ns();
        for _ in 0..reps {
            drop(lex(FileId(0), &text));
        }
        let t1 = cpu_ns();
        let mut drop_ns = 0;
        for _ in 0..reps {
            let p = parse(FileId(0), &text);
            let d0 = cpu_ns();
            drop(p);
            drop_ns += cpu_ns() - d0;
        }
        let t2 = cpu_ns();
        println!("drop share {:.0}%", drop_ns as f64 * 100.0 / (t2 - t1) as f64);
        let best_lex = (t1 - t0) / reps as u64;
        let best_parse = (t2 - t1) / reps as u64;
        let mb = text.len() as f64 / 1e6;
        println!(
            "{lines}: {:.1} MB, lex {:.0} MB/s, lex+parse {:.0} MB/s",
            mb,
            mb / (best_lex as f64 / 1e9),
            mb / (best_parse as f64 / 1e9)
        );
    }
}
