//! Graph edit distance: exact values cross-checked against brute force on random small
//! multigraphs (self-loops, parallel edges), the paper's development steps, and edit scripts.

mod common;

use common::{fetch_case, five_cubes_case, five_cubes_per_object_case, Step};
use policyc_ir::analysis::ged::{
    brute_force_ged, edit_script, ged, mapping_cost, EditScript, GedOptions, Graph,
};
use policyc_ir::lower::{lower_fsm, lower_hfsm, lower_seq_fsm};

/// xorshift64*: a seeded generator, so every failure can be replayed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
}

/// A random multigraph: up to `max_nodes` nodes with labels from a small alphabet, edges with
/// labels, self-loops and parallel edges allowed.
fn random_graph(rng: &mut Rng, max_nodes: u64) -> Graph {
    let mut graph = Graph::default();
    let n = rng.below(max_nodes + 1) as usize;
    for i in 0..n {
        let label = ["A", "B", "C"][rng.below(3) as usize];
        graph.add_node(label, format!("n{i}"));
    }
    if n > 0 {
        let edges = rng.below(2 * n as u64 + 2);
        for _ in 0..edges {
            let s = rng.below(n as u64) as usize;
            // One in four edges is a self-loop, so loops are common.
            let t = if rng.below(4) == 0 { s } else { rng.below(n as u64) as usize };
            let label = ["x", "y"][rng.below(2) as usize];
            graph.add_edge(s, t, label);
        }
    }
    graph
}

#[test]
fn ged_equals_brute_force_on_random_multigraphs() {
    let mut rng = Rng(0x5EED_1234_ABCD_0001);
    let mut cases = 0;
    let mut with_loops = 0;
    for case in 0..400 {
        // Keep most cases small; a few reach 7 nodes on one side (brute force is exponential).
        let (a, b) = if case % 10 == 0 { (7, 4) } else { (5, 5) };
        let g1 = random_graph(&mut rng, a);
        let g2 = random_graph(&mut rng, b);
        for labeled in [false, true] {
            let expected = brute_force_ged(&g1, &g2, labeled);
            let options = GedOptions { labeled, budget: 1_000_000 };
            let result = ged(&g1, &g2, options);
            assert!(result.bounds.exact, "case {case}: not proved: {:?}", result.bounds);
            assert_eq!(result.bounds.ged, expected, "case {case} labeled={labeled}: {g1:?} vs {g2:?}");
            assert_eq!(
                mapping_cost(&g1, &g2, &result.mapping, labeled),
                expected,
                "case {case}: mapping cost"
            );
            cases += 1;
        }
        if g1.edges.iter().any(|e| e.source == e.target) {
            with_loops += 1;
        }
    }
    assert_eq!(cases, 800);
    assert!(with_loops > 100, "the generator must produce self-loops ({with_loops})");
}

#[test]
fn self_loops_count_as_edges() {
    // A single node with a loop vs a single node without: one edge deletion.
    let mut a = Graph::default();
    a.add_node("A", "a");
    a.add_edge(0, 0, "x");
    let mut b = Graph::default();
    b.add_node("A", "a");
    assert_eq!(ged(&a, &b, GedOptions::unlabeled()).bounds.ged, 1);
    // Two parallel loops vs one, labeled differently: one deletion and one substitution.
    a.add_edge(0, 0, "x");
    b.add_edge(0, 0, "y");
    assert_eq!(ged(&a, &b, GedOptions::unlabeled()).bounds.ged, 1);
    assert_eq!(ged(&a, &b, GedOptions::labeled()).bounds.ged, 2);
}

fn fsm_graph(step: Step) -> (Graph, Graph, Graph, Graph) {
    let case = fetch_case(step);
    (
        Graph::of_bt(&case.bt, &case.model),
        Graph::of_fsm(&lower_fsm(&case.bt, &case.model), &case.model),
        Graph::of_fsm(&lower_seq_fsm(&case.bt, &case.model), &case.model),
        Graph::of_hfsm(&lower_hfsm(&case.bt, &case.model), &case.model),
    )
}

fn unlabeled(a: &Graph, b: &Graph) -> u64 {
    let result = ged(a, b, GedOptions::unlabeled());
    assert!(result.bounds.exact, "{:?}", result.bounds);
    result.bounds.ged
}

#[test]
fn effort_of_the_baseline_is_15() {
    let (_, fsm, seq, _) = fsm_graph(Step::Baseline);
    assert_eq!(unlabeled(&seq, &fsm), 15);
}

