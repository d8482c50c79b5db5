//! `policyc diff` speed: the paper's largest pair (the five-cube FSM, 24 nodes / 90 edges, vs
//! the five-cube-with-recharge FSM, 25 / 115: goal ≤ 1 ms), its HFSMs (80 / 242 vs 83 / 251,
//! and the per-object policies' 92 / 278 vs 95 / 287: both distances proved, goal ≤ 1 s), and
//! FSMs of about 1,000 states. Graphs are built outside the timed part; each iteration runs the
//! unlabeled and the labeled GED and the edit scripts. Run: `cargo bench -p policyc-ir --bench
//! diff`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use policyc_ir::analysis::diff::diff_graphs;
use policyc_ir::analysis::ged::{GedOptions, Graph};
use policyc_ir::lower::{lower_fsm, lower_hfsm};
use policyc_ir::Target;

fn fsm_graph(case: &common::Case) -> Graph {
    Graph::of_fsm(&lower_fsm(&case.bt, &case.model), &case.model)
}

fn hfsm_graph(case: &common::Case) -> Graph {
    Graph::of_hfsm(&lower_hfsm(&case.bt, &case.model), &case.model)
}

fn bench_pair(c: &mut Criterion, name: &str, target: Target, g1: &Graph, g2: &Graph) {
    let report = diff_graphs(g1, g2, target, GedOptions::DEFAULT_BUDGET);
    if target == Target::Hfsm {
        assert!(report.unlabeled.bounds.exact && report.labeled.bounds.exact, "{name}: {report:?}");
    }
    eprintln!(
        "{name}: {}/{} vs {}/{}: unlabeled {:?}, labeled {:?}",
        g1.nodes.len(),
        g1.edges.len(),
        g2.nodes.len(),
        g2.edges.len(),
        report.unlabeled,
        report.labeled
    );
    c.bench_function(name, |b| b.iter(|| black_box(diff_graphs(g1, g2, target, GedOptions::DEFAULT_BUDGET))));
}

fn diffs(c: &mut Criterion) {
    let five = fsm_graph(&common::five_cubes_case(5, false));
    let five_recharge = fsm_graph(&common::five_cubes_case(5, true));
    bench_pair(c, "diff/paper-largest-24x90-vs-25x115", Target::Fsm, &five, &five_recharge);

    // The same pair's HFSMs, where the search proves 14 (the root bounds give 12).
    let five = hfsm_graph(&common::five_cubes_case(5, false));
    let five_recharge = hfsm_graph(&common::five_cubes_case(5, true));
    bench_pair(c, "diff/paper-largest-hfsm-80x242-vs-83x251", Target::Hfsm, &five, &five_recharge);
    let per_object = hfsm_graph(&common::five_cubes_per_object_case(5, false));
    let per_object_recharge = hfsm_graph(&common::five_cubes_per_object_case(5, true));
    bench_pair(c, "diff/per-object-hfsm-92x278-vs-95x287", Target::Hfsm, &per_object, &per_object_recharge);

    // 250 fetch goals: 1,000 steps + SELECTOR + SUCCESS.
    let thousand = fsm_graph(&common::many_goals_case(250, false));
    let thousand_recharge = fsm_graph(&common::many_goals_case(250, true));
    bench_pair(c, "diff/fsm-1002-vs-1003-states-recharge", Target::Fsm, &thousand, &thousand_recharge);
    let thousand_more = fsm_graph(&common::many_goals_case(251, false));
    bench_pair(c, "diff/fsm-1002-vs-1006-states-one-more-goal", Target::Fsm, &thousand, &thousand_more);
}

criterion_group!(benches, diffs);
criterion_main!(benches);
