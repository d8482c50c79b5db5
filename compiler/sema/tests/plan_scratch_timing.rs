//! scratch timing (temporary)
#![allow(clippy::unwrap_used)]
use std::fmt::Write;
use policyc_sema::{analyze, plan::plan, Options, Stdlib};
fn cpu_ns() -> u64 { std::fs::read_to_string("/proc/thread-self/schedstat").unwrap().split_whitespace().next().unwrap().parse().unwrap() }
fn generated_task(goals: usize) -> String {
    let mut text = String::from("use moma\n");
    let names: Vec<String> = (0..goals).map(|i| format!("cube{i}")).collect();
    for line in names.chunks(10) { let _ = writeln!(text, "entity {}: Object", line.join(", ")); }
    text.push_str("entity delivery: Location\ntask DeliverAll {\n    goal ObjectAt(o, delivery) for o: Object\n}\n");
    text
}
#[test]
fn timing() {
    for goals in [1000usize, 10000] {
        let text = generated_task(goals);
        let iters = if goals == 1000 { 40 } else { 6 };
        let t = cpu_ns();
        for _ in 0..iters { let a = analyze("b.pol", &text, &Stdlib, Options::default()); std::hint::black_box(&a); }
        let analyze_ns = (cpu_ns() - t) / iters;
        let a = analyze("b.pol", &text, &Stdlib, Options::default());
        let t = cpu_ns();
        for _ in 0..iters { let p = plan(&a.model, &a.model.tasks[0], Options::default()); std::hint::black_box(&p); }
        let plan_ns = (cpu_ns() - t) / iters;
        let bt = a.bts[0].as_ref().unwrap();
        let t = cpu_ns();
        for _ in 0..iters { let j = policyc_ir::emit::bt::json(&a.model, bt); std::hint::black_box(&j); }
        let json_ns = (cpu_ns() - t) / iters;
        eprintln!("goals {goals}: analyze {:.2} ms (incl plan), plan {:.2} ms, json {:.2} ms", analyze_ns as f64/1e6, plan_ns as f64/1e6, json_ns as f64/1e6);
    }
}