/// The paper's table "Graph Edit Distance" (BT / FSM / HFSM per modification of the baseline)
/// is 6/5/12, 2/4/4, 8/5/17, 8/8/17. The BT values and three FSM values are exact GEDs and we
/// reproduce them. The others are counts of added elements, not minimal edit paths:
/// * FSM, Safe-Move-To: SPEC §3.2 moves MoveTo(cube)'s Failure edge from SELECTOR to the
///   alternative and SELECTOR never enters the alternative, so one old edge has no image
///   under any mapping: 1 node + 1 deletion + 4 insertions = 6, not 4.
/// * HFSM: the paper's 3Δc + 4Δa + 5Δi ignores that inserting a subtree re-routes the
///   previous sibling's outcome edge (and a new root re-routes the old root's three outcome
///   edges), so the exact distances are 14, 6, 19 and 21.
///
/// Every value here is proved (lower bound = upper bound).
#[test]
fn development_steps_have_proved_distances() {
    let (bt0, fsm0, _, hfsm0) = fsm_graph(Step::Baseline);
    let expected = [
        (Step::Tuck, [6, 5, 14]),
        (Step::SafeMove, [2, 6, 6]),
        (Step::Dock, [8, 5, 19]),
        (Step::Recharge, [8, 8, 21]),
    ];
    for (step, [bt, fsm, hfsm]) in expected {
        let (bt1, fsm1, _, hfsm1) = fsm_graph(step);
        assert_eq!(unlabeled(&bt0, &bt1), bt, "{step:?} BT");
        assert_eq!(unlabeled(&fsm0, &fsm1), fsm, "{step:?} FSM");
        assert_eq!(unlabeled(&hfsm0, &hfsm1), hfsm, "{step:?} HFSM");
    }
    // Experiment 3: docking added after recharge, FSM ED 6 (8 states / 30 transitions).
    let (_, fsm_recharge, _, _) = fsm_graph(Step::Recharge);
    let (_, fsm_both, _, _) = fsm_graph(Step::RechargeDock);
    assert_eq!(unlabeled(&fsm_recharge, &fsm_both), 6);
}

#[test]
fn labeled_distance_is_never_below_unlabeled() {
    let (bt0, fsm0, _, hfsm0) = fsm_graph(Step::Baseline);
    for step in [Step::Tuck, Step::SafeMove, Step::Dock, Step::Recharge] {
        let (bt1, fsm1, _, hfsm1) = fsm_graph(step);
        for (a, b) in [(&bt0, &bt1), (&fsm0, &fsm1), (&hfsm0, &hfsm1)] {
            let plain = ged(a, b, GedOptions::unlabeled());
            let labeled = ged(a, b, GedOptions::labeled());
            assert!(plain.bounds.exact && labeled.bounds.exact);
            assert!(labeled.bounds.ged >= plain.bounds.ged, "{step:?}");
        }
    }
}

#[test]
fn largest_pair_of_the_paper_is_26_and_proved_at_the_root() {
    let small = five_cubes_case(5, false);
    let large = five_cubes_case(5, true);
    let g1 = Graph::of_fsm(&lower_fsm(&small.bt, &small.model), &small.model);
    let g2 = Graph::of_fsm(&lower_fsm(&large.bt, &large.model), &large.model);
    assert_eq!((g1.nodes.len(), g1.edges.len(), g2.nodes.len(), g2.edges.len()), (24, 90, 25, 115));
    for options in [GedOptions::unlabeled(), GedOptions::labeled()] {
        let result = ged(&g1, &g2, options);
        assert_eq!(result.bounds.ged, 26);
        assert!(result.bounds.exact);
        assert_eq!(result.expansions, 1, "no search needed: the root bounds agree");
    }
}

/// The paper's largest HFSMs (Experiment 4, 80/242 vs 83/251 nodes/edges, and the per-object
/// policies, 92/278 vs 95/287): adding the recharge Fallback as the root's first child costs 14
/// (3 nodes, 10 edges, and the root's entry edge moved), and that is proved, labeled and
/// unlabeled: a lower bound equal to the cost of the mapping found. Every unlabeled cost between
/// these graphs is even (n1 + n2 + m1 + m2 is), so proving 14 means proving that no mapping costs
/// 12 = |ΔN| + |ΔE|, i.e. that the old HFSM is no subgraph of the new: the search refutes that
/// along the root's chain of children.
#[test]
fn largest_hfsms_of_the_paper_are_14_and_proved() {
    let cases = [
        (five_cubes_case(5, false), five_cubes_case(5, true), (80, 242, 83, 251)),
        (five_cubes_per_object_case(5, false), five_cubes_per_object_case(5, true), (92, 278, 95, 287)),
    ];
    for (small, large, sizes) in cases {
        let g1 = Graph::of_hfsm(&lower_hfsm(&small.bt, &small.model), &small.model);
        let g2 = Graph::of_hfsm(&lower_hfsm(&large.bt, &large.model), &large.model);
        assert_eq!((g1.nodes.len(), g1.edges.len(), g2.nodes.len(), g2.edges.len()), sizes);
        for options in [GedOptions::unlabeled(), GedOptions::labeled()] {
            let result = ged(&g1, &g2, options);
            assert_eq!(
                result.bounds,
                policyc_ir::analysis::ged::GedBounds { ged: 14, exact: true, lower: 14, upper: 14 },
                "{sizes:?} labeled={}",
                options.labeled
            );
            assert_eq!(result.unproved, None);
            assert_eq!(mapping_cost(&g1, &g2, &result.mapping, options.labeled), 14);
            assert!(result.expansions > 1, "the root bounds alone give 12: the search proves it");
        }
    }
}

