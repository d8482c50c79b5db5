//! Node/edge counts of every target for the paper's development steps (SPEC §3, the paper's
//! "Edit Distance" section), on BTs built by the test backchainer.

mod common;

use common::{fetch_case, five_cubes_case, Step};
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};

fn counts(case: &common::Case) -> [(usize, usize); 4] {
    let fsm = lower_fsm(&case.bt, &case.model).graph();
    let seq = lower_seq_fsm(&case.bt, &case.model).graph();
    let hfsm = lower_hfsm(&case.bt, &case.model);
    let flat = hfsm.flat();
    assert_eq!(hfsm.flat_counts(), (flat.graph.node_count(), flat.graph.edge_count()));
    [
        (case.bt.len(), case.bt.edge_count()),
        (fsm.node_count(), fsm.edge_count()),
        (seq.node_count(), seq.edge_count()),
        (flat.graph.node_count(), flat.graph.edge_count()),
    ]
}

#[test]
fn baseline_counts_match_the_paper() {
    assert_eq!(counts(&fetch_case(Step::Baseline)), [(14, 13), (6, 18), (5, 4), (17, 44)]);
}

#[test]
fn development_steps_match_the_paper() {
    assert_eq!(counts(&fetch_case(Step::Tuck)), [(17, 16), (7, 22), (6, 5), (20, 53)]);
    assert_eq!(counts(&fetch_case(Step::SafeMove)), [(15, 14), (7, 21), (5, 4), (18, 47)]);
    assert_eq!(counts(&fetch_case(Step::Dock)), [(18, 17), (7, 22), (6, 5), (21, 57)]);
    assert_eq!(counts(&fetch_case(Step::Recharge)), [(18, 17), (7, 25), (5, 4), (21, 57)]);
    assert_eq!(counts(&fetch_case(Step::RechargeDock)).map(|c| c).get(1).copied(), Some((8, 30)));
}

#[test]
fn scalability_experiment_matches_the_paper() {
    assert_eq!(counts(&five_cubes_case(5, false))[1], (24, 90));
    assert_eq!(counts(&five_cubes_case(5, true))[1], (25, 115));
}
