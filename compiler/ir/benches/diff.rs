//! `policyc diff` speed: the paper's largest pair (the five-cube FSM, 24 nodes / 90 edges, vs
//! the five-cube-with-recharge FSM, 25 / 115: goal ≤ 1 ms), and FSMs of about 1,000 states.
//! Graphs are built outside the timed part; each iteration runs the unlabeled and the labeled
//! GED and the edit script. Run: `cargo bench -p policyc-ir --bench diff`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use policyc_ir::ged::{GedOptions, Graph};
use policyc_ir::lower::lower_fsm;
use policyc_ir::metrics::{diff_graphs, Target};

fn fsm_graph(case: &common::Case) -> Graph {
    Graph::of_fsm(&lower_fsm(&case.bt, &case.model), &case.model)
}

fn bench_pair(c: &mut Criterion, name: &str, g1: &Graph, g2: &Graph) {
    let report = diff_graphs(g1, g2, Target::Fsm, GedOptions::DEFAULT_BUDGET);
    eprintln!(
        "{name}: {}/{} vs {}/{}: unlabeled {:?}, labeled {:?}",
        g1.nodes.len(),
        g1.edges.len(),
        g2.nodes.len(),
        g2.edges.len(),
        report.unlabeled,
        report.labeled
    );
    c.bench_function(name, |b| {
        b.iter(|| black_box(diff_graphs(g1, g2, Target::Fsm, GedOptions::DEFAULT_BUDGET)))
    });
}

fn diffs(c: &mut Criterion) {
    let five = fsm_graph(&common::five_cubes_case(5, false));
    let five_recharge = fsm_graph(&common::five_cubes_case(5, true));
    bench_pair(c, "diff/paper-largest-24x90-vs-25x115", &five, &five_recharge);

    // 250 fetch goals: 1,000 steps + SELECTOR + SUCCESS.
    let thousand = fsm_graph(&common::many_goals_case(250, false));
    let thousand_recharge = fsm_graph(&common::many_goals_case(250, true));
    bench_pair(c, "diff/fsm-1002-vs-1003-states-recharge", &thousand, &thousand_recharge);
    let thousand_more = fsm_graph(&common::many_goals_case(251, false));
    bench_pair(c, "diff/fsm-1002-vs-1006-states-one-more-goal", &thousand, &thousand_more);
}

criterion_group!(benches, diffs);
criterion_main!(benches);