/// The same shape at every size from 1 to 9 cubes (up to 136 + 139 nodes): always 14, proved.
#[test]
fn hfsm_recharge_distance_is_proved_at_every_size() {
    for cubes in 1..=9 {
        let small = five_cubes_case(cubes, false);
        let large = five_cubes_case(cubes, true);
        let g1 = Graph::of_hfsm(&lower_hfsm(&small.bt, &small.model), &small.model);
        let g2 = Graph::of_hfsm(&lower_hfsm(&large.bt, &large.model), &large.model);
        for options in [GedOptions::unlabeled(), GedOptions::labeled()] {
            let result = ged(&g1, &g2, options);
            assert!(result.bounds.exact, "{cubes} cubes: {:?}", result.bounds);
            assert_eq!(result.bounds.ged, 14, "{cubes} cubes");
        }
    }
}

#[test]
fn edit_script_of_recharge_names_what_changed() {
    let (_, fsm0, _, _) = fsm_graph(Step::Baseline);
    let (_, fsm1, _, _) = fsm_graph(Step::Recharge);
    let result = ged(&fsm0, &fsm1, GedOptions::labeled());
    assert_eq!(result.bounds.ged, 8);
    let script = edit_script(&fsm0, &fsm1, &result.mapping, true);
    assert_eq!(
        script,
        vec![
            "add node Recharge [Connected Recharge]",
            "add edge MoveTo(cube) -> Recharge [preempt]",
            "add edge Pick(cube) -> Recharge [preempt]",
            "add edge MoveTo(delivery) -> Recharge [preempt]",
            "add edge Place(cube, delivery) -> Recharge [preempt]",
            "add edge Recharge -> Recharge [running]",
            "add edge Recharge -> SELECTOR [failure,success]",
            "add edge SELECTOR -> Recharge [preempt]",
        ]
    );
    assert_eq!(script.len() as u64, result.bounds.ged);
}

#[test]
fn edit_script_of_dock_moves_the_success_edge() {
    let (_, fsm0, _, _) = fsm_graph(Step::Baseline);
    let (_, fsm1, _, _) = fsm_graph(Step::Dock);
    let result = ged(&fsm0, &fsm1, GedOptions::labeled());
    let script = edit_script(&fsm0, &fsm1, &result.mapping, true);
    assert_eq!(script.len() as u64, result.bounds.ged);
    assert!(script.contains(&"add node Dock [Step Dock]".to_string()), "{script:?}");
    assert!(
        script.contains(&"remove edge Place(cube, delivery) -> SUCCESS [success]".to_string()),
        "{script:?}"
    );
    assert!(script.contains(&"add edge Dock -> SUCCESS [success]".to_string()), "{script:?}");
}

/// Sorted (name, label) nodes and (source name, target name, label) edges.
type Canonical = (Vec<(String, String)>, Vec<(String, String, String)>);

/// A graph as [`Canonical`]: equal for two graphs exactly when the names are an isomorphism.
/// Unlabeled: labels dropped.
fn canonical(graph: &Graph, labeled: bool) -> Canonical {
    let label = |l: &str| if labeled { l.to_string() } else { String::new() };
    let mut nodes: Vec<(String, String)> =
        graph.nodes.iter().map(|n| (n.name.clone(), label(&n.label))).collect();
    let mut edges: Vec<(String, String, String)> = graph
        .edges
        .iter()
        .map(|e| (graph.nodes[e.source].name.clone(), graph.nodes[e.target].name.clone(), label(&e.label)))
        .collect();
    nodes.sort();
    edges.sort();
    (nodes, edges)
}

/// Applying an edit script to g1, then renaming by its `renamed` list, gives g2 (labels too when
/// labeled), and the script has as many edits as its mapping costs: on random multigraphs whose
/// node names overlap (`n0`… in both, and repeated names), for the GED's mapping and for
/// arbitrary ones.
#[test]
fn applying_an_edit_script_gives_the_new_graph() {
    let mut rng = Rng(0x00ED_175C_4197);
    for case in 0..600 {
        let mut g1 = random_graph(&mut rng, 6);
        let g2 = random_graph(&mut rng, 6);
        if case % 5 == 0 && g1.nodes.len() > 1 {
            // A repeated name, and a name that is the disambiguated form of another.
            g1.nodes[1].name = g1.nodes[0].name.clone();
        }
        for labeled in [false, true] {
            let mut mappings = vec![ged(&g1, &g2, GedOptions { labeled, budget: 1_000_000 }).mapping];
            // An arbitrary injective mapping (some nodes deleted).
            let mut free: Vec<usize> = (0..g2.nodes.len()).collect();
            let arbitrary = (0..g1.nodes.len())
                .map(|_| {
                    if free.is_empty() || rng.below(3) == 0 {
                        None
                    } else {
                        Some(free.remove(rng.below(free.len() as u64) as usize))
                    }
                })
                .collect();
            mappings.push(arbitrary);
            for mapping in mappings {
                let script = EditScript::new(&g1, &g2, &mapping, labeled);
                assert_eq!(
                    script.edits.len() as u64,
                    mapping_cost(&g1, &g2, &mapping, labeled),
                    "case {case} labeled={labeled}: {:?}",
                    script.lines()
                );
                let applied = script.apply(&g1).unwrap_or_else(|e| panic!("case {case}: {e}"));
                assert_eq!(
                    canonical(&applied, labeled),
                    canonical(&g2, labeled),
                    "case {case} labeled={labeled}: {:?} renamed {:?}\n{g1:?}\n{g2:?}",
                    script.lines(),
                    script.renamed
                );
            }
        }
    }
}

#[test]
fn budget_exhaustion_reports_both_bounds() {
    // Two random 12-node graphs with a budget of one expansion: bounds, not a proof.
    let mut rng = Rng(42);
    let mut found_inexact = false;
    for _ in 0..50 {
        let g1 = random_graph(&mut rng, 12);
        let g2 = random_graph(&mut rng, 12);
        let result = ged(&g1, &g2, GedOptions { labeled: true, budget: 1 });
        assert!(result.bounds.lower <= result.bounds.upper);
        assert_eq!(result.bounds.ged, result.bounds.upper);
        assert_eq!(result.bounds.exact, result.bounds.lower == result.bounds.upper);
        assert_eq!(result.bounds.exact, result.unproved.is_none());
        assert_eq!(mapping_cost(&g1, &g2, &result.mapping, true), result.bounds.upper);
        if !result.bounds.exact {
            found_inexact = true;
            assert_eq!(result.unproved, Some(policyc_ir::analysis::ged::Unproved::Budget { budget: 1 }));
            let full = ged(&g1, &g2, GedOptions { labeled: true, budget: 10_000_000 });
            assert!(full.bounds.exact);
            assert!(result.bounds.lower <= full.bounds.ged && full.bounds.ged <= result.bounds.upper);
        }
    }
    assert!(found_inexact, "a budget of 1 must leave some case unproved");
}

#[test]
fn local_search_finds_the_success_shift_on_large_fsms() {
    // Appending a goal: old SUCCESS becomes the new goal's first step (its two in-edges exist
    // there), so the old FSM embeds in the new one: GED = |ΔN| + |ΔE| = 4 + 16.
    let g1 = Graph::of_fsm(
        &{
            let c = common::many_goals_case(60, false);
            lower_fsm(&c.bt, &c.model)
        },
        &common::many_goals_case(60, false).model,
    );
    let c2 = common::many_goals_case(61, false);
    let g2 = Graph::of_fsm(&lower_fsm(&c2.bt, &c2.model), &c2.model);
    let result = ged(&g1, &g2, GedOptions::unlabeled());
    assert_eq!(
        result.bounds,
        policyc_ir::analysis::ged::GedBounds { ged: 20, exact: true, lower: 20, upper: 20 }
    );
}

#[test]
#[ignore = "timing probe; run with --release -- --ignored --nocapture"]
fn timing_probe() {
    let small = five_cubes_case(5, false);
    let large = five_cubes_case(5, true);
    let g1 = Graph::of_fsm(&lower_fsm(&small.bt, &small.model), &small.model);
    let g2 = Graph::of_fsm(&lower_fsm(&large.bt, &large.model), &large.model);
    for labeled in [false, true] {
        let start = std::time::Instant::now();
        let mut r = None;
        for _ in 0..100 {
            r = Some(ged(&g1, &g2, GedOptions { labeled, budget: 50_000 }));
        }
        eprintln!(
            "labeled={labeled}: {:?} per call, {:?}",
            start.elapsed() / 100,
            r.map(|r| (r.bounds, r.expansions))
        );
    }
}
